"""The pixel inspector: both colours, both depths and their differences at the image pixel under the cursor.

The software values come from the last finished :class:`~viewer.worker.SoftFrame`
(``draw_frame(...).image()`` and ``.depth_image()``); the OpenGL values are
read back from the viewer's GL framebuffer, one pixel, colour and depth.
Depths are window depths in [0, 1] (1 = cleared, nothing drawn).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PixelProbe:
    """What the inspector shows for one pixel.

    Attributes
    ----------
    col, row : int, the image pixel, row 0 at the top
    soft, gl : tuple of 4 ints (RGBA, 0..255) or None where unavailable
    soft_depth, gl_depth : float in [0, 1] or None
    stale : bool, the software frame is older than the scene shown by OpenGL
    """

    col: int
    row: int
    soft: tuple | None
    gl: tuple | None
    soft_depth: float | None
    gl_depth: float | None
    stale: bool = False

    @property
    def color_diff(self) -> tuple | None:
        """``soft - gl`` per channel, in 1/255."""
        if self.soft is None or self.gl is None:
            return None
        return tuple(int(a) - int(b) for a, b in zip(self.soft, self.gl))

    @property
    def depth_diff(self) -> float | None:
        if self.soft_depth is None or self.gl_depth is None:
            return None
        return self.soft_depth - self.gl_depth

    def lines(self) -> list[str]:
        """The inspector's text, one line per row."""
        fmt_c = lambda c: "-" if c is None else "(" + ", ".join(f"{v:3d}" for v in c) + ")"
        fmt_d = lambda d: "-" if d is None else f"{d:.7f}"
        dd = self.depth_diff
        out = [f"pixel ({self.col}, {self.row})" + ("   [software frame pending]" if self.stale else ""),
               f"software  rgba {fmt_c(self.soft)}  depth {fmt_d(self.soft_depth)}",
               f"OpenGL    rgba {fmt_c(self.gl)}  depth {fmt_d(self.gl_depth)}",
               f"soft-GL   rgba {fmt_c(self.color_diff)}  depth " + ("-" if dd is None else f"{dd:+.3e}")]
        if self.color_diff is not None:
            out.append(f"max |diff| {max(abs(v) for v in self.color_diff)}/255")
        return out


def read_gl_pixel(fbo, col: int, row: int, height: int):
    """``(rgba tuple, depth)`` of image pixel ``(col, row)`` (row 0 at the top) of a GL framebuffer."""
    y = height - 1 - row  # GL rows run bottom-up
    rgba = tuple(np.frombuffer(fbo.read(viewport=(col, y, 1, 1), components=4, alignment=1), np.uint8).tolist())
    depth = float(np.frombuffer(fbo.read(viewport=(col, y, 1, 1), attachment=-1, dtype="f4", alignment=1),
                                np.float32)[0])
    return rgba, depth


def probe(col: int, row: int, soft_frame, gl_pixel, stale: bool = False) -> PixelProbe:
    """Assemble a :class:`PixelProbe` from a software frame (or None) and ``gl_pixel = (rgba, depth)`` (or None)."""
    soft = soft_depth = None
    if soft_frame is not None and soft_frame.image is not None:
        h, w = soft_frame.image.shape[:2]
        if 0 <= row < h and 0 <= col < w:
            soft = tuple(int(v) for v in soft_frame.image[row, col])
            soft_depth = float(soft_frame.depth[row, col])
    gl, gl_depth = gl_pixel if gl_pixel is not None else (None, None)
    return PixelProbe(col, row, soft, gl, soft_depth, gl_depth, stale)
