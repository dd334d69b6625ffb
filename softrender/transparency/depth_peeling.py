"""``depth_peeling``: Everitt's depth peeling (2001) run from the back (reverse depth peeling), exact for every
blend state.

One pass per layer keeps, at each pixel, the farthest transparent fragment
strictly in front of the previous layer's depth (the opaque depth for the
first pass) and blends it into the colour at once with its own draw's blend
state (``merge.blend_layer``, the blend arithmetic every path shares): the
layers reach the framebuffer back to front, as sorted drawing brings them, so
any blend function, equation and blend colour, per object, gives the
A-buffer's image. (Peeling front to back and compositing with the *under*
operator only gives *over*; a general blend reads the destination, so a layer
can only be blended once everything behind it is in the frame.) Fragments of
equal depth at a pixel form one layer: the first in stream order is kept.
``peel_layers`` passes (the farthest layers), or (0) until a pass peels
nothing. glref's pass does the same, pass for pass.
"""

from __future__ import annotations

import numpy as np

from softrender.pipeline.merge import blend_layer, peel_back_layer, unorm8_colors
from softrender.transparency.common import draw_states, opaque_first, transparent_fragments
from softrender.transparency.registry import Method


def draw_depth_peeling(scene, draws, order, fb) -> None:
    """Reverse depth peeling: the farthest layer left, blended with its draws' states, one pass per layer."""
    b, frags, rgba = transparent_fragments(scene, draws, order, fb)
    codes, constant, _ = draw_states(scene, draws)
    src = unorm8_colors(rgba)
    bound = fb.depth.reshape(-1).copy()             # the previous layer's depth; first the opaque one
    chosen = np.empty(fb.depth.size, np.int64)
    color = fb.color.reshape(-1, 4)
    limit = scene.render.peel_layers or np.iinfo(np.int64).max
    layers = 0
    while layers < limit:
        if peel_back_layer(frags.band_start, frags.pixel, frags.depth, bound, chosen) == 0:
            break  # the occlusion query found nothing left
        blend_layer(chosen, src, frags.tri, b.draw, codes, constant, frags.depth, bound, color)
        layers += 1


DEPTH_PEELING = Method(
    "depth_peeling", "Depth peeling from the back: each pass peels the farthest layer left and blends it with its "
                     "object's blend state (peel_layers passes, the farthest layers, or 0: until a pass peels "
                     "nothing).",
    order=opaque_first, software=draw_depth_peeling, gl="depth_peeling",
    order_independent=True, exact=True, blend_states="any")
