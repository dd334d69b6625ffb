"""Perspective divide, viewport transform and snapping to the fixed-point grid.

``ndc = clip.xyz / clip.w``; window ``x = (ndc.x + 1) * width / 2``,
``y = (ndc.y + 1) * height / 2`` (y up, OpenGL's window coordinates: row 0 is
the bottom row), ``z = (ndc.z + 1) / 2`` (depth range [0, 1]).
Positions are then snapped to 1/256 of a pixel (8 sub-pixel bits, round to
nearest, ties to even, like Mesa llvmpipe), and everything after this stage
computes coverage with exact integer arithmetic on the snapped positions.

What is snapped is the window position as llvmpipe computes it, in float32
(``planes.window_positions``: ``fma(x_c * (1 / w_c), W / 2, W / 2)``; for a
vertex made by clipping, its clipper's ``x_c * (1 / w_c) * (W / 2) + W / 2``,
two roundings): ``lp_setup_tri.c`` snaps ``256 * (x_w - 1/2)`` to the nearest
integer, which is ``rint(256 * x_w) - 128`` since ``x_w - 1/2`` is exact in
float32 on the window. Snapping the float64 position instead moved about one
vertex in 200 by 1/256 pixel at 800 x 600, and with it the coverage of a
pixel now and then.

Depth is not interpolated from the snapped positions: each triangle carries
the plane equation llvmpipe sets its depth up with, in float32 from the
unsnapped window positions (``planes``), so that the depth buffer equals
OpenGL's bit for bit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba as nb
import numpy as np

from softrender.pipeline.planes import depth_setup, fma32_jit, plane_coefficients, setup_order

SUBPIXEL_BITS = 8
FIXED_ONE = 1 << SUBPIXEL_BITS


@dataclass(frozen=True)
class ScreenTriangles:
    """Triangles in window space.

    Attributes
    ----------
    x, y : (k, 3) int64
        Snapped window coordinates in 1/256 pixel, y up.
    z : (k, 3) float64
        Window depth in [0, 1].
    inv_w : (k, 3) float64
        1 / clip w, for perspective-correct interpolation.
    prim : (k,) int64
        Index of the triangle in the clipped stream it came from.
    area2 : (k,) int64
        Twice the signed area in fixed units squared; > 0 for counter-clockwise (front) triangles.
    window : (k, 3, 2) float32 or None
        The unsnapped window x, y in pixels, computed in single precision as OpenGL does (the snapped
        positions are these, snapped): line rasterizers that follow OpenGL set up from these (None:
        use the snapped ones).
    zplane : (k, 3) float32
        The depth plane ``(z_0, dz/dx, dz/dy)`` as llvmpipe sets it up (``planes.depth_planes``):
        the depth at pixel ``(x, y)`` is ``planes.depth_at(zplane, t, x, y)``. When not given, it
        is set up from the snapped positions and ``z``.
    winpos : (k, 3, 4) float32 or None
        Window ``x, y``, ``1 / w`` and ``z`` of the vertices as llvmpipe computes them, in its setup order
        (``planes.setup_order``): what the varyings' planes are set up from (``planes.interpolate``), and
        the lines' planes (``planes.line_setup``).
    """

    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    inv_w: np.ndarray
    prim: np.ndarray
    area2: np.ndarray
    window: np.ndarray | None = None
    zplane: np.ndarray | None = None
    winpos: np.ndarray | None = None

    def __post_init__(self):
        if self.zplane is None:
            order = setup_order(self.area2)
            pick = lambda v: np.take_along_axis(np.asarray(v), order, axis=1).astype(np.float32)
            object.__setattr__(self, "zplane", plane_coefficients(pick(self.x / FIXED_ONE), pick(self.y / FIXED_ONE),
                                                                  pick(self.z)))

    def __len__(self) -> int:
        return len(self.prim)

    def take(self, keep: np.ndarray) -> "ScreenTriangles":
        """The triangles where the boolean mask ``keep`` is True (itself when that is all of them)."""
        if keep.dtype == np.bool_ and keep.all():
            return self
        return ScreenTriangles(self.x[keep], self.y[keep], self.z[keep], self.inv_w[keep],
                               self.prim[keep], self.area2[keep], None if self.window is None else self.window[keep],
                               self.zplane[keep], None if self.winpos is None else self.winpos[keep])


def signed_area2(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Twice the signed area of fixed-point triangles (exact, int64)."""
    return (x[:, 1] - x[:, 0]) * (y[:, 2] - y[:, 0]) - (x[:, 2] - x[:, 0]) * (y[:, 1] - y[:, 0])


