"""Xiaolin Wu's anti-aliased lines (1991): each column's coverage split between two pixels.

In pixel-centre coordinates (``u = x - 1/2``), walk the major axis one column
at a time. The line's minor coordinate ``y`` at the column centre falls
between two pixel centres ``floor(y)`` and ``floor(y) + 1``; the first gets
coverage ``1 - frac(y)``, the second ``frac(y)``. That is the exact overlap of
a line one pixel thick along its minor axis (the way OpenGL measures the
width of its aliased lines) with the two pixels at the column centre::

    plot(x, floor(y), 1 - frac(y));  plot(x, floor(y) + 1, frac(y));  y += m

The two end columns are only partly covered: their coverage is scaled by
the fraction of the column the segment spans (``xgap``), with ``y`` taken at
the column centre. Coverage becomes the fragment's alpha (``FragmentStream.
coverage`` multiplies the shaded alpha), so the line is blended over what is
behind it: these draws take the blended, in-order path.
"""

import math

import numba as nb

from softrender.algorithms.lines import line_stream
from softrender.algorithms.variants import LineAlgorithm, register


@nb.njit(cache=True, nogil=True, inline="always")
def _plot(px, py, cov, n, x, y, c, steep):
    if steep:
        px[n], py[n] = y, x
    else:
        px[n], py[n] = x, y
    cov[n] = c
    return n + 1


@nb.njit(cache=True, nogil=True)
def wu_pixels(ax, ay, bx, by, width, height, px, py, cov):
    """Wu's pixels from (ax, ay) to (bx, by) with their coverage in [0, 1]; returns their number."""
    ### BEGIN SOLUTION
    u0, v0, u1, v1 = ax - 0.5, ay - 0.5, bx - 0.5, by - 0.5  # pixel centres on integers
    steep = abs(v1 - v0) > abs(u1 - u0)
    if steep:
        u0, v0, u1, v1 = v0, u0, v1, u1
    if u0 > u1:  # walk left to right
        u0, v0, u1, v1 = u1, v1, u0, v0
    du = u1 - u0
    if du == 0.0:
        return 0  # a point: no line
    m = (v1 - v0) / du
    n = 0
    c0 = int(math.floor(u0 + 0.5))  # the end points' columns
    c1 = int(math.floor(u1 + 0.5))
    if c0 == c1:  # both ends in one column: its covered part, at the segment's middle
        y = v0 + (0.5 * (u0 + u1) - u0) * m
        yi = int(math.floor(y))
        f = y - yi
        n = _plot(px, py, cov, n, c0, yi, (1.0 - f) * du, steep)
        return _plot(px, py, cov, n, c0, yi + 1, f * du, steep)
    # First column: covered from u0 to its right edge.
    gap = c0 + 0.5 - u0
    y = v0 + (c0 - u0) * m
    yi = int(math.floor(y))
    f = y - yi
    n = _plot(px, py, cov, n, c0, yi, (1.0 - f) * gap, steep)
    n = _plot(px, py, cov, n, c0, yi + 1, f * gap, steep)
    # Interior columns: fully spanned.
    y += m
    for x in range(c0 + 1, c1):
        yi = int(math.floor(y))
        f = y - yi
        n = _plot(px, py, cov, n, x, yi, 1.0 - f, steep)
        n = _plot(px, py, cov, n, x, yi + 1, f, steep)
        y += m
    # Last column: covered from its left edge to u1.
    gap = u1 - (c1 - 0.5)
    y = v0 + (c1 - u0) * m
    yi = int(math.floor(y))
    f = y - yi
    n = _plot(px, py, cov, n, c1, yi, (1.0 - f) * gap, steep)
    return _plot(px, py, cov, n, c1, yi + 1, f * gap, steep)
    ### END SOLUTION


def stream(tris, edges, bound, cap):
    return line_stream(wu_pixels, tris, edges, bound, cap, antialiased=True)


register("line", LineAlgorithm("wu", stream, "Xiaolin Wu's anti-aliased lines: each column's coverage split between "
                                              "two pixels, as alpha (blended)", antialiased=True))
