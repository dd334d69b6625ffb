"""The fused fragment path against the array path it stands for (``softrender.pipeline.fused``).

The array path (``SOFTRENDER_FUSED=0``) is the readable reference: the
fused kernel does the same arithmetic in the same order, so every scene must
come out bit for bit the same, and the same for any number of threads.
"""

from __future__ import annotations

import os
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest
from support import ROOT

from softrender import load_scene, render
from softrender.pipeline import fused
from softrender.shading.shaders import SHADERS, LambertPhong, get_shader, object_uniforms

SCENES = sorted((ROOT / "scenes").glob("*.toml"))


def both_ways(scene, monkeypatch):
    monkeypatch.setenv("SOFTRENDER_FUSED", "0")
    reference = render(scene)
    monkeypatch.setenv("SOFTRENDER_FUSED", "1")
    calls = []
    run = fused.run
    monkeypatch.setattr(fused, "run", lambda *a, **k: calls.append(1) or run(*a, **k))
    return reference, render(scene), calls


@pytest.mark.parametrize("path", SCENES, ids=lambda p: p.stem)
def test_every_scene_is_the_same_image_both_ways(path, monkeypatch):
    scene = load_scene(path).with_size(96, 72)
    reference, image, calls = both_ways(scene, monkeypatch)
    assert not fused._unavailable
    # the arithmetic is the array path's, operation for operation: equal to the bit
    assert np.array_equal(image, reference), f"{path.stem}: {(image != reference).any(axis=2).sum()} pixels differ"


def test_the_fused_kernel_draws_the_builtin_shaders(monkeypatch):
    """The benchmark scenes and the demo go through the kernel (the test above would pass without it); line
    scenes do not: their varyings come from the lines' own planes (``planes.interpolate_lines``)."""
    for name in ("cube", "default", "lines_lit"):
        scene = load_scene(ROOT / "scenes" / f"{name}.toml").with_size(64, 48)
        reference, image, calls = both_ways(scene, monkeypatch)
        assert bool(calls) == (scene.render.mode != "line"), name
        assert np.array_equal(image, reference)


def test_a_shader_that_overrides_fragment_is_not_fused():
    class Tinted(LambertPhong):
        name = "tinted_for_test"

        def fragment(self, u, v):
            return super().fragment(u, v) * 0.5

    scene = load_scene(ROOT / "scenes" / "cube.toml")
    u = object_uniforms(scene, scene.objects[0])
    assert fused.fragment_kind(Tinted(), u) == fused.NOT_FUSED
    assert fused.fragment_kind(get_shader("lambert_phong"), u) != fused.NOT_FUSED
    assert fused.fragment_kind(SHADERS["cook_torrance"], u) == fused.NOT_FUSED
    assert fused.fragment_kind(SHADERS["texture"], u) == fused.NOT_FUSED


def test_view_angle_alpha_below_one_is_left_to_the_array_path():
    scene = load_scene(ROOT / "scenes" / "cube.toml")
    obj = replace(scene.objects[0], alpha=0.5, alpha_mode="view_angle")
    u = object_uniforms(scene, obj)
    assert fused.fragment_kind(get_shader("lambert_phong"), u) == fused.NOT_FUSED


def test_a_mixed_frame_shades_the_other_draws_with_the_array_path(monkeypatch):
    """Fused and unfused draws in one visibility buffer: each pixel is shaded once, by its own draw's path."""
    scene = load_scene(ROOT / "scenes" / "default.toml").with_size(120, 90)
    objects = list(scene.objects)
    objects[1] = replace(objects[1], shader="cook_torrance", params={})
    scene = replace(scene, objects=objects)
    reference, image, calls = both_ways(scene, monkeypatch)
    assert calls
    assert np.array_equal(image, reference)


THREADS = """
import hashlib, numpy as np
from softrender import load_scene, render
img = np.concatenate([render(load_scene(f"scenes/{n}.toml").with_size(160, 120)) for n in ("default", "helix")])
print(hashlib.sha256(img.tobytes()).hexdigest())
"""


