"""``depth_peeling``: Everitt's depth peeling (2001), one layer per pass, composited front to back.

One pass per layer keeps, at each pixel, the nearest transparent fragment
behind the previous layer's depth (and in front of the opaque depth); layers
are composited front to back with the *under* operator, which gives the
*over* blend (``src_alpha``, ``one_minus_src_alpha``) whatever blend state the
scene sets; ``peel_layers`` passes, or (0) until a pass peels nothing.
"""

from __future__ import annotations

import numpy as np

from softrender.pipeline.merge import composite_under, finish_under, peel_layer
from softrender.transparency.common import opaque_first, transparent_fragments
from softrender.transparency.registry import Method


def draw_depth_peeling(scene, draws, order, fb) -> None:
    """Everitt's depth peeling, one layer per pass, composited front to back (under operator)."""
    b, frags, rgba = transparent_fragments(scene, draws, order, fb)
    n_pix = fb.depth.size
    prev = np.full(n_pix, -1, np.int64)           # the previous layer's depth (none yet)
    acc = np.zeros((n_pix, 4), np.float64)          # premultiplied colour and alpha, front to back
    chosen = np.empty(n_pix, np.int64)
    limit = scene.render.peel_layers or np.iinfo(np.int64).max
    layers = 0
    while layers < limit:
        peeled = peel_layer(frags.band_start, frags.pixel, frags.depth, fb.depth.reshape(-1), prev, chosen)
        if peeled == 0:  # the occlusion query found nothing left
            break
        composite_under(chosen, rgba, acc, prev, frags.depth)
        layers += 1
    finish_under(acc, fb.color.reshape(-1, 4))


DEPTH_PEELING = Method(
    "depth_peeling", "Everitt's depth peeling: one pass per layer, the layers composited front to back with the "
                     "under operator (peel_layers passes, or 0: until a pass peels nothing).",
    order=opaque_first, software=draw_depth_peeling, gl="depth_peeling",
    order_independent=True, exact=True, blend_states="over")
