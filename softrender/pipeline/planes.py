"""Plane equations of a triangle's attributes, set up and evaluated in float32 the way Mesa llvmpipe does.

OpenGL leaves the precision of interpolation to the implementation; to give
the very depth values OpenGL on llvmpipe (Mesa 22.3) stores, this module
repeats its arithmetic operation for operation, in float32:

1. **Window position** (``draw_llvm.c``, ``generate_viewport``): the vertex
   shader's clip position ``(x, y, z, w)``, ``oow = 1 / w``, and per axis
   ``fma(c * oow, scale, translate)`` (``lp_build_fmuladd``, one fused
   multiply-add on a CPU that has it) with ``scale = translate = W / 2``,
   ``H / 2`` and ``1 / 2`` for depth. The positions are *not* the snapped ones
   the rasterizer's coverage uses.
2. **Setup** (``lp_state_setup.c``, ``init_args`` and ``calc_coef4``), with the
   triangle's vertices in llvmpipe's order (:func:`setup_order`)::

       dx01 = x0 - x1, dy01 = y0 - y1, dx20 = x2 - x0, dy20 = y2 - y0
       ooa  = 1 / (dx01 * dy20 - dy01 * dx20)
       da01 = a0 - a1, da20 = a2 - a0
       dadx = da01 * (dy20 * ooa) - da20 * (dy01 * ooa)
       dady = da20 * (dx01 * ooa) - da01 * (dx20 * ooa)
       a_0  = a0 - (dadx * (x0 - 1/2) + dady * (y0 - 1/2))

   each operation rounded to float32, none fused: ``a_0`` is the value at the
   centre of pixel (0, 0).
3. **Evaluation** at pixel ``(x, y)`` (``lp_bld_interp.c``,
   ``interp_attrib_linear``): ``fma(dady, y, fma(dadx, x, a_0))`` with the
   integer pixel coordinates.
4. **Depth to 24 bits** (``lp_bld_conv.c``,
   ``lp_build_clamped_float_to_unsigned_norm`` for ``dst_width == 24``): clamp
   to [0, 1], multiply by ``2^24 - 1`` in float32 and round to nearest, ties to
   even (``lp_build_iround``).

Each step was checked against OpenGL itself: the window-space depth a
fragment shader sees (``gl_FragCoord.z``, read from a float colour target)
and the depth buffer (``tests/glref/test_depth.py``).

``fma32`` is the exactly rounded fused multiply-add in numpy (the reference)
and :func:`fma32_jit` the same in compiled code (LLVM's ``llvm.fma.f32``).
"""

from __future__ import annotations

import numba as nb
import numpy as np
from llvmlite import ir
from numba.core import types
from numba.extending import intrinsic

F32 = np.float32
DEPTH_SCALE = F32((1 << 24) - 1)


def fma32(a, b, c) -> np.ndarray:
    """``a * b + c`` for float32 arrays with one rounding, as a fused multiply-add gives it.

    The product of two float32 numbers is exact in float64 and the sum is
    rounded once to float64; rounding that to float32 can differ from one
    rounding of the exact value only when the float64 sum lies exactly half
    way between two float32 numbers and was itself inexact (double rounding),
    which the exact error of the sum (Knuth's two-sum) decides.
    """
    a, b, c = (np.asarray(v, F32).astype(np.float64) for v in (a, b, c))
    p = a * b
    s = p + c
    bb = s - p
    err = (p - (s - bb)) + (c - bb)  # exact: s + err == p + c
    r = s.astype(F32)
    r64 = r.astype(np.float64)
    other = np.where(s > r64, np.nextafter(r, F32(np.inf)), np.nextafter(r, F32(-np.inf)))
    halfway = (s == (r64 + other.astype(np.float64)) / 2) & (err != 0) & (s != r64)
    # at a tie the float64 sum sits on the midpoint: the exact value is on err's side of it
    toward_other = halfway & ((err > 0) == (other.astype(np.float64) > r64))
    return np.where(toward_other, other, r).astype(F32)


@intrinsic
def fma32_jit(typingctx, a, b, c):
    """``a * b + c`` with one rounding, for float32 scalars in compiled code (``llvm.fma.f32``)."""
    sig = types.float32(types.float32, types.float32, types.float32)

    def codegen(context, builder, signature, args):
        f32 = ir.FloatType()
        fn = builder.module.declare_intrinsic("llvm.fma", [f32], ir.FunctionType(f32, [f32, f32, f32]))
        return builder.call(fn, args)

    return sig, codegen


def window_positions(clip: np.ndarray, width: int, height: int):
    """Window ``x, y, z`` and ``1 / w`` of clip positions ``(..., 4)``, float32, as llvmpipe's draw module maps them."""
    c = np.asarray(clip, F32)
    oow = F32(1.0) / c[..., 3]
    hw, hh, hz = F32(width / 2), F32(height / 2), F32(0.5)
    return (fma32(c[..., 0] * oow, hw, hw), fma32(c[..., 1] * oow, hh, hh), fma32(c[..., 2] * oow, hz, hz), oow)


def setup_order(area2: np.ndarray) -> np.ndarray:
    """(k, 3) the vertex order llvmpipe sets each triangle up in: 1, 0, 2 where ``area2 > 0``, else 0, 1, 2.

    llvmpipe sets every triangle up as one of its own orientation, swapping
    the first two vertices of the others (``lp_setup_tri.c``,
    ``triangle_both``, with the last vertex provoking); its orientation is the
    opposite of window space's y up, so it is the counter-clockwise triangles
    (``area2 > 0``) that it swaps (found against OpenGL: the other orders
    differ from its depth on some pixels).
    """
    return np.where((np.asarray(area2) > 0)[:, None], np.array([1, 0, 2]), np.array([0, 1, 2]))


