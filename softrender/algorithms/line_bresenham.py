"""Bresenham's line algorithm for the triangle edges of ``mode = "line"`` (the kernel is in ``rasterize``)."""

from ..rasterize import line_stream
from ..variants import LineAlgorithm, register

register("line", LineAlgorithm("bresenham", line_stream,
                               "Bresenham's integer midpoint algorithm between the pixels holding the end points"))
