"""The fragments at one pixel, and each blend step: what the viewer's pixel inspector lists.

:func:`pixel_fragments` renders the scene's opaque part, rasterizes and
shades the transparent draws, keeps the fragments at the pixel, puts them in
the order the scene's transparency method blends them (back to front for an
order-independent method, the method's drawing order otherwise), and replays
the blend stage on that pixel one fragment at a time.

:func:`inspect_pixel` adds the opaque pass's side: every opaque fragment at
the pixel in drawing order, with what the depth test (LESS) did to it. The
running depth starts cleared; a fragment passes when it is nearer than the
running depth and then becomes it, so the *winner* is the first of the
nearest fragments and every other one is a loser: ``"failed"`` (behind what
was there when it came) or ``"overwritten"`` (it passed, a nearer one came
later). The winner's shaded colour, quantized, is the opaque pass's pixel.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from softrender.pipeline.draw import opaque_frame
from softrender.pipeline.drawlist import drawing_order
from softrender.pipeline.framebuffer import to_unorm8
from softrender.pipeline.merge import BLEND, WRITE_DEPTH, blend_into
from softrender.pipeline.rasterize import DEPTH_MAX
from softrender.scene.blend import describe
from softrender.transparency.common import draw_states, transparent_fragments
from softrender.transparency.registry import get_method


@dataclass(frozen=True)
class FragmentStep:
    """One transparent fragment at the pixel and what blending it did.

    Attributes
    ----------
    object_index : int, the object in ``scene.objects``
    depth : float, window depth in [0, 1]
    color : (4,) float, the shaded RGBA
    before, after : (4,) uint8, the framebuffer before and after blending it
    dropped : bool, behind the opaque depth (or failing the depth test): not blended
    equation : list of str, the blend equation written out per channel
    """

    object_index: int
    depth: float
    color: tuple
    before: tuple
    after: tuple
    dropped: bool
    equation: list


@dataclass(frozen=True)
class OpaqueFragment:
    """One opaque fragment at the pixel and what the depth test did to it.

    Attributes
    ----------
    object_index : int, the object in ``scene.objects``
    depth : float, window depth in [0, 1]
    color : (4,) float, the shaded RGBA
    color8 : (4,) uint8, the shaded RGBA as the framebuffer stores it
    fate : str, ``"winner"``, ``"overwritten"`` (passed, a nearer one came later) or ``"failed"``
    """

    object_index: int
    depth: float
    color: tuple
    color8: tuple
    fate: str

    @property
    def winner(self) -> bool:
        return self.fate == "winner"


@dataclass(frozen=True)
class PixelFragments:
    """Everything at one pixel: the opaque pass's colour and fragments, the transparent steps."""

    opaque: tuple
    opaque_fragments: list
    steps: list


def _opaque_fragments(scene, draws, order, fb, p: int) -> list[OpaqueFragment]:
    """The fragments of the opaque draws ``order`` at pixel index ``p`` (window rows), depth tested in order."""
    if not order:
        return []
    # Rasterize for this one pixel only: a bound of 0 elsewhere rejects every other fragment (none is nearer).
    bound = np.zeros(fb.depth.shape, np.uint32)
    bound.reshape(-1)[p] = np.iinfo(np.uint32).max
    b, frags, rgba = transparent_fragments(scene, draws, order, fb, bound=bound)
    here = np.flatnonzero(frags.pixel == p)
    if len(here) == 0:
        return []
    depth = frags.depth[here].astype(np.int64)
    win = int(np.argmin(depth))  # the first of the nearest: LESS keeps it against every later equal one
    out, z = [], np.iinfo(np.int64).max
    for k, f in enumerate(here):
        fate = "winner" if k == win else ("overwritten" if depth[k] < z else "failed")
        z = min(z, int(depth[k]))
        out.append(OpaqueFragment(draws[int(b.draw[frags.tri[f]])].object_index, float(depth[k]) / DEPTH_MAX,
                                  tuple(float(c) for c in rgba[f]), tuple(int(c) for c in to_unorm8(rgba[f])),
                                  fate))
    return out


def pixel_fragments(scene, x: int, y: int) -> tuple[tuple, list[FragmentStep]]:
    """``(opaque colour, steps)`` at image pixel ``(x, y)`` (row 0 at the top)."""
    r = inspect_pixel(scene, x, y, opaque_list=False)
    return r.opaque, r.steps


def inspect_pixel(scene, x: int, y: int, opaque_list: bool = True) -> PixelFragments:
    """The opaque colour, the opaque fragments (``opaque_list``) and the transparent steps at image pixel
    ``(x, y)`` (row 0 at the top)."""
    width, height = scene.render.size
    if not (0 <= x < width and 0 <= y < height):
        raise ValueError(f"pixel ({x}, {y}) is outside the {width} x {height} image")
    draws, rest, fb = opaque_frame(scene)
    p = (height - 1 - y) * width + x  # window coordinates: row 0 at the bottom
    color = fb.color.reshape(-1, 4)
    opaque = tuple(int(c) for c in color[p])
    ops = []
    if opaque_list:
        done = set(rest)
        ops = _opaque_fragments(scene, draws, [i for i in drawing_order(scene, draws) if i not in done], fb, p)
    if not rest:
        return PixelFragments(opaque, ops, [])
    bound = fb.depth if scene.render.depth_test else np.full(fb.depth.shape, np.iinfo(np.uint32).max, np.uint32)
    b, frags, rgba = transparent_fragments(scene, draws, rest, fb, bound=bound)
    here = np.flatnonzero(frags.pixel == p)
    # An order-independent method resolves each pixel's list back to front; the others blend the fragments
    # in drawing order, each one depth tested (and maybe writing depth) as it comes.
    in_order = not get_method(scene.render.transparency).order_independent
    if not in_order:
        here = here[np.argsort(-frags.depth[here].astype(np.int64), kind="stable")]  # back to front
    codes, constant, flags = draw_states(scene, draws)
    z = int(fb.depth.reshape(-1)[p])
    pixel = color[p:p + 1].copy()
    steps = []
    for f in here:
        d = int(b.draw[frags.tri[f]])
        before = tuple(int(c) for c in pixel[0])
        dropped = bool(scene.render.depth_test and frags.depth[f] >= z)
        if not dropped:
            if flags[d] & BLEND:
                blend_into(pixel, 0, rgba[f], codes[d], constant[d])
            else:  # an opaque draw after a transparent one: it replaces
                pixel[0] = to_unorm8(rgba[f])
            if in_order and flags[d] & WRITE_DEPTH:
                z = int(frags.depth[f])
        steps.append(FragmentStep(draws[d].object_index, float(frags.depth[f]) / DEPTH_MAX,
                                  tuple(float(c) for c in rgba[f]), before, tuple(int(c) for c in pixel[0]),
                                  dropped, describe(draws[d].blend)))
    return PixelFragments(opaque, ops, steps)
