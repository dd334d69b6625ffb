"""Sutherland-Hodgman clipping in homogeneous clip space, iterative (the kernel is in ``clip``)."""

from softrender.algorithms.variants import ClipAlgorithm, register
from softrender.pipeline.clip import clip_triangles


def clip(clip_positions, indices, width, height):
    return clip_triangles(clip_positions, indices)


register("clip", ClipAlgorithm("sutherland_hodgman", clip,
                               "iterative Sutherland-Hodgman against the six planes of the view volume"))
