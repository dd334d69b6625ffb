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
