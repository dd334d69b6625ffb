"""Weiler-Atherton clipping in screen space against the viewport rectangle.

Two steps per triangle that crosses a plane of the view volume:

1. **Near and far planes, in clip space.** ``z >= -w`` (which also removes
   every point with ``w <= 0`` for a perspective projection, so the divide
   that follows is safe; a third pass ``w > 0`` makes sure of it for any clip
   coordinates) and ``z <= w``, one Sutherland-Hodgman pass each: a convex
   polygon ``P`` of at most six vertices, with weights on the source
   triangle and edge flags.
2. **The viewport rectangle, in screen space.** ``P`` is divided by ``w`` and
   mapped to the window, then clipped against ``R = [0, W] x [0, H]`` the
   Weiler-Atherton way: walk the subject polygon's boundary; keep what lies in
   ``R``; where the boundary leaves ``R`` (an *exit*), follow ``R``'s boundary
   instead, in the subject's sense of rotation, up to the point where the
   subject comes back in (the next *entry*), taking ``R``'s corners passed on
   the way. Both polygons are convex, so one walk gives the one result.

The special cases, each handled by construction:

- which part of each subject edge lies in ``R`` comes from Liang-Barsky on
  the *closed* rectangle (``t0 <= t1`` in [0, 1]), so a vertex on the border,
  an edge along the border and an edge through a corner are all inside, and
  an intersection point is put exactly on the side it crosses; a vertex
  within rounding (1e-10 of the window's size) of a side is put on it, so an
  edge along a side stays on it whatever the clip-space arithmetic did;
- an entry or exit at a vertex is that vertex, never a second copy of it;
  a boundary that only touches ``R`` at a point is an exit there;
- corners are those strictly between an exit and the next entry along ``R``'s
  boundary, so a subject vertex on a corner is not doubled; an exit and entry
  at the same point (to rounding) take all four corners only if ``R`` lies
  inside the subject (all four corners do);
- a subject that never meets ``R``'s boundary is either inside it (kept
  whole), around it (``R`` itself) or outside (nothing);
- a triangle that is really a line (zero or almost zero area, so no sense of
  rotation to walk ``R`` in) keeps the parts of its boundary inside ``R``
  and never walks along ``R``: it encloses no corner.

Back to clip space: a point on subject edge ``a -> b`` at screen parameter
``s`` lies at clip parameter ``t = (s / w_b) / ((1 - s) / w_a + s / w_b)``; a
corner of ``R`` has screen barycentrics ``l`` on a triangle of ``P``, and
perspective-correct weights ``q_i = (l_i / w_i) / sum_j (l_j / w_j)`` (exact
for any point of the triangle's plane). Edge flags: a piece of a subject edge
keeps its flag, the legs along ``R`` and the fan's diagonals are not edges
of the source triangle.
"""

import numba as nb
import numpy as np

from softrender.algorithms.variants import ClipAlgorithm, compiled, register
from softrender.pipeline.clip import ClippedTriangles, clip_with, drop_repeats, fan

MAX_SUBJECT = 8   # a triangle cut by the near and far planes has at most 5 corners
MAX_OUT = 24      # every subject edge gives at most two points, plus R's four corners


@nb.njit(cache=True, nogil=True)
def _near_far(tri, poly, wts, flags):
    """Clip the triangle against ``z >= -w`` and ``z <= w`` (Sutherland-Hodgman); returns the corner count."""
    ### BEGIN SOLUTION
    n = 3
    for i in range(3):
        poly[i] = tri[i]
        wts[i, :] = 0.0
        wts[i, i] = 1.0
        flags[i] = True
    tmp_p = np.empty_like(poly)
    tmp_w = np.empty_like(wts)
    tmp_f = np.empty_like(flags)
    w_min = 1e-12 * max(abs(tri[0, 3]), abs(tri[1, 3]), abs(tri[2, 3]))
    for plane in range(3):  # near: w + z >= 0, far: w - z >= 0, and w > 0 for clip coordinates
        m = 0                # that do not come from a perspective projection (which has w >= near there)
        for i in range(n):
            j = (i + 1) % n
            if plane == 2:
                da, db = poly[i, 3] - w_min, poly[j, 3] - w_min
            else:
                sign = 1.0 if plane == 0 else -1.0
                da = poly[i, 3] + sign * poly[i, 2]
                db = poly[j, 3] + sign * poly[j, 2]
            if da >= 0.0:  # kept (a vertex on the plane where the polygon leaves: its next edge is the plane's)
                tmp_p[m], tmp_w[m], tmp_f[m] = poly[i], wts[i], flags[i] and not (da == 0.0 and db < 0.0)
                m += 1
            if (da > 0.0 and db < 0.0) or (da < 0.0 and db > 0.0):
                t = da / (da - db)
                tmp_p[m] = poly[i] + t * (poly[j] - poly[i])
                tmp_w[m] = wts[i] + t * (wts[j] - wts[i])
                tmp_f[m] = flags[i] if da < 0.0 else False
                m += 1
        n = m
        poly[:n] = tmp_p[:n]
        wts[:n] = tmp_w[:n]
        flags[:n] = tmp_f[:n]
        if n < 3:
            return 0
    return n
    ### END SOLUTION


