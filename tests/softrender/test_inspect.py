"""The pixel inspector's fragment list replays the blend stage to the very pixel the renderer wrote."""

from __future__ import annotations

from dataclasses import replace

import pytest
from support import SCENES

import softrender
from softrender.pipeline.inspect import pixel_fragments


@pytest.mark.parametrize("method", ["abuffer", "ordered", "sorted"])
def test_steps_end_at_the_rendered_pixel(method):
    scene = softrender.load_scene(SCENES / "transparency_layers.toml")
    scene = replace(scene, render=replace(scene.render, transparency=method, size=(96, 72)))
    image = softrender.render(scene)
    checked = 0
    for x, y in [(48, 36), (30, 40), (60, 30), (5, 5)]:
        opaque, steps = pixel_fragments(scene, x, y)
        final = steps[-1].after if steps else opaque
        assert tuple(image[y, x]) == final
        for a, b in zip(steps, steps[1:]):
            assert a.after == b.before
        checked += len(steps)
    assert checked >= 4, "the pixels chosen must have transparent fragments"


def test_back_to_front_for_the_abuffer():
    scene = softrender.load_scene(SCENES / "transparency_layers.toml")
    _, steps = pixel_fragments(scene, scene.render.size[0] // 2, scene.render.size[1] // 2)
    depths = [s.depth for s in steps]
    assert len(depths) >= 2 and depths == sorted(depths, reverse=True)
    assert steps[0].equation[0].startswith("R = ")


def test_outside_the_image_is_an_error():
    scene = softrender.load_scene(SCENES / "transparency_layers.toml")
    with pytest.raises(ValueError, match="outside"):
        pixel_fragments(scene, -1, 0)


def test_opaque_fragments_winner_is_the_rendered_pixel():
    # overlap.toml: a cube, a sphere and a torus intersecting, cull = "none" (front and back faces at a pixel).
    # Oracle: the rendered image and depth; each object's own nearest fragment from a render of it alone.
    from softrender.pipeline.inspect import inspect_pixel

    scene = replace(softrender.load_scene(SCENES / "overlap.toml"), render=replace(
        softrender.load_scene(SCENES / "overlap.toml").render, size=(80, 60)))
    fb = softrender.draw_frame(scene)
    image, depth = fb.image(), fb.depth_image()
    alone = {}
    for k in range(len(scene.objects)):
        only = replace(scene, objects=[replace(o, visible=i == k) for i, o in enumerate(scene.objects)])
        alone[k] = softrender.draw_frame(only).depth_image()
    losers = 0
    for x, y in [(40, 30), (35, 25), (45, 33), (30, 35), (50, 28), (2, 2)]:
        r = inspect_pixel(scene, x, y)
        assert r.steps == [] and r.opaque == tuple(image[y, x])
        ops = r.opaque_fragments
        if (x, y) == (2, 2):
            assert ops == [] and image[y, x].tolist() == [242, 242, 242, 255]  # the clear colour only
            continue
        winners = [f for f in ops if f.winner]
        assert len(winners) == 1
        w = winners[0]
        assert w.color8 == tuple(image[y, x]) and w.depth == pytest.approx(depth[y, x], abs=1e-9)
        for f in ops:
            assert f.depth >= w.depth and f.fate in ("winner", "overwritten", "failed")
            assert f.depth >= alone[f.object_index][y, x] - 1e-9  # no nearer than the object's own nearest
        for k in {f.object_index for f in ops}:
            assert min(f.depth for f in ops if f.object_index == k) == pytest.approx(alone[k][y, x], abs=1e-9)
        for k, d in alone.items():  # every object that covers the pixel is listed
            assert (d[y, x] < 1.0) == any(f.object_index == k for f in ops)
        # in drawing order: "failed" when behind the running depth, "overwritten" when a nearer one came later
        z = 2.0
        for f in ops:
            assert (f.fate == "failed") == (f.depth >= z) or f.winner
            z = min(z, f.depth)
        losers += len(ops) - 1
    assert losers >= 5, "the pixels chosen must have depth-test losers"


def test_opaque_fragments_under_transparent_ones():
    from softrender.pipeline.inspect import inspect_pixel

    scene = softrender.load_scene(SCENES / "transparency_layers.toml")
    w, h = scene.render.size
    r = inspect_pixel(scene, w // 2, h // 2)
    assert len(r.steps) >= 2
    winners = [f for f in r.opaque_fragments if f.winner]
    if winners:
        assert winners[0].color8 == r.opaque
    for s in r.steps:  # a transparent fragment behind the opaque winner is dropped
        assert not winners or s.dropped == (s.depth >= winners[0].depth)
