"""Output merger: depth test, blending and the order-independent transparency resolves.

Every function here takes fragments that are already shaded (float RGBA, in
the order OpenGL would produce them) and writes the RGBA8 framebuffer and the
24-bit depth buffer. Work is split by bands of rows (``ordered``, the A-buffer)
or by pixels (the other per-pixel resolves); each thread owns its pixels, so
the image does not depend on the number of threads.

The blend arithmetic is OpenGL's on a unorm target (``blend`` module
docstring), carried out bit for bit the way Mesa llvmpipe does for RGBA8
(``lp_bld_blend_aos.c`` blends in 8-bit integers; checked against it on every
factor pair of every equation for 2^18 random operands each):

- the source colour and the blend colour are converted to unorm8 first, as
  ``lp_build_clamped_float_to_unsigned_norm`` does: clamp to [0, 1], multiply
  by 255 in float32, round to nearest, ties to even;
- the destination is the stored unorm8 value; factors are unorm8 values
  (``1 - x`` is ``255 - x``, ``lp_build_comp``);
- each product ``a * b / 255`` is ``lp_build_mul_norm``'s geometric series
  with rounding (Jim Blinn): ``t = a b``, ``(t + (t >> 8) + 128) >> 8``. That
  is *not* always ``round(a b / 255)``: it is one less for 24 of the 65,536
  products (152 * 229 gives 136, not 137), and a chain of ``dst_color`` factors through
  several layers carries such a difference into the next layer's factor;
- the sum or difference saturates to [0, 255] (``lp_build_add`` and
  ``lp_build_sub`` on unsigned normalized types clamp); min and max ignore
  the factors.

Per-draw state arrives as arrays indexed by the fragment's draw:

``codes`` : (D, 6) int64
    src, dst, src_alpha, dst_alpha factor codes and the two equation codes (``blend.BlendState.codes``).
``constant`` : (D, 4) float32, the blend colour.
``flags`` : (D,) int64, bit 0: blend, bit 1: write depth.
"""

from __future__ import annotations

import numba as nb
import numpy as np

BLEND, WRITE_DEPTH = 1, 2
_NO_STATE = (np.int64(0),) * 6  # before a band's first blended fragment loads its draw's state


@nb.njit(cache=True, nogil=True, inline="always")
def _factor(code, sc, sa, dc, da, kc, ka, alpha_channel):
    """One blend factor in unorm8 (sc, dc, kc: this channel of the source, destination and constant colours)."""
    if code == 0:
        return 0
    if code == 1:
        return 255
    if code == 2:
        return sc
    if code == 3:
        return 255 - sc
    if code == 4:
        return dc
    if code == 5:
        return 255 - dc
    if code == 6:
        return sa
    if code == 7:
        return 255 - sa
    if code == 8:
        return da
    if code == 9:
        return 255 - da
    if code == 10:
        return kc
    if code == 11:
        return 255 - kc
    if code == 12:
        return ka
    if code == 13:
        return 255 - ka
    # 14: src_alpha_saturate
    return 255 if alpha_channel else min(sa, 255 - da)


@nb.njit(cache=True, nogil=True, inline="always")
def _mul(a, b):
    """a * b / 255 for unorm8 a and b as llvmpipe computes it: ``(t + (t >> 8) + 128) >> 8`` with ``t = a b``
    (``lp_build_mul_norm``; exact at 0 and 255, otherwise within 1 of ``round(a b / 255)``)."""
    t = a * b
    return (t + (t >> 8) + 128) >> 8


@nb.njit(cache=True, nogil=True, inline="always")
def _equation(eq, s, S, d, D):
    if eq == 0:
        r = _mul(s, S) + _mul(d, D)
    elif eq == 1:
        r = _mul(s, S) - _mul(d, D)
    elif eq == 2:
        r = _mul(d, D) - _mul(s, S)
    elif eq == 3:
        r = min(s, d)
    else:
        r = max(s, d)
    return min(max(r, 0), 255)


@nb.njit(cache=True, nogil=True, inline="always")
def _unorm8(v):
    """Float to unorm8 as llvmpipe converts a colour: clamp, times 255 in float32, round to nearest even."""
    x = np.float32(min(max(np.float32(v), np.float32(0.0)), np.float32(1.0)))
    return np.uint8(np.rint(x * np.float32(255.0)))


