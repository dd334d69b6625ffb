"""Sutherland-Hodgman clipping in homogeneous clip space, recursive over the planes.

The same algorithm as the iterative clipper (``softrender.pipeline.clip`` states it
and its cases), written the way it is often taught: clipping a
polygon against the planes ``p, p + 1, ...`` is clipping it against plane
``p`` and then clipping the result against the planes after ``p``::

    clip(polygon, p) = polygon                        if p is past the last plane or the polygon is empty
                     = clip(one_plane(polygon, p), p + 1)   otherwise

``one_plane`` walks the polygon's edges: an inside vertex is kept, an edge
that crosses the plane adds the intersection ``A + t (B - A)`` with
``t = d_A / (d_A - d_B)`` (``d`` the signed distance, ``>= 0`` inside). Weights on
the source triangle and edge flags ride along with every vertex.
"""

import numba as nb
import numpy as np

from softrender.algorithms.variants import ClipAlgorithm, compiled, register
from softrender.pipeline.clip import MAX_POLY, PLANES, ClippedTriangles, clip_with, fan

_AXES = np.array([a for a, _ in PLANES], np.int64)
_SIGNS = np.array([s for _, s in PLANES], np.float64)


@nb.njit(cache=True, nogil=True)
def one_plane(poly, wts, flags, n, axis, sign):
    """Clip the n-gon against the plane ``w + sign * coordinate[axis] >= 0``: (poly, wts, flags, m)."""
    ### BEGIN SOLUTION
    out_poly = np.empty((MAX_POLY + 1, 4))
    out_wts = np.empty((MAX_POLY + 1, 3))
    out_flags = np.empty(MAX_POLY + 1, np.bool_)
    m = 0
    for i in range(n):
        j = (i + 1) % n
        da = poly[i, 3] + sign * poly[i, axis]
        db = poly[j, 3] + sign * poly[j, axis]
        if da >= 0.0:  # A inside: kept, its edge flag with it (none when it leaves the polygon on the plane)
            out_poly[m] = poly[i]
            out_wts[m] = wts[i]
            out_flags[m] = flags[i] and not (da == 0.0 and db < 0.0)
            m += 1
        if (da > 0.0 and db < 0.0) or (da < 0.0 and db > 0.0):  # the edge crosses the plane between its ends
            t = da / (da - db)
            out_poly[m] = poly[i] + t * (poly[j] - poly[i])
            out_wts[m] = wts[i] + t * (wts[j] - wts[i])
            out_flags[m] = flags[i] if da < 0.0 else False  # leaving: the next edge runs along the plane
            m += 1
    return out_poly, out_wts, out_flags, m
    ### END SOLUTION


# Not cached: numba's cache cannot reload a self-recursive function (it crashes), so these two are
# compiled once per process, on first use.
@nb.njit(cache=False, nogil=True)
def clip_recursive(poly, wts, flags, n, p, axes, signs):
    """The n-gon clipped against planes ``p`` and after: (poly, wts, flags, m)."""
    ### BEGIN SOLUTION
    if p == axes.shape[0] or n < 3:
        return poly, wts, flags, n
    poly, wts, flags, n = one_plane(poly, wts, flags, n, axes[p], signs[p])
    return clip_recursive(poly, wts, flags, n, p + 1, axes, signs)
    ### END SOLUTION


@nb.njit(cache=False, nogil=True)
def _kernel(tri_clip, axes, signs):
    m = tri_clip.shape[0]
    out_clip = np.empty((m * (MAX_POLY - 2), 3, 4))
    out_w = np.empty((m * (MAX_POLY - 2), 3, 3))
    out_src = np.empty(m * (MAX_POLY - 2), np.int64)
    out_edges = np.empty((m * (MAX_POLY - 2), 3), np.bool_)
    k = 0
    for t in range(m):
        poly = np.zeros((MAX_POLY + 1, 4))
        wts = np.zeros((MAX_POLY + 1, 3))
        flags = np.ones(MAX_POLY + 1, np.bool_)
        for i in range(3):
            poly[i] = tri_clip[t, i]
            wts[i, i] = 1.0
        poly, wts, flags, n = clip_recursive(poly, wts, flags, 3, 0, axes, signs)
        k = fan(poly, wts, flags, n, t, out_clip, out_w, out_src, out_edges, k)
    return out_clip[:k], out_w[:k], out_src[:k], out_edges[:k]


def _probe():
    """Run the recursion as plain Python on one triangle (see ``variants.compiled``)."""
    poly, wts = np.zeros((MAX_POLY + 1, 4)), np.zeros((MAX_POLY + 1, 3))
    poly[:3, 3] = 1.0
    poly[1, 0] = poly[2, 1] = 0.5
    clip_recursive.py_func(poly, wts, np.ones(MAX_POLY + 1, np.bool_), 3, 0, _AXES, _SIGNS)


def clip(clip_positions, indices, width, height) -> ClippedTriangles:
    return clip_with(lambda tris: compiled(lambda: _kernel(tris, _AXES, _SIGNS), _probe), clip_positions, indices)


register("clip", ClipAlgorithm("sutherland_hodgman_recursive", clip,
                               "Sutherland-Hodgman, recursive over the six planes"))
