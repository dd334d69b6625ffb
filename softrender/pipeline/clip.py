"""Primitive assembly and clipping: Sutherland-Hodgman in homogeneous clip space.

A triangle is kept where all of its points satisfy the six plane inequalities
of the view volume (OpenGL, depth clamping off)::

    -w <= x <= w,   -w <= y <= w,   -w <= z <= w

Cases, per triangle (decided from the signed distances ``d`` of its three
vertices to each plane, ``d >= 0`` inside):

1. all vertices inside every plane: the triangle passes unchanged (the common case);
2. all vertices outside one same plane: the triangle is dropped;
3. otherwise the polygon is clipped against each plane in turn
   (Sutherland-Hodgman: walk the edges, keep inside vertices, add the
   intersection ``P = A + t (B - A)``, ``t = d_A / (d_A - d_B)``, where an edge
   crosses between its ends), giving a convex polygon of up to 9 vertices,
   which is split into a fan of triangles around its first vertex. A vertex
   exactly on a plane (``d = 0``) is inside and is never doubled by an
   intersection at it: a doubled vertex would make a fan triangle of no
   area, which culling drops together with the edge it carries.

The arithmetic is llvmpipe's (Mesa ``draw_pipe_clip.c``, ``do_clip_tri``,
``interp`` and ``emit_poly``), so that the clipped pieces, and with them the
depth planes set up from them (``planes``), are OpenGL's to the last bit:
the planes in the order ``x <= w, x >= -w, y <= w, y >= -w, z >= -w, z <= w``
(the bits of its clip mask), the distances and the new vertices in float32,
each interpolated from the end nearer the plane (``t <= 1/2``), and fan
triangle ``i`` emitted as ``(p_i, p_i+1, p_0)``, the polygon's first vertex
last (it provokes). Every plane is clipped against, the sides too: llvmpipe
keeps no guard band for triangles (checked against OpenGL's depth buffer,
``tests/glref/test_depth.py``). The window positions of the new vertices are
the clipper's too, mapped without a fused multiply-add (``planes.depth_setup``).

Each output triangle also carries edge flags (OpenGL's): which of its edges
lie on an edge of the source triangle. Edges made by clipping (along a plane)
or by the fan (diagonals) are not, and ``mode = "line"`` does not draw them.

Clipping against the near plane ``z >= -w`` also removes every point with
``w <= 0`` (behind the eye), so the perspective divide that follows is safe.

Each output vertex carries its barycentric weights with respect to the source
triangle's three vertices, so that every varying is interpolated from the
source vertices later (clipping itself never touches varyings); the weights
are linear in clip space, which is what keeps the later perspective-correct
interpolation exact.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba as nb
import numpy as np

from softrender.pipeline.fragment import frozen

# The six planes as (axis, sign): distance = w + sign * coordinate[axis].
PLANES = ((0, 1.0), (0, -1.0), (1, 1.0), (1, -1.0), (2, 1.0), (2, -1.0))
MAX_POLY = 9  # a triangle clipped by six planes has at most 3 + 6 vertices
_PLANE_AXES = np.array([a for a, _ in PLANES], np.int64)
_PLANE_SIGNS = np.array([s for _, s in PLANES], np.float64)


@dataclass(frozen=True)
class ClippedTriangles:
    """Triangles after clipping, in submission order.

    Attributes
    ----------
    clip : (k, 3, 4) float64, clip space
    weights : (k, 3, 3) float64
        ``weights[t, i]`` are vertex ``i``'s barycentric weights on the source triangle's vertices.
    source : (k,) int64
        Index of the source triangle in the input ``indices``.
    edges : (k, 3) bool
        Edge flags of the edges v0 -> v1, v1 -> v2, v2 -> v0: True where the
        edge lies on an edge of the source triangle.
    fresh : (k, 3) bool or None
        Which vertices were made by clipping (``viewport.made_by_clipping`` of
        ``weights``), when the clipper knows it; None: derive it from ``weights``.
    """

    clip: np.ndarray
    weights: np.ndarray
    source: np.ndarray
    edges: np.ndarray
    fresh: np.ndarray | None = None


def plane_distances(clip: np.ndarray) -> np.ndarray:
    """Signed distances (n, 6) of clip-space points to the six planes, ``>= 0`` inside."""
    w = clip[:, 3:4]
    d = np.empty((len(clip), 6), np.float64)
    for p, (axis, sign) in enumerate(PLANES):
        d[:, p] = w[:, 0] + sign * clip[:, axis]
    return d


def outcodes(clip: np.ndarray) -> np.ndarray:
    """Cohen-Sutherland outcodes (n,) int64 of clip-space points: bit ``p`` set unless inside plane ``p``
    (``plane_distances >= 0``)."""
    w = clip[:, 3]
    code = np.zeros(len(clip), np.int64)
    for p, (axis, sign) in enumerate(PLANES):
        code |= (~(w + sign * clip[:, axis] >= 0.0)).astype(np.int64) << p  # NaN counts as outside
    return code


@nb.njit(cache=True, nogil=True)
def _clip_polygon(poly, wts, flags, n, plane_axis, plane_sign, out_poly, out_wts, out_flags):
    """One Sutherland-Hodgman pass: clip the n-gon ``poly`` (with weights and edge flags) against one plane.

    ``flags[i]`` belongs to the edge from vertex i to vertex i + 1.
    """
    ### BEGIN SOLUTION (clip=sutherland_hodgman)
    m = 0
    for i in range(n):
        j = (i + 1) % n
        # the signed distances in float32 (llvmpipe: the dot product of the float32 position with the plane)
        da = np.float32(poly[i, 3]) + np.float32(plane_sign) * np.float32(poly[i, plane_axis])
        db = np.float32(poly[j, 3]) + np.float32(plane_sign) * np.float32(poly[j, plane_axis])
        if da >= 0.0:  # A inside: keep it; its edge runs on towards B or towards the intersection
            out_poly[m] = poly[i]
            out_wts[m] = wts[i]
            # A on the plane with B outside: A is where the polygon leaves, its next edge runs along the plane
            out_flags[m] = flags[i] and not (da == 0.0 and db < 0.0)
            m += 1
        if (da > 0.0 and db < 0.0) or (da < 0.0 and db > 0.0):  # the edge crosses the plane: add the intersection
            # (an end on the plane is that end, never a second copy of it). As llvmpipe computes it
            # (draw_pipe_clip.c, do_clip_tri and interp), in float32: from the end nearer the plane (the inside
            # one at a tie), P = E + t (F - E) with t = -d_E / (d_F - d_E) <= 1/2, so that t is small and exact.
            da32, db32 = np.float32(da), np.float32(db)
            denom = db32 - da32
            from_a = not (-db32 < da32) if db32 < 0.0 else -da32 < db32
            e, f = (i, j) if from_a else (j, i)
            t = -da32 / denom if from_a else db32 / denom
            for c in range(4):
                pe = np.float32(poly[e, c])
                out_poly[m, c] = pe + t * (np.float32(poly[f, c]) - pe)
            out_wts[m] = wts[e] + np.float64(t) * (wts[f] - wts[e])
            # Entering: the rest of the source edge follows. Leaving: the next edge runs along the plane.
            out_flags[m] = flags[i] if da < 0.0 else False
            m += 1
    return m
    ### END SOLUTION


@nb.njit(cache=True, nogil=True)
def clip_triangles_kernel(tri_clip, axes, signs):
    """Clip each (3, 4) triangle of ``tri_clip`` against all planes; fan-triangulate the results.

    Returns ``(clip (k, 3, 4), weights (k, 3, 3), source (k,), edges (k, 3))``
    with the triangles of each source triangle together and in source order.
    """
    ### BEGIN SOLUTION (clip=sutherland_hodgman)
    m = tri_clip.shape[0]
    max_out = m * (MAX_POLY - 2)
    out_clip = np.empty((max_out, 3, 4))
    out_w = np.empty((max_out, 3, 3))
    out_src = np.empty(max_out, np.int64)
    out_edges = np.empty((max_out, 3), np.bool_)
    a_poly = np.empty((MAX_POLY + 1, 4))
    a_wts = np.empty((MAX_POLY + 1, 3))
    a_flags = np.empty(MAX_POLY + 1, np.bool_)
    b_poly = np.empty((MAX_POLY + 1, 4))
    b_wts = np.empty((MAX_POLY + 1, 3))
    b_flags = np.empty(MAX_POLY + 1, np.bool_)
    k = 0
    for t in range(m):
        for i in range(3):
            a_poly[i] = tri_clip[t, i]
            a_wts[i, :] = 0.0
            a_wts[i, i] = 1.0
            a_flags[i] = True
        n = 3
        for p in range(axes.shape[0]):
            n = _clip_polygon(a_poly, a_wts, a_flags, n, axes[p], signs[p], b_poly, b_wts, b_flags)
            a_poly, b_poly = b_poly, a_poly
            a_wts, b_wts = b_wts, a_wts
            a_flags, b_flags = b_flags, a_flags
            if n < 3:
                break
        n = drop_repeats(a_poly, a_wts, a_flags, n)
        for i in range(1, n - 1):  # fan around vertex 0, which comes last (llvmpipe's emit_poly: it provokes)
            for v, q in enumerate((i, i + 1, 0)):
                out_clip[k, v] = a_poly[q]
                out_w[k, v] = a_wts[q]
            out_src[k] = t
            # Polygon edges keep their flags; the fan's diagonals are not edges of the source.
            out_edges[k, 0] = a_flags[i]
            out_edges[k, 1] = a_flags[n - 1] if i + 1 == n - 1 else False
            out_edges[k, 2] = a_flags[0] if i == 1 else False
            k += 1
    return out_clip[:k], out_w[:k], out_src[:k], out_edges[:k]
    ### END SOLUTION


@nb.njit(cache=True, nogil=True)
def drop_repeats(poly, wts, flags, n):
    """Merge consecutive vertices that are one point up to rounding (1e-12 of the polygon's size); returns n.

    Clipping at a vertex that lies on a plane (or two planes meeting) to
    rounding makes such copies. Left in, they would make fan triangles of no
    area after snapping, and culling would drop the edges those carry; merged,
    the surviving vertex takes the flag of the edge leaving the copy.
    """
    scale = 0.0
    for i in range(n):
        for c in range(4):
            scale = max(scale, abs(poly[i, c]))
    eps = 1e-12 * scale
    m = 0
    for i in range(n):
        if m > 0 and np.abs(poly[i] - poly[m - 1]).max() <= eps:
            flags[m - 1] = flags[i]
            continue
        poly[m] = poly[i]
        wts[m] = wts[i]
        flags[m] = flags[i]
        m += 1
    while m > 1 and np.abs(poly[m - 1] - poly[0]).max() <= eps:
        m -= 1  # the last is the first again: drop it, the edge into it now ends at the first
    return m


@nb.njit(cache=True, nogil=True)
def fan(poly, wts, flags, n, t, out_clip, out_w, out_src, out_edges, k):
    """Split the convex n-gon ``poly`` (source triangle ``t``) into a fan around vertex 0 at ``out[k:]``; returns k.

    Repeated vertices are merged first (``drop_repeats``). Polygon edges keep
    their flags; the fan's diagonals are not edges of the source.
    """
    n = drop_repeats(poly, wts, flags, n)
    for i in range(1, n - 1):
        out_clip[k, 0] = poly[0]
        out_clip[k, 1] = poly[i]
        out_clip[k, 2] = poly[i + 1]
        out_w[k, 0] = wts[0]
        out_w[k, 1] = wts[i]
        out_w[k, 2] = wts[i + 1]
        out_src[k] = t
        out_edges[k, 0] = flags[0] if i == 1 else False
        out_edges[k, 1] = flags[i]
        out_edges[k, 2] = flags[n - 1] if i + 1 == n - 1 else False
        k += 1
    return k


# The order llvmpipe clips in (draw_pipe_clip.c takes the planes by their bits of draw_llvm.c's clip mask):
# x <= w, x >= -w, y <= w, y >= -w, z >= -w, z <= w. The order decides the new vertices' last bits.
LLVMPIPE_ORDER = (1, 0, 3, 2, 4, 5)
_AXES = np.array([PLANES[p][0] for p in LLVMPIPE_ORDER], np.int64)
_SIGNS = np.array([PLANES[p][1] for p in LLVMPIPE_ORDER], np.float64)


def clip_triangles(clip: np.ndarray, indices: np.ndarray) -> ClippedTriangles:
    """Assemble triangles from vertices and clip them against the view volume (Sutherland-Hodgman).

    Parameters
    ----------
    clip : (n, 4) float, clip-space vertex positions
    indices : (m, 3) int, triangles

    Returns
    -------
    ClippedTriangles
        In submission order: the pieces of triangle ``i`` come before those of ``i + 1``.
    """
    return clip_with(lambda tris: clip_triangles_kernel(tris, _AXES, _SIGNS), clip, indices)


def clip_with(kernel, clip: np.ndarray, indices: np.ndarray) -> ClippedTriangles:
    """Cases 1 and 2 for every triangle at once; ``kernel`` clips the rest (case 3).

    ``kernel(tri_clip)`` takes the (k, 3, 4) clip-space triangles that cross a
    plane and returns ``(clip (j, 3, 4), weights (j, 3, 3), source (j,), edges (j, 3))``,
    the pieces of each input triangle together and in input order (``source``
    indexes the input). Every clipper shares this part.

    Compiled: the outcodes, the cases and the assembly of the result in
    submission order are one pass each over the triangles (:func:`_cases`,
    :func:`_assemble`), with no temporaries; :func:`reference_clip_with` is the
    same in numpy, the readable statement (tested equal, bit for bit).
    """
    clip = np.asarray(clip, np.float64)
    indices = np.asarray(indices)
    if not (indices.ndim == 2 and indices.shape[1] == 3 and indices.dtype.kind == "i"
            and clip.ndim == 2 and clip.shape[1] == 4):
        return reference_clip_with(kernel, clip, indices)
    clip, indices = np.ascontiguousarray(clip), frozen(np.ascontiguousarray(indices))  # one type for the kernels
    case, n_out = _cases(clip, indices)
    if n_out < 0:  # an index out of range: numpy's own error (or its negative indexing)
        return reference_clip_with(kernel, clip, indices)
    todo = np.flatnonzero(case == CASE_CLIP)
    if len(todo) == 0:
        pieces = _NO_PIECES
    else:
        pieces = kernel(np.take(clip, np.take(indices, todo, axis=0), axis=0))
        c_src = np.asarray(pieces[2])
        if len(c_src) and not (c_src[0] >= 0 and c_src[-1] < len(todo) and (np.diff(c_src) >= 0).all()):
            return reference_clip_with(kernel, clip, indices)  # not in input order: the reference sorts them
        n_out += len(c_src)
        pieces = (np.ascontiguousarray(pieces[0], np.float64), np.ascontiguousarray(pieces[1], np.float64),
                  np.ascontiguousarray(c_src, np.int64), np.ascontiguousarray(pieces[3], np.bool_))
    return ClippedTriangles(*_assemble(clip, indices, case, *pieces, n_out))


CASE_ACCEPT, CASE_REJECT, CASE_CLIP = 1, 2, 3  # the module docstring's cases
_NO_PIECES = (np.zeros((0, 3, 4)), np.zeros((0, 3, 3)), np.zeros(0, np.int64), np.zeros((0, 3), np.bool_))


@nb.njit(cache=True, nogil=True)
def _cases(clip, indices):
    """Each triangle's case (m,) int8 from its vertices' :func:`outcodes`, and how many are accepted.

    Returns ``(case, n_accepted)``; ``n_accepted`` is -1 when an index is out of range (nothing is read there).
    """
    n, m = clip.shape[0], indices.shape[0]
    code = np.empty(n, np.int64)
    for v in range(n):
        w = clip[v, 3]
        c = 0
        for p in range(6):
            axis, sign = _PLANE_AXES[p], _PLANE_SIGNS[p]
            if not (w + sign * clip[v, axis] >= 0.0):  # NaN counts as outside
                c |= 1 << p
        code[v] = c
    case = np.empty(m, np.int8)
    accepted = 0
    for t in range(m):
        i0, i1, i2 = indices[t, 0], indices[t, 1], indices[t, 2]
        if not (0 <= i0 < n and 0 <= i1 < n and 0 <= i2 < n):
            return case, -1
        c0, c1, c2 = code[i0], code[i1], code[i2]
        if (c0 | c1 | c2) == 0:
            case[t] = CASE_ACCEPT
            accepted += 1
        elif (c0 & c1 & c2) != 0:
            case[t] = CASE_REJECT
        else:
            case[t] = CASE_CLIP
    return case, accepted


@nb.njit(cache=True, nogil=True)
def _assemble(clip, indices, case, c_clip, c_w, c_src, c_edges, k):
    """The ``k`` output triangles in submission order: each accepted one as it is (weights the identity,
    every edge flagged), each clipped one's pieces ``c_*`` (``c_src`` counts the clipped triangles in order);
    and which vertices clipping made (``ClippedTriangles.fresh``)."""
    out_clip = np.empty((k, 3, 4))
    out_w = np.empty((k, 3, 3))
    out_src = np.empty(k, np.int64)
    out_edges = np.empty((k, 3), np.bool_)
    out_fresh = np.empty((k, 3), np.bool_)
    o = j = q = 0  # next output row, next piece, clipped triangles seen
    for t in range(case.shape[0]):
        if case[t] == CASE_ACCEPT:
            for i in range(3):
                v = indices[t, i]
                for c in range(4):
                    out_clip[o, i, c] = clip[v, c]
                for c in range(3):
                    out_w[o, i, c] = 1.0 if c == i else 0.0
                out_edges[o, i] = True
                out_fresh[o, i] = False
            out_src[o] = t
            o += 1
        elif case[t] == CASE_CLIP:
            while j < c_src.shape[0] and c_src[j] == q:
                out_clip[o] = c_clip[j]
                out_w[o] = c_w[j]
                out_edges[o] = c_edges[j]
                for i in range(3):  # made by clipping unless one weight is 1 and two 0 (viewport.made_by_clipping)
                    out_fresh[o, i] = ((c_w[j, i, 0] != 0.0) + (c_w[j, i, 1] != 0.0) + (c_w[j, i, 2] != 0.0)) != 1
                out_src[o] = t
                o += 1
                j += 1
            q += 1
    return out_clip, out_w, out_src, out_edges, out_fresh


def reference_clip_with(kernel, clip: np.ndarray, indices: np.ndarray) -> ClippedTriangles:
    """:func:`clip_with` in numpy: the cases of every triangle as array operations."""
    clip = np.asarray(clip, np.float64)
    # np.take gathers rows several times faster than fancy indexing, with the same result
    code = np.take(outcodes(clip), indices)                   # (m, 3)
    accept = (code[:, 0] | code[:, 1] | code[:, 2]) == 0      # case 1: no vertex outside any plane
    reject = (code[:, 0] & code[:, 1] & code[:, 2]) != 0      # case 2: every vertex outside one plane
    todo = np.flatnonzero(~accept & ~reject)                  # case 3

    acc = np.flatnonzero(accept)
    acc_clip = np.take(clip, indices if len(acc) == len(indices) else np.take(indices, acc, axis=0), axis=0)
    acc_w = np.broadcast_to(np.eye(3), (len(acc), 3, 3))
    acc_edges = np.ones((len(acc), 3), np.bool_)
    if len(todo) == 0:
        # A C-ordered writable copy whatever the count: ascontiguousarray returned the read-only broadcast itself
        # for one triangle (or none: it counts as contiguous then), and read-only is part of a kernel's argument
        # type, so a draw of one unclipped triangle compiled a second _fused_kernel (half a minute, which
        # softrender warmup never made)
        return ClippedTriangles(acc_clip, acc_w.copy(), acc.astype(np.int64), acc_edges)

    c_clip, c_w, c_src, c_edges = kernel(np.take(clip, np.take(indices, todo, axis=0), axis=0))
    src = np.concatenate([acc, todo[c_src]])
    order = np.argsort(src, kind="stable")  # back into submission order
    return ClippedTriangles(
        clip=np.concatenate([acc_clip, c_clip])[order],
        weights=np.concatenate([acc_w, c_w])[order],
        source=src[order].astype(np.int64),
        edges=np.concatenate([acc_edges, c_edges])[order],
    )
