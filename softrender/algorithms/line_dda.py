"""The digital differential analyser (DDA): step the major axis, add the slope to the minor one.

With the end points in pixel-centre coordinates (``u = x - 1/2``, so pixel
``i`` is centred on ``u = i``), the line crosses ``steps`` pixel columns
along its major axis (the one it changes more along). From the column of
the first end point to that of the second, each step moves one pixel along
the major axis and adds the slope ``m`` (at most 1 in size) to the minor
coordinate, which is rounded to the nearest pixel::

    x = round(u0);  y = v0 + (x - u0) * m
    repeat steps + 1 times:  plot(x, round(y));  x += 1;  y += m

Floating-point increments rather than an integer error term: the same pixels
as the midpoint algorithm up to rounding at exact half-way points.
"""

import math

import numba as nb

from softrender.algorithms.lines import line_stream
from softrender.algorithms.variants import LineAlgorithm, register


@nb.njit(cache=True, nogil=True)
def dda_pixels(ax, ay, bx, by, width, height, px, py, cov):
    """The DDA's pixels from (ax, ay) to (bx, by), both end pixels included; returns their number."""
    ### BEGIN SOLUTION
    u0, v0, u1, v1 = ax - 0.5, ay - 0.5, bx - 0.5, by - 0.5  # pixel centres on integers
    steep = abs(v1 - v0) > abs(u1 - u0)
    if steep:  # walk along y: swap the roles of the axes
        u0, v0, u1, v1 = v0, u0, v1, u1
    if u0 == u1 and v0 == v1:
        return 0
    m = (v1 - v0) / (u1 - u0)
    step = 1 if u1 >= u0 else -1
    x = int(math.floor(u0 + 0.5))
    x_end = int(math.floor(u1 + 0.5))
    y = v0 + (x - u0) * m
    n = 0
    while True:
        yi = int(math.floor(y + 0.5))
        if steep:  # (kept in the window: an edge on its right or top side is in it)
            px[n], py[n] = min(max(yi, 0), width - 1), min(max(x, 0), height - 1)
        else:
            px[n], py[n] = min(max(x, 0), width - 1), min(max(yi, 0), height - 1)
        cov[n] = 1.0
        n += 1
        if x == x_end:
            break
        x += step
        y += step * m
    return n
    ### END SOLUTION


def stream(tris, edges, bound, cap):
    return line_stream(dda_pixels, tris, edges, bound, cap)


register("line", LineAlgorithm("dda", stream, "the digital differential analyser: one pixel per step along the major "
                                               "axis, the slope added to the other"))
