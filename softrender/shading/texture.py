"""Textures: sampling exactly as OpenGL defines it.

The images and their mip chains are ``softrender.scene.images``' (read,
converted, and built in numpy once, for both paths); their names are
re-exported here, where the shaders and glref meet them.

Sampling (OpenGL 4.6 core, 8.14)
--------------------------------
For texture coordinates ``(s, t)`` on a level of ``w x h`` texels, ``u = s w``,
``v = t h``:

``nearest``
    texel ``(wrap(floor(u)), wrap(floor(v)))``.
``linear``
    ``i0 = floor(u - 1/2)``, ``a = frac(u - 1/2)``, ``i1 = i0 + 1`` (texel
    centres at +1/2), likewise ``j0``, ``b``, ``j1``; wrap each index, then
    ``(1-a)(1-b) T00 + a(1-b) T10 + (1-a) b T01 + a b T11``.
``linear_mipmap_linear``
    level of detail ``lambda`` (below); ``lambda <= 0`` magnifies: ``linear``
    on level 0. Otherwise ``d = floor(lambda)``: ``linear`` on levels ``d``
    and ``d + 1`` blended by ``frac(lambda)``, or only the last level
    once ``d`` reaches it.

Wrap modes, on integer texel indices ``i`` of a level of size ``n``:
``repeat`` ``i mod n``; ``clamp_to_edge`` ``clamp(i, 0, n - 1)``;
``mirrored_repeat`` ``m = i mod 2n``, ``m`` if ``m < n`` else ``2n - 1 - m``.

Level of detail, as Mesa's llvmpipe computes it (gallivm ``lp_bld_sample.c``,
``lp_build_rho`` and ``lp_build_lod_selector`` with the default
``GALLIVM_PERF``: no ``rho_approx``, no ``brilinear``, one lod per 2 x 2
quad): from the coordinates at the quad's pixels ``(x0, y0)``, ``(x0 + 1,
y0)``, ``(x0, y0 + 1)``::

    ds/dx = (s(x0+1, y0) - s(x0, y0)) w0     dt/dx = (t(x0+1, y0) - t(x0, y0)) h0
    ds/dy = (s(x0, y0+1) - s(x0, y0)) w0     dt/dy = (t(x0, y0+1) - t(x0, y0)) h0
    rho^2  = max(ds/dx^2 + dt/dx^2, ds/dy^2 + dt/dy^2)
    lambda = fast_log2(rho^2) / 2

where ``fast_log2(m 2^e) = e - 1 + m`` for ``m`` in [1, 2) is gallivm's
piecewise-linear ``lp_build_fast_log2`` (exact at powers of two, at most
0.086 below ``log2``). ``w0, h0`` is the size of level 0.

Sampling is a compiled (numba) loop over all fragments; :func:`reference_sample`
is its slow, obvious per-fragment twin for the tests.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numba as nb
import numpy as np

from softrender.scene.images import (  # noqa: F401 - re-exported
    MAX_TEXTURE_SIZE,
    Texture,
    downsample,
    load_texture,
    mip_chain,
    mip_sizes,
    texture_from_image,
)
from softrender.scene.model import TEXTURE_FILTERS, TEXTURE_WRAPS

NEAREST, LINEAR, LINEAR_MIPMAP_LINEAR = 0, 1, 2
REPEAT, MIRRORED_REPEAT, CLAMP_TO_EDGE = 0, 1, 2
FILTER_CODES = {"nearest": NEAREST, "linear": LINEAR, "linear_mipmap_linear": LINEAR_MIPMAP_LINEAR}
WRAP_CODES = {"repeat": REPEAT, "mirrored_repeat": MIRRORED_REPEAT, "clamp_to_edge": CLAMP_TO_EDGE}
assert tuple(FILTER_CODES) == TEXTURE_FILTERS and tuple(WRAP_CODES) == TEXTURE_WRAPS


# ---------------------------------------------------------------------------
# Samplers


@dataclass(frozen=True)
class Sampler:
    """How a texture is sampled: a filter of ``TEXTURE_FILTERS`` and a wrap mode of ``TEXTURE_WRAPS``."""

    filter: str = "linear_mipmap_linear"
    wrap: str = "repeat"

    @property
    def mipmapped(self) -> bool:
        return self.filter == "linear_mipmap_linear"


@dataclass(frozen=True, eq=False)
class BoundTexture:
    """A texture with the sampler one object uses it with."""

    texture: Texture
    sampler: Sampler = field(default_factory=Sampler)


# ---------------------------------------------------------------------------
# Sampling: the compiled loop


@nb.njit(cache=True, nogil=True)
def _wrap(i, n, mode):
    if mode == REPEAT:
        return i % n  # numba follows Python: the result has the sign of n
    if mode == CLAMP_TO_EDGE:
        return min(max(i, 0), n - 1)
    m = i % (2 * n)
    return m if m < n else 2 * n - 1 - m


@nb.njit(cache=True, nogil=True)
def _nearest(data, off, w, h, s, t, wrap_s, wrap_t, out, p, weight):
    i = _wrap(int(math.floor(s * w)), w, wrap_s)
    j = _wrap(int(math.floor(t * h)), h, wrap_t)
    k = off + j * w + i
    for c in range(4):
        out[p, c] += weight * data[k, c]


@nb.njit(cache=True, nogil=True)
def _bilinear(data, off, w, h, s, t, wrap_s, wrap_t, out, p, weight):
    ### BEGIN SOLUTION
    u = s * w - 0.5
    v = t * h - 0.5
    fu = math.floor(u)
    fv = math.floor(v)
    a = u - fu
    b = v - fv
    i0 = _wrap(int(fu), w, wrap_s)
    i1 = _wrap(int(fu) + 1, w, wrap_s)
    j0 = _wrap(int(fv), h, wrap_t)
    j1 = _wrap(int(fv) + 1, h, wrap_t)
    w00 = (1.0 - a) * (1.0 - b) * weight
    w10 = a * (1.0 - b) * weight
    w01 = (1.0 - a) * b * weight
    w11 = a * b * weight
    r0 = off + j0 * w
    r1 = off + j1 * w
    for c in range(4):
        out[p, c] += (w00 * data[r0 + i0, c] + w10 * data[r0 + i1, c]
                      + w01 * data[r1 + i0, c] + w11 * data[r1 + i1, c])
    ### END SOLUTION


@nb.njit(parallel=True, cache=True, nogil=True)
def sample_points(data, offsets, widths, heights, uv, lod, filt, wrap_s, wrap_t):
    """Sample P points: RGBA (P, 4) float32 in [0, 1].

    Parameters
    ----------
    data, offsets, widths, heights : :attr:`Texture.packed`
    uv : (P, 2) float32, texture coordinates (s, t)
    lod : (P,) float64, level of detail (read only by ``LINEAR_MIPMAP_LINEAR``)
    filt : ``NEAREST``, ``LINEAR`` or ``LINEAR_MIPMAP_LINEAR``
    wrap_s, wrap_t : ``REPEAT``, ``MIRRORED_REPEAT`` or ``CLAMP_TO_EDGE``
    """
    P = uv.shape[0]
    acc = np.zeros((P, 4), np.float64)
    last = widths.shape[0] - 1
    for p in nb.prange(P):
        s = np.float64(uv[p, 0])
        t = np.float64(uv[p, 1])
        if filt == NEAREST:
            _nearest(data, offsets[0], widths[0], heights[0], s, t, wrap_s, wrap_t, acc, p, 1.0)
        elif filt == LINEAR or not (lod[p] > 0.0):
            # linear, or the magnification side of linear_mipmap_linear (also a NaN lod)
            _bilinear(data, offsets[0], widths[0], heights[0], s, t, wrap_s, wrap_t, acc, p, 1.0)
        else:
            lam = lod[p]
            d = math.floor(lam)
            if d >= last:
                _bilinear(data, offsets[last], widths[last], heights[last], s, t, wrap_s, wrap_t, acc, p, 1.0)
            else:
                di = int(d)
                f = lam - d
                _bilinear(data, offsets[di], widths[di], heights[di], s, t, wrap_s, wrap_t, acc, p, 1.0 - f)
                if f > 0.0:
                    _bilinear(data, offsets[di + 1], widths[di + 1], heights[di + 1], s, t, wrap_s, wrap_t,
                              acc, p, f)
    out = np.empty((P, 4), np.float32)
    for p in nb.prange(P):
        for c in range(4):
            out[p, c] = acc[p, c] / 255.0
    return out


@nb.njit(cache=True, nogil=True, inline="always")
def fast_log2(x):
    """gallivm's ``lp_build_fast_log2``: ``e - 1 + m`` for ``x = m 2^e``, ``m`` in [1, 2); exact at powers of two."""
    if not (x > 0.0):
        return -128.0  # what the exponent trick gives for 0 (and denormals): far on the magnification side
    m, e = math.frexp(x)  # x = m 2^e, m in [0.5, 1)
    return (e - 2) + 2.0 * m


