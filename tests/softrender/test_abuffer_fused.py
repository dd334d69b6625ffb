"""The fused A-buffer against the array path it stands for (``softrender.transparency.abuffer``).

The array path (``SOFTRENDER_FUSED=0``: the fragment stream, ``draw.shade``,
``merge.unorm8_colors``, ``merge.resolve_abuffer``) is the readable
reference; the fused kernel does the same arithmetic in the same order, so
every frame must come out bit for bit the same: every scene that draws an
A-buffer, each benchmark scene at alpha 0.5, blend states per object with
every factor pair and equation, and for any number of threads. The checks
count the kernel's calls, so that they cannot pass by both sides taking the
array path.
"""

from __future__ import annotations

import os
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest
from support import ROOT

from softrender import SceneError, load_scene, loads_scene, render
from softrender.scene.blend import EQUATIONS, FACTORS, BlendState
from softrender.transparency import abuffer, common

TRANSPARENT_SCENES = sorted(p for p in (ROOT / "scenes").glob("*.toml")
                            if "transparency" in p.read_text() or "alpha" in p.read_text())


def both_ways(scene, monkeypatch):
    """``(array path, fused path, kernel calls)`` for ``scene`` drawn as an A-buffer."""
    scene = replace(scene, render=replace(scene.render, transparency="abuffer"))
    monkeypatch.setenv("SOFTRENDER_FUSED", "0")
    reference = render(scene)
    monkeypatch.setenv("SOFTRENDER_FUSED", "1")
    calls = []
    kernel = abuffer._abuffer_kernel
    monkeypatch.setattr(abuffer, "_abuffer_kernel", lambda *a: calls.append(1) or kernel(*a))
    image = render(scene)
    assert not abuffer._unavailable
    return reference, image, calls


def assert_same(reference, image, what):
    assert np.array_equal(image, reference), f"{what}: {(image != reference).any(axis=2).sum()} pixels differ"


@pytest.mark.parametrize("path", TRANSPARENT_SCENES, ids=lambda p: p.stem)
def test_every_transparent_scene_is_the_same_image_both_ways(path, monkeypatch):
    scene = load_scene(path).with_size(96, 72)
    reference, image, _ = both_ways(scene, monkeypatch)
    assert_same(reference, image, path.stem)


@pytest.mark.parametrize("name", ["cube", "torus", "helix", "transparency_layers", "transparency_intersecting"])
def test_the_kernel_draws_the_benchmark_and_layered_scenes(name, monkeypatch):
    """Alpha 0.5 everywhere (``bench --transparent``), and scenes that mix lit, unlit and opaque draws, clipped
    triangles and several draws per band: the kernel draws them (the test above would pass without it)."""
    scene = load_scene(ROOT / "scenes" / f"{name}.toml").with_size(120, 90)
    if not name.startswith("transparency"):
        scene = replace(scene, objects=[replace(o, alpha=0.5) for o in scene.objects])
    reference, image, calls = both_ways(scene, monkeypatch)
    assert calls, name
    assert_same(reference, image, name)


def deepest_list(scene) -> int:
    """The most transparent fragments in front of the opaque surface at one pixel (the array path's stream)."""
    from softrender.pipeline.draw import opaque_frame
    from softrender.transparency.common import transparent_fragments

    draws, rest, fb = opaque_frame(scene)
    _, frags, _ = transparent_fragments(scene, draws, rest, fb)
    keep = frags.depth < fb.depth.reshape(-1)[frags.pixel]
    return int(np.bincount(frags.pixel[keep]).max())


@pytest.mark.parametrize("slots", [1, 2])
def test_lists_longer_than_the_slot_planes_spill_and_come_out_the_same(slots, monkeypatch):
    """A pixel's fragments beyond the band's slot planes (``abuffer.SLOTS``) go to the band's spill list and are
    merged into the sorted list at the resolve: with 1 and 2 slots, scenes of up to 8 layers spill."""
    monkeypatch.setattr(abuffer, "SLOTS", slots)
    for name in ("transparency_layers", "transparency_intersecting", "helix"):
        scene = load_scene(ROOT / "scenes" / f"{name}.toml").with_size(120, 90)
        if not name.startswith("transparency"):
            scene = replace(scene, objects=[replace(o, alpha=0.5) for o in scene.objects])
        scene = replace(scene, render=replace(scene.render, transparency="abuffer"))
        assert deepest_list(scene) > slots, name  # the case is there: the check can fail
        reference, image, calls = both_ways(scene, monkeypatch)
        assert calls, name
        assert_same(reference, image, f"{name}, {slots} slots")