@nb.njit(cache=True, nogil=True)
def _channel(src, dst, eq, s, sa, d, da, k, ka, alpha):
    """One channel of the blend stage: ``eq(s * F_src, d * F_dst)`` in unorm8, saturated."""
    return _equation(eq, s, _factor(src, s, sa, d, da, k, ka, alpha), d, _factor(dst, s, sa, d, da, k, ka, alpha))


@nb.njit(cache=True, nogil=True, inline="always")
def _blend_values(s0, s1, s2, s3, d0, d1, d2, d3, state, k0, k1, k2, k3):
    """The blend stage on unorm8 values: source ``s``, destination ``d``, blend colour ``k``; returns the result.

    ``state`` is one draw's six codes as a tuple (src, dst, src_alpha,
    dst_alpha, equation, equation_alpha): scalars, so a loop that keeps them
    across fragments of one draw does not reload them after every store. The
    over operator's colour (``src_alpha``, ``one_minus_src_alpha``, add) and
    its usual alpha factors (``one`` or ``src_alpha``, ``one_minus_src_alpha``,
    add) are written out as the same arithmetic the general path does: what
    llvmpipe's blend code, compiled per state, also comes to.
    """
    src, dst, src_a, dst_a, eq, eq_a = state
    if eq == 0 and src == 6 and dst == 7:
        t = 255 - s3
        r0 = min(_mul(s0, s3) + _mul(d0, t), 255)
        r1 = min(_mul(s1, s3) + _mul(d1, t), 255)
        r2 = min(_mul(s2, s3) + _mul(d2, t), 255)
    else:
        r0 = _channel(src, dst, eq, s0, s3, d0, d3, k0, k3, False)
        r1 = _channel(src, dst, eq, s1, s3, d1, d3, k1, k3, False)
        r2 = _channel(src, dst, eq, s2, s3, d2, d3, k2, k3, False)
    if eq_a == 0 and dst_a == 7 and (src_a == 1 or src_a == 6):
        r3 = min((s3 if src_a == 1 else _mul(s3, s3)) + _mul(d3, 255 - s3), 255)
    else:
        r3 = _channel(src_a, dst_a, eq_a, s3, s3, d3, d3, k3, k3, True)
    return r0, r1, r2, r3


@nb.njit(cache=True, nogil=True, inline="always")
def _load(color, p):
    return np.int64(color[p, 0]), np.int64(color[p, 1]), np.int64(color[p, 2]), np.int64(color[p, 3])


@nb.njit(cache=True, nogil=True, inline="always")
def _store(color, p, r0, r1, r2, r3):
    color[p, 0] = np.uint8(r0)
    color[p, 1] = np.uint8(r1)
    color[p, 2] = np.uint8(r2)
    color[p, 3] = np.uint8(r3)


@nb.njit(cache=True, nogil=True, inline="always")
def _blend_unorm(color, p, s0, s1, s2, s3, state, k0, k1, k2, k3):
    """Blend the unorm8 source ``s0..s3`` into ``color[p]`` in place (see :func:`_blend_values`)."""
    d0, d1, d2, d3 = _load(color, p)
    r0, r1, r2, r3 = _blend_values(s0, s1, s2, s3, d0, d1, d2, d3, state, k0, k1, k2, k3)
    _store(color, p, r0, r1, r2, r3)


@nb.njit(cache=True, nogil=True, inline="always")
def _state(codes, d):
    return codes[d, 0], codes[d, 1], codes[d, 2], codes[d, 3], codes[d, 4], codes[d, 5]


@nb.njit(cache=True, nogil=True, inline="always")
def _source(rgba, f):
    """Fragment ``f``'s float RGBA as unorm8 (int64)."""
    return (np.int64(_unorm8(np.float64(rgba[f, 0]))), np.int64(_unorm8(np.float64(rgba[f, 1]))),
            np.int64(_unorm8(np.float64(rgba[f, 2]))), np.int64(_unorm8(np.float64(rgba[f, 3]))))


