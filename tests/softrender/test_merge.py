"""The output merger's fast paths against their plain references.

- ``merge.resolve_abuffer`` (lists built and resolved band by band) against
  ``pixel_lists`` + ``resolve_back_to_front`` (one global counting sort, then
  one pixel per task), on random fragment streams with several draws, mixed
  blend states, depth ties and fragments behind the opaque depth.
- The blend stage's written-out over operator against the blend arithmetic
  spelled out in Python from the ``merge`` docstring.
- ``fragment.interpolate_runs`` against ``fragment.interpolate``, and the
  single-pass fragment stream's cap handling.
"""

from __future__ import annotations

import numpy as np
import pytest

from softrender.pipeline.fragment import interpolate, interpolate_runs
from softrender.pipeline.merge import blend_into, pixel_lists, resolve_abuffer, resolve_back_to_front, unorm8_colors
from softrender.pipeline.rasterize import TooManyFragments, fragment_stream
from softrender.scene.blend import EQUATIONS, FACTORS

# -- the blend arithmetic, plainly -------------------------------------------


def unorm8(v: float) -> int:
    """llvmpipe's float to unorm8: clamp, times 255 in float32, round half to even."""
    return int(np.rint(np.float32(min(max(v, 0.0), 1.0)) * np.float32(255.0)))


def mul(a: int, b: int) -> int:
    """a * b / 255 as llvmpipe's lp_build_mul_norm (Blinn's geometric series with rounding)."""
    t = a * b
    return (t + (t >> 8) + 128) >> 8


def test_the_product_is_llvmpipes_not_the_rounded_quotient():
    """The products where the two differ are the ones the merger must get as llvmpipe does."""
    got = np.zeros((1, 4), np.uint8)
    got[0] = (229, 0, 0, 255)
    # src * dst_color + dst * zero: 152 * 229 / 255 = 136.502, which llvmpipe's product gives as 136
    blend_into(got, 0, np.float32([152 / 255, 0, 0, 1]), codes_of(("dst_color", "zero", "one", "zero", "add", "add")),
               np.zeros(4, np.float32))
    assert got[0, 0] == 136 and round(152 * 229 / 255) == 137


def factor(name: str, s: int, sa: int, d: int, da: int, k: int, ka: int, alpha: bool) -> int:
    return {"zero": 0, "one": 255, "src_color": s, "one_minus_src_color": 255 - s, "dst_color": d,
            "one_minus_dst_color": 255 - d, "src_alpha": sa, "one_minus_src_alpha": 255 - sa, "dst_alpha": da,
            "one_minus_dst_alpha": 255 - da, "constant_color": k, "one_minus_constant_color": 255 - k,
            "constant_alpha": ka, "one_minus_constant_alpha": 255 - ka,
            "src_alpha_saturate": 255 if alpha else min(sa, 255 - da)}[name]


def reference_blend(src, dst, state, constant):
    """RGBA8 ``dst`` after blending float RGBA ``src`` with ``state`` (names) and float ``constant``."""
    s = [unorm8(v) for v in src]
    k = [unorm8(v) for v in constant]
    out = []
    for c in range(4):
        alpha = c == 3
        fs, fd, eq = (state[2], state[3], state[5]) if alpha else (state[0], state[1], state[4])
        S = factor(fs, s[c], s[3], dst[c], dst[3], k[c], k[3], alpha)
        D = factor(fd, s[c], s[3], dst[c], dst[3], k[c], k[3], alpha)
        r = {"add": mul(s[c], S) + mul(dst[c], D), "subtract": mul(s[c], S) - mul(dst[c], D),
             "reverse_subtract": mul(dst[c], D) - mul(s[c], S), "min": min(s[c], dst[c]),
             "max": max(s[c], dst[c])}[eq]
        out.append(min(max(r, 0), 255))
    return out


def codes_of(state):
    return np.array([FACTORS[state[0]], FACTORS[state[1]], FACTORS[state[2]], FACTORS[state[3]],
                     EQUATIONS[state[4]], EQUATIONS[state[5]]], np.int64)


OVER_STATES = [
    ("src_alpha", "one_minus_src_alpha", "one", "one_minus_src_alpha", "add", "add"),
    ("src_alpha", "one_minus_src_alpha", "src_alpha", "one_minus_src_alpha", "add", "add"),
    # one written-out half with the other general
    ("src_alpha", "one_minus_src_alpha", "dst_alpha", "one", "add", "max"),
    ("one", "one_minus_src_alpha", "one", "one_minus_src_alpha", "add", "add"),
    ("src_alpha", "one_minus_src_alpha", "one", "one_minus_src_alpha", "subtract", "add"),
]


@pytest.mark.parametrize("state", OVER_STATES)
def test_blend_stage_equals_the_arithmetic_spelled_out(state):
    rng = np.random.default_rng(7)
    codes = codes_of(state)
    constant = np.array([0.2, 0.4, 0.6, 0.8], np.float32)
    src = rng.random((3000, 4)).astype(np.float32) * 1.2 - 0.1  # some outside [0, 1]: clamped
    src[:256, 3] = np.arange(256) / 255.0                        # every source alpha
    dst = rng.integers(0, 256, (3000, 4)).astype(np.uint8)
    dst[:256, 0] = np.arange(256)                                # every destination value
    got = dst.copy()
    for i in range(len(src)):
        blend_into(got, i, src[i], codes, constant)
    want = np.array([reference_blend([float(v) for v in src[i]], [int(v) for v in dst[i]], state,
                                     [float(v) for v in constant]) for i in range(len(src))])
    np.testing.assert_array_equal(got, want)


