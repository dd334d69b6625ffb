"""``abuffer``: the original framework's order-independent transparency, exact for any blend state.

Opaque objects first; then per-pixel lists of the transparent fragments
(colour, alpha, depth), each sorted back to front, those behind the opaque
depth dropped, the rest blended over the opaque colour with each draw's blend
state. Lists are built and resolved band by band, each band by the thread
that owns it (``softrender.pipeline.merge.resolve_band``). The A-buffer holds
at most ``ABUFFER_CAP`` fragments (``softrender.transparency.common``); a
scene that needs more is an error saying how many it needs. OpenGL draws it
as ``linked_list``.

Two paths draw it, to the same bit:

- the array path (the readable reference, ``SOFTRENDER_FUSED=0``): the
  fragment stream of every transparent draw (``rasterize.fragment_stream``),
  its varyings and colours as arrays (``draw.shade``), the colours in unorm8
  (``merge.unorm8_colors``), then ``merge.resolve_abuffer``;
- the fused path, for frames whose transparent draws all declare a compiled
  fragment function (``Shader.fused``, as for the opaque pass in
  ``pipeline.fused``): one compiled pass per band of rows that rasterizes the
  band's triangles against the opaque depth, interpolates each fragment's
  varyings from their planes at the pixel (``planes.setup_varyings``, once per
  triangle and band), shades it (the interpolated colour, or
  ``lighting.light_one``), converts it to unorm8 and stores it in band-sized
  arrays, which ``merge.resolve_band`` then sorts and blends while they are
  in cache. Nothing of the frame's size is made beside the framebuffer:
  Mesa's llvmpipe runs its fragment pipeline the same way, per tile
  (``lp_rast_tri.c``). Each step is the array path's, in the same order and
  precision (``tests/softrender/test_abuffer_fused.py``).
"""

from __future__ import annotations

import numba as nb
import numpy as np

from softrender.algorithms.variants import selected
from softrender.pipeline import fused
from softrender.pipeline.draw import batch
from softrender.pipeline.merge import _unorm8, resolve_abuffer, resolve_band, unorm8_colors
from softrender.pipeline.planes import setup_varyings, value_at
from softrender.pipeline.rasterize import (
    BAND_ROWS,
    TIE_HORIZONTAL_B_POSITIVE,
    TIE_LEFT_A_POSITIVE,
    TooManyFragments,
    _row,
    _sample,
    _setup,
    _stream_kernel,
    bin_by_band,
    fragment_stream,
    pixel_bounds,
)
from softrender.shading.lighting import FRAGMENT_UNLIT, light_one
from softrender.transparency import common
from softrender.transparency.common import draw_states, opaque_first, too_many_fragments, transparent_fragments
from softrender.transparency.registry import Method

VARYINGS = fused.VARYINGS


def draw_abuffer(scene, draws, order, fb) -> None:
    """Per-pixel lists, sorted back to front, blended over the opaque colour (band by band, see
    ``merge.resolve_band``): the fused path where it applies, else the array path."""
    if draw_fused(scene, draws, order, fb):
        return
    b, frags, rgba = transparent_fragments(scene, draws, order, fb)
    codes, constant, _ = draw_states(scene, draws)
    resolve_abuffer(frags.band_start, frags.pixel, frags.depth, frags.tri, b.draw, unorm8_colors(rgba), codes,
                    constant, fb.depth.reshape(-1), fb.color.reshape(-1, 4))


_unavailable: list[str] = []  # why the kernel could not be compiled, once it could not (a course handout's TODO)