@nb.njit(parallel=True, cache=True, nogil=True)
def unorm8_colors(rgba):
    """Float RGBA (P, 4) as the unorm8 sources the blend stage takes (P, 4) uint8: one parallel pass, so the
    sequential part of a resolve reads 4 bytes a fragment and converts nothing."""
    out = np.empty((rgba.shape[0], 4), np.uint8)
    for f in nb.prange(rgba.shape[0]):
        for c in range(4):
            out[f, c] = _unorm8(np.float64(rgba[f, c]))
    return out


@nb.njit(cache=True, nogil=True, inline="always")
def _constant(constant, d):
    """Draw ``d``'s blend colour as unorm8 (int64)."""
    return (np.int64(_unorm8(np.float64(constant[d, 0]))), np.int64(_unorm8(np.float64(constant[d, 1]))),
            np.int64(_unorm8(np.float64(constant[d, 2]))), np.int64(_unorm8(np.float64(constant[d, 3]))))


@nb.njit(cache=True, nogil=True)
def blend_into(color, p, src, codes, constant):
    """Blend the float RGBA ``src`` (4,) into ``color[p]`` (uint8 RGBA) with one draw's state, in place."""
    u = lambda v: np.int64(_unorm8(np.float64(v)))
    state = (codes[0], codes[1], codes[2], codes[3], codes[4], codes[5])
    _blend_unorm(color, p, u(src[0]), u(src[1]), u(src[2]), u(src[3]), state,
                 u(constant[0]), u(constant[1]), u(constant[2]), u(constant[3]))


@nb.njit(parallel=True, cache=True, nogil=True)
def merge_ordered(band_start, pixel, depth, draw, rgba, codes, constant, flags, depth_test, color, zbuf):
    """OpenGL's per-fragment operations in submission order: depth test (LESS), blend or replace, depth write."""
    ### BEGIN SOLUTION
    for band in nb.prange(band_start.shape[0] - 1):
        last = -1  # the draw whose state is in state, k0..k3
        state = _NO_STATE
        k0 = k1 = k2 = k3 = np.int64(0)
        for f in range(band_start[band], band_start[band + 1]):
            p = pixel[f]
            if depth_test and not depth[f] < zbuf[p]:
                continue
            d = draw[f]
            if flags[d] & BLEND:
                if d != last:
                    last, state = d, _state(codes, d)
                    k0, k1, k2, k3 = _constant(constant, d)
                s0, s1, s2, s3 = _source(rgba, f)
                _blend_unorm(color, p, s0, s1, s2, s3, state, k0, k1, k2, k3)
            else:
                for c in range(4):
                    color[p, c] = _unorm8(np.float64(rgba[f, c]))
            if flags[d] & WRITE_DEPTH:
                zbuf[p] = depth[f]
    ### END SOLUTION


@nb.njit(cache=True, nogil=True)
def _bucket(pixel, start):
    """Counting sort: fragment indices grouped by pixel, each pixel's in stream order."""
    fill = start[:-1].copy()
    order = np.empty(pixel.shape[0], np.int64)
    for f in range(pixel.shape[0]):
        p = pixel[f]
        order[fill[p]] = f
        fill[p] += 1
    return order


@nb.njit(parallel=True, cache=True, nogil=True)
def _sort_lists_back_to_front(start, order, depth):
    """Each pixel's list by depth, farthest first; equal depths keep stream order (insertion sort: lists are short)."""
    for p in nb.prange(start.shape[0] - 1):
        for j in range(start[p] + 1, start[p + 1]):
            f = order[j]
            k = j - 1
            while k >= start[p] and depth[order[k]] < depth[f]:
                order[k + 1] = order[k]
                k -= 1
            order[k + 1] = f


def pixel_lists(pixel: np.ndarray, n_pixels: int, depth: np.ndarray | None = None):
    """Group fragments by pixel (CSR): ``(start (n_pixels + 1,), order)``, each list in stream order, or with
    ``depth`` back to front (farthest first, equal depths in stream order)."""
    start = np.zeros(n_pixels + 1, np.int64)
    np.cumsum(np.bincount(pixel, minlength=n_pixels), out=start[1:])
    order = _bucket(pixel, start)
    if depth is not None:
        _sort_lists_back_to_front(start, order, depth)
    return start, order