@nb.njit(parallel=True, cache=True, nogil=True)
def quad_lod(uv0, uv1, uv2, width, height):
    """Level of detail (P,) float64 from each fragment's quad coordinates (see the module docstring).

    ``uv0``, ``uv1``, ``uv2`` : (P, 2) float32, the coordinates at ``(x0, y0)``, ``(x0 + 1, y0)``, ``(x0, y0 + 1)``.
    """
    ### BEGIN SOLUTION
    P = uv0.shape[0]
    out = np.empty(P, np.float64)
    for p in nb.prange(P):
        # differences and squares in float32, as the GL side computes them
        dsdx = np.float32(uv1[p, 0] - uv0[p, 0]) * np.float32(width)
        dtdx = np.float32(uv1[p, 1] - uv0[p, 1]) * np.float32(height)
        dsdy = np.float32(uv2[p, 0] - uv0[p, 0]) * np.float32(width)
        dtdy = np.float32(uv2[p, 1] - uv0[p, 1]) * np.float32(height)
        rx = dsdx * dsdx + dtdx * dtdx
        ry = dsdy * dsdy + dtdy * dtdy
        rho2 = max(rx, ry)
        if not math.isfinite(rho2):
            rho2 = np.float32(0.0)
        out[p] = 0.5 * fast_log2(np.float64(rho2))
    return out
    ### END SOLUTION


