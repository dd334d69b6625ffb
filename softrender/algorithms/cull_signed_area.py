"""Culling by the sign of the snapped window-space area (the rule is in ``cull``)."""

from softrender.pipeline.cull import cull_mask
from softrender.algorithms.variants import CullAlgorithm, register


def mask(screen, clip, mode):
    return cull_mask(screen.area2, mode)


register("cull", CullAlgorithm("signed_area", mask, "the sign of the triangle's area after snapping"))
