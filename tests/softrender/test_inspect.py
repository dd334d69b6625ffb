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