def plane_coefficients(x: np.ndarray, y: np.ndarray, a: np.ndarray) -> np.ndarray:
    """``(a_0, dadx, dady)`` (k, 3) float32 of attribute ``a`` over triangles with window vertices ``x, y``.

    All (k, 3) float32, the vertices already in llvmpipe's order (:func:`setup_order`).
    """
    x, y, a = (np.asarray(v, F32) for v in (x, y, a))
    dx01, dy01 = x[:, 0] - x[:, 1], y[:, 0] - y[:, 1]
    dx20, dy20 = x[:, 2] - x[:, 0], y[:, 2] - y[:, 0]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        ooa = F32(1.0) / (dx01 * dy20 - dy01 * dx20)
        dy20_ooa, dy01_ooa, dx20_ooa, dx01_ooa = dy20 * ooa, dy01 * ooa, dx20 * ooa, dx01 * ooa
        da01, da20 = a[:, 0] - a[:, 1], a[:, 2] - a[:, 0]
        dadx = da01 * dy20_ooa - da20 * dy01_ooa
        dady = da20 * dx01_ooa - da01 * dx20_ooa
        a0 = a[:, 0] - (dadx * (x[:, 0] - F32(0.5)) + dady * (y[:, 0] - F32(0.5)))
    return np.stack([a0, dadx, dady], axis=1)


def depth_planes(clip: np.ndarray, area2: np.ndarray, width: int, height: int) -> np.ndarray:
    """The depth plane ``(z_0, dzdx, dzdy)`` (k, 3) float32 of triangles with clip-space vertices ``clip`` (k, 3, 4).

    Compiled (:func:`_depth_planes`); :func:`reference_depth_planes` is the same arithmetic in numpy (tested equal).
    """
    out = np.empty((len(clip), 3), F32)
    _depth_planes(np.ascontiguousarray(clip, F32), np.asarray(area2, np.int64), width, height, out)
    return out


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _depth_planes(clip, area2, width, height, out):
    hw, hh, hz = np.float32(width / 2), np.float32(height / 2), np.float32(0.5)
    half = np.float32(0.5)
    x = np.empty(3, np.float32)
    y = np.empty(3, np.float32)
    z = np.empty(3, np.float32)
    for t in range(clip.shape[0]):
        for i in range(3):
            j = i if area2[t] <= 0 else (1, 0, 2)[i]  # setup_order
            oow = np.float32(1.0) / clip[t, j, 3]
            x[i] = fma32_jit(clip[t, j, 0] * oow, hw, hw)
            y[i] = fma32_jit(clip[t, j, 1] * oow, hh, hh)
            z[i] = fma32_jit(clip[t, j, 2] * oow, hz, hz)
        dx01, dy01 = x[0] - x[1], y[0] - y[1]
        dx20, dy20 = x[2] - x[0], y[2] - y[0]
        ooa = np.float32(1.0) / (dx01 * dy20 - dy01 * dx20)
        dy20_ooa, dy01_ooa, dx20_ooa, dx01_ooa = dy20 * ooa, dy01 * ooa, dx20 * ooa, dx01 * ooa
        da01, da20 = z[0] - z[1], z[2] - z[0]
        dadx = da01 * dy20_ooa - da20 * dy01_ooa
        dady = da20 * dx01_ooa - da01 * dx20_ooa
        out[t, 0] = z[0] - (dadx * (x[0] - half) + dady * (y[0] - half))
        out[t, 1] = dadx
        out[t, 2] = dady


def reference_depth_planes(clip: np.ndarray, area2: np.ndarray, width: int, height: int) -> np.ndarray:
    """:func:`depth_planes` in numpy, operation for operation as the module docstring states."""
    if len(clip) == 0:
        return np.zeros((0, 3), F32)
    x, y, z, _ = window_positions(clip, width, height)
    order = setup_order(area2)
    pick = lambda v: np.take_along_axis(v, order, axis=1)
    return plane_coefficients(pick(x), pick(y), pick(z))


def evaluate(plane: np.ndarray, x, y) -> np.ndarray:
    """Planes (n, 3) at pixels ``(x, y)`` (n,) (integer coordinates: the centre is in the plane's ``a_0``), float32."""
    return fma32(plane[:, 2], np.asarray(y, F32), fma32(plane[:, 1], np.asarray(x, F32), plane[:, 0]))


def depth24(z) -> np.ndarray:
    """Window depth (float32) to the 24-bit unorm llvmpipe stores: clamp, times 2^24 - 1 in float32, round to even."""
    z = np.clip(np.asarray(z, F32), F32(0.0), F32(1.0))
    return np.rint(z * DEPTH_SCALE).astype(np.uint32)


@nb.njit(cache=True, nogil=True, inline="always")
def depth_of(z0, dzdx, dzdy, x, y):
    """:func:`depth24` of :func:`evaluate` for one plane (float32 coefficients) at pixel (x, y), compiled."""
    z = fma32_jit(dzdy, np.float32(y), fma32_jit(dzdx, np.float32(x), z0))
    z = min(max(z, np.float32(0.0)), np.float32(1.0))
    return np.uint32(np.rint(z * DEPTH_SCALE))