@nb.njit(cache=True, nogil=True)
def _liang_barsky(ax, ay, bx, by, width, height):
    """The part ``[t0, t1]`` of segment a -> b inside the closed rectangle, the sides it enters and leaves by.

    Returns ``(t0, t1, side0, side1)``; ``t0 > t1`` when it misses. Sides: 0 left
    (x = 0), 1 right (x = W), 2 bottom (y = 0), 3 top (y = H); -1 when the part
    starts (ends) at a (b) itself.
    """
    ### BEGIN SOLUTION
    t0, t1 = 0.0, 1.0
    side0, side1 = -1, -1
    dx, dy = bx - ax, by - ay
    for side in range(4):
        if side == 0:
            p, q = -dx, ax           # x >= 0
        elif side == 1:
            p, q = dx, width - ax    # x <= W
        elif side == 2:
            p, q = -dy, ay           # y >= 0
        else:
            p, q = dy, height - ay   # y <= H
        if p == 0.0:
            if q < 0.0:
                return 1.0, 0.0, -1, -1  # parallel to this side and outside it
        elif p < 0.0:
            r = q / p
            if r > t0:
                t0, side0 = r, side
        else:
            r = q / p
            if r < t1:
                t1, side1 = r, side
    return t0, t1, side0, side1
    ### END SOLUTION


@nb.njit(cache=True, nogil=True, inline="always")
def _on_side(ax, ay, bx, by, t, side, width, height):
    """The point at t on a -> b, put exactly on ``side`` when it lies on one (and never outside R)."""
    x, y = ax + t * (bx - ax), ay + t * (by - ay)
    if side == 0:
        x = 0.0
    elif side == 1:
        x = width
    elif side == 2:
        y = 0.0
    elif side == 3:
        y = height
    return min(max(x, 0.0), width), min(max(y, 0.0), height)


@nb.njit(cache=True, nogil=True)
def _perimeter(x, y, width, height):
    """Where a point of R's boundary lies along it, counter-clockwise from corner (0, 0)."""
    d = np.array([y, width - x, height - y, x])  # distance to the bottom, right, top, left side
    k = np.argmin(d)
    if k == 0:
        return x
    if k == 1:
        return width + y
    if k == 2:
        return width + height + (width - x)
    return 2.0 * width + height + (height - y)


@nb.njit(cache=True, nogil=True)
def _inside_subject(sx, sy, n, orient, x, y):
    """Whether (x, y) lies in the convex subject polygon (closed, up to rounding)."""
    scale = 1.0
    for i in range(n):
        scale = max(scale, abs(sx[i]), abs(sy[i]))
    for i in range(n):
        j = (i + 1) % n
        c = (sx[j] - sx[i]) * (y - sy[i]) - (sy[j] - sy[i]) * (x - sx[i])
        if orient * c < -1e-12 * scale * scale:
            return False
    return True


@nb.njit(cache=True, nogil=True)
def _contains_window(sx, sy, n, orient, width, height):
    """Whether R lies in the subject: all four of its corners do (both are convex)."""
    return (_inside_subject(sx, sy, n, orient, 0.0, 0.0) and _inside_subject(sx, sy, n, orient, width, 0.0)
            and _inside_subject(sx, sy, n, orient, width, height) and _inside_subject(sx, sy, n, orient, 0.0, height))


VERTEX, ON_EDGE, CORNER = 0, 1, 2


