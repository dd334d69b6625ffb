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
