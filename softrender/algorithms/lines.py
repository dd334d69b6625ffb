"""What every line algorithm shares: walking the triangle edges and turning pixels into fragments.

``mode = "line"`` draws each triangle's flagged edges (the edges of the source
triangle; those made by clipping are not drawn, as OpenGL's edge flags say).
A line algorithm only answers one question: *which pixels does the segment
from a to b light, and how much?* It is one compiled function::

    pixels(ax, ay, bx, by, width, height, px, py, cov) -> n

taking the end points in window coordinates (pixels, y up, pixel centres at
``+0.5``) and the window's size, and writing ``n`` pixels into ``px``, ``py``
(int64) with their coverage in ``cov`` (float32, 1 for aliased lines). The
buffers hold at least ``2 * (max(|bx - ax|, |by - ay|) + 4)`` pixels; pixels
outside the window are dropped here, so an algorithm need not clip (but one
that starts from the pixels holding its end points should keep those in the
window: an edge exactly on the right or top side, ``x = width``, lies in the
window and OpenGL draws it in the last column).

Everything else is the driver's (:func:`line_stream`), the same for every
algorithm: edges are walked in submission order by one thread (so an edge
shared by two triangles always keeps the first one's fragments at equal
depth, and the image never flickers), each triangle's edges in OpenGL's order
(v2 -> v0, v0 -> v1, v1 -> v2, as Mesa's polygon-mode stage emits them); a
fragment's depth is the line's depth plane at the pixel, set up as llvmpipe
sets a line up (``planes.line_setup``: along the major axis, in float32 from
the window positions llvmpipe computes), so that it equals OpenGL's wherever
the algorithm lights the pixel OpenGL lights, and is tested against
``bound``; its barycentrics are ``1 - t`` and ``t`` on the edge's two
vertices, ``t`` (0 at the first end point, 1 at the second) the projection of
its pixel centre on the edge, clamped to [0, 1] (the varyings are the line's
planes at the pixel, ``planes.interpolate_lines``; the barycentrics serve
triangles that carry no window positions of llvmpipe's).

The driver takes the algorithm's function as an argument, a first-class
function of the signature :data:`PIXELS`: the driver is compiled once for
every algorithm and cached like any kernel, and it calls the algorithm through
its address (one call per edge, so not inlining it costs nothing that shows).
A new algorithm is one function and one registration.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from softrender.algorithms.variants import compiled
from softrender.pipeline.planes import depth_of, line_coefficients, line_setup, setup_order
from softrender.pipeline.rasterize import FragmentStream, TooManyFragments
from softrender.pipeline.viewport import FIXED_ONE

# Each triangle's edges in the order OpenGL draws them: (first vertex, second vertex).
EDGE_ORDER = np.array([[2, 0], [0, 1], [1, 2]], np.int64)
# Edge flag e belongs to the edge from vertex e to vertex e + 1 (``clip.ClippedTriangles``).
EDGE_FLAG = np.array([2, 0, 1], np.int64)
_PROBE = (np.zeros(16, np.int64), np.zeros(16, np.int64), np.zeros(16, np.float32))


# The line function's signature: ``pixels(ax, ay, bx, by, width, height, px, py, cov) -> n``.
PIXELS = nb.types.FunctionType(nb.int64(nb.float64, nb.float64, nb.float64, nb.float64, nb.int64, nb.int64,
                                        nb.int64[::1], nb.int64[::1], nb.float32[::1]))
_IN = lambda dtype, ndim: nb.types.Array(dtype, ndim, "C", readonly=True)  # read here: writable arrays fit too
_OUT = (nb.int64[::1], nb.int32[::1], nb.float32[::1], nb.float32[::1], nb.uint32[::1], nb.float32[::1])


# One explicit signature, ``pixels`` typed as the first-class function PIXELS (C-contiguous arrays, as
# line_stream passes them). Typed instead by the compiled function's own object (numba's default for a
# jitted function passed as an argument), the kernel was compiled once per algorithm and process, and could
# not be cached: that object differs in every process, so each process added an index entry that no later
# one could use, and once the index held entries whose functions were gone, saving it failed ("underlying
# object has vanished"). Typed as PIXELS, it calls ``pixels`` by its compiled address: one kernel, cached,
# for every algorithm; and a course handout's student code is no part of it (an edit recompiles the
# algorithm only).
@nb.njit(nb.int64(PIXELS, _IN(nb.int64, 2), _IN(nb.int64, 2), _IN(nb.float64, 2), _IN(nb.float64, 2),
                  _IN(nb.float32, 3), _IN(nb.int64, 1), _IN(nb.boolean, 2), nb.int64, nb.int64, _IN(nb.uint32, 2),
                  nb.boolean, *_OUT), cache=True, nogil=True)
def _edge_fragments(pixels, X, Y, WX, WY, W, area2, edges, width, height, bound, write,
                    out_pixel, out_tri, out_b1, out_b2, out_depth, out_cov):
    """Draw every flagged edge with ``pixels``; count (with ``write``, store) the fragments nearer than ``bound``."""
    half = FIXED_ONE / 2.0
    size = 2 * (width + height) + 16
    px = np.empty(size, np.int64)
    py = np.empty(size, np.int64)
    cov = np.empty(size, np.float32)
    bary = np.zeros(3)
    k = 0
    for t in range(X.shape[0]):
        for o in range(3):
            if not edges[t, EDGE_FLAG[o]]:
                continue  # made by clipping: not an edge of the primitive
            i = EDGE_ORDER[o, 0]
            j = EDGE_ORDER[o, 1]
            ax, ay, bx, by = WX[t, i], WY[t, i], WX[t, j], WY[t, j]
            need = 2 * (int(max(abs(bx - ax), abs(by - ay))) + 4)
            if need > size:
                size = need
                px = np.empty(size, np.int64)
                py = np.empty(size, np.int64)
                cov = np.empty(size, np.float32)
            n = pixels(ax, ay, bx, by, width, height, px, py, cov)
            g, pi, pj = line_setup(W, area2, t, i, j)
            z0, dzdx, dzdy = line_coefficients(g, W[t, pi, 3], W[t, pj, 3])
            ex = float(X[t, j] - X[t, i])
            ey = float(Y[t, j] - Y[t, i])
            len2 = ex * ex + ey * ey
            for m in range(n):
                x = px[m]
                y = py[m]
                if x < 0 or x >= width or y < 0 or y >= height or not cov[m] > 0.0:
                    continue
                # The fragment's position along the edge, 0 at vertex i, 1 at vertex j.
                tt = 0.0
                if len2 > 0.0:
                    tt = ((x * FIXED_ONE + half - X[t, i]) * ex + (y * FIXED_ONE + half - Y[t, i]) * ey) / len2
                    tt = min(max(tt, 0.0), 1.0)
                d = depth_of(z0, dzdx, dzdy, x, y)
                if d < bound[y, x]:
                    if write:
                        bary[:] = 0.0
                        bary[i] = 1.0 - tt
                        bary[j] = tt
                        out_pixel[k] = y * width + x
                        out_tri[k] = t
                        out_b1[k] = bary[1]
                        out_b2[k] = bary[2]
                        out_depth[k] = d
                        if out_cov.shape[0] > 0:
                            out_cov[k] = cov[m]
                    k += 1
    return k


def line_positions(tris) -> np.ndarray:
    """(k, 3, 4) float32: window ``x, y, 1 / w, z`` of the vertices in llvmpipe's setup order, what lines are set
    up from: ``ScreenTriangles.winpos``, or for triangles without it the snapped positions."""
    if tris.winpos is not None:
        return tris.winpos
    v = np.stack([tris.x / float(FIXED_ONE), tris.y / float(FIXED_ONE), tris.inv_w, tris.z], axis=2)
    return np.ascontiguousarray(np.take_along_axis(v, setup_order(tris.area2)[:, :, None], axis=1), np.float32)


def window_positions(tris) -> tuple[np.ndarray, np.ndarray]:
    """The end points the line algorithms see: (k, 3) float64 window x and y, in pixels.

    OpenGL sets lines up from the unsnapped window positions; where the
    triangles carry llvmpipe's (``ScreenTriangles.winpos``, in its setup
    order, or ``window``) those are used, otherwise the snapped ones.
    """
    if tris.winpos is not None:
        back = setup_order(tris.area2)  # the setup order swaps vertices 0 and 1: its own inverse
        pick = lambda c: np.take_along_axis(tris.winpos[:, :, c], back, axis=1).astype(np.float64)
        return pick(0), pick(1)
    window = getattr(tris, "window", None)
    if window is not None:
        return np.ascontiguousarray(window[:, :, 0], np.float64), np.ascontiguousarray(window[:, :, 1], np.float64)
    return tris.x / float(FIXED_ONE), tris.y / float(FIXED_ONE)


def line_stream(pixels, tris, edges: np.ndarray, bound: np.ndarray, cap: int,
                antialiased: bool = False) -> FragmentStream:
    """The fragments of the flagged ``edges`` (k, 3) of ``tris`` drawn with the line function ``pixels``.

    Lines are walked by one thread, so the stream is a single band in
    submission order. With ``antialiased`` the stream carries each fragment's
    coverage. Raises :class:`TooManyFragments` before allocating when there
    would be more than ``cap`` fragments.
    """
    height, width = bound.shape
    wx, wy = window_positions(tris)
    c = np.ascontiguousarray  # the kernel's signature: C-contiguous arrays (no copy when they are)
    args = (c(tris.x, np.int64), c(tris.y, np.int64), c(wx, np.float64), c(wy, np.float64),
            c(line_positions(tris), np.float32), c(tris.area2, np.int64), c(edges, np.bool_), width, height,
            c(bound, np.uint32))
    empty = (np.zeros(0, np.int64), np.zeros(0, np.int32), np.zeros(0, np.float32), np.zeros(0, np.float32),
             np.zeros(0, np.uint32), np.zeros(0, np.float32))
    probe = lambda: pixels.py_func(0.5, 0.5, 3.5, 1.5, 8, 8, *(e.copy() for e in _PROBE))
    total = compiled(lambda: _edge_fragments(pixels, *args, False, *empty), probe) if len(tris) else 0
    if total > cap:
        raise TooManyFragments(total, cap)
    out = (np.empty(total, np.int64), np.empty(total, np.int32), np.empty(total, np.float32),
           np.empty(total, np.float32), np.empty(total, np.uint32),
           np.empty(total if antialiased else 0, np.float32))
    if total:
        _edge_fragments(pixels, *args, True, *out)
    return FragmentStream(*out[:5], np.array([0, total], np.int64), coverage=out[5] if antialiased else None)