def draw_fused(scene, draws, order, fb) -> bool:
    """The A-buffer of ``draws[i] for i in order`` in one compiled pass per band (the module docstring).

    Returns False, having done nothing, where the fused path does not apply:
    the fused path is off (``SOFTRENDER_FUSED=0``), line mode, a fill
    algorithm other than the default one, a draw without a compiled fragment
    function, or a kernel that cannot be compiled (in a course handout whose
    helpers are a TODO, the array path shows the student's
    ``NotImplementedError``). A frame of more fragments than the cap is the
    array path's error, before anything is drawn.
    """
    from numba.core.errors import TypingError

    if _unavailable or not fused.enabled() or scene.render.mode == "line" \
            or selected(scene, "fill").stream is not fragment_stream:
        return False
    table = fused.draw_table(draws, order)
    if table is None or any(table.kind[i] == fused.NOT_FUSED for i in order):
        return False
    b = batch(draws, order)
    s = b.screen
    if s.winpos is None:
        return False
    height, width = fb.depth.shape
    if len(s) == 0:
        return True
    x0, x1, y0, y1 = pixel_bounds(s, width, height)
    start, band_tris = bin_by_band(y0, y1, (x0 > x1) | (y0 > y1), BAND_ROWS, height)
    args = (s.x, s.y, s.zplane, s.area2, x0, x1, y0, y1, BAND_ROWS, start, band_tris, TIE_LEFT_A_POSITIVE,
            TIE_HORIZONTAL_B_POSITIVE)
    try:
        room = _band_room(args, fb.depth, common.ABUFFER_CAP)  # read now: tests and users may change it
    except TooManyFragments as e:
        raise too_many_fragments(scene, e) from None
    codes, constant, _ = draw_states(scene, draws)
    try:
        _abuffer_kernel(*args, _dealt(len(room)), room, s.winpos, b.weights, b.source, b.draw, table.kind,
                        table.tri_base, table.indices, table.varyings, table.params, table.ambient, table.eye,
                        table.lights, table.light_start, codes, constant, width, height, fb.depth.reshape(-1),
                        fb.color.reshape(-1, 4))
    except TypingError as e:
        _unavailable.append(str(e).splitlines()[0])
        return False
    return True


def _dealt(n_bands: int) -> np.ndarray:
    """The bands in the order the kernel's loop takes them: dealt round the threads like cards (0, T, 2T, ...,
    then 1, T + 1, ...), since the loop gives each of its T threads one run of consecutive iterations and
    a picture's fragments crowd in some rows. Which thread draws a band never changes the image."""
    threads = nb.get_num_threads()
    return np.concatenate([np.arange(r, n_bands, threads) for r in range(threads)]).astype(np.int64)


def _band_room(args, bound, cap):
    """Room for each band's fragments: the pixels of its triangles' bounding boxes in its rows (counted in
    numpy: no pass over the triangles' rows), or, when those add up to more than ``cap``, its exact count of
    fragments nearer than ``bound``; more than ``cap`` in all raises :class:`TooManyFragments`, the error of
    the array path (``rasterize.fragment_stream``, which counts the same fragments)."""
    x0, x1, y0, y1, band_rows, start, band_tris = args[4:11]
    height = bound.shape[0]
    n_bands = len(start) - 1
    band = np.repeat(np.arange(n_bands), np.diff(start))
    lo = np.maximum(y0[band_tris], band * band_rows)
    hi = np.minimum(y1[band_tris], np.minimum(band * band_rows + band_rows, height) - 1)
    room = np.zeros(n_bands, np.int64)
    np.add.at(room, band, (hi - lo + 1) * (x1[band_tris] - x0[band_tris] + 1))
    if room.sum() > cap:
        empty_i64, empty_i32 = np.zeros(0, np.int64), np.zeros(0, np.int32)
        empty_f32, empty_u32 = np.zeros(0, np.float32), np.zeros(0, np.uint32)
        _stream_kernel(*args, bound, False, np.zeros(n_bands, np.int64), room, empty_i64, empty_i32, empty_f32,
                       empty_f32, empty_u32)
        if room.sum() > cap:
            raise TooManyFragments(room.sum(), cap)
    return room


@nb.njit(cache=True, nogil=True, inline="always")
def _interpolate_span(C, nv, xs, cnt, y, W, V):
    """Varyings ``0..nv-1`` of the set-up planes ``C`` at pixels ``(xs[i], y)``, ``i < cnt``, into ``V[c, i]``
    (``W[i]``: the pixels' ``w``): ``planes.w_at`` and ``planes.varying_at``, a plane at a time, so that each
    loop runs over the pixels alone (the compiler turns it into vector instructions, the same roundings)."""
    fy = np.float32(y)
    for i in range(cnt):
        W[i] = np.float32(1.0) / value_at(C[0, 0], C[0, 1], C[0, 2], xs[i], fy)
    for c in range(nv):
        a_0, dadx, dady = C[c + 1, 0], C[c + 1, 1], C[c + 1, 2]
        for i in range(cnt):
            V[c, i] = value_at(a_0, dadx, dady, xs[i], fy) * W[i]