@nb.njit(cache=True, nogil=True)
def _walk(lam_from, lam_to, orient, around, width, height, kind, px, py, along, m):
    """Append R's corners met going along R's boundary from one point to another, in the subject's sense.

    Corners strictly between the two are appended from ``m``. Two points that
    are one to rounding make a walk of nothing, or all the way round when
    ``around`` (R lies in the subject). Returns the count.
    """
    ### BEGIN SOLUTION
    total = 2.0 * (width + height)
    cx = (0.0, width, width, 0.0)
    cy = (0.0, 0.0, height, height)
    lam = (0.0, width, width + height, 2.0 * width + height)  # the corners, counter-clockwise
    span = ((lam_to - lam_from) if orient > 0 else (lam_from - lam_to)) % total
    if span < 1e-9 * total or span > (1.0 - 1e-9) * total:
        span = total if around else 0.0
    gaps = np.empty(4)
    for c in range(4):
        gaps[c] = ((lam[c] - lam_from) if orient > 0 else (lam_from - lam[c])) % total
    for c in np.argsort(gaps):  # in the order the walk meets them
        if 0.0 < gaps[c] < span:
            kind[m], px[m], py[m], along[m] = CORNER, cx[c], cy[c], False
            m += 1
    return m
    ### END SOLUTION


@nb.njit(cache=True, nogil=True)
def _clip_subject(sx, sy, n, width, height, kind, edge, param, px, py, along):
    """Weiler-Atherton: the subject polygon (window coordinates) clipped to R, as a list of points.

    Point ``i`` is a subject vertex (``kind`` VERTEX, vertex ``edge[i]``), a point
    on subject edge ``edge[i]`` at screen parameter ``param[i]`` (ON_EDGE: an
    entry or an exit), or a corner of R (CORNER) at ``px[i], py[i]``;
    ``along[i]`` says whether the output edge from it runs along its subject
    edge (else along R). Returns the number of points.
    """
    ### BEGIN SOLUTION
    # The subject's sense of rotation; 0 for a line, which has no inside to walk R around.
    # It is trusted when the area stands clear of the rounding of coordinates of this size.
    area2 = 0.0
    extent = 0.0
    size = max(width, height)
    for i in range(n):
        j = (i + 1) % n
        area2 += (sx[i] - sx[0]) * (sy[j] - sy[0]) - (sx[j] - sx[0]) * (sy[i] - sy[0])
        extent = max(extent, abs(sx[i] - sx[0]), abs(sy[i] - sy[0]))
        size = max(size, abs(sx[i]), abs(sy[i]))
    orient = 0
    if abs(area2) > 1e-9 * size * extent:
        orient = 1 if area2 > 0.0 else -1
    # The part of every subject edge inside R.
    t0, t1 = np.empty(n), np.empty(n)
    side0, side1 = np.empty(n, np.int64), np.empty(n, np.int64)
    for i in range(n):
        j = (i + 1) % n
        t0[i], t1[i], side0[i], side1[i] = _liang_barsky(sx[i], sy[i], sx[j], sy[j], width, height)
    # Entries and exits. An edge enters where its part starts past its first vertex, or at a vertex the
    # edge before did not reach; it leaves where its part ends before its second vertex, or at a vertex
    # the edge after does not start from (rounding can put one vertex inside for one edge only).
    enters = np.zeros(n, np.bool_)
    leaves = np.zeros(n, np.bool_)
    start = -1
    meets = False
    for i in range(n):
        h, j = (i - 1) % n, (i + 1) % n
        if t0[i] > t1[i]:
            continue
        meets = True
        enters[i] = t0[i] > 0.0 or not (t0[h] <= t1[h] and t1[h] == 1.0)
        leaves[i] = t1[i] < 1.0 or not (t0[j] <= t1[j] and t0[j] == 0.0)
        if start < 0 and enters[i]:
            start = i
    m = 0
    if start < 0:
        if meets:  # never entering yet inside: the subject lies in R
            for i in range(n):
                kind[m], edge[m], param[m], px[m], py[m], along[m] = VERTEX, i, 0.0, sx[i], sy[i], True
                m += 1
        elif orient != 0 and _contains_window(sx, sy, n, orient, width, height):
            m = _walk(0.0, 0.0, orient, True, width, height, kind, px, py, along, 0)  # R lies in the subject
            # ... starting from corner (0, 0) itself, which the walk leaves out
            for i in range(m, 0, -1):
                kind[i], px[i], py[i], along[i] = kind[i - 1], px[i - 1], py[i - 1], along[i - 1]
            kind[0], px[0], py[0], along[0] = CORNER, 0.0, 0.0, False
            m += 1
        return m
    around = orient != 0 and _contains_window(sx, sy, n, orient, width, height)
    pending = False  # an exit still waiting for the next entry
    exit_lam = 0.0
    first_lam = 0.0
    for k in range(n):
        i = (start + k) % n
        if t0[i] > t1[i]:
            continue  # wholly outside R
        j = (i + 1) % n
        if t0[i] > 0.0:  # the part starts on R's boundary
            x, y = _on_side(sx[i], sy[i], sx[j], sy[j], t0[i], side0[i], width, height)
            kind[m], edge[m], param[m] = ON_EDGE, i, t0[i]
        else:  # at the vertex
            x, y = sx[i], sy[i]
            kind[m], edge[m], param[m] = VERTEX, i, 0.0
        if enters[i]:
            lam = _perimeter(x, y, width, height)
            if k == 0:
                first_lam = lam
            elif pending and orient != 0:
                m0 = m
                m = _walk(exit_lam, lam, orient, around, width, height, kind, px, py, along, m)
                if m > m0:  # the corners went in first: this point comes after them
                    kind[m], edge[m], param[m] = (ON_EDGE, i, t0[i]) if t0[i] > 0.0 else (VERTEX, i, 0.0)
            pending = False
            if t0[i] == 1.0 and not leaves[i]:
                continue  # entering at the edge's end vertex, which the next edge starts from
        px[m], py[m] = x, y
        along[m] = t1[i] > t0[i]
        m += 1
        if leaves[i]:
            if t1[i] > t0[i]:
                x, y = _on_side(sx[i], sy[i], sx[j], sy[j], t1[i], side1[i], width, height)
                kind[m], edge[m], param[m], px[m], py[m], along[m] = ON_EDGE, i, t1[i], x, y, False
                m += 1
            else:  # a part of one point is its own exit
                along[m - 1] = False
            exit_lam = _perimeter(px[m - 1], py[m - 1], width, height)
            pending = True
    if pending and orient != 0:
        m = _walk(exit_lam, first_lam, orient, around, width, height, kind, px, py, along, m)
    return m
    ### END SOLUTION