@nb.njit(parallel=True, cache=True, nogil=True)
def resolve_back_to_front(start, order, depth, draw, rgba, codes, constant, zbuf, color):
    """The A-buffer resolve, plainly: each pixel's list (CSR from :func:`pixel_lists`, already sorted back to
    front) blended over the opaque colour; fragments at or behind the opaque depth are dropped.

    The reference :func:`resolve_abuffer` is tested against.
    """
    ### BEGIN SOLUTION
    for p in nb.prange(start.shape[0] - 1):
        for j in range(start[p], start[p + 1]):
            f = order[j]
            if depth[f] < zbuf[p]:
                d = draw[f]
                blend_into(color, p, rgba[f], codes[d], constant[d])
    ### END SOLUTION


@nb.njit(parallel=True, cache=True, nogil=True)
def resolve_abuffer(band_start, pixel, depth, tri, draw_of_tri, src, codes, constant, zbuf, color):
    """The A-buffer, built and resolved band by band: what ``pixel_lists`` + ``resolve_back_to_front`` do, fused.

    A band's fragments (``band_start[i]:band_start[i + 1]``) are all the
    fragments of its pixels, so each thread resolves its band's fragments
    (:func:`resolve_band`) while they are in its cache. ``src`` is the
    fragments' colour in unorm8 (:func:`unorm8_colors`); ``draw_of_tri`` maps
    their triangles to their draws' blend state.
    """
    for band in nb.prange(band_start.shape[0] - 1):
        resolve_band(band_start[band], band_start[band + 1], pixel, depth, tri, draw_of_tri, src, codes, constant,
                     zbuf, color)


@nb.njit(cache=True, nogil=True)
def resolve_band(lo, hi, pixel, depth, tri, draw_of_tri, src, codes, constant, zbuf, color):
    """Resolve fragments ``lo:hi``, every fragment of their pixels, in stream order, into ``color`` (P, 4).

    Groups them by pixel (counting sort over their pixel span), drops those
    at or behind the opaque depth ``zbuf`` (P,), sorts each list back to
    front (insertion sort, equal depths in stream order) and blends it over
    the opaque colour. The band step of :func:`resolve_abuffer`; the fused
    A-buffer (``transparency.abuffer``) keeps the same lists sorted as its
    fragments arrive and blends them with the same blend stage.
    """
    if hi == lo:
        return
    last = -1  # the draw whose state is in state, k0..k3
    state = _NO_STATE
    k0 = k1 = k2 = k3 = np.int64(0)
    p0, p1 = pixel[lo], pixel[lo]
    for f in range(lo, hi):
        p0 = min(p0, pixel[f])
        p1 = max(p1, pixel[f])
    n = p1 - p0 + 1
    start = np.zeros(n + 1, np.int64)
    for f in range(lo, hi):
        start[pixel[f] - p0 + 1] += 1
    for q in range(n):
        start[q + 1] += start[q]
    fill = start[:-1].copy()
    lists = np.empty(hi - lo, np.int64)
    for f in range(lo, hi):
        q = pixel[f] - p0
        lists[fill[q]] = f
        fill[q] += 1
    ### BEGIN SOLUTION
    for q in range(n):  # each pixel's list: drop what the opaque surface hides, sort back to front, blend
        a, b = start[q], start[q + 1]
        if a == b:
            continue
        p = p0 + q
        z = zbuf[p]
        m = a  # lists[a:m]: the kept fragments so far, farthest first
        for j in range(a, b):
            f = lists[j]
            if depth[f] < z:
                k = m - 1
                while k >= a and depth[lists[k]] < depth[f]:
                    lists[k + 1] = lists[k]
                    k -= 1
                lists[k + 1] = f
                m += 1
        d0, d1, d2, d3 = _load(color, p)  # the pixel stays in registers while its list is blended
        for j in range(a, m):
            f = lists[j]
            d = draw_of_tri[tri[f]]
            if d != last:
                last, state = d, _state(codes, d)
                k0, k1, k2, k3 = _constant(constant, d)
            s0, s1, s2, s3 = np.int64(src[f, 0]), np.int64(src[f, 1]), np.int64(src[f, 2]), np.int64(src[f, 3])
            d0, d1, d2, d3 = _blend_values(s0, s1, s2, s3, d0, d1, d2, d3, state, k0, k1, k2, k3)
        _store(color, p, d0, d1, d2, d3)
    ### END SOLUTION


