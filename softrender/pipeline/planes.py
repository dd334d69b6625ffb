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

**Lines** (``lp_setup_line.c``, ``try_setup_line`` and ``linear_coef``): a
line from ``(x1, y1)`` (its first end, as the polygon-mode stage emits it) to
``(x2, y2)`` is set up along its major axis only ("the preferred wide-lines
formula")::

    dx = x1 - x2, dy = y1 - y2, ooa = 1 / (dx * dx + dy * dy)
    x major (|dx| >= |dy|): fx = dx * (1 + (dy / dx) * (dy / dx)), fy = 0
    y major:                fx = 0, fy = dy * (1 + (dx / dy) * (dx / dy))
    da21 = a1 - a2, dadx = da21 * fx * ooa, dady = da21 * fy * ooa
    a_0  = a1 - (dadx * (x1 - 1/2) + dady * (y1 - 1/2))

(so ``dadx = da21 / dx`` up to rounding: the value changes along the major
axis only, the same across the line's width), in float32 and in C, so without
fused multiply-adds; a line's planes are evaluated at the pixel as a
triangle's (step 3), perspective-correct the same way (:func:`interpolate_lines`).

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


if nb.config.DISABLE_JIT:  # NUMBA_DISABLE_JIT=1 runs the kernels as Python, where an intrinsic cannot run
    def fma32_jit(a, b, c):  # noqa: F811  (the same value: the numpy reference, one rounding)
        """``a * b + c`` with one rounding, for float32 scalars (the numpy reference, ``fma32``)."""
        return F32(fma32(a, b, c))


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


def depth_planes(clip: np.ndarray, area2: np.ndarray, width: int, height: int,
                 fresh: np.ndarray | None = None) -> np.ndarray:
    """The depth plane ``(z_0, dzdx, dzdy)`` (k, 3) float32 of triangles with clip-space vertices ``clip`` (k, 3, 4)
    (``fresh``: see :func:`depth_setup`).

    Compiled (:func:`_depth_planes`); :func:`reference_depth_planes` is the same arithmetic in numpy (tested equal).
    """
    return depth_setup(clip, area2, width, height, fresh)[0]


def depth_setup(clip: np.ndarray, area2: np.ndarray, width: int, height: int, fresh: np.ndarray | None = None):
    """``(zplane, winpos)``: :func:`depth_planes` and the window ``x, y, 1 / w, z`` (k, 3, 4) float32 of each
    triangle's vertices in llvmpipe's setup order, from which :func:`interpolate` sets the varyings up (and
    :func:`interpolate_lines` and the line driver, ``algorithms.lines``, the lines').

    ``fresh`` (k, 3) bool: the vertices made by clipping. llvmpipe's clipper
    maps those itself (``draw_pipe_clip.c``, ``interp``), in C without a fused
    multiply-add: ``(c * (1 / w)) * scale + translate``, two roundings where
    the vertex shader's viewport has one (:func:`window_positions`).
    """
    out, winpos = np.empty((len(clip), 3), F32), np.empty((len(clip), 3, 4), F32)
    fresh = np.zeros((len(clip), 3), np.bool_) if fresh is None else np.ascontiguousarray(fresh, np.bool_)
    _depth_planes(np.ascontiguousarray(clip, F32), np.asarray(area2, np.int64), width, height, fresh, out, winpos)
    return out, winpos


@nb.njit(cache=True, nogil=True, inline="always")
def setup_vertex(area2, t, i):
    """The triangle vertex that is vertex ``i`` of llvmpipe's setup (:func:`setup_order`)."""
    return i if area2[t] <= 0 else (1, 0, 2)[i]


@nb.njit(cache=True, nogil=True, inline="always")
def triangle_setup(winpos, t):
    """``init_args`` of triangle ``t`` (``winpos`` (k, 3, 4) float32, setup order): the pixel-centre origin of
    vertex 0 and the edge vectors over the doubled area, what :func:`coefficients` takes."""
    x0, y0 = winpos[t, 0, 0], winpos[t, 0, 1]
    dx01, dy01 = x0 - winpos[t, 1, 0], y0 - winpos[t, 1, 1]
    dx20, dy20 = winpos[t, 2, 0] - x0, winpos[t, 2, 1] - y0
    ooa = np.float32(1.0) / (dx01 * dy20 - dy01 * dx20)
    return x0 - np.float32(0.5), y0 - np.float32(0.5), dy20 * ooa, dy01 * ooa, dx20 * ooa, dx01 * ooa


@nb.njit(cache=True, nogil=True, inline="always")
def coefficients(g, a0, a1, a2):
    """``calc_coef4``: ``(a_0, dadx, dady)`` of the values ``a0, a1, a2`` at the setup's vertices (float32)."""
    x0c, y0c, dy20_ooa, dy01_ooa, dx20_ooa, dx01_ooa = g
    da01, da20 = a0 - a1, a2 - a0
    dadx = da01 * dy20_ooa - da20 * dy01_ooa
    dady = da20 * dx01_ooa - da01 * dx20_ooa
    return a0 - (dadx * x0c + dady * y0c), dadx, dady


@nb.njit(cache=True, nogil=True, inline="always")
def value_at(a_0, dadx, dady, x, y):
    """A plane at pixel (x, y): ``fma(dady, y, fma(dadx, x, a_0))`` (``interp_attrib_linear``)."""
    return fma32_jit(dady, np.float32(y), fma32_jit(dadx, np.float32(x), a_0))


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _depth_planes(clip, area2, width, height, fresh, out, winpos):
    hw, hh, hz = np.float32(width / 2), np.float32(height / 2), np.float32(0.5)
    z = np.empty(3, np.float32)
    for t in range(clip.shape[0]):
        for i in range(3):
            j = setup_vertex(area2, t, i)
            oow = np.float32(1.0) / clip[t, j, 3]
            if fresh[t, j]:  # made by clipping: mapped by the clipper, two roundings
                winpos[t, i, 0] = clip[t, j, 0] * oow * hw + hw
                winpos[t, i, 1] = clip[t, j, 1] * oow * hh + hh
                z[i] = clip[t, j, 2] * oow * hz + hz
            else:  # the vertex shader's viewport: one fused multiply-add
                winpos[t, i, 0] = fma32_jit(clip[t, j, 0] * oow, hw, hw)
                winpos[t, i, 1] = fma32_jit(clip[t, j, 1] * oow, hh, hh)
                z[i] = fma32_jit(clip[t, j, 2] * oow, hz, hz)
            winpos[t, i, 2] = oow
            winpos[t, i, 3] = z[i]
        out[t, 0], out[t, 1], out[t, 2] = coefficients(triangle_setup(winpos, t), z[0], z[1], z[2])


@nb.njit(parallel=True, cache=True, nogil=True)
def interpolate(rows, tri, pixel, width, dx, dy, winpos, area2, weights, source, indices, varyings):
    """Varyings (P, c) float32 at fragments, interpolated as llvmpipe interpolates them (perspective-correct).

    Fragment ``p`` is row ``r = rows[p]`` of ``tri`` (its triangle) and of
    ``pixel`` (its flat pixel index ``y * width + x``; an empty ``pixel``: the
    row is the pixel). With ``dx >= 0`` the varyings are taken at pixel
    ``(x0 + dx, y0 + dy)`` of the fragment's 2 x 2 quad instead (``x0, y0``
    even), the planes extended beyond the triangle as a GPU's helper pixels
    see them. ``winpos``, ``area2``: the ``ScreenTriangles``' ; ``weights``,
    ``source``: each triangle's clip weights on its source triangle (k, 3, 3)
    and the source (k,); ``indices`` (m, 3) and ``varyings`` (n, c) the mesh's.

    Per triangle (``lp_state_setup.c``): each vertex's varying is multiplied
    by its ``1 / w`` and set up as a plane, as is ``1 / w`` itself; per
    fragment (``lp_bld_interp.c``): ``w = 1 / (1/w plane at the pixel)`` and
    each varying is its plane at the pixel times ``w``, all in float32.
    Fragments come in runs of one triangle (a fragment stream) or change
    triangle often (a visibility buffer); the planes are set up once per run.
    """
    P = rows.shape[0]
    c = varyings.shape[1]
    out = np.empty((P, c), np.float32)
    chunk = 4096
    for ch in nb.prange((P + chunk - 1) // chunk):
        C = np.empty((c + 1, 3), np.float32)  # the 1/w plane, then each varying's
        a = np.empty(3, np.float32)
        last = -1
        for p in range(ch * chunk, min(P, (ch + 1) * chunk)):
            r = rows[p]
            t = tri[r]
            if t != last:
                last = t
                src = source[t]
                setup_varyings(C, a, winpos, area2, weights, t, indices[src, 0], indices[src, 1], indices[src, 2],
                               varyings, c)
            q = pixel[r] if pixel.shape[0] > 0 else r
            x, y = q % width, q // width
            if dx >= 0:
                x, y = x - (x & 1) + dx, y - (y & 1) + dy
            w = w_at(C, x, y)
            for k in range(c):
                out[p, k] = varying_at(C, k, x, y, w)
    return out


@nb.njit(cache=True, nogil=True, inline="always")
def setup_varyings(C, a, winpos, area2, weights, t, v0, v1, v2, varyings, c):
    """Set triangle ``t``'s planes up into ``C`` (c + 1, 3): its ``1 / w``, then varyings ``0..c-1`` of the
    source vertices ``v0, v1, v2`` (``a``: (3,) float32 scratch)."""
    g = triangle_setup(winpos, t)
    C[0, 0], C[0, 1], C[0, 2] = coefficients(g, winpos[t, 0, 2], winpos[t, 1, 2], winpos[t, 2, 2])
    for k in range(c):
        for i in range(3):
            j = setup_vertex(area2, t, i)
            # the vertex's varying (its source vertex's own when it was not clipped), times its 1 / w
            val = np.float32(weights[t, j, 0] * varyings[v0, k] + weights[t, j, 1] * varyings[v1, k]
                             + weights[t, j, 2] * varyings[v2, k])
            a[i] = val * winpos[t, i, 2]
        C[k + 1, 0], C[k + 1, 1], C[k + 1, 2] = coefficients(g, a[0], a[1], a[2])


@nb.njit(cache=True, nogil=True, inline="always")
def w_at(C, x, y):
    """The fragment's ``w``: one over the ``1 / w`` plane at pixel (x, y) (``lp_build_rcp``, a division)."""
    return np.float32(1.0) / value_at(C[0, 0], C[0, 1], C[0, 2], x, y)


@nb.njit(cache=True, nogil=True, inline="always")
def varying_at(C, k, x, y, w):
    """Varying ``k`` at pixel (x, y): its plane there times ``w`` (perspective-correct)."""
    return value_at(C[k + 1, 0], C[k + 1, 1], C[k + 1, 2], x, y) * w


@nb.njit(cache=True, nogil=True, inline="always")
def line_setup(winpos, area2, t, i, j):
    """``try_setup_line`` of the line from vertex ``i`` to vertex ``j`` of triangle ``t`` (``winpos`` (k, 3, 4)
    float32, setup order): ``(g, pi, pj)``, what :func:`line_coefficients` takes and where the two ends are
    in ``winpos``.

    A line of no length (which llvmpipe culls; another algorithm may still
    light a pixel for it) gets flat planes: the first end's values.
    """
    pi, pj = setup_vertex(area2, t, i), setup_vertex(area2, t, j)  # the setup order swaps 0 and 1: its own inverse
    x1, y1 = winpos[t, pi, 0], winpos[t, pi, 1]
    dx, dy = x1 - winpos[t, pj, 0], y1 - winpos[t, pj, 1]
    area = dx * dx + dy * dy
    zero, one = np.float32(0.0), np.float32(1.0)
    if area == zero:
        return (zero, zero, zero, zero, zero), pi, pj
    ooa = one / area
    if abs(dx) >= abs(dy):
        s = dy / dx
        fx, fy = dx * (one + s * s), zero
    else:
        s = dx / dy
        fx, fy = zero, dy * (one + s * s)
    return (x1 - np.float32(0.5), y1 - np.float32(0.5), fx, fy, ooa), pi, pj


@nb.njit(cache=True, nogil=True, inline="always")
def line_coefficients(g, a1, a2):
    """``linear_coef``: ``(a_0, dadx, dady)`` of the values ``a1, a2`` at a line's first and second end (float32)."""
    x1c, y1c, fx, fy, ooa = g
    da21 = a1 - a2
    dadx = da21 * fx * ooa
    dady = da21 * fy * ooa
    return a1 - (dadx * x1c + dady * y1c), dadx, dady


@nb.njit(cache=True, nogil=True, inline="always")
def line_ends(edges, t):
    """The ends ``(i, j)`` of row ``t``'s line: its first flagged edge ``e``, from vertex ``e`` to ``e + 1``."""
    e = 0
    while e < 2 and not edges[t, e]:
        e += 1
    return e, (e + 1) % 3


@nb.njit(parallel=True, cache=True, nogil=True)
def interpolate_lines(rows, tri, pixel, width, dx, dy, winpos, area2, edges, weights, source, indices, varyings):
    """Varyings (P, c) float32 at line fragments, interpolated as llvmpipe interpolates them.

    As :func:`interpolate`, for a batch of lines (``draw.line_batch``): row
    ``t`` of the triangles is one line, its one flagged edge of ``edges``
    (k, 3) bool (:func:`line_ends`). Per line: each end's varying times its
    ``1 / w`` and ``1 / w`` itself are set up as the line's planes
    (:func:`line_setup`, :func:`line_coefficients`); per fragment: ``w = 1 /
    (1/w plane at the pixel)`` and each varying its plane at the pixel times
    ``w``, all in float32. ``dx >= 0``: at pixel ``(x0 + dx, y0 + dy)`` of the
    fragment's 2 x 2 quad (helper pixels, on the same planes).
    """
    P = rows.shape[0]
    c = varyings.shape[1]
    out = np.empty((P, c), np.float32)
    chunk = 4096
    for ch in nb.prange((P + chunk - 1) // chunk):
        C = np.empty((c + 1, 3), np.float32)  # the 1/w plane, then each varying's
        last = -1
        for p in range(ch * chunk, min(P, (ch + 1) * chunk)):
            r = rows[p]
            t = tri[r]
            if t != last:
                last = t
                src = source[t]
                i, j = line_ends(edges, t)
                g, pi, pj = line_setup(winpos, area2, t, i, j)
                oi, oj = winpos[t, pi, 2], winpos[t, pj, 2]
                C[0, 0], C[0, 1], C[0, 2] = line_coefficients(g, oi, oj)
                v0, v1, v2 = indices[src, 0], indices[src, 1], indices[src, 2]
                for k in range(c):
                    # each end's varying (its source vertex's own when it was not clipped), times its 1 / w
                    ai = np.float32(weights[t, i, 0] * varyings[v0, k] + weights[t, i, 1] * varyings[v1, k]
                                    + weights[t, i, 2] * varyings[v2, k])
                    aj = np.float32(weights[t, j, 0] * varyings[v0, k] + weights[t, j, 1] * varyings[v1, k]
                                    + weights[t, j, 2] * varyings[v2, k])
                    C[k + 1, 0], C[k + 1, 1], C[k + 1, 2] = line_coefficients(g, ai * oi, aj * oj)
            q = pixel[r] if pixel.shape[0] > 0 else r
            x, y = q % width, q // width
            if dx >= 0:
                x, y = x - (x & 1) + dx, y - (y & 1) + dy
            w = w_at(C, x, y)
            for k in range(c):
                out[p, k] = varying_at(C, k, x, y, w)
    return out


def reference_line_planes(x1, y1, x2, y2, a1, a2) -> np.ndarray:
    """``(a_0, dadx, dady)`` (n, 3) float32 of lines from ``(x1, y1)`` to ``(x2, y2)`` with the values ``a1``,
    ``a2`` at their ends (all (n,) float32): :func:`line_setup` and :func:`line_coefficients` in numpy,
    operation for operation as the module docstring states (lines of no length: flat, ``a1``)."""
    x1, y1, x2, y2, a1, a2 = (np.asarray(v, F32) for v in (x1, y1, x2, y2, a1, a2))
    dx, dy = x1 - x2, y1 - y2
    area = dx * dx + dy * dy
    x_major = np.abs(dx) >= np.abs(dy)
    with np.errstate(divide="ignore", invalid="ignore"):
        ooa = F32(1.0) / area
        s = np.where(x_major, dy / dx, dx / dy)
        f = np.where(x_major, dx, dy) * (F32(1.0) + s * s)
    zero = np.zeros_like(f)
    fx, fy = np.where(x_major, f, zero), np.where(x_major, zero, f)
    with np.errstate(invalid="ignore", over="ignore"):
        da21 = a1 - a2
        dadx, dady = da21 * fx * ooa, da21 * fy * ooa
        a0 = a1 - (dadx * (x1 - F32(0.5)) + dady * (y1 - F32(0.5)))
    flat = area == 0
    return np.stack([np.where(flat, a1, a0), np.where(flat, zero, dadx), np.where(flat, zero, dady)], axis=1)


def reference_depth_planes(clip: np.ndarray, area2: np.ndarray, width: int, height: int,
                           fresh: np.ndarray | None = None) -> np.ndarray:
    """:func:`depth_planes` in numpy, operation for operation as the module docstring states; ``fresh`` (k, 3)
    bool: the vertices made by clipping, mapped by llvmpipe's clipper without a fused multiply-add."""
    if len(clip) == 0:
        return np.zeros((0, 3), F32)
    x, y, z, oow = window_positions(clip, width, height)
    if fresh is not None:
        c = np.asarray(clip, F32)
        for k, (v, half) in enumerate(((x, F32(width / 2)), (y, F32(height / 2)), (z, F32(0.5)))):
            v[fresh] = (c[..., k] * oow * half + half)[fresh]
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