def test_the_same_image_for_any_number_of_threads():
    out = []
    for threads in ("1", "2"):
        done = subprocess.run([sys.executable, "-c", THREADS], cwd=ROOT, capture_output=True, text=True, check=True,
                              env={**os.environ, "NUMBA_NUM_THREADS": threads, "SOFTRENDER_FUSED": "1"})
        out.append(done.stdout)
    assert out[0] == out[1]


def test_lambert_under_one_directional_light_is_light_one_to_the_bit():
    """The kernel's vectorized case (``lighting.lambert_directional``) against ``light_one`` it stands for."""
    from softrender.shading.lighting import LAMBERT, LIGHT_DIRECTIONAL, lambert_directional, light_one

    rng = np.random.default_rng(12)
    n = rng.normal(size=(300, 3)).astype(np.float32)
    n[:20] = 0.0  # no normal at all: the clamp of the length
    albedo = rng.uniform(0.0, 1.5, size=(300, 3)).astype(np.float32)
    for i in range(len(n)):
        direction = rng.normal(size=3)
        direction /= np.linalg.norm(direction)
        lights = np.zeros((1, 10))
        lights[0, 0], lights[0, 1:4], lights[0, 4:7] = LIGHT_DIRECTIONAL, direction, rng.uniform(0.0, 1.2, 3)
        ambient = tuple(rng.uniform(0.0, 0.3, 3))
        expected = light_one(LAMBERT, np.float32(0), np.float32(0), np.float32(0), *n[i], *albedo[i], ambient, lights,
                             0, 1, (0.0, 0.0, 0.0), 1.0, 0.0)
        got = lambert_directional(*n[i], *albedo[i], ambient, tuple(lights[0, 1:7]))
        assert np.array(got).tobytes() == np.array(expected).tobytes(), i  # to the bit (a -0.0 too)


@pytest.mark.parametrize("segments", [64, 512], ids=["4k-serial", "32k-parallel"])
def test_the_binned_records_are_the_reference_binning(segments):
    """``fused._bin_records`` (ranges of triangles counted and written one after the other, or in parallel from
    ``PARALLEL_BINNING`` triangles on) lists each band's triangles in submission order, with their bounds
    clamped to the band: ``rasterize.reference_bin_by_band``."""
    from softrender.pipeline.draw import batch, vertex_stage
    from softrender.pipeline.rasterize import pixel_bounds, reference_bin_by_band

    scene = load_scene(ROOT / "scenes" / "torus.toml").with_size(203, 157)
    scene = replace(scene, objects=[replace(o, shape_params={**o.shape_params, "segments": segments})
                                    for o in scene.objects])
    draws = vertex_stage(scene)
    assert (len(draws[0].screen.x) >= fused.PARALLEL_BINNING) == (segments == 512)
    b, table = batch(draws, [0]), fused.draw_table(draws, [0])
    s = b.screen
    start, rec, reck, recz = fused._bin_records(s.x, s.y, s.zplane, s.area2, 203, 157, b.draw, b.source,
                                                table.tri_base, table.indices, True, True, 1 << 62)
    x0, x1, y0, y1 = pixel_bounds(s, 203, 157)
    want_start, want = reference_bin_by_band(y0, y1, (x0 > x1) | (y0 > y1), fused.ROWS, 157)
    assert np.array_equal(start, want_start)
    assert np.array_equal(rec[:, fused.REC_T], want)
    band = np.repeat(np.arange(len(start) - 1), np.diff(start))
    assert np.array_equal(rec[:, fused.REC_Y0], np.maximum(y0[want], band * fused.ROWS))
    assert np.array_equal(rec[:, fused.REC_Y1], np.minimum(y1[want], band * fused.ROWS + fused.ROWS - 1))
    assert np.array_equal(recz, s.zplane[want])
    src = table.indices[b.source[want]]
    assert np.array_equal(rec[:, fused.REC_V:fused.REC_V + 3], src)
    # beyond max_pairs: nothing written, the count said
    start2, rec2, reck2, recz2 = fused._bin_records(s.x, s.y, s.zplane, s.area2, 203, 157, b.draw, b.source,
                                                    table.tri_base, table.indices, True, True, int(start[-1]) - 1)
    assert np.array_equal(start2, start) and len(rec2) == len(reck2) == len(recz2) == 0