@nb.njit(cache=True, nogil=True)
def _kernel(tri_clip, width, height):
    m = tri_clip.shape[0]
    cap = m * (MAX_OUT - 2)
    out_clip = np.empty((cap, 3, 4))
    out_w = np.empty((cap, 3, 3))
    out_src = np.empty(cap, np.int64)
    out_edges = np.empty((cap, 3), np.bool_)
    poly = np.empty((MAX_SUBJECT, 4))
    wts = np.empty((MAX_SUBJECT, 3))
    flags = np.empty(MAX_SUBJECT, np.bool_)
    sx, sy, iw = np.empty(MAX_SUBJECT), np.empty(MAX_SUBJECT), np.empty(MAX_SUBJECT)
    kind, edge = np.empty(MAX_OUT, np.int64), np.empty(MAX_OUT, np.int64)
    param, px, py = np.empty(MAX_OUT), np.empty(MAX_OUT), np.empty(MAX_OUT)
    along = np.empty(MAX_OUT, np.bool_)
    o_poly, o_wts, o_flags = np.empty((MAX_OUT, 4)), np.empty((MAX_OUT, 3)), np.empty(MAX_OUT, np.bool_)
    k = 0
    for t in range(m):
        n = drop_repeats(poly, wts, flags, _near_far(tri_clip[t], poly, wts, flags))
        if n < 3:
            continue
        eps = 1e-10 * max(width, height)
        for i in range(n):  # to the window; a vertex on a side up to rounding is put on it
            iw[i] = 1.0 / poly[i, 3]
            sx[i] = (poly[i, 0] * iw[i] + 1.0) * (0.5 * width)
            sy[i] = (poly[i, 1] * iw[i] + 1.0) * (0.5 * height)
            for v, side in ((sx, 0.0), (sx, width), (sy, 0.0), (sy, height)):
                if abs(v[i] - side) <= eps:
                    v[i] = side
        q = _clip_subject(sx, sy, n, width, height, kind, edge, param, px, py, along)
        # The largest triangle of the subject's fan, for corners of R.
        best, best_area = 1, -1.0
        for i in range(1, n - 1):
            a = abs((sx[i] - sx[0]) * (sy[i + 1] - sy[0]) - (sx[i + 1] - sx[0]) * (sy[i] - sy[0]))
            if a > best_area:
                best, best_area = i, a
        # Back to clip space, leaving out a point equal to the one after it.
        r = 0
        for p in range(q):
            nxt = (p + 1) % q
            if q > 1 and px[p] == px[nxt] and py[p] == py[nxt]:
                continue
            e = edge[p]
            if kind[p] == VERTEX:
                o_poly[r], o_wts[r] = poly[e], wts[e]
                o_flags[r] = along[p] and flags[e]
            elif kind[p] == ON_EDGE:
                f = (e + 1) % n
                s = param[p]  # screen parameter to clip-space parameter: perspective-correct
                tt = s * iw[f] / ((1.0 - s) * iw[e] + s * iw[f])
                o_poly[r] = poly[e] + tt * (poly[f] - poly[e])
                o_wts[r] = wts[e] + tt * (wts[f] - wts[e])
                o_flags[r] = along[p] and flags[e]
            else:  # a corner: perspective-correct barycentrics on the fan triangle (0, best, best + 1)
                a, b = best, best + 1
                det = (sx[a] - sx[0]) * (sy[b] - sy[0]) - (sx[b] - sx[0]) * (sy[a] - sy[0])
                if det == 0.0:
                    continue
                la = ((px[p] - sx[0]) * (sy[b] - sy[0]) - (sx[b] - sx[0]) * (py[p] - sy[0])) / det
                lb = ((sx[a] - sx[0]) * (py[p] - sy[0]) - (px[p] - sx[0]) * (sy[a] - sy[0])) / det
                q0, qa, qb = (1.0 - la - lb) * iw[0], la * iw[a], lb * iw[b]
                tot = q0 + qa + qb
                if not tot > 0.0:
                    continue  # only rounding can put a corner where the plane is behind the eye
                q0, qa, qb = q0 / tot, qa / tot, qb / tot
                o_poly[r] = q0 * poly[0] + qa * poly[a] + qb * poly[b]
                o_wts[r] = q0 * wts[0] + qa * wts[a] + qb * wts[b]
                o_flags[r] = False
            r += 1
        k = fan(o_poly, o_wts, o_flags, r, t, out_clip, out_w, out_src, out_edges, k)
    return out_clip[:k], out_w[:k], out_src[:k], out_edges[:k]


