"""The framebuffer: RGBA8 colour and a 24-bit depth buffer, in OpenGL's window orientation.

Row 0 of the arrays is the bottom row of the window, as in OpenGL;
:meth:`Framebuffer.image` flips to the image convention (row 0 at the top)
that both back ends hand out.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba as nb
import numpy as np

from softrender.pipeline.rasterize import DEPTH_MAX


def to_unorm8(x) -> np.ndarray:
    """OpenGL's float-to-unorm conversion for 8 bits: clamp to [0, 1], scale by 255 in float32, round to nearest.

    Ties go to even, as llvmpipe rounds (its clear colour through ``float_to_ubyte``, its shader outputs through
    ``lp_build_clamped_float_to_unsigned_norm``: ``x * 255/256 + 2^15`` in float32 leaves ``rint(x * 255)`` in
    the low byte). Rounding half up instead makes a clear colour of 0.3 (76.5) 77 where GL stores 76; a
    ``dst_color`` blend factor then doubles that difference.
    """
    return np.rint(np.clip(np.asarray(x, np.float32), 0.0, 1.0) * np.float32(255.0)).astype(np.uint8)


def packed_rgba8(rgba) -> np.uint32:
    """An RGBA colour as the uint32 of its four unorm8 bytes in memory order (R first)."""
    return to_unorm8(rgba).view(np.uint32)[0]


@dataclass
class Framebuffer:
    """Attributes: ``color`` (H, W, 4) uint8; ``depth`` (H, W) uint32, 24-bit unorm; row 0 at the bottom."""

    color: np.ndarray
    depth: np.ndarray

    @classmethod
    def cleared(cls, width: int, height: int, clear_color, depth=None) -> "Framebuffer":
        """A framebuffer cleared to ``clear_color`` and depth 1.0 (or holding ``depth``, (H, W) uint32)."""
        color = np.empty((height, width, 4), np.uint8)
        color.view(np.uint32).fill(packed_rgba8(clear_color))
        return cls(color, np.full((height, width), DEPTH_MAX, np.uint32) if depth is None else depth)

    @classmethod
    def uncleared(cls, width: int, height: int) -> "Framebuffer":
        """A framebuffer whose contents are undefined: for a pass that clears it as it draws (``fused``)."""
        return cls(np.empty((height, width, 4), np.uint8), np.empty((height, width), np.uint32))

    def clear(self, clear_color) -> None:
        """Colour to ``clear_color``, depth to 1.0, in place."""
        self.color.view(np.uint32).fill(packed_rgba8(clear_color))
        self.depth.fill(DEPTH_MAX)

    def write(self, pixels: np.ndarray, rgba: np.ndarray) -> None:
        """Store float RGBA (P, 4) at the flat pixel indices ``pixels``, converted with :func:`to_unorm8`."""
        _write_unorm8(self.color.reshape(-1, 4), pixels, rgba)

    def image(self) -> np.ndarray:
        """The colour as ``(H, W, 4) uint8`` with row 0 at the top."""
        return np.ascontiguousarray(self.color[::-1])

    def depth_image(self) -> np.ndarray:
        """Depth as float in [0, 1], row 0 at the top."""
        return (self.depth[::-1] / DEPTH_MAX).astype(np.float64)


@nb.njit(parallel=True, cache=True, nogil=True)
def _write_unorm8(color, pixels, rgba):
    for p in nb.prange(pixels.shape[0]):
        for c in range(4):
            v = min(max(rgba[p, c], np.float32(0.0)), np.float32(1.0))
            color[pixels[p], c] = np.uint8(np.rint(v * np.float32(255.0)))  # to_unorm8: ties to even
