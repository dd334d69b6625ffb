"""Culling by the sign of the snapped window-space area (the rule is in ``cull``)."""

from softrender.algorithms.variants import CullAlgorithm, register
from softrender.pipeline.cull import cull_mask


def mask(screen, clip, mode):
    return cull_mask(screen.area2, mode)


register("cull", CullAlgorithm("signed_area", mask, "the sign of the triangle's area after snapping"))
