"""llvmpipe's plane arithmetic (``pipeline.planes``): the fused multiply-add and the compiled setup."""

from __future__ import annotations

from fractions import Fraction

import numba as nb
import numpy as np

from softrender.pipeline import planes


@nb.njit(cache=True)
def _fma_loop(a, b, c):
    out = np.empty_like(a)
    for i in range(a.shape[0]):
        out[i] = planes.fma32_jit(a[i], b[i], c[i])
    return out


def _exact_fma(a, b, c):
    """a * b + c rounded once to float32, with exact rationals (ties to even)."""
    v = Fraction(float(a)) * Fraction(float(b)) + Fraction(float(c))
    r = np.float32(float(v))  # float64 then float32: may double-round, so fix up from the neighbours
    cands = [np.nextafter(r, np.float32(-np.inf)), r, np.nextafter(r, np.float32(np.inf))]
    dist = [abs(Fraction(float(x)) - v) for x in cands]
    best = min(dist)
    ties = [x for x, d in zip(cands, dist) if d == best]
    return ties[0] if len(ties) == 1 else next(x for x in ties if int(x.view(np.int32)) % 2 == 0)


def test_fma32_is_one_rounding_in_numpy_and_compiled():
    rng = np.random.default_rng(3)
    a, b = rng.standard_normal(4000).astype(np.float32), rng.standard_normal(4000).astype(np.float32)
    c = (-(a.astype(np.float64) * b)).astype(np.float32)  # cancellation: where a plain multiply-add loses bits
    c[::2] = rng.standard_normal(2000).astype(np.float32)
    want = np.array([_exact_fma(x, y, z) for x, y, z in zip(a, b, c)], np.float32)
    assert (planes.fma32(a, b, c) == want).all()
    assert (_fma_loop(a, b, c) == want).all()
    assert (planes.fma32(a, b, c) != (a * b + c)).any()  # the test can tell a fused from an unfused one


def test_compiled_depth_planes_equal_the_numpy_reference():
    rng = np.random.default_rng(4)
    clip = rng.uniform(-1, 1, size=(5000, 3, 4)).astype(np.float32)
    clip[..., 3] = rng.uniform(0.2, 3.0, size=(5000, 3))
    area2 = rng.integers(-5, 6, size=5000)
    got = planes.depth_planes(clip, area2, 160, 120)
    want = planes.reference_depth_planes(clip, area2, 160, 120)
    assert ((got == want) | (np.isnan(got) & np.isnan(want))).all()
    # vertices made by clipping are mapped by the clipper, without a fused multiply-add
    fresh = rng.random((5000, 3)) < 0.5
    got_fresh = planes.depth_planes(clip, area2, 160, 120, fresh)
    want_fresh = planes.reference_depth_planes(clip, area2, 160, 120, fresh)
    assert ((got_fresh == want_fresh) | (np.isnan(got_fresh) & np.isnan(want_fresh))).all()
    assert (got_fresh != got).any()  # the test can tell the two mappings apart


def test_depth24_rounds_to_even_in_float32():
    z = np.array([0.0, 1.0, 0.5, 2.0, -1.0], np.float32)
    assert planes.depth24(z).tolist() == [0, 16777215, 8388608, 16777215, 0]  # 0.5 * (2^24 - 1) ties to even


@nb.njit(cache=True)
def _line_planes(winpos, edges):
    out = np.empty((winpos.shape[0], 3), np.float32)
    area2 = np.zeros(winpos.shape[0], np.int64)
    for t in range(winpos.shape[0]):
        i, j = planes.line_ends(edges, t)
        g, pi, pj = planes.line_setup(winpos, area2, t, i, j)
        out[t, 0], out[t, 1], out[t, 2] = planes.line_coefficients(g, winpos[t, pi, 3], winpos[t, pj, 3])
    return out


def test_compiled_line_planes_equal_the_numpy_reference():
    """Lines of every slope, of no length, horizontal and vertical: the compiled setup (float32 throughout)
    is the numpy reference's to the bit, and the planes give the ends' values along the major axis."""
    rng = np.random.default_rng(5)
    n = 6000
    winpos = np.zeros((n, 3, 4), np.float32)
    winpos[:, :, :2] = rng.uniform(0, 200, size=(n, 3, 2))
    winpos[:, :, 3] = rng.uniform(0, 1, size=(n, 3))
    winpos[::7, 1, 1] = winpos[::7, 0, 1]  # horizontal
    winpos[1::7, 1, 0] = winpos[1::7, 0, 0]  # vertical
    winpos[2::97, 1, :2] = winpos[2::97, 0, :2]  # no length
    edges = np.zeros((n, 3), np.bool_)
    edges[:, 0] = True  # the edge from vertex 0 to vertex 1
    got = _line_planes(winpos, edges)
    w = winpos
    want = planes.reference_line_planes(w[:, 0, 0], w[:, 0, 1], w[:, 1, 0], w[:, 1, 1], w[:, 0, 3], w[:, 1, 3])
    assert (got == want).all()
    # the plane is the first end's value there, the second's one major-axis length away (to rounding)
    x1, y1, x2, y2 = (w[:, k // 2, k % 2].astype(np.float64) for k in range(4))
    at = lambda x, y: got[:, 0] + got[:, 1] * (x - 0.5) + got[:, 2] * (y - 0.5)
    ok = (x1 != x2) | (y1 != y2)
    assert np.allclose(at(x1, y1)[ok], w[ok, 0, 3], atol=1e-3)
    assert np.allclose(at(x2, y2)[ok], w[ok, 1, 3], atol=1e-3)