BLEND_SCENE = """
[render]
size = [40, 32]
clear_color = [0.3, 0.55, 0.8, 0.4]
transparency = "abuffer"
[[lights]]
kind = "directional"
direction = [-0.3, -0.5, -0.8]
color = [0.85, 0.85, 0.85]
[camera]
eye = [0.0, 0.0, 4.0]
target = [0.0, 0.0, 0.0]
up = [0.0, 1.0, 0.0]
[[objects]]
shape = "plane"
shader = "color"
color = [0.35, 0.2, 0.6]
translate = [0.6, 0.0, -1.0]
scale = [1.2, 3.0, 1.0]
[[objects]]
shape = "plane"
shader = "lambert_phong"
color = [0.9, 0.3, 0.15]
alpha = 0.45
translate = [-0.2, -0.2, -0.4]
scale = 0.9
[[objects]]
shape = "plane"
shader = "color"
color = [0.2, 0.8, 0.35]
alpha = 0.7
translate = [0.15, 0.1, 0.0]
scale = 0.9
[[objects]]
shape = "plane"
shader = "blinn_gouraud"
color = [0.25, 0.4, 0.95]
alpha = 0.6
translate = [0.0, 0.3, 0.4]
scale = 0.8
"""


def blend_scene(scene_state: BlendState, own_state: BlendState | None):
    """Four quads, three transparent and overlapping: the scene's blend state, the nearest quad its own."""
    scene = loads_scene(BLEND_SCENE)
    objects = list(scene.objects)
    objects[3] = replace(objects[3], blend=own_state)
    return replace(scene, render=replace(scene.render, blend=scene_state), objects=objects)


@pytest.mark.parametrize("src", list(FACTORS))
def test_every_factor_pair_is_the_same_both_ways(src, monkeypatch):
    """Every source factor against every destination factor (the scene's state), the nearest quad with a state
    of its own: the blend stage is the array path's (``merge.resolve_band``) on the same unorm8 sources."""
    own = BlendState(src="one_minus_dst_color", dst="src_alpha", equation="reverse_subtract",
                     color=(0.7, 0.2, 0.5, 0.35))
    for dst in FACTORS:
        scene = blend_scene(BlendState(src=src, dst=dst, color=(0.2, 0.4, 0.6, 0.8)), own)
        reference, image, calls = both_ways(scene, monkeypatch)
        assert calls
        assert_same(reference, image, f"{src}/{dst}")


def test_every_equation_and_separate_alpha_states_are_the_same_both_ways(monkeypatch):
    rng = np.random.default_rng(7)
    names, equations = list(FACTORS), list(EQUATIONS)
    differ = False
    for i in range(12):
        s, d, sa, da = (names[j] for j in rng.integers(0, len(names), 4))
        e, ea = equations[i % len(equations)], equations[rng.integers(0, len(equations))]
        scene = blend_scene(BlendState(src=s, dst=d, src_alpha=sa, dst_alpha=da, equation=e, equation_alpha=ea,
                                       color=(0.6, 0.1, 0.3, 0.5)), None)
        reference, image, calls = both_ways(scene, monkeypatch)
        assert calls
        assert_same(reference, image, f"{s},{d},{sa},{da},{e},{ea}")
        differ |= not np.array_equal(image, render(replace(scene, render=replace(scene.render, blend=BlendState()))))
    assert differ  # the states change the image: the check can fail