# -- the A-buffer: fused band resolve against lists + resolve ------------------


def random_stream(rng, width, height, band_rows, n):
    """A fragment stream's fields: pixels grouped by band (as the rasterizer hands them), random order within."""
    pixel = rng.integers(0, width * height, n)
    band = (pixel // width) // band_rows
    order = np.argsort(band, kind="stable")
    pixel = pixel[order]
    n_bands = (height + band_rows - 1) // band_rows
    band_start = np.zeros(n_bands + 1, np.int64)
    np.cumsum(np.bincount(band[order], minlength=n_bands), out=band_start[1:])
    depth = rng.integers(100, 140, n).astype(np.uint32)  # narrow: many equal depths
    return pixel, band_start, depth


@pytest.mark.parametrize("seed", range(6))
def test_fused_abuffer_equals_lists_then_resolve(seed):
    rng = np.random.default_rng(seed)
    width, height, band_rows = 17, 13, 3
    pixel, band_start, depth = random_stream(rng, width, height, band_rows, 900)
    n_draws = 3
    names, equations = list(FACTORS), list(EQUATIONS)
    states = [OVER_STATES[0]] + [tuple(rng.choice(names, 4)) + tuple(rng.choice(equations, 2)) for _ in range(2)]
    codes = np.stack([codes_of(s) for s in states])
    constant = rng.random((n_draws, 4)).astype(np.float32)
    n_tris = 20
    draw_of_tri = rng.integers(0, n_draws, n_tris).astype(np.int64)
    tri = rng.integers(0, n_tris, len(pixel)).astype(np.int32)
    rgba = rng.random((len(pixel), 4)).astype(np.float32)
    zbuf = rng.integers(110, 200, width * height).astype(np.uint32)  # some fragments behind the opaque depth
    color = rng.integers(0, 256, (width * height, 4)).astype(np.uint8)

    want = color.copy()
    start, lists = pixel_lists(pixel, width * height, depth=depth)
    resolve_back_to_front(start, lists, depth, draw_of_tri[tri], rgba, codes, constant, zbuf, want)
    got = color.copy()
    resolve_abuffer(band_start, pixel, depth, tri, draw_of_tri, unorm8_colors(rgba), codes, constant, zbuf, got)
    assert not np.array_equal(want, color)  # the case blends something
    np.testing.assert_array_equal(got, want)


def test_pixel_lists_are_back_to_front_with_ties_in_stream_order():
    pixel = np.array([4, 1, 4, 4, 1, 4])
    depth = np.array([10, 5, 30, 10, 7, 20], np.uint32)
    start, order = pixel_lists(pixel, 6, depth=depth)
    assert list(order[start[1]:start[2]]) == [4, 1]
    assert list(order[start[4]:start[5]]) == [2, 5, 0, 3]  # 30, 20, then the two 10s in stream order


# -- interpolation over runs of one triangle -----------------------------------


def clipped_batch():
    """A scene whose triangles cross the near plane (clip weights that are not the identity)."""
    from support import SCENES

    from softrender.pipeline.draw import batch, vertex_stage
    from softrender.resolve import load_scene

    scene = load_scene(SCENES / "clip_near.toml").with_size(160, 120)
    draws = vertex_stage(scene)
    return scene, draws, batch(draws, range(len(draws)))


def test_interpolate_runs_equals_interpolate():
    scene, draws, b = clipped_batch()
    assert not np.allclose(b.weights, np.eye(3)[None])  # clipping made new vertices
    frags = fragment_stream(b.screen, np.full((120, 160), 2 ** 24 - 1, np.uint32), 10 ** 9)
    d = draws[0]
    rows = np.flatnonzero(b.draw[frags.tri] == 0)
    args = (rows, frags.tri, frags.b1, frags.b2, b.screen.inv_w, b.weights, b.source, d.mesh.indices, d.varyings)
    plain, runs = interpolate(*args), interpolate_runs(*args)
    assert len(rows) > 1000
    np.testing.assert_allclose(runs, plain, rtol=1e-6, atol=1e-6)
    assert np.mean(runs == plain) > 0.99  # float64 regrouping: a float32 rounding flips rarely


# -- the fragment stream's cap -------------------------------------------------


def test_stream_cap_between_the_fragments_and_the_covered_pixels():
    """The single pass reserves room for every covered pixel; when that is over the cap but the fragments that
    pass the depth bound are not, it counts exactly and still delivers them; over the cap it refuses."""
    _, _, b = clipped_batch()
    free = np.full((120, 160), 2 ** 24 - 1, np.uint32)
    everything = fragment_stream(b.screen, free, 10 ** 9)
    bound = np.zeros_like(free)
    bound[:, :60] = 2 ** 24 - 1  # only the left part of the window lets fragments through
    want = fragment_stream(b.screen, bound, 10 ** 9)
    assert 0 < len(want) < len(everything)
    got = fragment_stream(b.screen, bound, len(want))  # cap below the reserved room, at the real count
    for f in ("pixel", "tri", "b1", "b2", "depth", "band_start"):
        np.testing.assert_array_equal(getattr(got, f), getattr(want, f), err_msg=f)
    keep = (everything.pixel % 160) < 60
    np.testing.assert_array_equal(want.pixel, everything.pixel[keep])
    with pytest.raises(TooManyFragments, match=f"{len(want)} fragments"):
        fragment_stream(b.screen, bound, len(want) - 1)
