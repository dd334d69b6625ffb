"""Projection to the window and colour interpolation: the divide, the viewport, the snapping, perspective correction."""

from __future__ import annotations

import numpy as np

from softrender.pipeline.fragment import interpolate
from softrender.pipeline.viewport import FIXED_ONE, to_window


def test_divide_viewport_and_snapping():
    # NDC (-1, -1) is the window's bottom-left corner, (1, 1) its top-right; depth [-1, 1] to [0, 1].
    clip = np.array([[[-2.0, -2.0, -2.0, 2.0], [4.0, 4.0, 4.0, 4.0], [0.0, 0.5, 0.0, 1.0]]])
    s = to_window(clip, 64, 48)
    np.testing.assert_array_equal(s.x[0], [0, 64 * FIXED_ONE, 32 * FIXED_ONE])
    np.testing.assert_array_equal(s.y[0], [0, 48 * FIXED_ONE, 36 * FIXED_ONE])
    np.testing.assert_allclose(s.z[0], [0.0, 1.0, 0.5])
    np.testing.assert_allclose(s.inv_w[0], [0.5, 0.25, 1.0])
    # 8 sub-pixel bits, rounded to nearest
    s = to_window(np.array([[[3 / 16384 - 1, -1.0, 0.0, 1.0], [0.0, 0.0, 0.0, 1.0], [0.5, 0.0, 0.0, 1.0]]]),
                  64, 48)
    assert s.x[0, 0] == 2  # 1.5 / 256 pixel rounds to 2 (half to even)
    assert s.area2[0] == (s.x[0, 1] - s.x[0, 0]) * (s.y[0, 2] - s.y[0, 0]) - (s.x[0, 2] - s.x[0, 0]) * (
        s.y[0, 1] - s.y[0, 0])


def test_perspective_correct_interpolation():
    """A colour ramp on a triangle seen at a slant: screen-space barycentrics, corrected by 1/w."""
    w = np.array([[1.0, 4.0, 2.0]])
    inv_w = 1.0 / w
    varyings = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], np.float32)
    rng = np.random.default_rng(0)
    l = rng.dirichlet([1, 1, 1], size=50)
    tri = np.zeros(50, np.int32)
    out = interpolate(np.arange(50), tri, l[:, 1].astype(np.float32), l[:, 2].astype(np.float32), inv_w,
                      np.eye(3)[None], np.zeros(1, np.int64), np.array([[0, 1, 2]], np.int32), varyings)
    q = l * inv_w
    q /= q.sum(axis=1, keepdims=True)
    np.testing.assert_allclose(out, q, atol=1e-6)
    # weights from clipping: a vertex halfway along an edge of the source triangle
    weights = np.array([[[1.0, 0, 0], [0.5, 0.5, 0], [0, 0, 1.0]]])
    out = interpolate(np.arange(1), np.zeros(1, np.int32), np.array([1.0], np.float32), np.array([0.0], np.float32),
                      np.ones((1, 3)), weights, np.zeros(1, np.int64), np.array([[0, 1, 2]], np.int32), varyings)
    np.testing.assert_allclose(out[0], [0.5, 0.5, 0.0], atol=1e-7)
