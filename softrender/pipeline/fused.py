"""The fused fragment path: rasterize, interpolate, depth test, shade and write each band in one pass.

The array path (``draw.shade``) makes several passes through memory: the
visibility buffer, the list of covered pixels, the interpolated varyings
(P, c), the shaded colours (P, 4), the write. Mesa's llvmpipe instead
compiles the whole fragment pipeline per shader state and runs it over each
tile while the tile is in cache (``lp_state_fs.c``, ``lp_rast_tri.c``). This
module does the same with one compiled kernel per frame: each thread owns a
band of rows (``ROWS``, 32); it rasterizes the band's triangles into the band's
part of the visibility buffer (the edge functions and depth test of
``rasterize._fill_band``, without the barycentrics, which it does not need),
then walks the band's pixels once more while they are in its cache: the
varyings from their plane equations at the pixel, as llvmpipe interpolates
them (``planes.setup_varyings``, once per band and triangle), the shader's
compiled fragment function, and the RGBA8 store.

As llvmpipe bins its triangles into tiles after setting each up once
(``lp_setup_tri.c``), the frame's triangles are first set up and binned into
band-ordered records (``_bin_records``: bounds, edge functions, depth plane,
draw and vertices), so that a band streams its triangles' setup instead of
gathering it from a dozen per-triangle arrays, which on a mesh of small
triangles (the bunny: 69k triangles of a few pixels) cost more than the
pixels. The visibility buffer holds the record's row during the pass. Before
it shades any run, a band sets up the planes of the records its pixels show,
in record order, so that their scattered reads of window positions, clip
weights and vertices overlap.

Each row is walked, between the extents the rasterizer drew, as runs of
pixels of one triangle, and each run is shaded by a loop without branches
that the compiler vectorizes (over whole vectors of ``LANES`` pixels:
:func:`_lanes`), as llvmpipe shades a block of pixels of one triangle at a
time. Lambert under one directional light (the
common case) has a loop of its own, ``lighting.lambert_directional``, which
reads the light from registers; other lights run ``lighting.light_one`` per
pixel. Bands are handed to the threads in a scattered order, so that each
thread gets its share of the covered pixels.

A built-in shader declares its compiled fragment function with the class
attribute ``fused`` (``Shader.fused``):

``FRAGMENT_UNLIT``
    the interpolated colour (varying ``color``, 3) with the object's alpha:
    ``color``, ``lambert_gouraud``, ``blinn_gouraud``;
``FRAGMENT_LIT``
    ``lighting.light_one`` of the interpolated ``world``, ``normal`` and
    ``color`` (Lambert or Blinn-Phong): ``lambert_phong``, ``blinn_phong``.

numba keys a kernel that takes a compiled function as an argument by that
function's object, which defeats its on-disk cache (see
``tests/softrender/test_kernel_cache.py``), so the kernel takes each draw's
function as this code and calls it by a branch, once per run of pixels. Shaders without a declaration (custom Python shaders,
textures, the other reflectance models) stay on the array path, and so do
pixels of draws whose declaration does not cover their uniforms; the kernel
leaves those pixels for it.

Every operation is the array path's, in the same order and precision
(the same compiled plane helpers, float64 lighting, colours rounded to
float32 where the array path stores them, float32 unorm conversion), so the two paths give
the same image bit for bit (``tests/softrender/test_fused.py``). The
environment variable ``SOFTRENDER_FUSED=0`` selects the array path, the
readable reference.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numba as nb
import numpy as np

from softrender import budget
from softrender.pipeline.fragment import frozen, source_weights
from softrender.pipeline.planes import depth_of, setup_varying_range, value_at, varying_at, w_at
from softrender.pipeline.rasterize import (
    DEPTH_MAX,
    TIE_HORIZONTAL_B_POSITIVE,
    TIE_LEFT_A_POSITIVE,
    _setup,
    _span,
    floor_div,
)
from softrender.pipeline.viewport import FIXED_ONE, SUBPIXEL_BITS
from softrender.shading.lighting import (
    BLINN,
    FRAGMENT_LIT,
    LAMBERT,
    LIGHT_DIRECTIONAL,
    lambert_directional,
    light_one,
    light_table,
)

NOT_FUSED = -1  # a draw the kernel leaves to the array path
VARYINGS = 9    # the widest built-in layout: world (3), normal (3), colour (3)
ROWS = 32  # rows per band: fewer triangles met by two bands than with ``rasterize.BAND_ROWS`` (8), still in cache
LANES = 16  # pixels per vector in the kernel's loops: what the compiler makes their main loop of (AVX-512)
PLANE_SLOTS = 128  # triangles whose planes a band keeps when shading a visibility buffer filled elsewhere (15 KB)


def enabled() -> bool:
    """Whether the fused path is on (the default; ``SOFTRENDER_FUSED=0`` turns it off)."""
    return os.environ.get("SOFTRENDER_FUSED", "1") != "0"


def fragment_kind(shader, uniforms: dict) -> int:
    """The code of the compiled fragment function the kernel runs for a draw, or ``NOT_FUSED``.

    A declaration counts only on the class that also defines the ``fragment``
    it stands for (a subclass that overrides ``fragment`` without declaring
    ``fused`` again falls back to its own code), and only for the uniforms it
    covers: the ``view_angle`` alpha mode changes alpha only below 1.
    """
    kind = getattr(shader, "fused", None)
    if kind is None:
        return NOT_FUSED
    mro = type(shader).__mro__
    declared = next(c for c in mro if "fused" in c.__dict__)
    defined = next((c for c in mro if "fragment" in c.__dict__), None)
    if defined is None or mro.index(declared) > mro.index(defined):
        return NOT_FUSED
    if int(uniforms.get("alpha_mode", 0)) != 0 and float(uniforms["alpha"]) < 1.0:
        return NOT_FUSED
    return int(kind)


@dataclass(frozen=True)
class DrawTable:
    """The batch's draws as the kernel reads them (D draws, k triangles).

    Attributes
    ----------
    kind : (D,) int64, each draw's fragment function (``FRAGMENT_*``) or ``NOT_FUSED``
    shade : (D,) int64, how the kernel runs it (``SHADE_*``: ``SHADE_LAMBERT`` for Lambert under one directional
        light, a case it has a vectorized loop for)
    tri_base : (D,) int64, the draw's first row in ``indices``
    indices : (m, 3) int32, every draw's triangles, vertex numbers offset into ``varyings``
    varyings : (n, c) float32, every draw's vertex varyings (c = 3, or 9 padded when draws differ)
    params : (D, 4) float64, alpha (rounded to float32), shininess, specular, lighting model
    ambient, eye : (D, 3) float64
    lights : (L, 10) float64, the draws' light tables one after the other (``lighting.light_table``)
    light_start : (D + 1,) int64, draw ``d``'s lights are rows ``light_start[d]:light_start[d + 1]``
    light : (D, 6) float64, a ``SHADE_LAMBERT`` draw's light: direction towards it and colour (its table row)
    """

    kind: np.ndarray
    shade: np.ndarray
    tri_base: np.ndarray
    indices: np.ndarray
    varyings: np.ndarray
    params: np.ndarray
    ambient: np.ndarray
    eye: np.ndarray
    lights: np.ndarray
    light_start: np.ndarray
    light: np.ndarray

    @property
    def complete(self) -> bool:
        """Whether the kernel shades every draw (nothing is left to the array path)."""
        return bool((self.kind != NOT_FUSED).all())


def draw_table(draws, order) -> DrawTable | None:
    """The kernel's view of ``draws[i] for i in order`` (indexed like the frame's draw list ``draws``; the
    others are ``NOT_FUSED``); None when none of them has a fused fragment function."""
    wanted = set(order)
    kinds = np.array([fragment_kind(d.shader, d.uniforms) if i in wanted else NOT_FUSED
                      for i, d in enumerate(draws)], np.int64)
    if not (kinds != NOT_FUSED).any():
        return None
    widths = {d.varyings.shape[1] for d, k in zip(draws, kinds) if k != NOT_FUSED}
    if len(draws) == 1:
        indices = frozen(np.ascontiguousarray(draws[0].mesh.indices, np.int32))  # read-only either way: one type
        varyings = frozen(np.ascontiguousarray(draws[0].varyings, np.float32))  # read-only either way: one type
        tri_base = np.zeros(1, np.int64)
    else:
        c = widths.pop() if len(widths) == 1 else VARYINGS
        vbase = np.cumsum([0] + [len(d.varyings) for d in draws])
        tri_base = np.cumsum([0] + [len(d.mesh.indices) for d in draws])[:-1].astype(np.int64)
        indices = frozen(np.concatenate([np.asarray(d.mesh.indices, np.int32) + np.int32(vbase[i])
                                         for i, d in enumerate(draws)]))
        varyings = np.zeros((vbase[-1], c), np.float32)
        for i, (d, k) in enumerate(zip(draws, kinds)):
            if k != NOT_FUSED:
                varyings[vbase[i]:vbase[i + 1], :d.varyings.shape[1]] = d.varyings
        varyings = frozen(varyings)
    params = np.zeros((len(draws), 4))
    ambient, eye = np.zeros((len(draws), 3)), np.zeros((len(draws), 3))
    tables = []
    for i, d in enumerate(draws):
        u = d.uniforms
        blinn = kinds[i] == FRAGMENT_LIT and d.shader.model == BLINN
        # the array path's very arguments (shaders.light and with_alpha)
        params[i] = (np.float32(u["alpha"]), float(u["shininess"]) if blinn else 1.0,
                     float(u["specular"]) if blinn else 0.0, BLINN if blinn else LAMBERT)
        ambient[i], eye[i] = u["ambient"].astype(np.float64), u["eye"].astype(np.float64)
        tables.append(light_table(u) if kinds[i] == FRAGMENT_LIT else np.zeros((0, 10)))
    light_start = np.cumsum([0] + [len(t) for t in tables]).astype(np.int64)
    shade = np.where(kinds == FRAGMENT_LIT, SHADE_LIT, SHADE_UNLIT).astype(np.int64)
    light = np.zeros((len(draws), 6))
    for i, t in enumerate(tables):
        if kinds[i] == FRAGMENT_LIT and params[i, 3] == LAMBERT and len(t) == 1 and t[0, 0] == LIGHT_DIRECTIONAL:
            shade[i], light[i] = SHADE_LAMBERT, t[0, 1:7]
    return DrawTable(kinds, shade, tri_base, indices, varyings, params, ambient, eye,
                     np.ascontiguousarray(np.concatenate(tables)), light_start, light)


@nb.njit(cache=True, nogil=True, inline="always")
def _unorm8(v):
    """``framebuffer.to_unorm8`` of one float32 value: clamp, scale in float32, round to nearest, ties to even."""
    v = min(max(v, np.float32(0.0)), np.float32(1.0))
    return np.uint32(np.uint8(np.rint(v * np.float32(255.0))))


@nb.njit(cache=True, nogil=True, inline="always")
def _rgba8(r, g, b, a8):
    """RGBA8 little-endian in one word: float32 ``r, g, b`` and the alpha byte already in place (``a8``)."""
    return np.uint32(_unorm8(r) | (_unorm8(g) << np.uint32(8)) | (_unorm8(b) << np.uint32(16)) | a8)


@nb.njit(cache=True, nogil=True, inline="always")
def _lerp(varyings, v0, v1, v2, lam0, lam1, lam2, c):
    """Varying ``c`` at the fragment, in float64 and rounded to float32 as ``fragment.interpolate`` stores it."""
    return np.float32(lam0 * varyings[v0, c] + lam1 * varyings[v1, c] + lam2 * varyings[v2, c])


@nb.njit(cache=True, nogil=True, inline="always")
def _plane(planes, s, k):
    """Plane ``k`` of slot ``s`` of the plane cache as three scalars: a loop that reads them from registers, not
    from an array its stores might overwrite, is one the compiler can vectorize."""
    return planes[s, k, 0], planes[s, k, 1], planes[s, k, 2]


@nb.njit(cache=True, nogil=True, inline="always")
def _at(plane, x, y, w):
    """``planes.varying_at`` of a plane held as scalars (:func:`_plane`)."""
    return value_at(plane[0], plane[1], plane[2], x, y) * w


# The binned triangles, in each band's order (``_bin_records``): one row per (band, triangle) pair, so that a
# band reads its triangles' setup as one stream instead of gathering it from a dozen per-triangle arrays (on the
# bunny, 69k triangles, those scattered reads were a quarter of the frame). ``REC`` (int32) columns:
REC_T, REC_X0, REC_X1, REC_Y0, REC_Y1 = 0, 1, 2, 3, 4  # the triangle; its pixel bounds, the rows within the band
REC_AB = 5      # A_0, B_0, A_1, B_1, A_2, B_2: the edge functions' coefficients (``rasterize._setup``)
REC_DRAW = 11   # its draw
REC_V = 12      # its source vertices v0, v1, v2 (rows of ``DrawTable.varyings``)
REC_WIDTH = 15
# ``REC_K`` (int64) columns 0..2: each edge's ``A_i * 128 + C_i + bias_i``, its value at row 0's pixel centres
# at x = 0 less ``B_i * py`` (``rasterize._row``'s ``r_i = A_i * 128 + B_i * py + C_i + bias_i``); ``REC_Z``
# (float32) columns 0..2: the depth plane (``ScreenTriangles.zplane``).
REC_BYTES = REC_WIDTH * 4 + 3 * 8 + 3 * 4  # a row of the three, counted against the memory budget


BIN_CHUNKS = 32  # the binning's share of work: ranges of triangles, whatever the number of threads
PARALLEL_BINNING = 16384  # triangles from which the ranges are binned in parallel: below, waking the threads for
# two parallel loops took longer than the work (torus, 4,104 triangles: 0.65 ms in parallel, 0.30 ms serial)


@nb.njit(cache=True, nogil=True)
def _count_range(c, size, X, Y, width, height, bounds, counts):
    """Range ``c`` of :func:`_bin_records`: each triangle's pixel bounds, and how many it puts in each band."""
    half = FIXED_ONE // 2
    for t in range(c * size, min(X.shape[0], (c + 1) * size)):
        # rasterize._pixel_bounds: pixel x is sampled at x * 256 + 128
        xmin, xmax = min(X[t, 0], X[t, 1], X[t, 2]), max(X[t, 0], X[t, 1], X[t, 2])
        ymin, ymax = min(Y[t, 0], Y[t, 1], Y[t, 2]), max(Y[t, 0], Y[t, 1], Y[t, 2])
        x0 = max(-((-(xmin - half)) >> SUBPIXEL_BITS), 0)
        x1 = min((xmax - half) >> SUBPIXEL_BITS, width - 1)
        y0 = max(-((-(ymin - half)) >> SUBPIXEL_BITS), 0)
        y1 = min((ymax - half) >> SUBPIXEL_BITS, height - 1)
        if x0 > x1 or y0 > y1:
            y0, y1 = 0, -ROWS  # empty: in no band
        bounds[t, 0], bounds[t, 1], bounds[t, 2], bounds[t, 3] = x0, x1, y0, y1
        for band in range(y0 // ROWS, y1 // ROWS + 1):
            counts[c, band] += 1


@nb.njit(cache=True, nogil=True)
def _write_range(c, size, X, Y, P, area2, tri_draw, source, tri_base, indices, tie_left_pos, tie_horiz_pos,
                 bounds, fill, rec, reck, recz):
    """Range ``c`` of :func:`_bin_records`: its triangles' records, each band's from ``fill[c, band]`` on."""
    half = FIXED_ONE // 2
    for t in range(c * size, min(X.shape[0], (c + 1) * size)):
        x0, x1, y0, y1 = bounds[t, 0], bounds[t, 1], bounds[t, 2], bounds[t, 3]
        if y1 < y0:
            continue
        e = _setup(X, Y, P, area2, t, tie_left_pos, tie_horiz_pos)
        src = tri_base[tri_draw[t]] + source[t]
        for band in range(y0 // ROWS, y1 // ROWS + 1):
            p = fill[c, band]
            fill[c, band] += 1
            rec[p, REC_T], rec[p, REC_X0], rec[p, REC_X1] = t, x0, x1
            rec[p, REC_Y0], rec[p, REC_Y1] = max(y0, band * ROWS), min(y1, band * ROWS + ROWS - 1)
            rec[p, REC_AB], rec[p, REC_AB + 1], reck[p, 0] = e[0], e[1], e[0] * half + e[2] + e[3]
            rec[p, REC_AB + 2], rec[p, REC_AB + 3], reck[p, 1] = e[4], e[5], e[4] * half + e[6] + e[7]
            rec[p, REC_AB + 4], rec[p, REC_AB + 5], reck[p, 2] = e[8], e[9], e[8] * half + e[10] + e[11]
            rec[p, REC_DRAW] = tri_draw[t]
            rec[p, REC_V], rec[p, REC_V + 1], rec[p, REC_V + 2] = indices[src, 0], indices[src, 1], indices[src, 2]
            recz[p, 0], recz[p, 1], recz[p, 2] = e[13], e[14], e[15]


# parallel: its prange loops only (numba would make each np.zeros a parallel loop too: two more wake-ups of the
# threads a frame, for a few hundred bytes)
_PRANGE_ONLY = {"prange": True, "numpy": False, "comprehension": False, "reduction": False, "setitem": False,
                "stencil": False, "fusion": False, "inplace_binop": False}


@nb.njit(parallel=_PRANGE_ONLY, cache=True, nogil=True, error_model="numpy")
def _bin_records(X, Y, P, area2, width, height, tri_draw, source, tri_base, indices, tie_left_pos, tie_horiz_pos,
                 max_pairs):
    """``rasterize.pixel_bounds``, ``rasterize.bin_by_band`` and the triangle setup of every triangle at once,
    written in band order: ``(start, rec, reck, recz)``, band ``i``'s triangles being rows
    ``start[i]:start[i + 1]``, in submission order (the columns: ``REC_*``). More than ``max_pairs`` rows
    (``REC_BYTES`` each): none are written, ``start`` says how many they would be (``rec`` has no rows).

    Each triangle is set up once (``rasterize._setup``), however many bands it meets, and read in one
    sequential pass; integer arithmetic throughout, the very values ``rasterize._fill_band`` computes.
    The triangles are cut into ``BIN_CHUNKS`` ranges, counted and then written range by range, in
    parallel from ``PARALLEL_BINNING`` triangles on; a range's rows of a band follow those of the ranges
    before it, so the records are in submission order, the same for any number of threads.
    """
    m = X.shape[0]
    n_bands = (height + ROWS - 1) // ROWS
    bounds = np.empty((m, 4), np.int64)
    size = (m + BIN_CHUNKS - 1) // BIN_CHUNKS
    counts = np.zeros((BIN_CHUNKS, n_bands), np.int64)
    if m < PARALLEL_BINNING:
        for c in range(BIN_CHUNKS):
            _count_range(c, size, X, Y, width, height, bounds, counts)
    else:
        for c in nb.prange(BIN_CHUNKS):
            _count_range(c, size, X, Y, width, height, bounds, counts)
    start = np.zeros(n_bands + 1, np.int64)
    fill = np.empty((BIN_CHUNKS, n_bands), np.int64)  # where each range writes its next row of each band
    for band in range(n_bands):
        start[band + 1] = start[band]
        for c in range(BIN_CHUNKS):
            fill[c, band] = start[band + 1]
            start[band + 1] += counts[c, band]
    n = start[-1]
    if n > max_pairs:
        return start, np.empty((0, REC_WIDTH), np.int32), np.empty((0, 3), np.int64), np.empty((0, 3), np.float32)
    rec = np.empty((n, REC_WIDTH), np.int32)
    reck = np.empty((n, 3), np.int64)
    recz = np.empty((n, 3), np.float32)
    if m < PARALLEL_BINNING:
        for c in range(BIN_CHUNKS):
            _write_range(c, size, X, Y, P, area2, tri_draw, source, tri_base, indices, tie_left_pos, tie_horiz_pos,
                         bounds, fill, rec, reck, recz)
    else:
        for c in nb.prange(BIN_CHUNKS):
            _write_range(c, size, X, Y, P, area2, tri_draw, source, tri_base, indices, tie_left_pos, tie_horiz_pos,
                         bounds, fill, rec, reck, recz)
    return start, rec, reck, recz


@nb.njit(cache=True, nogil=True, inline="always")
def _lanes(xa, xb, width):
    """``rasterize.lanes`` with vectors of this module's ``LANES``: the compiler makes the main loop of the
    kernel's loops over pixels sixteen float32 wide (AVX-512) and vectorizes the rest four wide, so a run of
    up to sixteen pixels takes one pass of the main loop rather than two or four of the rest."""
    n = min((max(xb - xa, 0) + LANES - 1) // LANES * LANES, width)
    xs = max(min(xa, width - n), 0)
    return xs, xs + n


_UNBOUNDED = 1 << 40  # beyond any pixel: ``_span`` within it is the edge's own bound


@nb.njit(cache=True, nogil=True, inline="always")
def _edge_walk(A, B, K, y):
    """An edge's bound on row ``y`` and how it moves from row to row, in exact integers.

    The row's pixels inside the edge are those where ``A * 256 * x + r > 0`` with ``r = B * py + K``: for
    ``A > 0`` the pixels from ``q + 1`` on, for ``A < 0`` those up to ``-q - 1``, where ``q = floor(-r / D)``
    and ``D = |A| * 256`` (what ``rasterize._span`` computes, which gives ``q`` here); for ``A == 0`` every pixel
    or none, as ``-r < 0`` or not (``q = -r``, ``D = 1``). From row to row ``-r`` moves by ``-B * 256``, so ``q``
    moves by ``dq`` and its remainder ``m`` (``-r = q * D + m``, ``0 <= m < D``) by ``dm`` (a carry into ``q``
    when it reaches ``D``): :func:`_edge_step`, with no division. Returns ``(q, m, D, dq, dm)``."""
    r = B * (y * FIXED_ONE + FIXED_ONE // 2) + K
    if A > 0:
        D = A * FIXED_ONE
        q = _span(A, r, -_UNBOUNDED, _UNBOUNDED)[0] - 1
    elif A < 0:
        D = -A * FIXED_ONE
        q = -_span(A, r, -_UNBOUNDED, _UNBOUNDED)[1] - 1
    else:
        D = np.int64(1)
        q = -r
    dq = floor_div(-B * FIXED_ONE, D)
    return q, -r - q * D, D, dq, -B * FIXED_ONE - dq * D


@nb.njit(cache=True, nogil=True, inline="always")
def _edge_step(q, m, D, dq, dm):
    """:func:`_edge_walk`'s ``q, m`` on the next row."""
    m += dm
    if m >= D:
        return q + dq + 1, m - D
    return q + dq, m


@nb.njit(cache=True, nogil=True, inline="always")
def _clip_span(A, q, xa, xb):
    """Narrow ``[xa, xb]`` to an edge's pixels on a row (its :func:`_edge_walk` ``q``): ``rasterize._span``."""
    if A > 0:
        return max(xa, q + 1), xb
    if A < 0:
        return xa, min(xb, -q - 1)
    return (xa, xb) if q < 0 else (xa, xa - 1)


@nb.njit(cache=True, nogil=True, inline="always")
def _raster_records(rec, reck, recz, lo, hi, ids, vis_depth, xmin, xmax, row_lo):
    """``rasterize._fill_band`` (the depth test alone, without the barycentrics) of records ``lo..hi-1`` of one
    band: ``ids`` (the band's rows, from ``row_lo``) gets the record's row (not the triangle), and ``xmin,
    xmax`` (per row of the band) the extent of the spans drawn, the pixels the shading has to walk. Each edge's
    span bound is walked from row to row (:func:`_edge_walk`), the very pixels ``rasterize._span`` gives."""
    width = vis_depth.shape[1]
    for p in range(lo, hi):
        x0, x1 = np.int64(rec[p, REC_X0]), np.int64(rec[p, REC_X1])
        A0, A1, A2 = np.int64(rec[p, REC_AB]), np.int64(rec[p, REC_AB + 2]), np.int64(rec[p, REC_AB + 4])
        y_first = np.int64(rec[p, REC_Y0])
        q0, m0, D0, dq0, dm0 = _edge_walk(A0, np.int64(rec[p, REC_AB + 1]), reck[p, 0], y_first)
        q1, m1, D1, dq1, dm1 = _edge_walk(A1, np.int64(rec[p, REC_AB + 3]), reck[p, 1], y_first)
        q2, m2, D2, dq2, dm2 = _edge_walk(A2, np.int64(rec[p, REC_AB + 5]), reck[p, 2], y_first)
        z0, dzdx, dzdy = recz[p, 0], recz[p, 1], recz[p, 2]
        tag = np.int32(p)
        for y in range(y_first, np.int64(rec[p, REC_Y1]) + 1):
            xa, xb = _clip_span(A0, q0, x0, x1)
            xa, xb = _clip_span(A1, q1, xa, xb)
            xa, xb = _clip_span(A2, q2, xa, xb)
            q0, m0 = _edge_step(q0, m0, D0, dq0, dm0)
            q1, m1 = _edge_step(q1, m1, D1, dq1, dm1)
            q2, m2 = _edge_step(q2, m2, D2, dq2, dm2)
            if xa > xb:
                continue
            r = y - row_lo
            xmin[r], xmax[r] = min(xmin[r], xa), max(xmax[r], xb)
            # as in rasterize._fill_band: over whole vectors, branch-free, with an unsigned index
            xs, xe = _lanes(xa, xb + 1, width)
            lo32, hi32, fy = np.int32(xa), np.int32(xb), np.float32(y)
            for x in range(xs, xe):
                xi = np.int32(x)
                d = depth_of(z0, dzdx, dzdy, np.float32(xi), fy)
                i = np.uint64(x)
                nearer = (d < vis_depth[y, i]) & (xi >= lo32) & (xi <= hi32)
                ids[y - row_lo, i] = tag if nearer else ids[y - row_lo, i]
                vis_depth[y, i] = d if nearer else vis_depth[y, i]


# How the kernel shades a fused draw's runs of pixels (chosen per draw by ``draw_table``):
SHADE_UNLIT = 0    # FRAGMENT_UNLIT: the interpolated colour
SHADE_LIT = 1      # FRAGMENT_LIT, any lights: lighting.light_one per pixel
SHADE_LAMBERT = 2  # FRAGMENT_LIT, Lambert under one directional light: lighting.lambert_directional, vectorized


@nb.njit(cache=True, nogil=True, inline="always")
def _run_unlit(color, y, xa, xb, planes, s, a8):
    """Pixels ``xa..xb-1`` of row ``y``, of one triangle (its planes: slot ``s``): the interpolated colour.

    Vectorized over whole vectors of pixels (:func:`_lanes`); the lanes outside the run keep their pixel
    (an unsigned index: the wrap-around of negative ones keeps a loop that reads and writes from vectorizing).
    """
    pw, pr, pg, pb = _plane(planes, s, 0), _plane(planes, s, 1), _plane(planes, s, 2), _plane(planes, s, 3)
    xs, xe = _lanes(xa, xb, color.shape[1])
    lo, hi, fy = np.int32(xa), np.int32(xb), np.float32(y)
    for x in range(xs, xe):
        xi = np.int32(x)  # 32-bit lanes: the conversion to float32 (exact) and the comparisons stay vectors
        fx = np.float32(xi)
        w = np.float32(1.0) / value_at(pw[0], pw[1], pw[2], fx, fy)  # planes.w_at
        rgba = _rgba8(_at(pr, fx, fy, w), _at(pg, fx, fy, w), _at(pb, fx, fy, w), a8)
        i = np.uint64(x)
        color[y, i] = rgba if (xi >= lo) & (xi < hi) else color[y, i]


@nb.njit(cache=True, nogil=True, inline="always")
def _run_lambert(color, y, xa, xb, planes, s, ambient, light, a8):
    """:func:`_run_unlit` for ``SHADE_LAMBERT``: the normal and colour (varyings 3..8; Lambert under a
    directional light does not read the world position), lit by ``light``; branch-free, vectorized."""
    pw = _plane(planes, s, 0)
    n0, n1, n2 = _plane(planes, s, 4), _plane(planes, s, 5), _plane(planes, s, 6)
    c0, c1, c2 = _plane(planes, s, 7), _plane(planes, s, 8), _plane(planes, s, 9)
    xs, xe = _lanes(xa, xb, color.shape[1])
    lo, hi, fy = np.int32(xa), np.int32(xb), np.float32(y)
    for x in range(xs, xe):
        xi = np.int32(x)
        fx = np.float32(xi)
        w = np.float32(1.0) / value_at(pw[0], pw[1], pw[2], fx, fy)
        r, g, b = lambert_directional(_at(n0, fx, fy, w), _at(n1, fx, fy, w), _at(n2, fx, fy, w),
                                      _at(c0, fx, fy, w), _at(c1, fx, fy, w), _at(c2, fx, fy, w), ambient, light)
        rgba = _rgba8(np.float32(r), np.float32(g), np.float32(b), a8)
        i = np.uint64(x)
        color[y, i] = rgba if (xi >= lo) & (xi < hi) else color[y, i]


@nb.njit(cache=True, nogil=True, inline="always")
def _run_lit(color, y, xa, xb, C, model, ambient, lights, first, last, eye, shininess, specular, a8):
    """:func:`_run_unlit` for ``SHADE_LIT``: ``lighting.light_one`` of the world, normal and colour."""
    for x in range(xa, xb):
        w = w_at(C, x, y)
        r, g, b = light_one(model, varying_at(C, 0, x, y, w), varying_at(C, 1, x, y, w), varying_at(C, 2, x, y, w),
                            varying_at(C, 3, x, y, w), varying_at(C, 4, x, y, w), varying_at(C, 5, x, y, w),
                            varying_at(C, 6, x, y, w), varying_at(C, 7, x, y, w), varying_at(C, 8, x, y, w),
                            ambient, lights, first, last, eye, shininess, specular)
        color[y, x] = _rgba8(np.float32(r), np.float32(g), np.float32(b), a8)


@nb.njit(cache=True, nogil=True, inline="always")
def _run_barycentric(color, y, xa, xb, t, v0, v1, v2, n, vis_b1, vis_b2, inv_w, weights, varyings, val, lit, model,
                     ambient, lights, first, last, eye, shininess, specular, a8):
    """A run of pixels whose varyings come from the visibility buffer's barycentrics (``fragment.interpolate``,
    lines): ``n`` varyings into ``val``, then the colour, or ``light_one`` of them when ``lit``."""
    for x in range(xa, xb):
        lam0, lam1, lam2 = source_weights(np.float64(vis_b1[y, x]), np.float64(vis_b2[y, x]), inv_w, weights, t)
        for c in range(n):
            val[c] = _lerp(varyings, v0, v1, v2, lam0, lam1, lam2, c)
        if lit:
            rr, gg, bb = light_one(model, val[0], val[1], val[2], val[3], val[4], val[5], val[6], val[7], val[8],
                                   ambient, lights, first, last, eye, shininess, specular)
            r, g, b = np.float32(rr), np.float32(gg), np.float32(bb)
        else:
            r, g, b = val[0], val[1], val[2]
        color[y, x] = _rgba8(r, g, b, a8)


# compiled on its own (not inlined into the parallel kernel, whose array analysis trips over its tuples)
@nb.njit(cache=True, nogil=True, error_model="numpy")
def _shade_rows(row_lo, row_hi, xmin, xmax, rec, rec_lo, rec_hi, vis_tri, tri_row0, vis_b1, vis_b2, inv_w, weights,
                source, winpos, area2, at_pixels, tri_draw, kind, shade, tri_base, indices, varyings, params, ambient,
                eye, lights, light_start, light, color):
    """Shade the covered pixels of rows ``row_lo..row_hi`` whose draw is fused, writing ``color`` (H, W) uint32.

    Each row is walked as runs of pixels of one triangle (``x`` from ``xa`` to ``xb - 1``), and each run is
    shaded by a loop without branches over its pixels (``_run_*``, by the draw's ``shade``).
    ``at_pixels``: the varyings from their planes at the pixel (``planes.interpolate``, filled triangles);
    otherwise from the visibility buffer's barycentrics (``fragment.interpolate``, lines).
    Row ``y`` is walked from ``xmin[y - row_lo]`` to ``xmax[y - row_lo]`` (beyond them nothing is drawn). With
    ``rec`` (``_bin_records``, non-empty) ``vis_tri`` holds rows ``rec_lo..rec_hi-1`` of ``rec`` (the band's),
    otherwise triangles; its row ``y - tri_row0`` is the picture's row ``y``.
    """
    by_record = rec.shape[0] > 0
    a = np.empty(3, np.float32)
    val = np.empty(VARYINGS, np.float32)
    # The planes of the band's triangles (the 1/w plane, then each varying's), set up once per band and
    # triangle (not once per run: a small triangle has runs on several rows).
    tag = np.full(PLANE_SLOTS, -1, np.int64)
    if by_record:
        # Slot q - rec_lo holds record q's. They are set up before any run is shaded, for the records that
        # some pixel shows, in the order of the records: one setup does not wait for the previous one's
        # scattered reads (the triangles' window positions, clip weights and vertices), as it would between
        # the runs of pixels.
        n_rec = rec_hi - rec_lo
        planes = np.empty((max(n_rec, 1), VARYINGS + 1, 3), np.float32)
        seen = np.zeros(n_rec, np.bool_)
        for y in range(row_lo, row_hi + 1):
            for x in range(xmin[y - row_lo], xmax[y - row_lo] + 1):
                q = vis_tri[y - tri_row0, x]
                if q >= 0:
                    seen[q - rec_lo] = True
        for j in range(n_rec):
            q = rec_lo + j
            d = rec[q, REC_DRAW]
            if seen[j] and at_pixels and kind[d] != NOT_FUSED:
                how = shade[d]
                setup_varying_range(planes[j], a, winpos, area2, weights, np.int64(rec[q, REC_T]), rec[q, REC_V],
                                    rec[q, REC_V + 1], rec[q, REC_V + 2], varyings, 3 if how == SHADE_LAMBERT else 0,
                                    3 if how == SHADE_UNLIT else VARYINGS)
    else:
        # slot q % PLANE_SLOTS holds those of triangle tag[slot]
        planes = np.empty((PLANE_SLOTS, VARYINGS + 1, 3), np.float32)
    for y in range(row_lo, row_hi + 1):
        xa = xmin[y - row_lo]
        x_end = xmax[y - row_lo] + 1
        while xa < x_end:
            q = vis_tri[y - tri_row0, xa]
            xb = xa + 1
            while xb < x_end and vis_tri[y - tri_row0, xb] == q:
                xb += 1
            if q < 0:
                xa = xb
                continue
            if by_record:
                t, d = np.int64(rec[q, REC_T]), np.int64(rec[q, REC_DRAW])
                v0, v1, v2 = rec[q, REC_V], rec[q, REC_V + 1], rec[q, REC_V + 2]
            else:
                t = np.int64(q)
                d = tri_draw[t]
                src = tri_base[d] + source[t]
                v0, v1, v2 = indices[src, 0], indices[src, 1], indices[src, 2]
            if kind[d] != NOT_FUSED:
                a8 = _unorm8(np.float32(params[d, 0])) << np.uint32(24)
                how = shade[d]
                amb, e = (ambient[d, 0], ambient[d, 1], ambient[d, 2]), (eye[d, 0], eye[d, 1], eye[d, 2])
                model, first, end = np.int64(params[d, 3]), light_start[d], light_start[d + 1]
                if not at_pixels:
                    _run_barycentric(color, y, xa, xb, t, v0, v1, v2, 3 if how == SHADE_UNLIT else VARYINGS,
                                     vis_b1, vis_b2, inv_w, weights, varyings, val, how != SHADE_UNLIT, model, amb,
                                     lights, first, end, e, params[d, 1], params[d, 2], a8)
                else:
                    s = q - rec_lo if by_record else q % PLANE_SLOTS
                    if not by_record and tag[s] != q:  # set up the planes of the varyings the draw reads
                        tag[s] = q
                        setup_varying_range(planes[s], a, winpos, area2, weights, t, v0, v1, v2, varyings,
                                            3 if how == SHADE_LAMBERT else 0, 3 if how == SHADE_UNLIT else VARYINGS)
                    if how == SHADE_UNLIT:
                        _run_unlit(color, y, xa, xb, planes, s, a8)
                    elif how == SHADE_LAMBERT:
                        _run_lambert(color, y, xa, xb, planes, s, amb,
                                     (light[d, 0], light[d, 1], light[d, 2], light[d, 3], light[d, 4], light[d, 5]), a8)
                    else:
                        _run_lit(color, y, xa, xb, planes[s], model, amb, lights, first, end, e, params[d, 1],
                                 params[d, 2], a8)
            xa = xb


@nb.njit(parallel=True, cache=True, nogil=True, error_model="numpy")
def _fused_kernel(band_start, rec, reck, recz, rasterize, keep_tri, vis_tri, vis_depth, vis_b1, vis_b2, inv_w,
                  weights, source, winpos, at_pixels, tri_draw, area2, kind, shade, tri_base, indices, varyings, params,
                  ambient, eye, lights, light_start, light, color, clear, clear_rgba, band_stride):
    height, width = vis_tri.shape
    n_bands = (height + ROWS - 1) // ROWS
    for i in nb.prange(n_bands):
        # Each thread gets a contiguous range of iterations; visited in this order (a permutation: the stride
        # is prime to the count), each range holds bands from all over the picture, so the threads share the
        # work evenly when the covered pixels are in one part of it (the image does not depend on the order).
        band = (i * band_stride) % n_bands
        row_lo = band * ROWS
        row_hi = min(height, row_lo + ROWS) - 1
        xmin = np.zeros(ROWS, np.int64)  # the extent of each row's drawn pixels
        xmax = np.full(ROWS, width - 1, np.int64)
        if rasterize:
            # The band's triangle ids in a buffer of its own, cleared and read while in cache: the frame's
            # are written only where the array path reads them after the kernel (``keep_tri``).
            ids = np.empty((ROWS, width), np.int32)
            for y in range(row_lo, row_hi + 1):  # the band's clear, in its cache before it is drawn
                ids[y - row_lo, :] = -1
                if clear:
                    vis_depth[y, :] = DEPTH_MAX
                    color[y, :] = clear_rgba
            xmin[:], xmax[:] = width, -1
            # with the varyings from their planes at the pixel, the barycentrics are not needed
            _raster_records(rec, reck, recz, band_start[band], band_start[band + 1], ids, vis_depth, xmin, xmax,
                            row_lo)
            _shade_rows(row_lo, row_hi, xmin, xmax, rec, band_start[band], band_start[band + 1], ids, row_lo, vis_b1,
                        vis_b2, inv_w, weights, source, winpos, area2, at_pixels, tri_draw, kind, shade, tri_base,
                        indices, varyings, params, ambient, eye, lights, light_start, light, color)
            if keep_tri:  # the visibility buffer's triangles, for the array path after it
                for y in range(row_lo, row_hi + 1):
                    for x in range(width):
                        q = ids[y - row_lo, x]
                        vis_tri[y, x] = rec[q, REC_T] if q >= 0 else -1
        else:
            _shade_rows(row_lo, row_hi, xmin, xmax, rec[:0], 0, 0, vis_tri, 0, vis_b1, vis_b2, inv_w, weights,
                        source, winpos, area2, at_pixels, tri_draw, kind, shade, tri_base, indices, varyings, params,
                        ambient, eye, lights, light_start, light, color)


def band_stride(n: int) -> int:
    """A stride prime to ``n`` near ``n`` over the golden ratio: ``i * stride % n`` spreads any range of
    consecutive ``i`` over all of ``0..n-1`` (the kernel's order of bands)."""
    s = max(1, round(n * 0.6180339887))
    while math.gcd(s, n) != 1:
        s += 1
    return s


_EMPTY_REC = np.zeros((0, REC_WIDTH), np.int32)
_EMPTY_REC_K = np.zeros((0, 3), np.int64)
_EMPTY_REC_Z = np.zeros((0, 3), np.float32)
_EMPTY_WINPOS = np.zeros((0, 3, 3), np.float32)


_unavailable: list[str] = []  # why the kernel could not be compiled, once it could not


def run(b, vis, table: DrawTable, color: np.ndarray, rasterize: bool, clear=None, at_pixels: bool = True) -> bool:
    """Shade batch ``b``'s fused draws into ``color`` (H, W, 4) uint8; with ``rasterize``, fill ``vis`` first.

    ``rasterize`` True: each band's triangle ids are cleared, then the band is
    rasterized (as ``rasterize.rasterize_fill`` does) and shaded in one pass;
    with ``clear`` (packed RGBA8, ``framebuffer.packed_rgba8``) the band's
    colour and depth (``vis.depth``) are cleared first too. False: ``vis`` is
    already resolved (line mode, another fill algorithm) and only the
    shading is fused. ``at_pixels``: the varyings come from their planes at
    the pixel, as for filled triangles (``planes.interpolate``); False (line
    mode): from the visibility buffer's barycentrics.

    Returns False, having done nothing, with ``rasterize`` when the varyings do not come from their planes
    (the kernel's rasterizer writes no barycentrics), and when the kernel cannot be compiled: in
    a course handout the helpers it shares with the array path are a TODO,
    and the array path is where the student's code runs and its
    ``NotImplementedError`` shows.
    """
    from numba.core.errors import TypingError

    if _unavailable:
        return False

    s = b.screen
    height, width = vis.tri.shape
    n_bands = (height + ROWS - 1) // ROWS
    if rasterize and (s.winpos is None or not at_pixels):
        return False  # the kernel's rasterizer leaves the barycentrics out: the array path fills them
    try:
        if rasterize:
            room = (budget.memory_budget() - budget.frame_bytes(width, height)) // REC_BYTES
            start, rec, reck, recz = _bin_records(s.x, s.y, s.zplane, s.area2, width, height, b.draw, b.source,
                                                  table.tri_base, table.indices, TIE_LEFT_A_POSITIVE,
                                                  TIE_HORIZONTAL_B_POSITIVE, max(room, 0))
            if len(rec) < start[-1]:  # the triangles meet too many bands for the budget: say so, write nothing
                budget.check(budget.frame_bytes(width, height) + int(start[-1]) * REC_BYTES,
                             f"a {width} x {height} frame whose {len(s.x)} triangles cover {int(start[-1])} "
                             f"bands of {ROWS} rows in all")
        else:
            start, rec, reck, recz = np.zeros(n_bands + 1, np.int64), _EMPTY_REC, _EMPTY_REC_K, _EMPTY_REC_Z
        winpos = _EMPTY_WINPOS if s.winpos is None or not at_pixels else s.winpos
        _fused_kernel(start, rec, reck, recz, rasterize, not table.complete, vis.tri, vis.depth, vis.b1, vis.b2,
                      s.inv_w, b.weights, b.source, winpos, s.winpos is not None and at_pixels, b.draw, s.area2,
                      table.kind, table.shade, table.tri_base, table.indices, table.varyings, table.params,
                      table.ambient, table.eye, table.lights, table.light_start, table.light,
                      color.view(np.uint32).reshape(height, width), clear is not None,
                      np.uint32(0 if clear is None else clear), band_stride(n_bands))
    except TypingError as e:
        _unavailable.append(str(e).splitlines()[0])
        return False
    return True