def to_window(clip: np.ndarray, width: int, height: int, fresh: np.ndarray | None = None) -> ScreenTriangles:
    """Divide and map ``(k, 3, 4)`` clip-space triangles (already clipped, so w > 0) to the window.

    Each triangle's depth plane is set up from its clip positions rounded to
    float32 (``planes.depth_planes``): for a triangle that needed no clipping
    these are the vertex shader's, as in OpenGL. ``fresh`` (k, 3) bool marks
    the vertices made by clipping (:func:`made_by_clipping`), whose window
    positions llvmpipe maps in its clipper's own arithmetic; None: none are.
    """
    k = len(clip)
    x, y = np.empty((k, 3), np.int64), np.empty((k, 3), np.int64)
    z, inv_w = np.empty((k, 3)), np.empty((k, 3))
    window = np.empty((k, 3, 2), np.float32)
    fresh = np.zeros((k, 3), np.bool_) if fresh is None else np.ascontiguousarray(fresh, np.bool_)
    _to_window(np.asarray(clip, np.float64), width, height, fresh, x, y, z, inv_w, window)
    area2 = signed_area2(x, y)
    zplane, winpos = depth_setup(np.asarray(clip, np.float32), area2, width, height, fresh)
    return ScreenTriangles(x, y, z, inv_w, np.arange(k, dtype=np.int64), area2, window, zplane, winpos)


def made_by_clipping(weights: np.ndarray) -> np.ndarray:
    """(k, 3) bool: which vertices of clipped triangles were made by clipping, from their weights (k, 3, 3) on
    the source triangle's vertices (a source vertex has one weight 1 and two 0)."""
    return np.count_nonzero(weights, axis=2) != 1


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _to_window(clip, width, height, fresh, x, y, z, inv_w, window):
    ### BEGIN SOLUTION
    hw32, hh32 = np.float32(width / 2), np.float32(height / 2)
    for t in range(clip.shape[0]):
        for i in range(3):
            iw = 1.0 / clip[t, i, 3]
            inv_w[t, i] = iw
            z[t, i] = min(max(clip[t, i, 2] * iw * 0.5 + 0.5, 0.0), 1.0)
            # The window position as llvmpipe computes it, in float32: its draw module's viewport,
            # x_w = fma(x_c * (1 / w_c), W / 2, W / 2) (``planes.window_positions``), or for a vertex made by
            # clipping its clipper's, without the fused multiply-add (``planes.depth_setup``).
            r32 = np.float32(1.0) / np.float32(clip[t, i, 3])
            xc, yc = np.float32(clip[t, i, 0]) * r32, np.float32(clip[t, i, 1]) * r32
            if fresh[t, i]:
                window[t, i, 0], window[t, i, 1] = xc * hw32 + hw32, yc * hh32 + hh32
            else:
                window[t, i, 0], window[t, i, 1] = fma32_jit(xc, hw32, hw32), fma32_jit(yc, hh32, hh32)
            # snapped to 1/256 pixel, to nearest, ties to even (exact: 256 x_w is a float32 product)
            x[t, i] = np.int64(np.rint(np.float64(window[t, i, 0]) * FIXED_ONE))
            y[t, i] = np.int64(np.rint(np.float64(window[t, i, 1]) * FIXED_ONE))
    ### END SOLUTION
