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
  triangle and band), shades it (the interpolated colour,
  ``lighting.lambert_directional`` on vectors of pixels, or
  ``lighting.light_one``), converts it to unorm8 and inserts it into its
  pixel's list, kept sorted back to front as it grows, in band-sized slot
  planes (:data:`SLOTS` fragments a pixel, the rest in a spill list merged in
  at the resolve); then each pixel's list is blended over its colour as
  ``merge.resolve_band`` blends it, while the band is in cache (no second
  pass through a band's fragments to group and sort them). Nothing of the
  frame's size is made beside the framebuffer:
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
from softrender.pipeline.merge import (
    _NO_STATE,
    _blend_values,
    _constant,
    _load,
    _state,
    _store,
    resolve_abuffer,
    unorm8_colors,
)
from softrender.pipeline.planes import setup_varying_range, value_at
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
from softrender.shading.lighting import lambert_directional, light_one
from softrender.transparency import common
from softrender.transparency.common import draw_states, opaque_first, too_many_fragments, transparent_fragments
from softrender.transparency.registry import Method

VARYINGS = fused.VARYINGS
SLOTS = 8  # fragments of a pixel kept in its band's slot planes; more go to the band's spill list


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
_probed: list[bool] = []  # lists_written() was called


def draw_fused(scene, draws, order, fb) -> bool:
    """The A-buffer of ``draws[i] for i in order`` in one compiled pass per band (the module docstring).

    Returns False, having done nothing, where the fused path does not apply:
    the fused path is off (``SOFTRENDER_FUSED=0``), line mode, a fill
    algorithm other than the default one, a draw without a compiled fragment
    function, or a kernel that cannot be compiled or whose lists are a TODO
    (:func:`lists_written`: in a course handout, the array path shows the
    student's ``NotImplementedError``). A frame of more fragments than the cap is the
    array path's error, before anything is drawn.
    """
    from numba.core.errors import TypingError

    if not _probed:
        _probed.append(True)
        try:
            lists_written()
        except NotImplementedError as e:
            _unavailable.append(str(e))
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
        _abuffer_kernel(*args, _dealt(len(room)), room, SLOTS, s.winpos, b.weights, b.source, b.draw, table.kind,
                        table.shade, table.tri_base, table.indices, table.varyings, table.params, table.ambient,
                        table.eye, table.lights, table.light_start, table.light, codes, constant, width, height,
                        fb.depth.reshape(-1), fb.color.reshape(-1, 4), fb.color.reshape(-1).view(np.uint32))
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
def _interpolate_span(C, lo, hi, xs, cnt, y, W, V):
    """Varyings ``lo..hi-1`` of the set-up planes ``C`` at pixels ``(xs[i], y)``, ``i < cnt``, into ``V[c, i]``
    (``W[i]``: the pixels' ``w``): ``planes.w_at`` and ``planes.varying_at``, a plane at a time, so that each
    loop runs over the pixels alone (the compiler turns it into vector instructions, the same roundings)."""
    fy = np.float32(y)
    for i in range(cnt):
        W[i] = np.float32(1.0) / value_at(C[0, 0], C[0, 1], C[0, 2], np.float32(xs[i]), fy)
    for c in range(lo, hi):
        a_0, dadx, dady = C[c + 1, 0], C[c + 1, 1], C[c + 1, 2]
        for i in range(cnt):
            V[c, i] = value_at(a_0, dadx, dady, np.float32(xs[i]), fy) * W[i]


@nb.njit(cache=True, nogil=True, inline="always")
def _span_lambert(C, xs, cnt, y, ambient, light, a8, out):
    """``SHADE_LAMBERT`` (``pipeline.fused``): pixels ``(xs[i], y)``, ``i < cnt``, lit by one directional light
    (``lighting.lambert_directional``, bit for bit ``light_one``) into packed RGBA8 ``out[i]``: one loop without
    branches over the pixels, the planes of ``w``, the normal and the colour (varyings 3..8) in registers, so
    that the compiler runs it on vectors of pixels (the world position is not read: not set up either)."""
    fy = np.float32(y)
    pw = (C[0, 0], C[0, 1], C[0, 2])
    n0, n1, n2 = (C[4, 0], C[4, 1], C[4, 2]), (C[5, 0], C[5, 1], C[5, 2]), (C[6, 0], C[6, 1], C[6, 2])
    c0, c1, c2 = (C[7, 0], C[7, 1], C[7, 2]), (C[8, 0], C[8, 1], C[8, 2]), (C[9, 0], C[9, 1], C[9, 2])
    for i in range(cnt):
        fx = np.float32(xs[i])
        w = np.float32(1.0) / value_at(pw[0], pw[1], pw[2], fx, fy)
        r, g, b = lambert_directional(fused._at(n0, fx, fy, w), fused._at(n1, fx, fy, w), fused._at(n2, fx, fy, w),
                                      fused._at(c0, fx, fy, w), fused._at(c1, fx, fy, w), fused._at(c2, fx, fy, w),
                                      ambient, light)
        out[i] = fused._rgba8(np.float32(r), np.float32(g), np.float32(b), a8)


@nb.njit(cache=True, nogil=True, inline="always")
def _blend_packed(v, dr, d0, d1, d2, d3, last, state, k0, k1, k2, k3, codes, constant):
    """Blend the packed RGBA8 source ``v`` of draw ``dr`` over ``d0..d3`` (``merge._blend_values``), the draw's
    state reloaded only when the draw changes: returns the new ``d0..d3``, ``last``, ``state``, ``k0..k3``."""
    if dr != last:
        last, state = dr, _state(codes, dr)
        k0, k1, k2, k3 = _constant(constant, dr)
    s0, s1 = np.int64(v & np.uint32(255)), np.int64((v >> np.uint32(8)) & np.uint32(255))
    s2, s3 = np.int64((v >> np.uint32(16)) & np.uint32(255)), np.int64(v >> np.uint32(24))
    d0, d1, d2, d3 = _blend_values(s0, s1, s2, s3, d0, d1, d2, d3, state, k0, k1, k2, k3)
    return d0, d1, d2, d3, last, state, k0, k1, k2, k3


@nb.njit(cache=True, nogil=True, inline="always")
def _mul32(a, b):
    """``merge._mul`` in unsigned 32-bit lanes (``a b`` is at most 255 * 255: the same integers)."""
    t = a * b
    return (t + (t >> np.uint32(8)) + np.uint32(128)) >> np.uint32(8)


@nb.njit(cache=True, nogil=True, inline="always")
def _over32(v, dst, ka):
    """The over operator of ``merge._blend_values`` (colour ``src_alpha, one_minus_src_alpha``, alpha ``one``
    (``ka`` 255) or ``src_alpha`` (``ka`` 0), ``one_minus_src_alpha``, both added) on packed RGBA8 words: the
    same integers, in 32-bit lanes and without branches, so that a loop over pixels runs on vectors of them.

    The saturation of the sums is left out, since it never acts: ``_mul`` is monotone in each operand and
    exact at 255, so ``_mul(s, a) + _mul(d, 255 - a) <= a + (255 - a)``; the alpha factor ``one`` is
    ``_mul(a, 255)``, which is ``a``.
    """
    m8, c255 = np.uint32(255), np.uint32(255)
    s3 = v >> np.uint32(24)
    t = c255 - s3
    r0 = _mul32(v & m8, s3) + _mul32(dst & m8, t)
    r1 = _mul32((v >> np.uint32(8)) & m8, s3) + _mul32((dst >> np.uint32(8)) & m8, t)
    r2 = _mul32((v >> np.uint32(16)) & m8, s3) + _mul32((dst >> np.uint32(16)) & m8, t)
    r3 = _mul32(s3, s3 | ka) + _mul32(dst >> np.uint32(24), t)
    return r0 | (r1 << np.uint32(8)) | (r2 << np.uint32(16)) | (r3 << np.uint32(24))


@nb.njit(cache=True, nogil=True, inline="always")
def _over_kind(codes, d):
    """1 or 2 when draw ``d``'s blend codes are the over operator :func:`_over32` computes (alpha factor ``one``:
    1, ``src_alpha``: 2), else 0."""
    if codes[d, 4] == 0 and codes[d, 0] == 6 and codes[d, 1] == 7 and codes[d, 5] == 0 and codes[d, 3] == 7:
        if codes[d, 2] == 1:
            return 1
        if codes[d, 2] == 6:
            return 2
    return 0


@nb.njit(parallel=True, cache=True, nogil=True, error_model="numpy")
def _abuffer_kernel(X, Y, P, area2, x0, x1, y0, y1, band_rows, band_start, band_tris, tie_left_pos, tie_horiz_pos,
                    bands, room, slots, winpos, weights, source, tri_draw, kind, shade, tri_base, indices, varyings,
                    params, ambient, eye, lights, light_start, light, codes, constant, width, height, zbuf, color, color32):
    """Rasterize, shade and resolve each band's transparent fragments (``zbuf`` (P,) and ``color`` (P, 4): the
    framebuffer's depth and colour, flat, P = width * height; ``color32`` (P,): the colour as packed words).

    The fragments come in the fragment stream's order (the band's triangles
    in submission order, each row by row, left to right: ``_stream_kernel``),
    those at or behind the opaque depth left out before they are shaded, and
    each is shaded as ``draw.shade`` shades it: the varyings from their planes
    at the pixel (``planes.interpolate``), then the draw's fragment function
    (the ``fused`` module docstring: Lambert under one directional light in a
    loop of its own), in float32 where the array path stores float32, and
    converted to unorm8 as ``merge.unorm8_colors`` does. A row of a
    triangle goes stage by stage (depth test, interpolation, lighting,
    store), each a short loop over the row's fragments, so that the
    processor overlaps the fragments' long chains of operations (a square
    root and divisions per fragment) instead of waiting on each in turn.

    Each fragment goes straight into its pixel's list, kept sorted back to
    front as it grows (insertion: farther first, equal depths in stream
    order, what ``merge.resolve_band`` sorts): the band's first ``slots``
    fragments of each pixel in slot planes (slot ``j`` of the band's pixels
    side by side, so a frame of two layers touches two planes), any further
    ones in a spill list in stream order, merged in at the resolve. Once the
    band's triangles are drawn, each pixel's list is blended over its colour
    (the blend stage of ``merge.resolve_band``), the band still in cache.
    Where the band's fragments are all of one draw blending with the over
    operator, that is a loop over the pixels per slot plane that the
    compiler runs on vectors of them (:func:`_over32`, the same integers).
    ``bands`` is the order the bands are taken in (:func:`_dealt`).
    """
    for turn in nb.prange(bands.shape[0]):
        band = bands[turn]
        if room[band] == 0:
            continue
        row_lo = band * band_rows
        row_hi = min(height, row_lo + band_rows) - 1
        npx = (row_hi - row_lo + 1) * width  # the band's pixels, q = (y - row_lo) * width + x
        count = np.zeros(npx, np.int32)  # fragments of each pixel so far
        s_depth = np.empty(slots * npx, np.uint32)  # slot j of pixel q at j * npx + q, farthest first
        s_rgba = np.empty(slots * npx, np.uint32)
        s_draw = np.empty(slots * npx, np.int32)
        n_spill = 0  # a pixel's fragments after its first slots, in stream order (allocated at the first)
        sp_q, sp_depth = np.empty(0, np.int32), np.empty(0, np.uint32)
        sp_rgba, sp_draw = np.empty(0, np.uint32), np.empty(0, np.int32)
        C = np.empty((VARYINGS + 1, 3), np.float32)  # the 1/w plane, then each varying's
        a = np.empty(3, np.float32)
        xs = np.empty(width, np.int32)  # one row of a triangle: its fragments' x,
        zs = np.empty(width, np.uint32)  # depth,
        W = np.empty(width, np.float32)  # w,
        V = np.empty((VARYINGS, width), np.float32)  # varyings (the colour's rows take the lit colour)
        rgba = np.empty(width, np.uint32)  # and packed colour
        one_draw = tri_draw[band_tris[band_start[band]]]  # the band's draw, or -1 when it has several
        deepest = 0  # the longest list in the slot planes
        for j in range(band_start[band], band_start[band + 1]):
            t = band_tris[j]
            e = _setup(X, Y, P, area2, t, tie_left_pos, tie_horiz_pos)
            d = tri_draw[t]
            if d != one_draw:
                one_draw = -1
            how = shade[d]
            lo = 3 if how == fused.SHADE_LAMBERT else 0  # the varyings the draw reads
            hi = 3 if how == fused.SHADE_UNLIT else VARYINGS
            rgb = 0 if how == fused.SHADE_UNLIT else 6  # the row of V where the colour is
            a8 = fused._unorm8(np.float32(params[d, 0])) << np.uint32(24)
            amb = (ambient[d, 0], ambient[d, 1], ambient[d, 2])
            ready = False  # the planes are set up at the triangle's first fragment in the band
            for y in range(max(y0[t], row_lo), min(y1[t], row_hi) + 1):
                r1, r2, xa, xb = _row(e, y, x0[t], x1[t])
                base = y * width
                cnt = 0
                for x in range(xa, xb + 1):
                    _, _, z = _sample(e, x, y, r1, r2)
                    if z < zbuf[base + x]:  # the rest cannot pass LESS against the opaque depth: never shaded
                        xs[cnt] = x
                        zs[cnt] = z
                        cnt += 1
                if cnt == 0:
                    continue
                if not ready:
                    ready = True
                    sv = tri_base[d] + source[t]
                    setup_varying_range(C, a, winpos, area2, weights, t, indices[sv, 0], indices[sv, 1],
                                        indices[sv, 2], varyings, lo, hi)
                if how == fused.SHADE_LAMBERT:
                    _span_lambert(C, xs, cnt, y, amb, (light[d, 0], light[d, 1], light[d, 2], light[d, 3],
                                                       light[d, 4], light[d, 5]), a8, rgba)
                else:
                    _interpolate_span(C, lo, hi, xs, cnt, y, W, V)
                    if how == fused.SHADE_LIT:  # world, normal, colour, then lit (float64, stored as float32)
                        model, first, last = np.int64(params[d, 3]), light_start[d], light_start[d + 1]
                        at = (eye[d, 0], eye[d, 1], eye[d, 2])
                        for i in range(cnt):
                            rr, gg, bb = light_one(model, V[0, i], V[1, i], V[2, i], V[3, i], V[4, i], V[5, i],
                                                   V[6, i], V[7, i], V[8, i], amb, lights, first, last, at,
                                                   params[d, 1], params[d, 2])
                            V[6, i], V[7, i], V[8, i] = np.float32(rr), np.float32(gg), np.float32(bb)
                    for i in range(cnt):
                        rgba[i] = fused._rgba8(V[rgb, i], V[rgb + 1, i], V[rgb + 2, i], a8)
                qb = (y - row_lo) * width
                for i in range(cnt):  # into the pixels' lists
                    q = qb + xs[i]
                    z = zs[i]
                    k = count[q]
                    count[q] = k + 1
                    if k >= slots:
                        if n_spill == sp_q.shape[0]:  # room[band] bounds the band's fragments
                            sp_q, sp_depth = np.empty(room[band], np.int32), np.empty(room[band], np.uint32)
                            sp_rgba, sp_draw = np.empty(room[band], np.uint32), np.empty(room[band], np.int32)
                        sp_q[n_spill], sp_depth[n_spill], sp_rgba[n_spill], sp_draw[n_spill] = q, z, rgba[i], d
                        n_spill += 1
                        continue
                    ### BEGIN SOLUTION (task 7)
                    while k > 0 and s_depth[(k - 1) * npx + q] < z:  # nearer ones move up a slot
                        s_depth[k * npx + q] = s_depth[(k - 1) * npx + q]
                        s_rgba[k * npx + q] = s_rgba[(k - 1) * npx + q]
                        s_draw[k * npx + q] = s_draw[(k - 1) * npx + q]
                        k -= 1
                    s_depth[k * npx + q], s_rgba[k * npx + q], s_draw[k * npx + q] = z, rgba[i], d
                    deepest = max(deepest, count[q])
                    ### END SOLUTION
        ### BEGIN SOLUTION (task 7)
        # the spilled fragments grouped by pixel (counting sort, stream order kept) and room to merge a list
        sp_start = np.zeros(npx + 1 if n_spill > 0 else 1, np.int64)
        sp_order = np.empty(n_spill, np.int64)
        t_depth, t_rgba = np.empty(slots + n_spill, np.uint32), np.empty(slots + n_spill, np.uint32)
        t_draw = np.empty(slots + n_spill, np.int32)
        if n_spill > 0:
            for f in range(n_spill):
                sp_start[sp_q[f] + 1] += 1
            for q in range(npx):
                sp_start[q + 1] += sp_start[q]
            fill = sp_start[:-1].copy()
            for f in range(n_spill):
                sp_order[fill[sp_q[f]]] = f
                fill[sp_q[f]] += 1
        pb = row_lo * width
        over = _over_kind(codes, one_draw) if one_draw >= 0 else 0
        if over != 0:  # one over operator: slot plane by slot plane, on vectors of pixels
            ka = np.uint32(255 if over == 1 else 0)
            jmax, top = min(deepest, slots), np.int32(slots)
            for j in range(jmax):
                jj = np.int32(j)
                for q in range(npx):
                    dst = color32[pb + q]
                    c = count[q]
                    color32[pb + q] = _over32(s_rgba[j * npx + q], dst, ka) if (jj < c) & (c <= top) else dst
            if n_spill == 0:
                continue
        last = -1  # the draw whose state is in state, k0..k3
        state = _NO_STATE
        k0 = k1 = k2 = k3 = np.int64(0)
        for q in range(npx):  # each pixel's list over its colour, the pixel in registers meanwhile
            c = count[q]
            if c == 0 or (over != 0 and c <= slots):
                continue
            p = pb + q
            d0, d1, d2, d3 = _load(color, p)
            if c <= slots:
                for j in range(c):
                    v, dr = s_rgba[j * npx + q], s_draw[j * npx + q]
                    d0, d1, d2, d3, last, state, k0, k1, k2, k3 = _blend_packed(
                        v, dr, d0, d1, d2, d3, last, state, k0, k1, k2, k3, codes, constant)
            else:
                for j in range(slots):
                    t_depth[j], t_rgba[j], t_draw[j] = s_depth[j * npx + q], s_rgba[j * npx + q], s_draw[j * npx + q]
                m = slots
                for s in range(sp_start[q], sp_start[q + 1]):
                    f = sp_order[s]
                    z = sp_depth[f]
                    k = m
                    while k > 0 and t_depth[k - 1] < z:
                        t_depth[k], t_rgba[k], t_draw[k] = t_depth[k - 1], t_rgba[k - 1], t_draw[k - 1]
                        k -= 1
                    t_depth[k], t_rgba[k], t_draw[k] = z, sp_rgba[f], sp_draw[f]
                    m += 1
                for j in range(m):
                    d0, d1, d2, d3, last, state, k0, k1, k2, k3 = _blend_packed(
                        t_rgba[j], t_draw[j], d0, d1, d2, d3, last, state, k0, k1, k2, k3, codes, constant)
            _store(color, p, d0, d1, d2, d3)
        ### END SOLUTION


def lists_written() -> bool:
    """True: the fused kernel's lists (their sorting and blending) are written. In the course's transparency
    handout they are the student's task, a TODO here, which sends the frame to the array path, where the
    student's ``merge.resolve_band`` runs (and its ``NotImplementedError`` shows until it is written)."""
    ### BEGIN SOLUTION (task 7)
    return True
    ### END SOLUTION


ABUFFER = Method(
    "abuffer", "Per-pixel lists of the transparent fragments, each sorted back to front and blended over the "
               "opaque colour with its object's blend state.",
    order=opaque_first, software=draw_abuffer, gl=None, stand_in="linked_list",
    order_independent=True, exact=True, blend_states="any")
