"""Output merger: depth test, blending and the order-independent transparency resolves.

Every function here takes fragments that are already shaded (float RGBA, in
the order OpenGL would produce them) and writes the RGBA8 framebuffer and the
24-bit depth buffer. Work is split by bands of rows (``ordered``) or by pixels
(the per-pixel resolves); each thread owns its pixels, so the image does not
depend on the number of threads.

The blend arithmetic is OpenGL's on a unorm target (``blend`` module
docstring), carried out the way Mesa llvmpipe does for RGBA8, which the
tests found to match it exactly: the source colour and the blend colour are
converted to unorm8 first (clamp, round to nearest), factors are unorm8
values (``1 - x`` is ``255 - x``), each product is ``round(a * b / 255)``,
and the sum or difference saturates to [0, 255].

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
    """a * b / 255 rounded to nearest, exactly, for unorm8 a and b."""
    t = a * b + 128
    return (t + (t >> 8)) >> 8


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
    return np.uint8(min(max(v, 0.0), 1.0) * 255.0 + 0.5)


@nb.njit(cache=True, nogil=True, inline="always")
def _blend_channel(c, src, color, p, codes, constant, sa, da, ka):
    alpha = c == 3
    s = np.int64(_unorm8(np.float64(src[c])))
    d = np.int64(color[p, c])
    k = np.int64(_unorm8(np.float64(constant[c])))
    S = _factor(codes[2] if alpha else codes[0], s, sa, d, da, k, ka, alpha)
    D = _factor(codes[3] if alpha else codes[1], s, sa, d, da, k, ka, alpha)
    return np.uint8(_equation(codes[5] if alpha else codes[4], s, S, d, D))


@nb.njit(cache=True, nogil=True)
def blend_into(color, p, src, codes, constant):
    """Blend the float RGBA ``src`` (4,) into ``color[p]`` (uint8 RGBA) with one draw's state, in place."""
    sa = np.int64(_unorm8(np.float64(src[3])))
    da = np.int64(color[p, 3])
    ka = np.int64(_unorm8(np.float64(constant[3])))
    r = _blend_channel(0, src, color, p, codes, constant, sa, da, ka)
    g = _blend_channel(1, src, color, p, codes, constant, sa, da, ka)
    b = _blend_channel(2, src, color, p, codes, constant, sa, da, ka)
    a = _blend_channel(3, src, color, p, codes, constant, sa, da, ka)
    color[p, 0] = r
    color[p, 1] = g
    color[p, 2] = b
    color[p, 3] = a


@nb.njit(parallel=True, cache=True, nogil=True)
def merge_ordered(band_start, pixel, depth, draw, rgba, codes, constant, flags, depth_test, color, zbuf):
    """OpenGL's per-fragment operations in submission order: depth test (LESS), blend or replace, depth write."""
    ### BEGIN SOLUTION
    for band in nb.prange(band_start.shape[0] - 1):
        for f in range(band_start[band], band_start[band + 1]):
            p = pixel[f]
            if depth_test and not depth[f] < zbuf[p]:
                continue
            d = draw[f]
            if flags[d] & BLEND:
                blend_into(color, p, rgba[f], codes[d], constant[d])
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
    """The A-buffer resolve: each pixel's list, already sorted back to front, blended over the opaque colour.

    Fragments at or behind the opaque depth are dropped.
    """
    ### BEGIN SOLUTION
    for p in nb.prange(start.shape[0] - 1):
        for j in range(start[p], start[p + 1]):
            f = order[j]
            if depth[f] < zbuf[p]:
                d = draw[f]
                blend_into(color, p, rgba[f], codes[d], constant[d])
    ### END SOLUTION


# Final composites as OpenGL's blend stage does them on RGBA8: (src factor, dst factor) for colour and alpha.
_UNDER_FINAL = np.array([1, 7, 1, 7, 0, 0], np.int64)      # one, one_minus_src_alpha: premultiplied over
_WEIGHTED_FINAL = np.array([7, 6, 0, 1, 0, 0], np.int64)   # colour: avg * (1 - reveal) + dst * reveal; keep alpha
_NO_CONSTANT = np.zeros(4, np.float32)


@nb.njit(parallel=True, cache=True, nogil=True)
def peel_layer(band_start, pixel, depth, opaque_depth, prev, chosen):
    """One depth-peeling pass: per pixel, the nearest fragment behind ``prev`` and in front of the opaque depth.

    Equal depths keep the first fragment (the depth test is LESS). Writes
    ``chosen`` (fragment or -1) and returns how many pixels peeled one.
    """
    chosen[:] = -1
    n_bands = band_start.shape[0] - 1
    counts = np.zeros(n_bands, np.int64)
    for band in nb.prange(n_bands):
        n = 0
        for f in range(band_start[band], band_start[band + 1]):
            p = pixel[f]
            d = np.int64(depth[f])
            if d > prev[p] and d < opaque_depth[p]:
                c = chosen[p]
                if c < 0:
                    n += 1
                    chosen[p] = f
                elif d < depth[c]:
                    chosen[p] = f
        counts[band] = n
    return counts.sum()


@nb.njit(parallel=True, cache=True, nogil=True)
def composite_under(chosen, rgba, acc, prev, depth):
    """Add a peeled layer behind what is accumulated (front to back): ``acc += (1 - acc.a) * (a c, a)``."""
    for p in nb.prange(chosen.shape[0]):
        f = chosen[p]
        if f < 0:
            continue
        a = min(max(np.float64(rgba[f, 3]), 0.0), 1.0)
        t = (1.0 - acc[p, 3]) * a
        for c in range(3):
            acc[p, c] += t * min(max(np.float64(rgba[f, c]), 0.0), 1.0)
        acc[p, 3] += t
        prev[p] = depth[f]


@nb.njit(parallel=True, cache=True, nogil=True)
def finish_under(acc, color):
    """Blend the accumulated layers (premultiplied) over the opaque colour: one, one_minus_src_alpha."""
    for p in nb.prange(acc.shape[0]):
        if acc[p, 3] > 0.0:
            blend_into(color, p, acc[p].astype(np.float32), _UNDER_FINAL, _NO_CONSTANT)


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
            blend_into(color, p, s, _WEIGHTED_FINAL, _NO_CONSTANT)
