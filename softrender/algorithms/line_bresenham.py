"""Bresenham's line algorithm (1965): integer steps between the pixels holding the end points.

The segment runs from the pixel holding its first end point to the pixel
holding its second, both drawn (kept in the window). Along the major axis
every step moves one pixel; an integer error term, the doubled distance of
the ideal line from the pixel centre in units of the minor axis, decides when
the minor axis steps too::

    dx = |x1 - x0|,  dy = -|y1 - y0|,  err = dx + dy
    loop:  plot(x, y);  stop at (x1, y1)
           e2 = 2 err
           if e2 >= dy:  err += dy; x += sx
           if e2 <= dx:  err += dx; y += sy

No multiplication or division, all octants with the signs ``sx``, ``sy``.
"""

import math

import numba as nb

from softrender.algorithms.lines import line_stream
from softrender.algorithms.variants import LineAlgorithm, register


@nb.njit(cache=True, nogil=True)
def bresenham_pixels(ax, ay, bx, by, width, height, px, py, cov):
    """The pixels from the one holding (ax, ay) to the one holding (bx, by); returns their number."""
    ### BEGIN SOLUTION
    # The pixels holding the end points, kept in the window (an end on its right or top side is in it).
    x, y = min(max(int(math.floor(ax)), 0), width - 1), min(max(int(math.floor(ay)), 0), height - 1)
    xb, yb = min(max(int(math.floor(bx)), 0), width - 1), min(max(int(math.floor(by)), 0), height - 1)
    dx = abs(xb - x)
    dy = -abs(yb - y)
    sx = 1 if x < xb else -1
    sy = 1 if y < yb else -1
    err = dx + dy
    n = 0
    while True:
        px[n] = x
        py[n] = y
        cov[n] = 1.0
        n += 1
        if x == xb and y == yb:
            break
        e2 = 2 * err
        if e2 >= dy:  # step along x
            err += dy
            x += sx
        if e2 <= dx:  # step along y
            err += dx
            y += sy
    return n
    ### END SOLUTION


def stream(tris, edges, bound, cap):
    return line_stream(bresenham_pixels, tris, edges, bound, cap)


register("line", LineAlgorithm("bresenham", stream,
                               "Bresenham's integer midpoint algorithm between the pixels holding the end points"))
