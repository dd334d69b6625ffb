"""``weighted``: McGuire and Bavoil's weighted blended order-independent transparency (2013), approximate.

Every transparent fragment adds its premultiplied colour times a weight of
its depth (equation 7) to a sum, and multiplies a revealage by ``1 - alpha``;
one resolve per pixel blends the weighted average over the opaque colour
(``softrender.pipeline.merge.weighted_resolve``). The *over* operator is
assumed, and the result is an approximation of the exact one.
"""

from __future__ import annotations

from softrender.pipeline.merge import weighted_resolve
from softrender.transparency.common import opaque_first, transparent_fragments
from softrender.transparency.registry import Method


def draw_weighted(scene, draws, order, fb) -> None:
    """Weighted blended order-independent transparency (McGuire and Bavoil 2013), approximate."""
    b, frags, rgba = transparent_fragments(scene, draws, order, fb)
    cam = scene.camera
    weighted_resolve(frags.band_start, frags.pixel, frags.depth, rgba, cam.near, cam.far, fb.color.reshape(-1, 4))


WEIGHTED = Method(
    "weighted", "McGuire and Bavoil's weighted blended OIT (equation 7 weights): a depth-weighted average of the "
                "transparent fragments over the opaque colour, approximate.",
    order=opaque_first, software=draw_weighted, gl="weighted",
    order_independent=True, exact=False, blend_states="over")