def test_draws_without_a_compiled_fragment_function_take_the_array_path(monkeypatch):
    """A texture or Cook-Torrance draw, or the view-angle alpha mode, sends the frame to the array path."""
    scene = load_scene(ROOT / "scenes" / "transparency_view_angle.toml").with_size(64, 48)
    reference, image, calls = both_ways(scene, monkeypatch)
    assert not calls
    assert_same(reference, image, "view_angle")
    layers = load_scene(ROOT / "scenes" / "transparency_layers.toml").with_size(64, 48)
    objects = [replace(o, shader="cook_torrance", params={}) if o.alpha < 1 else o for o in layers.objects]
    reference, image, calls = both_ways(replace(layers, objects=objects), monkeypatch)
    assert not calls
    assert_same(reference, image, "cook_torrance")


def test_over_the_cap_is_the_array_paths_error(monkeypatch):
    """The cap counts the same fragments on both paths: over it, the same one-line error, nothing drawn."""
    scene = load_scene(ROOT / "scenes" / "transparency_layers.toml").with_size(80, 60)
    messages = []
    for fused in ("0", "1"):
        monkeypatch.setenv("SOFTRENDER_FUSED", fused)
        monkeypatch.setattr(common, "ABUFFER_CAP", 1000)
        with pytest.raises(SceneError, match="more than the A-buffer's cap of 1000") as e:
            render(scene)
        messages.append(str(e.value))
    assert messages[0] == messages[1]


THREADS = """
import hashlib, numpy as np
from dataclasses import replace
from softrender import load_scene, render
img = []
for n in ("transparency_layers", "transparency_intersecting", "torus"):
    s = load_scene(f"scenes/{n}.toml").with_size(160, 120)
    s = replace(s, render=replace(s.render, transparency="abuffer"), objects=[replace(o, alpha=min(o.alpha, 0.5))
                                                                              for o in s.objects])
    img.append(render(s))
print(hashlib.sha256(np.concatenate(img).tobytes()).hexdigest())
"""


def test_the_same_image_for_any_number_of_threads():
    out = []
    for threads in ("1", "2"):
        done = subprocess.run([sys.executable, "-c", THREADS], cwd=ROOT, capture_output=True, text=True, check=True,
                              env={**os.environ, "NUMBA_NUM_THREADS": threads, "SOFTRENDER_FUSED": "1"})
        out.append(done.stdout)
    assert out[0] == out[1]


def test_the_vectorized_over_operator_is_the_blend_stage_bit_for_bit():
    """``abuffer._over32`` (the over operator on packed words, the band's vector loop) against the blend stage
    it stands for (``merge._blend_values``), both alpha factors: every source, alpha and destination value of a
    colour channel (2^24, the alpha channel's every pair with them), and 2^18 random whole words."""
    import numba as nb

    from softrender.pipeline.merge import _blend_values

    @nb.njit
    def word(r):
        return np.uint32(r[0] | (r[1] << 8) | (r[2] << 16) | (r[3] << 24))

    @nb.njit
    def differences(alpha_one, v_random, dst_random):
        state = (6, 7, 1 if alpha_one else 6, 7, 0, 0)
        ka = np.uint32(255 if alpha_one else 0)
        bad = 0
        for s in range(256):
            for a in range(256):
                for d in range(256):
                    r = _blend_values(s, 0, 0, a, d, 0, 0, d, state, 0, 0, 0, 0)
                    v, dst = np.uint32(s | (a << 24)), np.uint32(d | (d << 24))
                    bad += abuffer._over32(v, dst, ka) != word(r)
        for i in range(v_random.shape[0]):
            v, dst = v_random[i], dst_random[i]
            r = _blend_values(np.int64(v & 255), np.int64((v >> 8) & 255), np.int64((v >> 16) & 255),
                              np.int64(v >> 24), np.int64(dst & 255), np.int64((dst >> 8) & 255),
                              np.int64((dst >> 16) & 255), np.int64(dst >> 24), state, 0, 0, 0, 0)
            bad += abuffer._over32(v, dst, ka) != word(r)
        return bad

    rng = np.random.default_rng(3)
    v, dst = (rng.integers(0, 2**32, 2**18, dtype=np.uint32) for _ in range(2))
    for alpha_one in (True, False):
        assert differences(alpha_one, v, dst) == 0
    assert abuffer._over32(np.uint32(0x80FF0000), np.uint32(0xFF00FF00), np.uint32(255)) != np.uint32(0xFF00FF00)
