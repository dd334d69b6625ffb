"""Fragment stage: perspective-correct interpolation of the varyings, then the fragment shader.

For a fragment with screen-space barycentrics ``l`` on a (clipped) triangle
whose vertices have clip ``w_i``, the perspective-correct weights are::

    q_i = (l_i / w_i) / sum_j (l_j / w_j)

and, since clipping gave each vertex weights ``W[i]`` on the source
triangle's vertices, the weights on the source vertices are ``q @ W``. Every
varying is interpolated from the source vertices with them. Interpolation is
a compiled loop over all fragments of a draw; the shader then runs over the
whole array of fragments at once.

The render loop interpolates filled triangles' varyings from plane
equations at the pixel instead, as OpenGL on llvmpipe does
(``planes.interpolate``: the same values, rounded as llvmpipe rounds them);
the barycentric interpolation here serves the lines, whose fragments carry
their position along the edge.
"""

from __future__ import annotations

import numba as nb
import numpy as np


def frozen(a: np.ndarray) -> np.ndarray:
    """A read-only view of ``a`` (no copy).

    numba compiles a kernel once per argument type, and read-only is part of
    an array's type: the meshes of built-in shapes come read-only (cached),
    others do not. Kernels that take mesh arrays are handed this view, so
    they see one type and are compiled once.
    """
    v = a.view()
    v.flags.writeable = False
    return v


@nb.njit(cache=True, nogil=True, inline="always")
def source_weights(l1, l2, inv_w, weights, t):
    """Perspective-correct weights ``(lam0, lam1, lam2)`` on triangle ``t``'s source vertices, float64.

    ``l1, l2`` are the screen-space barycentrics of vertices 1 and 2 (float64);
    ``inv_w`` and ``weights`` as in :func:`interpolate`. The one formula both
    :func:`interpolate` and the fused fragment kernels (``pipeline.fused``) use.
    """
    ### BEGIN SOLUTION (task 3)
    q0 = (1.0 - l1 - l2) * inv_w[t, 0]
    q1 = l1 * inv_w[t, 1]
    q2 = l2 * inv_w[t, 2]
    s = q0 + q1 + q2
    q0 /= s
    q1 /= s
    q2 /= s
    # Weights on the source triangle's vertices: q @ weights[t].
    lam0 = q0 * weights[t, 0, 0] + q1 * weights[t, 1, 0] + q2 * weights[t, 2, 0]
    lam1 = q0 * weights[t, 0, 1] + q1 * weights[t, 1, 1] + q2 * weights[t, 2, 1]
    lam2 = q0 * weights[t, 0, 2] + q1 * weights[t, 1, 2] + q2 * weights[t, 2, 2]
    return lam0, lam1, lam2
    ### END SOLUTION


@nb.njit(parallel=True, cache=True, nogil=True)
def interpolate(pixels, vis_tri, vis_b1, vis_b2, inv_w, weights, source, indices, varyings):
    """Interpolate ``varyings`` (n, c) at P fragments.

    Parameters
    ----------
    pixels : (P,) int, flat indices of the fragments' pixels
    vis_tri : (H * W,) int32, triangle at each pixel (row of ``inv_w``, ``weights``, ``source``)
    vis_b1, vis_b2 : (H * W,) float32, screen-space barycentrics of vertices 1 and 2
    inv_w : (k, 3) float64, 1 / w of each triangle's vertices
    weights : (k, 3, 3) float64, each vertex's weights on its source triangle's vertices
    source : (k,) int64, the source triangle (row of ``indices``)
    indices : (m, 3) int32, the mesh's triangles
    varyings : (n, c) float32, per vertex

    Returns
    -------
    (P, c) float32
    """
    ### BEGIN SOLUTION (task 3)
    P = pixels.shape[0]
    c = varyings.shape[1]
    out = np.empty((P, c), np.float32)
    for p in nb.prange(P):
        i = pixels[p]
        t = vis_tri[i]
        lam0, lam1, lam2 = source_weights(np.float64(vis_b1[i]), np.float64(vis_b2[i]), inv_w, weights, t)
        src = source[t]
        v0, v1, v2 = indices[src, 0], indices[src, 1], indices[src, 2]
        for k in range(c):
            out[p, k] = lam0 * varyings[v0, k] + lam1 * varyings[v1, k] + lam2 * varyings[v2, k]
    return out
    ### END SOLUTION


RUN_CHUNK = 4096  # fragments per task of interpolate_runs


