"""OpenGL's diamond-exit rule, as Mesa's llvmpipe rasterizes it.

The rule (OpenGL 4.6, 14.5.1): each pixel owns the diamond
``|x - xc| + |y - yc| < 1/2`` around its centre; a segment from a to b lights
the pixels whose diamond it *leaves*: those it crosses, except the one
holding b if b lies inside that pixel's diamond. So of two segments joined at
a vertex the joint pixel is drawn once, and a line is one pixel per column
along its major axis (per row for a steep line).

The way a rasterizer does it (llvmpipe's ``lp_setup_line.c``, whose choices
at every tie this module follows; ``tests/glref/test_lines.py`` checks them
against it pixel for pixel): the segment becomes a parallelogram one pixel
thick along the minor axis, rasterized with the triangles' edge functions
and fill rule; it lights exactly one pixel per major-axis column between
its ends. Each end is then decided by the diamond test:

- the start pixel is drawn when ``a`` lies inside its diamond, or when the
  segment, leaving ``a`` towards b, exits the diamond (tested by where it
  crosses the column's centre line);
- the end pixel is drawn only when ``b`` lies outside its diamond and the
  segment entered that diamond before reaching b;

and where the parallelogram would cover the end column differently, its end
is moved along the line to the column's boundary (``x_c -+ 1/2``).
The arithmetic is single precision, as in the driver, and the parallelogram's
corners are snapped to 1/256 pixel (8 sub-pixel bits). The choices are
those of the Mesa this project is tested on (22.3); later versions decide
what the unmoved parallelogram covers at an end slightly differently. The
parallelogram's rasterization (``_fill_quad``) is given; the decisions at
the ends are the algorithm.
"""

import math

import numba as nb
import numpy as np

from softrender.algorithms.lines import line_stream
from softrender.algorithms.variants import LineAlgorithm, register

F32 = np.float32
HALF = F32(0.5)
ZERO = F32(0.0)
ONE = F32(1.0)


@nb.njit(cache=True, nogil=True, inline="always")
def _pos(v):
    """The sign test of the rule: True for v >= 0 (so for -0.0 too)."""
    return v >= ZERO


@nb.njit(cache=True, nogil=True, inline="always")
def _snap(v):
    """A window coordinate in 1/256 pixel, on the grid whose origin is the centre of pixel 0 (round half away)."""
    f = F32(256.0) * (v - HALF)
    return int(f + HALF) if f >= ZERO else int(f - HALF)


@nb.njit(cache=True, nogil=True, inline="always")
def _inside(xs, ys, sx, sy):
    """Whether sample (sx, sy) (1/256 pixel) lies in the clockwise quad ``xs``, ``ys``, ties by the fill rule.

    A quad turned anticlockwise (an end moved past the other) contains nothing.
    """
    for i in range(4):
        j = (i + 1) % 4
        a = ys[j] - ys[i]  # the edge function of a clockwise edge, positive inside
        b = xs[i] - xs[j]
        e = a * (sx - xs[i]) + b * (sy - ys[i])
        if e < 0 or (e == 0 and not (a > 0 or (a == 0 and b > 0))):
            return False
    return True


