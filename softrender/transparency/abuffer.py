"""``abuffer``: the original framework's order-independent transparency, exact for any blend state.

Opaque objects first; then per-pixel lists of the transparent fragments
(colour, alpha, depth), each sorted back to front, those behind the opaque
depth dropped, the rest blended over the opaque colour with each draw's blend
state. Lists are resolved in parallel, one pixel per task
(``softrender.pipeline.merge.resolve_abuffer``). The A-buffer holds at most
``ABUFFER_CAP`` fragments (``softrender.transparency.common``); a scene that
needs more is an error saying how many it needs. OpenGL draws it as
``linked_list``.
"""

from __future__ import annotations

from softrender.pipeline.merge import resolve_abuffer, unorm8_colors
from softrender.transparency.common import draw_states, opaque_first, transparent_fragments
from softrender.transparency.registry import Method


def draw_abuffer(scene, draws, order, fb) -> None:
    """Per-pixel lists, sorted back to front, blended over the opaque colour (band by band, see
    ``merge.resolve_abuffer``)."""
    b, frags, rgba = transparent_fragments(scene, draws, order, fb)
    codes, constant, _ = draw_states(scene, draws)
    resolve_abuffer(frags.band_start, frags.pixel, frags.depth, frags.tri, b.draw, unorm8_colors(rgba), codes,
                    constant, fb.depth.reshape(-1), fb.color.reshape(-1, 4))


ABUFFER = Method(
    "abuffer", "Per-pixel lists of the transparent fragments, each sorted back to front and blended over the "
               "opaque colour with its object's blend state.",
    order=opaque_first, software=draw_abuffer, gl=None, stand_in="linked_list",
    order_independent=True, exact=True, blend_states="any")
