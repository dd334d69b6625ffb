"""``ordered`` and ``none``: OpenGL's per-fragment operations, draw after draw in submission order.

``ordered`` blends every non-opaque fragment with the blend state as it
arrives (depth test and depth writes as set), exactly what OpenGL does with
the draws in the scene's order; ``none`` blends nothing: every fragment
replaces the stored one (with the depth test as set), so every draw is opaque.
"""

from __future__ import annotations

import numpy as np

from softrender.budget import fragment_cap
from softrender.pipeline.merge import merge_ordered
from softrender.transparency.common import draw_states, submission_order, transparent_fragments
from softrender.transparency.registry import IN_ORDER, Method


def draw_ordered(scene, draws, order, fb) -> None:
    """OpenGL's per-fragment operations on the fragments of ``order``, in order."""
    depth_test = scene.render.depth_test
    bound = fb.depth if depth_test else np.full(fb.depth.shape, np.iinfo(np.uint32).max, np.uint32)
    # every fragment of the frame is kept until it is merged: as many as the memory budget holds
    b, frags, rgba = transparent_fragments(scene, draws, order, fb, bound=bound, cap=fragment_cap(scene),
                                           budgeted=True)
    codes, constant, flags = draw_states(scene, draws)
    merge_ordered(frags.band_start, frags.pixel, frags.depth, b.draw[frags.tri], rgba, codes, constant, flags,
                  depth_test, fb.color.reshape(-1, 4), fb.depth.reshape(-1))


NONE = Method(
    "none", "No blending: every fragment replaces the stored one (depth test as set).",
    order=submission_order, software=draw_ordered, gl=IN_ORDER,
    order_independent=False, exact=False, blend_states="none")

ORDERED = Method(
    "ordered", "OpenGL blending in submission order, depth test and depth writes as set.",
    order=submission_order, software=draw_ordered, gl=IN_ORDER,
    order_independent=False, exact=False, blend_states="any")
