"""Edge functions in fixed point (barycentric coordinates), the foundation's rasterizer (in ``rasterize``)."""

from softrender.algorithms.variants import FillAlgorithm, register
from softrender.pipeline.rasterize import fragment_stream, rasterize_fill

register("fill", FillAlgorithm("barycentric", rasterize_fill, fragment_stream,
                               "edge functions with 8 sub-pixel bits, evaluated over each row's covered span"))
