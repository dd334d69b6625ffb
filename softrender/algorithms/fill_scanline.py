"""Scan-line fill: sort the corners by y, walk the left and right edges in fixed point, fill spans.

The textbook scan-line algorithm on the snapped fixed-point triangle
(1/256 pixel), kept exact so that it covers the very pixels of the edge
functions under the same fill rule:

1. Sort the corners by y: ``lo``, ``mid``, ``hi``. The long edge ``lo -> hi``
   is one side of every row; ``lo -> mid`` then ``mid -> hi`` is the other.
   ``mid`` left of the long edge puts the short edges on the left.
2. For each pixel row whose centre ``py`` lies in ``[lo.y, hi.y)`` (a row on
   a horizontal bottom edge belongs to the triangle, one on a horizontal top
   edge does not: OpenGL's rule as llvmpipe has it), each side's edge
   crosses the row at the exact rational ``x* = N / D`` with
   ``D = b.y - a.y > 0`` and ``N = a.x D + (py - a.y)(b.x - a.x)``. Walking up
   one row adds ``256 (b.x - a.x)`` to ``N``: the edge is stepped in fixed
   point, with no division until the span ends are needed.
3. The span: pixel centres ``x * 256 + 128`` with ``x*_left <= centre <
   x*_right``. A centre exactly on the left edge is in, one exactly on the
   right edge is out: the tie-break of the fill rule.
4. Each pixel of the span gets its barycentrics and depth from the same
   triangle setup as the edge functions (``rasterize._setup``/``_sample``),
   so the two algorithms agree to the bit, then the depth test ``LESS``.

Work is split into bands of rows, each band walking the triangles in
submission order, exactly as the edge-function rasterizer does.
"""

import numba as nb
import numpy as np

from softrender.algorithms.variants import FillAlgorithm, compiled, register
from softrender.pipeline.rasterize import (
    BAND_ROWS,
    TIE_HORIZONTAL_B_POSITIVE,
    TIE_LEFT_A_POSITIVE,
    FragmentStream,
    TooManyFragments,
    _sample,
    _setup,
    bin_by_band,
    pixel_bounds,
)
from softrender.pipeline.viewport import FIXED_ONE

assert TIE_LEFT_A_POSITIVE and TIE_HORIZONTAL_B_POSITIVE  # the one fill rule this module implements