@nb.njit(parallel=True, cache=True, nogil=True)
def _abuffer_kernel(X, Y, P, area2, x0, x1, y0, y1, band_rows, band_start, band_tris, tie_left_pos, tie_horiz_pos,
                    bands, room, winpos, weights, source, tri_draw, kind, tri_base, indices, varyings, params, ambient, eye,
                    lights, light_start, codes, constant, width, height, zbuf, color):
    """Rasterize, shade and resolve each band's transparent fragments (``zbuf`` (P,) and ``color`` (P, 4): the
    framebuffer's depth and colour, flat, P = width * height).

    The fragments come in the fragment stream's order (the band's triangles
    in submission order, each row by row, left to right: ``_stream_kernel``),
    those at or behind the opaque depth left out before they are shaded, and
    each is shaded as ``draw.shade`` shades it: the varyings from their planes
    at the pixel (``planes.interpolate``), then the draw's fragment function
    (the ``fused`` module docstring), in float32 where the array path stores
    float32, and converted to unorm8 as ``merge.unorm8_colors`` does. A row
    of a triangle goes stage by stage (depth test, interpolation, lighting,
    store), each a short loop over the row's fragments, so that the
    processor overlaps the fragments' long chains of operations (a square
    root and divisions per fragment) instead of waiting on each in turn.
    ``bands`` is the order the bands are taken in (:func:`_dealt`).
    """
    for turn in nb.prange(bands.shape[0]):
        band = bands[turn]
        n = room[band]
        if n == 0:
            continue
        row_lo = band * band_rows
        row_hi = min(height, row_lo + band_rows) - 1
        pixel = np.empty(n, np.int64)  # the band's fragments, as resolve_band takes them
        depth = np.empty(n, np.uint32)
        tri = np.empty(n, np.int32)
        src = np.empty((n, 4), np.uint8)
        C = np.empty((VARYINGS + 1, 3), np.float32)  # the 1/w plane, then each varying's
        a = np.empty(3, np.float32)
        xs = np.empty(width, np.int64)  # one row of a triangle: its fragments' x,
        W = np.empty(width, np.float32)  # w,
        V = np.empty((VARYINGS, width), np.float32)  # varyings (the colour's rows take the lit colour)
        m = 0
        for j in range(band_start[band], band_start[band + 1]):
            t = band_tris[j]
            e = _setup(X, Y, P, area2, t, tie_left_pos, tie_horiz_pos)
            d = tri_draw[t]
            lit = kind[d] != FRAGMENT_UNLIT
            nv = VARYINGS if lit else 3
            rgb = 6 if lit else 0  # the row of V where the colour is
            alpha = _unorm8(np.float32(params[d, 0]))
            ready = False  # the planes are set up at the triangle's first fragment in the band
            for y in range(max(y0[t], row_lo), min(y1[t], row_hi) + 1):
                r1, r2, xa, xb = _row(e, y, x0[t], x1[t])
                base = y * width
                cnt = 0
                for x in range(xa, xb + 1):
                    _, _, z = _sample(e, x, y, r1, r2)
                    if z < zbuf[base + x]:  # the rest cannot pass LESS against the opaque depth: never shaded
                        xs[cnt] = x
                        depth[m + cnt] = z
                        cnt += 1
                if cnt == 0:
                    continue
                if not ready:
                    ready = True
                    sv = tri_base[d] + source[t]
                    setup_varyings(C, a, winpos, area2, weights, t, indices[sv, 0], indices[sv, 1], indices[sv, 2],
                                   varyings, nv)
                _interpolate_span(C, nv, xs, cnt, y, W, V)
                if lit:  # FRAGMENT_LIT: world, normal, colour, then lit (float64, stored as float32)
                    model, first, last = np.int64(params[d, 3]), light_start[d], light_start[d + 1]
                    amb, at = (ambient[d, 0], ambient[d, 1], ambient[d, 2]), (eye[d, 0], eye[d, 1], eye[d, 2])
                    for i in range(cnt):
                        rr, gg, bb = light_one(model, V[0, i], V[1, i], V[2, i], V[3, i], V[4, i], V[5, i],
                                               V[6, i], V[7, i], V[8, i], amb, lights, first, last, at,
                                               params[d, 1], params[d, 2])
                        V[6, i], V[7, i], V[8, i] = np.float32(rr), np.float32(gg), np.float32(bb)
                for i in range(cnt):
                    pixel[m + i] = base + xs[i]
                    tri[m + i] = t
                    src[m + i, 0] = _unorm8(V[rgb, i])
                    src[m + i, 1] = _unorm8(V[rgb + 1, i])
                    src[m + i, 2] = _unorm8(V[rgb + 2, i])
                    src[m + i, 3] = alpha
                m += cnt
        resolve_band(0, m, pixel, depth, tri, tri_draw, src, codes, constant, zbuf, color)


ABUFFER = Method(
    "abuffer", "Per-pixel lists of the transparent fragments, each sorted back to front and blended over the "
               "opaque colour with its object's blend state.",
    order=opaque_first, software=draw_abuffer, gl=None, stand_in="linked_list",
    order_independent=True, exact=True, blend_states="any")