def test_binned_records_beyond_the_memory_budget_are_its_error(tmp_path, monkeypatch):
    """Triangles taller than a 16 x 8192 frame and as wide meet each of its 256 bands: 2,000 of them, cut in two by
    clipping at the top and the bottom of the view, would be 1,024,000 records (98 MB) beside the frame (8 MB).
    Under a 32 MB budget that is the budget's one-line error, naming what; under the default budget the frame
    renders."""
    from softrender import SceneError

    lines = []
    for i in range(2000):  # triangles from bottom to top, across the frame, each its own vertices (none merged)
        z = i * 1e-5
        lines += [f"v -1 -1.2 {z:.5f}", f"v 1 -1.2 {z:.5f}", f"v 0 1.2 {z:.5f}"]
    lines += [f"f {3 * i + 1} {3 * i + 2} {3 * i + 3}" for i in range(2000)]
    (tmp_path / "tall.obj").write_text("\n".join(lines) + "\n")
    (tmp_path / "s.toml").write_text("[render]\nsize = [16, 8192]\ncull = 'none'\n"
                                     "[camera]\neye = [0, 0, 3]\nup = [0, 1, 0]\nfov_y = 60\n"
                                     "[[objects]]\nmesh = 'tall.obj'\nscale = [0.003, 2, 1]\n")
    scene = load_scene(tmp_path / "s.toml")
    monkeypatch.setenv("SOFTRENDER_MEMORY_BUDGET", "32M")
    with pytest.raises(SceneError, match=r"16 x 8192 frame whose 4000 triangles cover 1024000 bands of 32 rows in all needs about .*"
                                         "more than the memory budget of 32.0 MB"):
        render(scene)
    monkeypatch.delenv("SOFTRENDER_MEMORY_BUDGET")
    assert render(scene)[..., :3].any()


def test_random_triangles_are_the_same_image_both_ways(tmp_path, monkeypatch):
    """A soup of triangles of every size and slope (slivers, ones wider than the window, ones seen edge on):
    the fused rasterizer walks each edge's bound from row to row (``fused._edge_walk``), which must give the
    very pixels ``rasterize._span`` gives each row."""
    rng = np.random.default_rng(7)
    n = 400
    centre = rng.uniform(-1.5, 1.5, size=(n, 1, 3))
    scale = np.exp(rng.uniform(np.log(0.005), np.log(2.0), size=(n, 1, 1)))
    v = (centre + scale * rng.normal(size=(n, 3, 3))).reshape(-1, 3)
    v[: 3 * 40, 2] = v[: 3 * 40: 3, 2].repeat(3)  # some triangles in planes of constant z
    lines = [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in v] + [f"f {3 * i + 1} {3 * i + 2} {3 * i + 3}" for i in range(n)]
    mesh = tmp_path / "soup.obj"
    mesh.write_text("\n".join(lines) + "\n")
    scene = load_scene(ROOT / "scenes" / "cube.toml").with_size(211, 163)
    scene = replace(scene, render=replace(scene.render, cull="none"),
                    objects=[replace(scene.objects[0], shape=None, mesh=str(mesh), shader="lambert_phong")])
    reference, image, calls = both_ways(scene, monkeypatch)
    assert calls and not fused._unavailable
    assert (reference != reference[0, 0]).any(axis=2).sum() > 5000
    assert np.array_equal(image, reference), f"{(image != reference).any(axis=2).sum()} pixels differ"
