"""Face culling by the sign of the snapped triangle's area.

In OpenGL's window coordinates (y up) a counter-clockwise triangle has
positive signed area and is a front face. Triangles whose snapped area is zero
cover no pixel and are always dropped (degenerate triangles are skipped, never
an error).
"""

from __future__ import annotations

import numpy as np

from softrender.pipeline.viewport import ScreenTriangles


def cull_mask(area2: np.ndarray, mode: str) -> np.ndarray:
    """Which triangles survive: ``mode`` is ``"none"``, ``"back"`` or ``"front"``."""
    ### BEGIN SOLUTION (cull=signed_area)
    if mode == "none":
        return area2 != 0
    if mode == "back":
        return area2 > 0
    if mode == "front":
        return area2 < 0
    raise ValueError(f"unknown cull mode {mode!r}")
    ### END SOLUTION


def cull(tris: ScreenTriangles, mode: str) -> ScreenTriangles:
    return tris.take(cull_mask(tris.area2, mode))