# Final composite as OpenGL's blend stage does it on RGBA8: (src factor, dst factor) for colour and alpha.
_WEIGHTED_FINAL = np.array([7, 6, 0, 1, 0, 0], np.int64)   # colour: avg * (1 - reveal) + dst * reveal; keep alpha
_NO_CONSTANT = np.zeros(4, np.float32)


@nb.njit(parallel=True, cache=True, nogil=True)
def peel_back_layer(band_start, pixel, depth, bound, chosen):
    """One reverse depth-peeling pass: per pixel, the farthest fragment strictly in front of ``bound``.

    ``bound`` starts as the opaque depth and then holds the previous layer's
    depth, so successive passes peel the layers from the back to the front.
    Equal depths keep the first fragment in stream order (the pass's depth
    test is GREATER). Writes ``chosen`` (fragment or -1) and returns how many
    pixels peeled one.
    """
    chosen[:] = -1
    n_bands = band_start.shape[0] - 1
    counts = np.zeros(n_bands, np.int64)
    for band in nb.prange(n_bands):
        n = 0
        for f in range(band_start[band], band_start[band + 1]):
            p = pixel[f]
            d = depth[f]
            if d < bound[p]:
                c = chosen[p]
                if c < 0:
                    n += 1
                    chosen[p] = f
                elif d > depth[c]:
                    chosen[p] = f
        counts[band] = n
    return counts.sum()


@nb.njit(parallel=True, cache=True, nogil=True)
def blend_layer(chosen, src, tri, draw_of_tri, codes, constant, depth, bound, color):
    """Blend a peeled layer into the colour, each fragment with its own draw's blend state, and move
    ``bound`` to its depth: what the layer's draw would do in sorted order, in the same arithmetic."""
    for p in nb.prange(chosen.shape[0]):
        f = chosen[p]
        if f < 0:
            continue
        d = draw_of_tri[tri[f]]
        k0, k1, k2, k3 = _constant(constant, d)
        s0, s1, s2, s3 = np.int64(src[f, 0]), np.int64(src[f, 1]), np.int64(src[f, 2]), np.int64(src[f, 3])
        _blend_unorm(color, p, s0, s1, s2, s3, _state(codes, d), k0, k1, k2, k3)
        bound[p] = depth[f]


@nb.njit(cache=True, nogil=True, inline="always")
def weight(z_window, alpha, near, far):
    """McGuire and Bavoil's equation (7) weight, from the view-space distance of the fragment."""
    z_ndc = 2.0 * z_window - 1.0
    z = 2.0 * far * near / ((far + near) - z_ndc * (far - near))
    return alpha * min(max(10.0 / (1e-5 + (z / 5.0) ** 2 + (z / 200.0) ** 6), 1e-2), 3e3)


@nb.njit(parallel=True, cache=True, nogil=True)
def weighted_resolve(band_start, pixel, depth, rgba, near, far, color):
    """Weighted blended OIT: per pixel ``sum(w a c) / sum(w a)`` over the opaque colour by the revealage ``prod(1 - a)``."""
    n_pix = color.shape[0]
    accum = np.zeros((n_pix, 4))
    reveal = np.ones(n_pix)
    touched = np.zeros(n_pix, np.bool_)
    for band in nb.prange(band_start.shape[0] - 1):
        for f in range(band_start[band], band_start[band + 1]):
            p = pixel[f]
            a = min(max(np.float64(rgba[f, 3]), 0.0), 1.0)
            w = weight(depth[f] / 16777215.0, a, near, far)
            for c in range(3):
                accum[p, c] += min(max(np.float64(rgba[f, c]), 0.0), 1.0) * a * w
            accum[p, 3] += a * w
            reveal[p] *= 1.0 - a
            touched[p] = True
    for p in nb.prange(n_pix):
        if touched[p]:
            s = np.empty(4, np.float32)
            for c in range(3):
                s[c] = accum[p, c] / max(accum[p, 3], 1e-5)
            s[3] = reveal[p]
            blend_into(color, np.int64(p), s, _WEIGHTED_FINAL, _NO_CONSTANT)  # int64 as the other callers (one specialization)
