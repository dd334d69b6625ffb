"""The pixel inspector: both colours, both depths and their differences at the image pixel under the cursor.

The software values come from the last finished :class:`~viewer.worker.SoftFrame`
(``draw_frame(...).image()`` and ``.depth_image()``); the OpenGL values are
read back from the viewer's GL framebuffer, one pixel, colour and depth.
Depths are window depths in [0, 1] (1 = cleared, nothing drawn).

Colours are shown in both units side by side, each labelled: ``rgba8`` the
stored 8-bit values (0..255), ``float`` the same over 255 (0..1) or, for a
shaded fragment, the shader's float output and beside it the 8-bit value it
is stored as (:func:`fmt_color`).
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
        """The inspector's text, one line per row: each colour in 8-bit and float, labelled."""
        fmt_d = lambda d: "-" if d is None else f"{d:.7f}"
        dd = self.depth_diff
        diff = self.color_diff
        out = [f"pixel ({self.col}, {self.row})" + ("   [software frame pending]" if self.stale else ""),
               f"software  {fmt_color(self.soft)}",
               f"          depth {fmt_d(self.soft_depth)}",
               f"OpenGL    {fmt_color(self.gl)}",
               f"          depth {fmt_d(self.gl_depth)}",
               "soft-GL   rgba8 " + ("-" if diff is None else " ".join(f"{v:+4d}" for v in diff))
               + ("" if diff is None else "  float " + " ".join(f"{v / 255:+.3f}" for v in diff)),
               "          depth " + ("-" if dd is None else f"{dd:+.3e}")]
        if diff is not None:
            out.append(f"max |diff| {max(abs(v) for v in diff)}/255 = {max(abs(v) for v in diff) / 255:.4f}")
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


# -- the fragments at the pixel: the A-buffer list and each blend step ---------------------------------


def object_label(obj) -> str:
    """What the panels call an object: its name, else its shape or mesh file."""
    from pathlib import Path

    return obj.name or obj.shape or (Path(obj.mesh).name if obj.mesh else "?")


def fmt_rgba8(c) -> str:
    return " ".join(f"{int(v):3d}" for v in c)


def fmt_rgbaf(c) -> str:
    return " ".join(f"{float(v):.3f}" for v in c)


def fmt_color(c8=None, cf=None) -> str:
    """A colour in both units, labelled: ``rgba8 R G B A  float r g b a``.

    ``c8``: the 8-bit values; ``cf``: the float values (a shader's output). Given one, the other is derived
    (float = 8-bit / 255; 8-bit = the framebuffer's quantization of the float).
    """
    if c8 is None and cf is None:
        return "rgba8 -  float -"
    if c8 is None:
        from softrender.pipeline.framebuffer import to_unorm8

        c8 = tuple(int(v) for v in to_unorm8(np.asarray(cf, np.float32)))
    if cf is None:
        cf = tuple(int(v) / 255 for v in c8)
    return f"rgba8 {fmt_rgba8(c8)}  float {fmt_rgbaf(cf)}"


@dataclass(frozen=True)
class FragmentList:
    """The fragments at one pixel: the opaque ones (the depth test's winner and losers) and the transparent
    ones in the order they are blended, with each blend step.

    What :func:`softrender.pipeline.inspect.pixel_fragments` returns for the scene of
    ``generation``, plus the objects' names; computed on the software worker's
    thread (:func:`fragments_job`), never on the interface's.

    Attributes
    ----------
    col, row : int, the image pixel, row 0 at the top
    generation : int, the session generation of the scene it was computed for
    opaque : tuple of 4 ints, the framebuffer after the opaque pass (before the first step)
    steps : tuple of ``softrender.pipeline.inspect.FragmentStep``
    names : tuple of str, the object of each step
    seconds : float, what computing it took
    opaque_fragments : tuple of ``softrender.pipeline.inspect.OpaqueFragment``, in drawing order, the
        depth test's winner marked
    opaque_names : tuple of str, the object of each
    """

    col: int
    row: int
    generation: int
    opaque: tuple
    steps: tuple
    names: tuple
    seconds: float = 0.0
    opaque_fragments: tuple = ()
    opaque_names: tuple = ()

    @property
    def final(self) -> tuple:
        """The pixel after the last step: what the software image shows there."""
        return tuple(self.steps[-1].after) if self.steps else tuple(self.opaque)

    def rows(self) -> list[dict]:
        """One record per fragment, plain values (the panel's lines and the scripted dump)."""
        return [{"index": k, "object_index": st.object_index, "object": name, "depth": st.depth,
                 "color": list(st.color), "before": list(st.before), "after": list(st.after),
                 "dropped": st.dropped, "equation": list(st.equation)}
                for k, (st, name) in enumerate(zip(self.steps, self.names))]

    def opaque_rows(self) -> list[dict]:
        """One record per opaque fragment, plain values."""
        return [{"index": k, "object_index": f.object_index, "object": name, "depth": f.depth,
                 "color": list(f.color), "color8": list(f.color8), "fate": f.fate, "winner": f.winner}
                for k, (f, name) in enumerate(zip(self.opaque_fragments, self.opaque_names))]

    def opaque_lines(self, k: int) -> tuple[str, str]:
        """Opaque fragment ``k`` in two lines: object, depth and fate; its shaded colour in both units."""
        f = self.opaque_fragments[k]
        fate = {"winner": "WINNER (nearest: its colour is the pixel)", "overwritten": "passed, then covered",
                "failed": "failed the depth test"}[f.fate]
        return (f"{k}: {self.opaque_names[k]}  (object {f.object_index})  z {f.depth:.6f}  {fate}",
                f"    shaded  {fmt_color(f.color8, f.color)}")

    def lines(self, k: int) -> tuple[str, str, str]:
        """Fragment ``k`` in three lines: object, depth and fate; shaded RGBA; framebuffer before -> after."""
        st = self.steps[k]
        fate = "DROPPED" if st.dropped else "blended"
        return (f"{k}: {self.names[k]}  (object {st.object_index})  z {st.depth:.6f}  {fate}",
                f"    shaded  {fmt_color(None, st.color)}",
                f"    rgba8 {fmt_rgba8(st.before)} -> {fmt_rgba8(st.after)}")


def fragments_job(scene, col: int, row: int, generation: int) -> FragmentList:
    """Compute the :class:`FragmentList` at ``(col, row)`` of ``scene`` (a snapshot): a software render
    of the scene's transparent part, so it runs on the software worker's thread."""
    import time

    from softrender.pipeline.inspect import inspect_pixel

    t0 = time.perf_counter()
    r = inspect_pixel(scene, col, row)
    label = lambda i: object_label(scene.objects[i])
    return FragmentList(col, row, generation, tuple(int(v) for v in r.opaque), tuple(r.steps),
                        tuple(label(st.object_index) for st in r.steps), time.perf_counter() - t0,
                        tuple(r.opaque_fragments), tuple(label(f.object_index) for f in r.opaque_fragments))
