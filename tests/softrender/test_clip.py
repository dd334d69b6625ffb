"""Sutherland-Hodgman clipping in homogeneous clip space: properties that must hold for any triangle."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from softrender.pipeline.clip import clip_triangles, plane_distances

# float32 positions, as the vertex shader gives them: the clipper computes new vertices in float32 (as
# llvmpipe does), so "on the plane" and "the weighted combination" hold to float32's rounding
coord = st.floats(-3.0, 3.0, allow_nan=False, width=32)
w_coord = st.floats(-1.0, 3.0, allow_nan=False, width=32)
F32_TOL = 1e-6  # a few units in the last place of float32, relative to the coordinates' size
vertex = st.tuples(coord, coord, coord, w_coord)
triangle = st.lists(vertex, min_size=3, max_size=3)


def clip_one(tri):
    clip = np.array(tri, float)
    return clip, clip_triangles(clip, np.array([[0, 1, 2]], np.int32))


@settings(max_examples=300, deadline=None)
@given(triangle)
def test_outputs_lie_inside_and_on_the_source_plane(tri):
    clip, out = clip_one(tri)
    if len(out.source) == 0:
        return
    assert (out.source == 0).all()
    # every output vertex is inside the view volume (up to rounding)
    d = plane_distances(out.clip.reshape(-1, 4))
    scale = np.abs(out.clip.reshape(-1, 4)).max(axis=1, keepdims=True) + 1
    assert (d >= -F32_TOL * scale).all()
    # and is the weighted combination of the source vertices its weights say
    np.testing.assert_allclose(out.weights.sum(axis=2), 1.0, atol=1e-9)
    np.testing.assert_allclose(out.weights @ clip, out.clip, rtol=0, atol=F32_TOL * (np.abs(clip).max() + 1))
    assert out.weights.min() >= -1e-9


@settings(max_examples=200, deadline=None)
@given(triangle)
def test_inside_triangles_pass_unchanged_and_outside_ones_vanish(tri):
    clip, out = clip_one(tri)
    inside = (plane_distances(clip) >= 0).all()
    if inside:
        assert len(out.source) == 1
        np.testing.assert_array_equal(out.clip[0], clip)
        assert out.edges.all()
    if ((plane_distances(clip) < 0).all(axis=0)).any():
        assert len(out.source) == 0


def test_near_plane_crossing_splits_into_two_and_flags_the_new_edge():
    # one vertex behind the eye (w < 0): clipped by the near plane z >= -w
    tri = [(0.0, 0.0, 0.5, 1.0), (0.5, 0.0, 0.5, 1.0), (0.0, 0.0, -3.0, -1.0)]
    _, out = clip_one(tri)
    assert len(out.source) == 2                        # a quad, as a fan of two triangles
    assert (out.clip[:, :, 3] > 0).all()               # nothing behind the eye survives
    assert out.edges.sum() == 3                        # 4 polygon edges + 1 diagonal; the edge on the plane is not flagged
    np.testing.assert_allclose(out.clip[:, :, 2] + out.clip[:, :, 3] >= -F32_TOL, True)  # on it, to float32


def test_clipped_area_in_ndc_matches_an_analytic_case():
    # a big triangle in the z = 0 plane with w = 1 covers the square [-1, 1]^2 entirely
    tri = [(-10.0, -10.0, 0.0, 1.0), (30.0, -10.0, 0.0, 1.0), (-10.0, 30.0, 0.0, 1.0)]
    _, out = clip_one(tri)
    p = out.clip[:, :, :2] / out.clip[:, :, 3:]
    e1, e2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    area = 0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]).sum()
    assert abs(area - 4.0) < 1e-9


def test_order_is_preserved_across_many_triangles():
    rng = np.random.default_rng(0)
    clip = rng.uniform(-2, 2, (300, 4))
    clip[:, 3] = rng.uniform(0.2, 2, 300)
    idx = rng.integers(0, 300, (200, 3)).astype(np.int32)
    out = clip_triangles(clip, idx)
    assert (np.diff(out.source) >= 0).all()
    assert len(np.unique(out.source)) > 50