@nb.njit(cache=True, nogil=True, inline="always")
def _fill_quad(xs, ys, x_major, px, py, cov):
    """The samples inside the quad: along its major axis, the few nearest its lower (or left) side."""
    n = 0
    u, v = (xs, ys) if x_major else (ys, xs)  # u along the major axis
    lo, hi = min(u[0], u[1], u[2], u[3]), max(u[0], u[1], u[2], u[3])
    if u[1] == u[0]:
        return 0
    for i in range(-((-lo) // 256), hi // 256 + 1):
        side = v[0] + (i * 256 - u[0]) * (v[1] - v[0]) / (u[1] - u[0])  # the lower side at this sample
        k0 = int(math.floor(side / 256.0))
        for k in range(k0 - 1, k0 + 3):
            sx, sy = (i, k) if x_major else (k, i)
            if _inside(xs, ys, sx * 256, sy * 256):
                px[n], py[n], cov[n] = sx, sy, 1.0
                n += 1
    return n


@nb.njit(cache=True, nogil=True)
def diamond_pixels(ax, ay, bx, by, width, height, px, py, cov):
    """The pixels the segment (ax, ay) -> (bx, by) exits, by the diamond-exit rule; returns their number."""
    ### BEGIN SOLUTION
    x1, y1, x2, y2 = F32(ax), F32(ay), F32(bx), F32(by)
    dx, dy = x1 - x2, y1 - y2  # from the end towards the start
    if dx == ZERO and dy == ZERO:
        return 0
    # Where each end point lies in its pixel, from the centre: in [-1/2, 1/2).
    x1d, y1d = x1 - np.floor(x1) - HALF, y1 - np.floor(y1) - HALF
    x2d, y2d = x2 - np.floor(x2) - HALF, y2 - np.floor(y2) - HALF
    x_major = abs(dx) >= abs(dy)
    if x_major:
        slope = dy / dx
        if y2d == -HALF and dy < ZERO:
            y2d = HALF
        if abs(x1d) + abs(y1d) < HALF:  # the start inside its diamond
            draw_start = True
        elif _pos(x1d) == _pos(-dx):  # beyond the centre: it leaves the pixel without crossing the diamond
            draw_start = False
        elif _pos(-y1d) != _pos(dy):
            draw_start = True
        else:  # where it crosses the column's centre line
            cross = (y1 - np.floor(y1)) + x1d * slope
            draw_start = ZERO < cross < ONE
        if abs(x2d) + abs(y2d) < HALF:  # the end inside its diamond: not drawn
            draw_end = False
        elif _pos(x2d) != _pos(-dx):
            draw_end = False
        elif _pos(-y2d) == _pos(dy):
            draw_end = True
        else:
            cross = (y2 - np.floor(y2)) + x2d * slope
            draw_end = ZERO < cross < ONE
        # What the unmoved parallelogram covers at each end, and the column boundary to move an end to.
        covers_start = _pos(-x1d) != _pos(dx)
        covers_end = _pos(x2d) == _pos(-dx) or x2d == ZERO
        boundary = HALF if dx >= ZERO else -HALF
        d1 = x1d if covers_start == draw_start else boundary
        d2 = x2d if covers_end == draw_end else boundary
        o1, o2 = d1 - x1d, d2 - x2d  # how far each end moves along x
        # Corners, clockwise: right end below, left end below, left end above, right end above.
        r_x, r_y, r_o, l_x, l_y, l_o = (x1, y1, o1, x2, y2, o2) if dx >= ZERO else (x2, y2, o2, x1, y1, o1)
        xs = np.array([_snap(r_x + r_o), _snap(l_x + l_o), _snap(l_x + l_o), _snap(r_x + r_o)])
        ys = np.array([_snap(r_y + r_o * slope) - 128, _snap(l_y + l_o * slope) - 128,
                       _snap(l_y + l_o * slope) + 128, _snap(r_y + r_o * slope) + 128])
    else:
        slope = dx / dy
        if x2d == -HALF and dx < ZERO:
            x2d = HALF
        if abs(x1d) + abs(y1d) < HALF:
            draw_start = True
        elif _pos(-y1d) == _pos(dy):
            draw_start = False
        elif _pos(x1d) != _pos(-dx):
            draw_start = True
        else:
            cross = (x1 - np.floor(x1)) + y1d * slope
            draw_start = ZERO < cross < ONE
        if abs(x2d) + abs(y2d) < HALF:
            draw_end = False
        elif _pos(-y2d) != _pos(dy):
            draw_end = False
        elif _pos(x2d) == _pos(-dx):
            draw_end = True
        else:
            cross = (x2 - np.floor(x2)) + y2d * slope
            draw_end = ZERO <= cross < ONE  # closed at 0 here: llvmpipe's choice
        covers_start = _pos(y1d) == _pos(dy)
        covers_end = _pos(-y2d) == _pos(dy) or y2d == ZERO
        boundary = HALF if dy > ZERO else -HALF
        d1 = y1d if covers_start == draw_start else boundary
        d2 = y2d if covers_end == draw_end else boundary
        o1, o2 = d1 - y1d, d2 - y2d  # how far each end moves along y
        # Corners, clockwise: lower end left, upper end left, upper end right, lower end right.
        b_x, b_y, b_o, t_x, t_y, t_o = (x1, y1, o1, x2, y2, o2) if dy <= ZERO else (x2, y2, o2, x1, y1, o1)
        xs = np.array([_snap(b_x + b_o * slope) - 128, _snap(t_x + t_o * slope) - 128,
                       _snap(t_x + t_o * slope) + 128, _snap(b_x + b_o * slope) + 128])
        ys = np.array([_snap(b_y + b_o), _snap(t_y + t_o), _snap(t_y + t_o), _snap(b_y + b_o)])
    return _fill_quad(xs, ys, x_major, px, py, cov)
    ### END SOLUTION


def stream(tris, edges, bound, cap):
    return line_stream(diamond_pixels, tris, edges, bound, cap)


register("line", LineAlgorithm("diamond", stream,
                               "OpenGL's diamond-exit rule as llvmpipe draws it: GL's lines, pixel for pixel"))