@nb.njit(cache=True, nogil=True, inline="always")
def _first_at_or_right(n, d):
    """The first pixel whose centre lies at or right of x* = n / d (d > 0)."""
    return -((-(n - 128 * d)) // (256 * d))  # ceil((x* - 128) / 256)


@nb.njit(cache=True, nogil=True)
def _spans(X, Y, t, row_lo, row_hi, width, out_y, out_x0, out_x1):
    """The covered span of every row of triangle ``t`` within [row_lo, row_hi]: (y, x0, x1) rows; returns how many."""
    ### BEGIN SOLUTION
    # 1. corners sorted by y
    a, b, c = 0, 1, 2
    if Y[t, b] < Y[t, a]:
        a, b = b, a
    if Y[t, c] < Y[t, b]:
        b, c = c, b
    if Y[t, b] < Y[t, a]:
        a, b = b, a
    lox, loy, midx, midy, hix, hiy = X[t, a], Y[t, a], X[t, b], Y[t, b], X[t, c], Y[t, c]
    cross = (hix - lox) * (midy - loy) - (hiy - loy) * (midx - lox)
    if cross == 0 or hiy == loy:
        return 0  # no area
    short_left = cross > 0  # mid lies left of the long edge
    # The rows whose centre lies in [lo.y, hi.y), clamped to the band.
    y0 = max(row_lo, -((-(loy - 128)) // 256))
    y1 = min(row_hi, -((-(hiy - 128)) // 256) - 1)
    if y0 > y1:
        return 0
    # 2. the long edge, stepped in fixed point from row y0
    d_long = hiy - loy
    py = y0 * FIXED_ONE + FIXED_ONE // 2
    n_long = lox * d_long + (py - loy) * (hix - lox)
    step_long = FIXED_ONE * (hix - lox)
    k = 0
    for y in range(y0, y1 + 1):
        py = y * FIXED_ONE + FIXED_ONE // 2
        # the short edge under this row: lo -> mid below mid's height, mid -> hi from there
        if py < midy:
            ax, ay, bx, by = lox, loy, midx, midy
        else:
            ax, ay, bx, by = midx, midy, hix, hiy
        d_short = by - ay
        n_short = ax * d_short + (py - ay) * (bx - ax)
        if short_left:
            xl = _first_at_or_right(n_short, d_short)
            xr = _first_at_or_right(n_long, d_long) - 1
        else:
            xl = _first_at_or_right(n_long, d_long)
            xr = _first_at_or_right(n_short, d_short) - 1
        # 3. the span, clamped to the window
        xl = max(xl, 0)
        xr = min(xr, width - 1)
        if xl <= xr:
            out_y[k] = y
            out_x0[k] = xl
            out_x1[k] = xr
            k += 1
        n_long += step_long
    return k
    ### END SOLUTION


@nb.njit(parallel=True, cache=True, nogil=True)
def _scanline_kernel(X, Y, P, area2, band_rows, band_start, band_tris, bound, write, fill,
                     offsets, counts, out_pixel, out_tri, out_b1, out_b2, out_depth,
                     vis_tri, vis_depth, vis_b1, vis_b2):
    """Every band's triangles in submission order, span by span.

    With ``fill`` the fragments are depth-tested into the visibility buffer;
    otherwise they are counted (``write`` False) or stored from ``offsets[band]``
    (``write`` True), keeping those nearer than ``bound``.
    """
    height, width = bound.shape
    n_bands = band_start.shape[0] - 1
    for band in nb.prange(n_bands):
        row_lo = band * band_rows
        row_hi = min(height, row_lo + band_rows) - 1
        span_y = np.empty(band_rows, np.int64)
        span_x0 = np.empty(band_rows, np.int64)
        span_x1 = np.empty(band_rows, np.int64)
        k = offsets[band]
        n = 0
        for j in range(band_start[band], band_start[band + 1]):
            t = band_tris[j]
            e = _setup(X, Y, P, area2, t, True, True)
            for s in range(_spans(X, Y, t, row_lo, row_hi, width, span_y, span_x0, span_x1)):
                y = span_y[s]
                py = y * FIXED_ONE + FIXED_ONE // 2
                # E_1, E_2 at x = 0 on this row's centre line (the triangle setup's edges 1 and 2)
                r1 = e[4] * (FIXED_ONE // 2) + e[5] * py + e[6]
                r2 = e[8] * (FIXED_ONE // 2) + e[9] * py + e[10]
                for x in range(span_x0[s], span_x1[s] + 1):
                    l1, l2, d = _sample(e, x, y, r1, r2)
                    if fill:
                        if d < vis_depth[y, x]:
                            vis_depth[y, x] = d
                            vis_tri[y, x] = t
                            vis_b1[y, x] = l1
                            vis_b2[y, x] = l2
                        continue
                    if d >= bound[y, x]:
                        continue
                    if write:
                        out_pixel[k] = y * width + x
                        out_tri[k] = t
                        out_b1[k] = l1
                        out_b2[k] = l2
                        out_depth[k] = d
                        k += 1
                    n += 1
        counts[band] = n


def _probe():
    """Run the span walk as plain Python on one small triangle (see ``variants.compiled``)."""
    X, Y = np.array([[0, 1024, 0]], np.int64), np.array([[0, 0, 1024]], np.int64)
    out = np.zeros(8, np.int64), np.zeros(8, np.int64), np.zeros(8, np.int64)
    _spans.py_func(X, Y, 0, 0, 7, 8, *out)


def _bands(tris, width, height, band_rows):
    x0, x1, y0, y1 = pixel_bounds(tris, width, height)
    return bin_by_band(y0, y1, (x0 > x1) | (y0 > y1), band_rows, height)


_E64, _E32 = np.zeros(0, np.int64), np.zeros(0, np.int32)
_EF, _EU = np.zeros(0, np.float32), np.zeros(0, np.uint32)
_E2I, _E2U, _E2F = np.zeros((0, 0), np.int32), np.zeros((0, 0), np.uint32), np.zeros((0, 0), np.float32)


def fill(tris, vis, band_rows: int = BAND_ROWS) -> None:
    """Rasterize filled triangles into the visibility buffer ``vis`` (in place), in submission order."""
    if len(tris) == 0:
        return
    height, width = vis.tri.shape
    start, band_tris = _bands(tris, width, height, band_rows)
    n_bands = len(start) - 1
    compiled(lambda: _scanline_kernel(tris.x, tris.y, tris.zplane, tris.area2, band_rows, start, band_tris, vis.depth,
                                      False, True, np.zeros(n_bands, np.int64), np.zeros(n_bands, np.int64),
                                      _E64, _E32, _EF, _EF, _EU, vis.tri, vis.depth, vis.b1, vis.b2), _probe)


def stream(tris, bound, cap, band_rows: int = BAND_ROWS) -> FragmentStream:
    """Every fragment of ``tris`` nearer than ``bound``, band by band in submission order."""
    height, width = bound.shape
    n_bands = (height + band_rows - 1) // band_rows
    counts = np.zeros(n_bands, np.int64)
    if len(tris) == 0:
        return FragmentStream(_E64, _E32, _EF, _EF, _EU, np.zeros(n_bands + 1, np.int64))
    start, band_tris = _bands(tris, width, height, band_rows)
    args = (tris.x, tris.y, tris.zplane, tris.area2, band_rows, start, band_tris, bound)
    vis = (_E2I, _E2U, _E2F, _E2F)
    compiled(lambda: _scanline_kernel(*args, False, False, np.zeros(n_bands, np.int64), counts, _E64, _E32, _EF, _EF,
                                      _EU, *vis), _probe)
    offsets = np.zeros(n_bands + 1, np.int64)
    np.cumsum(counts, out=offsets[1:])
    total = int(offsets[-1])
    if total > cap:
        raise TooManyFragments(total, cap)
    out = (np.empty(total, np.int64), np.empty(total, np.int32), np.empty(total, np.float32),
           np.empty(total, np.float32), np.empty(total, np.uint32))
    _scanline_kernel(*args, True, False, offsets[:-1], counts, *out, *vis)
    return FragmentStream(*out, offsets)


register("fill", FillAlgorithm("scanline", fill, stream,
                               "corners sorted by y, left and right edges stepped in fixed point, spans filled "
                               "(the edge functions' image, bit for bit)"))