@nb.njit(parallel=True, cache=True, nogil=True)
def interpolate_runs(pixels, vis_tri, vis_b1, vis_b2, inv_w, weights, source, indices, varyings):
    """:func:`interpolate` for fragments that come in runs of one triangle (a fragment stream).

    The same weights, regrouped: ``value = q @ (W @ V)`` with ``M = W @ V``
    (3, c) computed once per run instead of ``(q @ W) @ V`` per fragment, so
    a fragment costs 3c multiply-adds and no vertex gathers. Equal to
    :func:`interpolate` up to float64 rounding (tested); slower than it where
    runs are a pixel or two long (small triangles in a visibility buffer),
    which is why the visibility buffer keeps :func:`interpolate`.
    """
    ### BEGIN SOLUTION (task 3)
    P = pixels.shape[0]
    c = varyings.shape[1]
    out = np.empty((P, c), np.float32)
    for chunk in nb.prange((P + RUN_CHUNK - 1) // RUN_CHUNK):
        M = np.empty((3, c))
        last = -1
        iw0 = iw1 = iw2 = 0.0
        for p in range(chunk * RUN_CHUNK, min(P, (chunk + 1) * RUN_CHUNK)):
            i = pixels[p]
            t = vis_tri[i]
            if t != last:
                last = t
                iw0, iw1, iw2 = inv_w[t, 0], inv_w[t, 1], inv_w[t, 2]
                src = source[t]
                v0, v1, v2 = indices[src, 0], indices[src, 1], indices[src, 2]
                for j in range(3):
                    w0, w1, w2 = weights[t, j, 0], weights[t, j, 1], weights[t, j, 2]
                    for k in range(c):
                        M[j, k] = w0 * varyings[v0, k] + w1 * varyings[v1, k] + w2 * varyings[v2, k]
            l1 = np.float64(vis_b1[i])
            l2 = np.float64(vis_b2[i])
            q0 = (1.0 - l1 - l2) * iw0
            q1 = l1 * iw1
            q2 = l2 * iw2
            s = q0 + q1 + q2
            q0 /= s
            q1 /= s
            q2 /= s
            for k in range(c):
                out[p, k] = q0 * M[0, k] + q1 * M[1, k] + q2 * M[2, k]
    return out
    ### END SOLUTION


def barycentric_gradients(x: np.ndarray, y: np.ndarray, area2: np.ndarray) -> np.ndarray:
    """Screen-space gradients of the barycentrics of vertices 1 and 2, per pixel: (k, 4) float64.

    Columns: d l1/dx, d l1/dy, d l2/dx, d l2/dy for fixed-point triangles ``x``, ``y`` (k, 3)
    (1/256 pixel units, so a pixel step is 256 units) with doubled signed areas ``area2``.
    """
    scale = 256.0 / area2.astype(np.float64)
    return np.stack([(y[:, 2] - y[:, 0]) * scale, (x[:, 0] - x[:, 2]) * scale,
                     (y[:, 0] - y[:, 1]) * scale, (x[:, 1] - x[:, 0]) * scale], axis=1)


@nb.njit(parallel=True, cache=True, nogil=True)
def quad_barycentrics(pixel, width, tri, b1, b2, grad, dx, dy):
    """Each fragment's triangle's barycentrics at pixel ``(x0 + dx, y0 + dy)`` of its 2 x 2 quad.

    Per fragment: its flat pixel index, triangle and barycentrics (all (P,));
    ``(x0, y0)`` is the quad's first pixel (even coordinates, window space).
    The barycentrics are extended beyond the triangle as planes, as the helper
    invocations of a GPU quad see them. Returns (b1, b2), each (P,) float32.
    """
    ### BEGIN SOLUTION (task 6)
    P = pixel.shape[0]
    o1 = np.empty(P, np.float32)
    o2 = np.empty(P, np.float32)
    for p in nb.prange(P):
        x = pixel[p] % width
        y = pixel[p] // width
        ox = dx - (x & 1)
        oy = dy - (y & 1)
        t = tri[p]
        o1[p] = b1[p] + grad[t, 0] * ox + grad[t, 1] * oy
        o2[p] = b2[p] + grad[t, 2] * ox + grad[t, 3] * oy
    return o1, o2
    ### END SOLUTION


@nb.njit(parallel=True, cache=True, nogil=True)
def _count_covered(tri, chunk):
    n = (tri.shape[0] + chunk - 1) // chunk
    counts = np.zeros(n, np.int64)
    for c in nb.prange(n):
        k = 0
        for i in range(c * chunk, min(tri.shape[0], (c + 1) * chunk)):
            if tri[i] >= 0:
                k += 1
        counts[c] = k
    return counts


@nb.njit(parallel=True, cache=True, nogil=True)
def _fill_covered(tri, chunk, starts, out):
    for c in nb.prange(starts.shape[0] - 1):
        k = starts[c]
        for i in range(c * chunk, min(tri.shape[0], (c + 1) * chunk)):
            if tri[i] >= 0:
                out[k] = i
                k += 1


def covered_pixels(tri: np.ndarray, chunk: int = 16384) -> np.ndarray:
    """``np.flatnonzero(tri >= 0)``, in parallel (ordered: chunks are counted, then filled)."""
    counts = _count_covered(tri, chunk)
    starts = np.zeros(len(counts) + 1, np.int64)
    np.cumsum(counts, out=starts[1:])
    out = np.empty(starts[-1], np.int64)
    _fill_covered(tri, chunk, starts, out)
    return out


@nb.njit(parallel=True, cache=True, nogil=True)
def scatter_rows(out, rows, values):
    """``out[rows] = values`` for (P, c) arrays, in parallel (numpy's fancy assignment is a slow single loop)."""
    for i in nb.prange(rows.shape[0]):
        r = rows[i]
        for c in range(values.shape[1]):
            out[r, c] = values[i, c]


def group_by_draw(tri: np.ndarray, draw_of_tri: np.ndarray, n_draws: int, rows: np.ndarray) -> list[np.ndarray]:
    """Split fragment rows (indices into ``tri``, all with ``tri >= 0``) by the draw of their triangle.

    Each draw's rows keep their order.
    """
    if n_draws == 1:
        return [rows]
    d = draw_of_tri[tri[rows]]
    order = np.argsort(d, kind="stable")
    bounds = np.cumsum(np.bincount(d, minlength=n_draws))[:-1]
    return np.split(rows[order], bounds)