def sample(bound: BoundTexture, uv: np.ndarray, quad=None) -> np.ndarray:
    """Sample ``bound`` at fragments ``uv`` ((P, 2) float32): RGBA (P, 4) float32.

    ``quad`` is the fragments' coordinates at the three reference pixels of
    their 2 x 2 quads (see :func:`quad_lod`), needed by ``linear_mipmap_linear``.
    """
    tex, smp = bound.texture, bound.sampler
    uv = np.ascontiguousarray(uv, np.float32)
    filt = FILTER_CODES[smp.filter]
    if filt == LINEAR_MIPMAP_LINEAR:
        if quad is None:
            raise ValueError("linear_mipmap_linear needs the quad coordinates for the level of detail")
        lod = quad_lod(*(np.ascontiguousarray(q, np.float32) for q in quad), tex.width, tex.height)
    else:
        lod = np.zeros(len(uv))
    wrap = WRAP_CODES[smp.wrap]
    data, offsets, widths, heights = tex.packed
    return sample_points(data, offsets, widths, heights, uv, lod, filt, wrap, wrap)


# ---------------------------------------------------------------------------
# The slow, obvious reference


def _wrap_ref(i: int, n: int, mode: str) -> int:
    if mode == "repeat":
        return i % n
    if mode == "clamp_to_edge":
        return min(max(i, 0), n - 1)
    m = i % (2 * n)
    return m if m < n else 2 * n - 1 - m


def _level_ref(level: np.ndarray, s: float, t: float, filt: str, wrap: str) -> np.ndarray:
    h, w = level.shape[:2]
    if filt == "nearest":
        return level[_wrap_ref(math.floor(t * h), h, wrap), _wrap_ref(math.floor(s * w), w, wrap)] / 255.0
    u, v = s * w - 0.5, t * h - 0.5
    i0, j0 = math.floor(u), math.floor(v)
    a, b = u - i0, v - j0
    texel = lambda i, j: level[_wrap_ref(j, h, wrap), _wrap_ref(i, w, wrap)].astype(np.float64)
    return ((1 - a) * (1 - b) * texel(i0, j0) + a * (1 - b) * texel(i0 + 1, j0)
            + (1 - a) * b * texel(i0, j0 + 1) + a * b * texel(i0 + 1, j0 + 1)) / 255.0


def reference_sample(bound: BoundTexture, s: float, t: float, lod: float = 0.0) -> np.ndarray:
    """One sample, per the OpenGL specification, in plain Python: RGBA (4,) float64."""
    levels, smp = bound.texture.levels, bound.sampler
    if smp.filter != "linear_mipmap_linear" or not lod > 0.0:
        return _level_ref(levels[0], s, t, "nearest" if smp.filter == "nearest" else "linear", smp.wrap)
    d = math.floor(lod)
    q = len(levels) - 1
    if d >= q:
        return _level_ref(levels[q], s, t, "linear", smp.wrap)
    f = lod - d
    return ((1 - f) * _level_ref(levels[d], s, t, "linear", smp.wrap)
            + f * _level_ref(levels[d + 1], s, t, "linear", smp.wrap))


def reference_lod(uv0, uv1, uv2, width: int, height: int) -> float:
    """:func:`quad_lod` for one fragment, in float64 with the exact ``log2`` (differs by fast_log2's error)."""
    dsdx, dtdx = (uv1[0] - uv0[0]) * width, (uv1[1] - uv0[1]) * height
    dsdy, dtdy = (uv2[0] - uv0[0]) * width, (uv2[1] - uv0[1]) * height
    rho2 = max(dsdx * dsdx + dtdx * dtdx, dsdy * dsdy + dtdy * dtdy)
    return 0.5 * math.log2(rho2) if rho2 > 0 else -math.inf