def _probe():
    """Run each step as plain Python on one triangle (see ``variants.compiled``)."""
    tri = np.array([[-2.0, -0.5, 0.0, 1.0], [2.0, -0.5, 0.0, 1.0], [0.0, 2.0, 0.0, 1.0]])
    poly, wts, flags = np.empty((MAX_SUBJECT, 4)), np.empty((MAX_SUBJECT, 3)), np.empty(MAX_SUBJECT, np.bool_)
    n = _near_far.py_func(tri, poly, wts, flags)
    _liang_barsky.py_func(-1.0, 1.0, 3.0, 1.0, 2.0, 2.0)
    out = [np.empty(MAX_OUT, t) for t in (np.int64, np.int64, np.float64, np.float64, np.float64, np.bool_)]
    _walk.py_func(1.0, 5.0, 1, False, 2.0, 2.0, out[0], out[3], out[4], out[5], 0)
    _clip_subject.py_func(poly[:n, 0] + 1.0, poly[:n, 1] + 1.0, n, 2.0, 2.0, *out)


def clip(clip_positions, indices, width, height) -> ClippedTriangles:
    """Clip against the near and far planes in clip space, then against the window (NDC [-1, 1]^2 without a size)."""
    w, h = (2.0, 2.0) if width is None else (float(width), float(height))
    return clip_with(lambda tris: compiled(lambda: _kernel(tris, w, h), _probe), clip_positions, indices)


register("clip", ClipAlgorithm("weiler_atherton", clip,
                               "near and far planes in clip space, then Weiler-Atherton against the window rectangle"))
