"""Rasterization with an early depth test into a visibility buffer.

Fill: edge functions in fixed point
-----------------------------------
Vertices are snapped to 1/256 pixel (``viewport``); a pixel is sampled at its
centre ``(x + 1/2, y + 1/2)``. For a counter-clockwise triangle (clockwise
ones are flipped by the sign ``s`` of their area) the edge function of the
edge ``a -> b`` opposite vertex ``i`` is the exact integer::

    E_i(p) = s * ((b.x - a.x) * (p.y - a.y) - (b.y - a.y) * (p.x - a.x))
           = A_i p.x + B_i p.y + C_i

``E_i > 0`` inside; ``E_i(v_i) = |area2|`` so ``E_i / |area2|`` is vertex
``i``'s screen-space barycentric coordinate. A pixel centre exactly on an edge
(``E_i == 0``) belongs to the triangle only for the edges the fill rule
names, so a pixel on an edge shared by two triangles is drawn exactly once.
The rule is OpenGL's on Mesa llvmpipe rendering into a framebuffer object,
established by testing against it (``tests/glref/test_coverage.py``): in
window coordinates with y up, an edge owns its pixels when ``A > 0`` (a left
edge) or ``A == 0 and B > 0`` (a horizontal edge at the bottom of the
triangle).

Depth is the triangle's depth plane (``ScreenTriangles.zplane``, set up in
float32 from the unsnapped window positions as llvmpipe does, ``planes``)
at the pixel, converted to a 24-bit unorm as llvmpipe converts it and
tested ``LESS``; a fragment that passes writes
its depth, its triangle and its barycentrics: the visibility buffer. Colours
are shaded afterwards for the surviving fragments only (``fragment``), which
gives the very image forward shading would, since shading has no side effects.

Work is split into horizontal bands of rows; each band walks all triangles
in submission order and owns its pixels, so the image does not depend on the
number of threads and, as in OpenGL, a later fragment at equal depth never
replaces an earlier one.

Lines
-----
``mode = "line"`` draws each triangle's edges with the selected line
algorithm (``softrender.algorithms``; the shared edge walk and fragment
emission are in ``algorithms.lines``), depth tested the same way.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np

from softrender.pipeline import planes
from softrender.pipeline.planes import depth_of
from softrender.pipeline.viewport import FIXED_ONE, SUBPIXEL_BITS, ScreenTriangles

DEPTH_BITS = 24
DEPTH_MAX = (1 << DEPTH_BITS) - 1  # the cleared depth, 1.0 as a 24-bit unorm
BAND_ROWS = 8
LANES = 8  # pixels per vector in the vectorized loops (eight float32 in a 256-bit register)

# Fill-rule tie breaks (see the module docstring): pixels on an edge with
# A > 0 belong to it, and on a horizontal edge (A == 0) when B > 0.
TIE_LEFT_A_POSITIVE = True
TIE_HORIZONTAL_B_POSITIVE = True


@dataclass(frozen=True)
class VisibilityBuffer:
    """What survived the depth test at each pixel, window coordinates (row 0 at the bottom).

    Attributes
    ----------
    tri : (H, W) int32
        Index into the frame's ``ScreenTriangles``, -1 where nothing was drawn.
    depth : (H, W) uint32
        24-bit unorm depth, ``DEPTH_MAX`` where nothing was drawn.
    b1, b2 : (H, W) float32
        Screen-space barycentric coordinates of the triangle's vertices 1 and 2.
    """

    tri: np.ndarray
    depth: np.ndarray
    b1: np.ndarray
    b2: np.ndarray

    @classmethod
    def empty(cls, width: int, height: int, depth: np.ndarray | None = None) -> "VisibilityBuffer":
        """Nothing drawn; ``depth`` (H, W) uint32, cleared, is used in place when given (a framebuffer's).

        The barycentrics are left uninitialised: they are read only where ``tri >= 0``.
        """
        if depth is None:
            depth = np.full((height, width), DEPTH_MAX, np.uint32)
        return cls(np.full((height, width), -1, np.int32), depth,
                   np.empty((height, width), np.float32), np.empty((height, width), np.float32))

    @classmethod
    def uncleared(cls, width: int, height: int, depth: np.ndarray) -> "VisibilityBuffer":
        """:meth:`empty` without the clear of ``tri``: for a kernel that clears each band as it draws it."""
        return cls(np.empty((height, width), np.int32), depth,
                   np.empty((height, width), np.float32), np.empty((height, width), np.float32))


def to_depth24(z: float) -> int:
    """Float depth in [0, 1] to a 24-bit unorm (round to nearest), as OpenGL stores it."""
    return int(z * DEPTH_MAX + 0.5)


@nb.njit(cache=True, nogil=True, inline="always")
def _depth24(z):
    return np.uint32(z * DEPTH_MAX + 0.5)


@nb.njit(cache=True, nogil=True, inline="always")
def _edge(ax, ay, bx, by, s, tie_left_pos, tie_horiz_pos):
    """Coefficients of ``E(p) = A p.x + B p.y + C`` for the edge a -> b, and its tie bias (1 if it owns E == 0)."""
    A = s * (ay - by)
    B = s * (bx - ax)
    C = -(A * ax + B * ay)
    owns = (A > 0) == tie_left_pos if A != 0 else (B > 0) == tie_horiz_pos
    return A, B, C, 1 if owns else 0


@nb.njit(cache=True, nogil=True, inline="always")
def floor_div(n, d):
    """``n // d`` for integers with ``d > 0`` and ``|n| < 2^53``, by a float64 division (a quarter of the time
    of a 64-bit integer one on this project's machines): the rounded quotient is at least the exact one, and
    above its floor only when it rounded up to the next integer, which one product detects."""
    q = np.int64(math.floor(np.float64(n) / np.float64(d)))
    return q - 1 if q * d > n else q


@nb.njit(cache=True, nogil=True, inline="always")
def _span(A, r, lo, hi):
    """Narrow [lo, hi] to the pixels x where ``A * (x * 256) + r > 0`` (one edge on one row)."""
    ### BEGIN SOLUTION (fill=barycentric)
    if A > 0:
        lo = max(lo, floor_div(-r, A * FIXED_ONE) + 1)
    elif A < 0:
        hi = min(hi, -floor_div(-r, -A * FIXED_ONE) - 1)
    elif r <= 0:
        hi = lo - 1  # a horizontal edge with the row outside it
    return lo, hi
    ### END SOLUTION


@nb.njit(cache=True, nogil=True, inline="always")
def _setup(X, Y, P, area2, t, tie_left_pos, tie_horiz_pos):
    """Triangle setup: the three edge functions (edge i opposite vertex i), |area2| and the depth plane.

    ``P`` (k, 3) float32: the triangles' depth planes (``ScreenTriangles.zplane``).
    """
    s = 1 if area2[t] > 0 else -1
    A0, B0, C0, t0 = _edge(X[t, 1], Y[t, 1], X[t, 2], Y[t, 2], s, tie_left_pos, tie_horiz_pos)
    A1, B1, C1, t1 = _edge(X[t, 2], Y[t, 2], X[t, 0], Y[t, 0], s, tie_left_pos, tie_horiz_pos)
    A2, B2, C2, t2 = _edge(X[t, 0], Y[t, 0], X[t, 1], Y[t, 1], s, tie_left_pos, tie_horiz_pos)
    return (A0, B0, C0, t0, A1, B1, C1, t1, A2, B2, C2, t2,
            float(area2[t] * s), P[t, 0], P[t, 1], P[t, 2])


@nb.njit(cache=True, nogil=True, inline="always")
def _row(e, y, xlo, xhi):
    """Row y of a set-up triangle ``e``: ``r1, r2`` (E_1, E_2 at x = 0 with their bias) and the covered span."""
    ### BEGIN SOLUTION (fill=barycentric)
    A0, B0, C0, t0, A1, B1, C1, t1, A2, B2, C2, t2 = e[:12]
    py = y * FIXED_ONE + FIXED_ONE // 2
    # E_i at pixel x is A_i * (x * 256) + r_i, the tie bias included.
    r0 = A0 * (FIXED_ONE // 2) + B0 * py + C0 + t0
    r1 = A1 * (FIXED_ONE // 2) + B1 * py + C1 + t1
    r2 = A2 * (FIXED_ONE // 2) + B2 * py + C2 + t2
    xa, xb = _span(A0, r0, xlo, xhi)
    xa, xb = _span(A1, r1, xa, xb)
    xa, xb = _span(A2, r2, xa, xb)
    return r1 - t1, r2 - t2, xa, xb
    ### END SOLUTION


@nb.njit(cache=True, nogil=True, inline="always")
def _sample(e, x, y, r1, r2):
    """Barycentrics of vertices 1 and 2 and the 24-bit depth at pixel (x, y) (r1, r2: the row's, ``_row``)."""
    area = e[12]
    l1 = (e[4] * (x * FIXED_ONE) + r1) / area
    l2 = (e[8] * (x * FIXED_ONE) + r2) / area
    return l1, l2, depth_of(e[13], e[14], e[15], x, y)


@nb.njit(cache=True, nogil=True, inline="always")
def lanes(xa, xb, width):
    """The pixels ``xs..xe-1`` of whole vectors of ``LANES`` that hold pixels ``xa..xb-1``, within a row of
    ``width``: a loop over them has no scalar remainder, which for the short spans of small triangles would
    be all of the loop (the lanes outside ``xa..xb-1`` must leave their pixel as it is)."""
    n = min((max(xb - xa, 0) + LANES - 1) // LANES * LANES, width)
    xs = max(min(xa, width - n), 0)
    return xs, xs + n


@nb.njit(cache=True, nogil=True, inline="always")
def _fill_band(X, Y, P, area2, x0, x1, y0, y1, row_lo, row_hi, tris, tie_left_pos, tie_horiz_pos,
               vis_tri, vis_depth, vis_b1, vis_b2, barycentrics):
    """Rasterize ``tris`` (one band's triangles, in submission order) into rows ``row_lo..row_hi`` of ``vis``.

    ``barycentrics`` False: only ``vis``'s depth and triangle are written, not ``b1, b2``: for the fused
    kernel, which takes the varyings of filled triangles from their planes at the pixel.
    """
    ### BEGIN SOLUTION (fill=barycentric)
    for t in tris:
        e = _setup(X, Y, P, area2, t, tie_left_pos, tie_horiz_pos)
        for y in range(max(y0[t], row_lo), min(y1[t], row_hi) + 1):
            r1, r2, xa, xb = _row(e, y, x0[t], x1[t])
            if not barycentrics:
                # The depth test alone, as a loop the compiler vectorizes: over whole vectors of pixels
                # (lanes), without branches (each pixel keeps the nearer of its fragment and what is there;
                # the lanes outside the span keep theirs), with an unsigned index (the wrap-around of negative
                # indices keeps a loop that reads and writes one array from vectorizing).
                xs, xe = lanes(xa, xb + 1, vis_depth.shape[1])
                lo, hi, fy = np.int32(xa), np.int32(xb), np.float32(y)
                for x in range(xs, xe):
                    xi = np.int32(x)  # 32-bit lanes: the conversion to float32 (exact) and comparisons stay vectors
                    d = depth_of(e[13], e[14], e[15], np.float32(xi), fy)
                    i = np.uint64(x)
                    nearer = (d < vis_depth[y, i]) & (xi >= lo) & (xi <= hi)
                    vis_tri[y, i] = t if nearer else vis_tri[y, i]
                    vis_depth[y, i] = d if nearer else vis_depth[y, i]
                continue
            for x in range(xa, xb + 1):
                l1, l2, d = _sample(e, x, y, r1, r2)
                if d < vis_depth[y, x]:
                    vis_depth[y, x] = d
                    vis_tri[y, x] = t
                    vis_b1[y, x] = l1
                    vis_b2[y, x] = l2
    ### END SOLUTION


@nb.njit(parallel=True, cache=True, nogil=True)
def _fill_kernel(X, Y, P, area2, x0, x1, y0, y1, band_rows, band_start, band_tris, tie_left_pos, tie_horiz_pos,
                 vis_tri, vis_depth, vis_b1, vis_b2):
    height = vis_tri.shape[0]
    for band in nb.prange(band_start.shape[0] - 1):
        row_lo = band * band_rows
        _fill_band(X, Y, P, area2, x0, x1, y0, y1, row_lo, min(height, row_lo + band_rows) - 1,
                   band_tris[band_start[band]:band_start[band + 1]], tie_left_pos, tie_horiz_pos,
                   vis_tri, vis_depth, vis_b1, vis_b2, True)


@nb.njit(parallel=True, cache=True, nogil=True)
def _stream_kernel(X, Y, P, area2, x0, x1, y0, y1, band_rows, band_start, band_tris, tie_left_pos, tie_horiz_pos,
                   bound, write, offsets, counts, out_pixel, out_tri, out_b1, out_b2, out_depth):
    """Every fragment (no depth test, except against ``bound``: fragments at or behind it cannot pass LESS).

    With ``write`` False it only counts each band's fragments into ``counts``;
    with ``write`` True it stores them from ``offsets[band]`` on.
    """
    ### BEGIN SOLUTION (fill=barycentric)
    height, width = bound.shape
    n_bands = band_start.shape[0] - 1
    for band in nb.prange(n_bands):
        row_lo = band * band_rows
        row_hi = min(height, row_lo + band_rows) - 1
        k = offsets[band]
        n = 0
        for j in range(band_start[band], band_start[band + 1]):
            t = band_tris[j]
            e = _setup(X, Y, P, area2, t, tie_left_pos, tie_horiz_pos)
            for y in range(max(y0[t], row_lo), min(y1[t], row_hi) + 1):
                r1, r2, xa, xb = _row(e, y, x0[t], x1[t])
                for x in range(xa, xb + 1):
                    l1, l2, d = _sample(e, x, y, r1, r2)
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
    ### END SOLUTION


@nb.njit(parallel=True, cache=True, nogil=True)
def _span_counts(X, Y, P, area2, x0, x1, y0, y1, band_rows, band_start, band_tris, tie_left_pos, tie_horiz_pos,
                 height, counts):
    """Each band's covered pixels before any depth test (row spans only): an upper bound of its fragments."""
    for band in nb.prange(band_start.shape[0] - 1):
        row_lo = band * band_rows
        row_hi = min(height, row_lo + band_rows) - 1
        n = 0
        for j in range(band_start[band], band_start[band + 1]):
            t = band_tris[j]
            e = _setup(X, Y, P, area2, t, tie_left_pos, tie_horiz_pos)
            for y in range(max(y0[t], row_lo), min(y1[t], row_hi) + 1):
                _, _, xa, xb = _row(e, y, x0[t], x1[t])
                n += max(xb - xa + 1, 0)
        counts[band] = n


@nb.njit(parallel=True, cache=True, nogil=True)
def _compact(src_start, counts, dst_start, arrays_in, arrays_out):
    """Copy each band's ``counts[i]`` fragments from ``src_start[i]`` to ``dst_start[i]``, for every array."""
    for band in nb.prange(counts.shape[0]):
        a, b, n = src_start[band], dst_start[band], counts[band]
        arrays_out[0][b:b + n] = arrays_in[0][a:a + n]
        arrays_out[1][b:b + n] = arrays_in[1][a:a + n]
        arrays_out[2][b:b + n] = arrays_in[2][a:a + n]
        arrays_out[3][b:b + n] = arrays_in[3][a:a + n]
        arrays_out[4][b:b + n] = arrays_in[4][a:a + n]


def bin_by_band(y0: np.ndarray, y1: np.ndarray, empty: np.ndarray, band_rows: int, height: int):
    """Lists of the triangles overlapping each band of rows, in submission order (CSR: starts, ids)."""
    return _bin_by_band(y0, y1, empty, band_rows, (height + band_rows - 1) // band_rows)


@nb.njit(cache=True, nogil=True)
def _bin_by_band(y0, y1, empty, band_rows, n_bands):
    """Counting sort of (triangle, band) pairs by band; a band's triangles in submission order.

    Each triangle's first and last band are found once and kept for the second pass, from a table of each
    row's band (an integer division per row end is the costly part of a triangle that spans a band or two).
    """
    m = y0.shape[0]
    first, last = np.empty(m, np.int64), np.empty(m, np.int64)
    start = np.zeros(n_bands + 1, np.int64)
    band_of = np.arange(n_bands * band_rows) // band_rows  # the rows of a non-empty triangle are in the window
    for t in range(m):
        if empty[t]:
            first[t], last[t] = 0, -1
            continue
        first[t], last[t] = band_of[y0[t]], band_of[y1[t]]
        for band in range(first[t], last[t] + 1):
            start[band + 1] += 1
    for band in range(n_bands):
        start[band + 1] += start[band]
    fill = start[:-1].copy()
    tris = np.empty(start[-1], np.int64)
    for t in range(m):
        for band in range(first[t], last[t] + 1):
            tris[fill[band]] = t
            fill[band] += 1
    return start, tris


def reference_bin_by_band(y0, y1, empty, band_rows, height):
    """:func:`bin_by_band` in plain Python: band by band, the triangles whose rows meet it, in order."""
    n_bands = (height + band_rows - 1) // band_rows
    lists = [[t for t in range(len(y0)) if not empty[t] and y0[t] // band_rows <= band <= y1[t] // band_rows]
             for band in range(n_bands)]
    start = np.cumsum([0] + [len(ts) for ts in lists]).astype(np.int64)
    return start, np.array([t for ts in lists for t in ts], np.int64)


def pixel_bounds(tris: ScreenTriangles, width: int, height: int):
    """Per-triangle bounding boxes of the pixel centres that may be covered, clamped to the window."""
    k = len(tris)
    x0, x1, y0, y1 = (np.empty(k, np.int64) for _ in range(4))
    _pixel_bounds(tris.x, tris.y, width, height, x0, x1, y0, y1)
    return x0, x1, y0, y1


@nb.njit(cache=True, nogil=True)
def _pixel_bounds(X, Y, width, height, x0, x1, y0, y1):
    # pixel x is sampled at x * 256 + 128: covered centres lie in [min X, max X]
    half = FIXED_ONE // 2
    for t in range(X.shape[0]):
        xmin, xmax = min(X[t, 0], X[t, 1], X[t, 2]), max(X[t, 0], X[t, 1], X[t, 2])
        ymin, ymax = min(Y[t, 0], Y[t, 1], Y[t, 2]), max(Y[t, 0], Y[t, 1], Y[t, 2])
        x0[t] = max(-((-(xmin - half)) >> SUBPIXEL_BITS), 0)   # ceil((v - half) / 256)
        x1[t] = min((xmax - half) >> SUBPIXEL_BITS, width - 1)  # floor((v - half) / 256)
        y0[t] = max(-((-(ymin - half)) >> SUBPIXEL_BITS), 0)
        y1[t] = min((ymax - half) >> SUBPIXEL_BITS, height - 1)


def rasterize_fill(tris: ScreenTriangles, vis: VisibilityBuffer, band_rows: int = BAND_ROWS,
                   tie_left_pos: bool = TIE_LEFT_A_POSITIVE, tie_horiz_pos: bool = TIE_HORIZONTAL_B_POSITIVE) -> None:
    """Rasterize filled triangles into ``vis`` (in place), in submission order."""
    if len(tris) == 0:
        return
    height, width = vis.tri.shape
    x0, x1, y0, y1 = pixel_bounds(tris, width, height)
    start, band_tris = bin_by_band(y0, y1, (x0 > x1) | (y0 > y1), band_rows, height)
    _fill_kernel(tris.x, tris.y, tris.zplane, tris.area2, x0, x1, y0, y1, band_rows, start, band_tris,
                 tie_left_pos, tie_horiz_pos, vis.tri, vis.depth, vis.b1, vis.b2)


@dataclass(frozen=True)
class FragmentStream:
    """Every fragment of some triangles, before any depth test, in submission order within each band.

    Attributes
    ----------
    pixel : (F,) int64, flat pixel index ``y * W + x`` (window coordinates, row 0 at the bottom)
    tri : (F,) int32, index of the fragment's triangle in the ``ScreenTriangles``
    b1, b2 : (F,) float32, screen-space barycentrics of vertices 1 and 2
    depth : (F,) uint32, 24-bit depth
    band_start : (n_bands + 1,) int64
        Fragments of band ``i`` are ``band_start[i]:band_start[i + 1]``; bands own disjoint rows, so
        fragments of one pixel are in one band, in the order OpenGL would produce them.
    coverage : (F,) float32 or None
        The part of each fragment's pixel the primitive covers (anti-aliased lines), which scales
        its shaded alpha; None: every fragment covers its pixel.
    """

    pixel: np.ndarray
    tri: np.ndarray
    b1: np.ndarray
    b2: np.ndarray
    depth: np.ndarray
    band_start: np.ndarray
    coverage: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.pixel)


class TooManyFragments(RuntimeError):
    """A fragment stream would exceed its stated cap: ``count`` fragments, more than ``cap``."""

    def __init__(self, count: int, cap: int):
        super().__init__(f"{count} fragments, more than the cap of {cap}")
        self.count, self.cap = int(count), int(cap)


def fragment_stream(tris: ScreenTriangles, bound: np.ndarray, cap: int, band_rows: int = BAND_ROWS) -> FragmentStream:
    """Rasterize ``tris`` keeping every fragment nearer than ``bound`` ((H, W) uint32 depth), in order.

    Raises :class:`TooManyFragments` before allocating when there would be more than ``cap``.
    """
    height, width = bound.shape
    n_bands = (height + band_rows - 1) // band_rows
    counts = np.zeros(n_bands, np.int64)
    empty_i64, empty_i32 = np.zeros(0, np.int64), np.zeros(0, np.int32)
    empty_f32, empty_u32 = np.zeros(0, np.float32), np.zeros(0, np.uint32)
    if len(tris) == 0:
        return FragmentStream(empty_i64, empty_i32, empty_f32, empty_f32, empty_u32, np.zeros(n_bands + 1, np.int64))
    x0, x1, y0, y1 = pixel_bounds(tris, width, height)
    start, band_tris = bin_by_band(y0, y1, (x0 > x1) | (y0 > y1), band_rows, height)
    args = (tris.x, tris.y, tris.zplane, tris.area2, x0, x1, y0, y1, band_rows, start, band_tris,
            TIE_LEFT_A_POSITIVE, TIE_HORIZONTAL_B_POSITIVE)
    # One rasterizing pass: room for every covered pixel of each band (row spans are cheap to count), then the
    # bands' fragments that pass ``bound`` are packed together if the depth test dropped any.
    upper = np.zeros(n_bands, np.int64)
    _span_counts(*args, height, upper)
    room = np.zeros(n_bands + 1, np.int64)
    np.cumsum(upper, out=room[1:])
    if room[-1] > cap:  # too much room: count exactly, then maybe refuse
        _stream_kernel(*args, bound, False, np.zeros(n_bands, np.int64), counts, empty_i64, empty_i32, empty_f32,
                       empty_f32, empty_u32)
        room[1:] = np.cumsum(counts)
        if room[-1] > cap:
            raise TooManyFragments(room[-1], cap)
    out = (np.empty(room[-1], np.int64), np.empty(room[-1], np.int32), np.empty(room[-1], np.float32),
           np.empty(room[-1], np.float32), np.empty(room[-1], np.uint32))
    _stream_kernel(*args, bound, True, room[:-1], counts, *out)
    offsets = np.zeros(n_bands + 1, np.int64)
    np.cumsum(counts, out=offsets[1:])
    if offsets[-1] < room[-1]:
        packed = tuple(np.empty(offsets[-1], a.dtype) for a in out)
        _compact(room[:-1], counts, offsets[:-1], out, packed)
        out = packed
    return FragmentStream(*out, offsets)


@nb.njit(parallel=True, cache=True, nogil=True)
def _resolve_kernel(band_start, pixel, tri, b1, b2, depth, vis_tri, vis_depth, vis_b1, vis_b2):
    ### BEGIN SOLUTION
    for band in nb.prange(band_start.shape[0] - 1):
        for f in range(band_start[band], band_start[band + 1]):
            p = pixel[f]
            if depth[f] < vis_depth[p]:
                vis_depth[p] = depth[f]
                vis_tri[p] = tri[f]
                vis_b1[p] = b1[f]
                vis_b2[p] = b2[f]
    ### END SOLUTION


def resolve_visibility(frags: FragmentStream, vis: VisibilityBuffer) -> None:
    """Depth-test a fragment stream (LESS, in order) into the visibility buffer, in place."""
    _resolve_kernel(frags.band_start, frags.pixel, frags.tri, frags.b1, frags.b2, frags.depth,
                    vis.tri.reshape(-1), vis.depth.reshape(-1), vis.b1.reshape(-1), vis.b2.reshape(-1))


def rasterize_reference(tris: ScreenTriangles, width: int, height: int,
                        tie_left_pos: bool = TIE_LEFT_A_POSITIVE,
                        tie_horiz_pos: bool = TIE_HORIZONTAL_B_POSITIVE) -> VisibilityBuffer:
    """The slow, obvious rasterizer: every pixel against every triangle in plain Python.

    The compiled kernel is tested against it on small inputs.
    """
    vis = VisibilityBuffer.empty(width, height)
    for t in range(len(tris)):
        s = 1 if tris.area2[t] > 0 else -1
        area = abs(int(tris.area2[t]))
        X, Y = [int(v) for v in tris.x[t]], [int(v) for v in tris.y[t]]
        for y in range(height):
            for x in range(width):
                px, py = x * FIXED_ONE + FIXED_ONE // 2, y * FIXED_ONE + FIXED_ONE // 2
                e = []
                inside = True
                for i in range(3):
                    a, b = (i + 1) % 3, (i + 2) % 3
                    ei = s * ((X[b] - X[a]) * (py - Y[a]) - (Y[b] - Y[a]) * (px - X[a]))
                    A, B = s * (Y[a] - Y[b]), s * (X[b] - X[a])
                    owns = (A > 0) == tie_left_pos if A != 0 else (B > 0) == tie_horiz_pos
                    inside &= ei > 0 or (ei == 0 and owns)
                    e.append(ei)
                if not inside:
                    continue
                l1, l2 = e[1] / area, e[2] / area
                d = int(planes.depth24(planes.evaluate(tris.zplane[t:t + 1], [x], [y]))[0])
                if d < vis.depth[y, x]:
                    vis.depth[y, x], vis.tri[y, x], vis.b1[y, x], vis.b2[y, x] = d, t, l1, l2
    return vis
