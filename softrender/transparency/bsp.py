"""Binary space partitioning trees: transparent meshes drawn back to front, triangle by triangle.

Build (Fuchs, Kedem and Naylor 1980), once per mesh, cached
----------------------------------------------------------
Pick a splitting plane among the node's triangles (the candidate, of a few
sampled, that splits the fewest triangles and balances best; where all of them
leave most of a large node on one side, as on a convex patch, planes through
the median of the centroids along each axis compete too, so that a sphere
builds in O(n log n) rather than peeling one triangle per node); triangles in
the plane stay at the node, those wholly in front or behind go to the front
or back child, and those that straddle it are cut along it into pieces
(1 + 2 triangles, or 1 + 1 when a vertex lies on the plane), every vertex
attribute interpolated at the new vertices. A node's classification uses a
small relative tolerance, so that nearly coplanar triangles do not split into
slivers.

Traversal, per frame
--------------------
With the eye in the mesh's model space: at a node whose plane has the eye in
front, draw the back subtree, then the node's triangles, then the front
subtree; otherwise the other way round. That is back to front for any eye,
so blending in this order is correct within one mesh. Across meshes, objects
are drawn by ``render_order``, then from the farthest to the nearest; two
transparent objects that interpenetrate come out wrong, which is the point of
the scene ``transparency_bsp_intersecting.toml`` (the original framework's
Figure 6.1, next to the A-buffer getting it right, its Figure 6.2).
"""

from __future__ import annotations

import sys
import threading
import time
import weakref
from dataclasses import dataclass, replace

import numba as nb
import numpy as np

from softrender.scene.mesh import Mesh, make_mesh
from softrender.transparency.common import eye_distance
from softrender.transparency.ordered import draw_ordered
from softrender.transparency.registry import IN_ORDER, Method

EPSILON = 1e-6          # relative to the mesh's size
CANDIDATES = 6          # splitting planes tried per node
SAMPLE = 64             # triangles each candidate is scored on
MEDIAN_AFTER = 256      # triangles in a node above which median planes compete (module docstring)
PROGRESS_AFTER = 1.0    # seconds before a build shows a progress bar
PROGRESS_EVERY = 5.0    # seconds between progress lines when stderr is not a terminal


@dataclass(frozen=True, eq=False)
class BSPTree:
    """A BSP tree over the (split) triangles of a mesh.

    Attributes
    ----------
    mesh : Mesh, the mesh with straddling triangles split; its triangles are the tree's
    plane : (N, 4) float64, each node's plane ``n . p + d = 0`` (model space)
    front, back : (N,) int64, children (-1: none)
    tri_start, tri_count : (N,) int64, the node's triangles are ``node_tris[tri_start:tri_start + tri_count]``
    node_tris : (M,) int64, triangle indices into ``mesh.indices``
    root : int
    build_seconds : float
    """

    mesh: Mesh
    plane: np.ndarray
    front: np.ndarray
    back: np.ndarray
    tri_start: np.ndarray
    tri_count: np.ndarray
    node_tris: np.ndarray
    root: int
    build_seconds: float

    @property
    def node_count(self) -> int:
        return len(self.plane)

    def back_to_front(self, eye_model) -> np.ndarray:
        """Triangle indices of ``mesh`` in back-to-front order seen from ``eye_model`` (model space)."""
        return _traverse(self.plane, self.front, self.back, self.tri_start, self.tri_count, self.node_tris,
                         self.root, np.asarray(eye_model, np.float64))


@nb.njit(cache=True, nogil=True)
def _traverse(plane, front, back, tri_start, tri_count, node_tris, root, eye):
    out = np.empty(node_tris.shape[0], np.int64)
    k = 0
    # Explicit stack of (node, state): state 0 = first visit, 1 = emit own triangles then go far->near second child.
    stack = np.empty((2 * plane.shape[0] + 2, 2), np.int64)
    top = 0
    stack[0, 0], stack[0, 1] = root, 0
    top = 1
    while top > 0:
        top -= 1
        node, state = stack[top, 0], stack[top, 1]
        if node < 0:
            continue
        side = plane[node, 0] * eye[0] + plane[node, 1] * eye[1] + plane[node, 2] * eye[2] + plane[node, 3]
        far_child = back[node] if side >= 0 else front[node]
        near_child = front[node] if side >= 0 else back[node]
        if state == 0:
            # push in reverse: near child last visited, then own triangles, far child first
            stack[top, 0], stack[top, 1] = near_child, 0
            stack[top + 1, 0], stack[top + 1, 1] = node, 1
            stack[top + 2, 0], stack[top + 2, 1] = far_child, 0
            top += 3
        else:
            for j in range(tri_start[node], tri_start[node] + tri_count[node]):
                out[k] = node_tris[j]
                k += 1
    return out[:k]


# ---------------------------------------------------------------------------
# The build, one compiled loop over an explicit stack of nodes


@nb.njit(cache=True, nogil=True, inline="always")
def _distance(pos, tri, t, j, plane, eps):
    """Signed distance of vertex j of triangle t to ``plane``, 0 within ``eps``."""
    p = tri[t, j]
    v = plane[0] * pos[p, 0] + plane[1] * pos[p, 1] + plane[2] * pos[p, 2] + plane[3]
    return 0.0 if abs(v) <= eps else v


@nb.njit(cache=True, nogil=True)
def _plane_of(pos, tri, t, plane):
    """Write triangle t's unit plane ``n . p + d = 0`` into ``plane``; False when it has no area."""
    a, b, c = tri[t, 0], tri[t, 1], tri[t, 2]
    ux, uy, uz = pos[b, 0] - pos[a, 0], pos[b, 1] - pos[a, 1], pos[b, 2] - pos[a, 2]
    vx, vy, vz = pos[c, 0] - pos[a, 0], pos[c, 1] - pos[a, 1], pos[c, 2] - pos[a, 2]
    nx, ny, nz = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx
    length = np.sqrt(nx * nx + ny * ny + nz * nz)
    if not length > 0.0:
        return False
    nx, ny, nz = nx / length, ny / length, nz / length
    plane[0], plane[1], plane[2] = nx, ny, nz
    plane[3] = -(nx * pos[a, 0] + ny * pos[a, 1] + nz * pos[a, 2])
    return True


@nb.njit(cache=True, nogil=True)
def _score(pos, tri, sample, plane, eps):
    """8 x (triangles split) + |in front - behind|, over the sample: lower is better."""
    n_split, n_front, n_back = _sides(pos, tri, sample, plane, eps)
    return 8 * n_split + abs(n_front - n_back)


@nb.njit(cache=True, nogil=True)
def _sides(pos, tri, sample, plane, eps):
    """``(split, in front, behind)`` counts of the sample's triangles against ``plane``."""
    n_front = n_back = n_split = 0
    for k in range(sample.shape[0]):
        pos_side = neg_side = False
        for j in range(3):
            d = _distance(pos, tri, sample[k], j, plane, eps)
            pos_side |= d > 0.0
            neg_side |= d < 0.0
        if pos_side and neg_side:
            n_split += 1
        elif pos_side:
            n_front += 1
        elif neg_side:
            n_back += 1
    return n_split, n_front, n_back


@nb.njit(cache=True, nogil=True)
def _median_plane(pos, tri, sample, axis, plane):
    """The plane ``p[axis] = m``, m the median of the sample's centroids along ``axis``."""
    c = np.empty(sample.shape[0])
    for k in range(sample.shape[0]):
        t = sample[k]
        c[k] = (pos[tri[t, 0], axis] + pos[tri[t, 1], axis] + pos[tri[t, 2], axis]) / 3.0
    plane[0] = plane[1] = plane[2] = 0.0
    plane[axis] = 1.0
    plane[3] = -np.median(c)


@nb.njit(cache=True, nogil=True)
def _rows(a, n):
    """``a`` with room for at least n rows (doubling)."""
    if n <= a.shape[0]:
        return a
    b = np.empty((max(n, 2 * a.shape[0]), a.shape[1]), a.dtype)
    b[: a.shape[0]] = a
    return b


@nb.njit(cache=True, nogil=True)
def _items(a, n):
    if n <= a.shape[0]:
        return a
    b = np.empty(max(n, 2 * a.shape[0]), a.dtype)
    b[: a.shape[0]] = a
    return b


@nb.njit(cache=True, nogil=True)
def _build(positions, attrs, normal_col, tangent_col, triangles, eps, seed, progress):
    """The whole build (module docstring). ``attrs`` (n, A) holds every other vertex attribute, the unit
    normal at columns ``normal_col:normal_col + 3`` and the tangent (x, y, z, handedness) at ``tangent_col``
    (-1: none). ``progress[0]`` counts the triangles placed so far, for a progress bar.

    Returns (positions, attrs, triangles, plane, front, back, tri_start, tri_count, node_tris), trimmed.
    """
    np.random.seed(seed)
    pos, att, tri = positions.copy(), attrs.copy(), triangles.copy()
    nv, nt = pos.shape[0], tri.shape[0]
    planes = np.empty((16, 4))
    front = np.empty(16, np.int64)
    back = np.empty(16, np.int64)
    tri_start = np.empty(16, np.int64)
    tri_count = np.empty(16, np.int64)
    node_tris = np.empty(max(nt, 16), np.int64)
    n_nodes = placed = 0
    plane, candidate = np.empty(4), np.empty(4)

    live = np.empty(nt, np.int64)  # the triangles with an area
    n_live = 0
    for t in range(nt):
        if _plane_of(pos, tri, t, candidate):
            live[n_live] = t
            n_live += 1
    stack_tris, stack_parent, stack_side = [live[:n_live].copy()], [-1], [0]
    while len(stack_tris) > 0:
        tris, parent, side = stack_tris.pop(), stack_parent.pop(), stack_side.pop()
        n = tris.shape[0]
        if n == 0:
            continue
        # the splitting plane: of a few sampled candidates, the best scored on a sample
        picks = tris.copy() if n <= CANDIDATES else tris[np.random.randint(0, n, CANDIDATES)]
        sample = tris if n <= SAMPLE else tris[np.random.randint(0, n, SAMPLE)]
        best = -1
        for c in range(picks.shape[0]):
            if _plane_of(pos, tri, picks[c], candidate):
                score = _score(pos, tri, sample, candidate, eps)
                if best < 0 or score < best:
                    best = score
                    plane[:] = candidate
        if n > MEDIAN_AFTER and best >= sample.shape[0] // 2:
            # The triangles' own planes leave most of the sample on one side (a convex or nearly convex patch,
            # a sphere: each node would peel off one triangle, O(n^2) in all). A plane through the median of the
            # centroids along an axis halves such a set, cutting only the triangles along one curve: scored
            # alike, and taken only if it has sampled triangles on both sides, so that the build goes on.
            for axis in range(3):
                _median_plane(pos, tri, sample, axis, candidate)
                n_split, n_front, n_back = _sides(pos, tri, sample, candidate, eps)
                score = 8 * n_split + abs(n_front - n_back)
                if n_front > 0 and n_back > 0 and score < best:
                    best = score
                    plane[:] = candidate
        if best < 0:  # no sampled candidate has an area: take the first triangle that has one
            for k in range(n):
                if _plane_of(pos, tri, tris[k], plane):
                    best = 0
                    break
            if best < 0:
                continue  # only pieces without area are left: nothing to draw
        node = n_nodes
        n_nodes += 1
        planes, front, back = _rows(planes, n_nodes), _items(front, n_nodes), _items(back, n_nodes)
        tri_start, tri_count = _items(tri_start, n_nodes), _items(tri_count, n_nodes)
        planes[node] = plane
        front[node] = back[node] = -1
        if parent >= 0:
            if side == 0:
                front[parent] = node
            else:
                back[parent] = node
        # classify every triangle; cut the straddling ones (Sutherland-Hodgman against the plane, both sides)
        to_front = np.empty(2 * n, np.int64)
        to_back = np.empty(2 * n, np.int64)
        nf = nb_ = n_on = 0
        on = np.empty(n, np.int64)
        for k in range(n):
            t = tris[k]
            d0 = _distance(pos, tri, t, 0, plane, eps)
            d1 = _distance(pos, tri, t, 1, plane, eps)
            d2 = _distance(pos, tri, t, 2, plane, eps)
            if d0 == 0.0 and d1 == 0.0 and d2 == 0.0:
                on[n_on] = t
                n_on += 1
            elif d0 >= 0.0 and d1 >= 0.0 and d2 >= 0.0:
                to_front[nf] = t
                nf += 1
            elif d0 <= 0.0 and d1 <= 0.0 and d2 <= 0.0:
                to_back[nb_] = t
                nb_ += 1
            else:
                v = (tri[t, 0], tri[t, 1], tri[t, 2])
                d = (d0, d1, d2)
                poly_f = np.empty(4, np.int64)
                poly_b = np.empty(4, np.int64)
                mf = mb = 0
                for i in range(3):
                    j = (i + 1) % 3
                    a, b, da, db = v[i], v[j], d[i], d[j]
                    if da >= 0.0:
                        poly_f[mf] = a
                        mf += 1
                    if da <= 0.0:
                        poly_b[mb] = a
                        mb += 1
                    if (da > 0.0 and db < 0.0) or (da < 0.0 and db > 0.0):
                        s = da / (da - db)
                        pos, att = _rows(pos, nv + 1), _rows(att, nv + 1)
                        for c in range(3):
                            pos[nv, c] = (1.0 - s) * pos[a, c] + s * pos[b, c]
                        for c in range(att.shape[1]):
                            att[nv, c] = (1.0 - s) * att[a, c] + s * att[b, c]
                        _renormalise(att, nv, normal_col)
                        if tangent_col >= 0:  # the handedness is the first vertex's
                            _renormalise(att, nv, tangent_col)
                            att[nv, tangent_col + 3] = att[a, tangent_col + 3]
                        poly_f[mf] = nv
                        poly_b[mb] = nv
                        mf += 1
                        mb += 1
                        nv += 1
                tri, nt, nf = _fan(poly_f, mf, tri, nt, to_front, nf)
                tri, nt, nb_ = _fan(poly_b, mb, tri, nt, to_back, nb_)
        node_tris = _items(node_tris, placed + n_on)
        tri_start[node], tri_count[node] = placed, n_on
        node_tris[placed:placed + n_on] = on[:n_on]
        placed += n_on
        progress[0] = placed
        stack_tris.append(to_back[:nb_].copy())
        stack_parent.append(node)
        stack_side.append(1)
        stack_tris.append(to_front[:nf].copy())
        stack_parent.append(node)
        stack_side.append(0)
    return (pos[:nv], att[:nv], tri[:nt], planes[:n_nodes], front[:n_nodes], back[:n_nodes],
            tri_start[:n_nodes], tri_count[:n_nodes], node_tris[:placed])


@nb.njit(cache=True, nogil=True)
def _fan(poly, m, tri, nt, out, n_out):
    """The fan ``(poly[0], poly[q], poly[q + 1])`` of an m-gon appended to ``tri`` at row ``nt``, their rows to
    ``out`` from ``n_out``; returns ``(tri, nt, n_out)`` after them."""
    for q in range(1, m - 1):
        tri = _rows(tri, nt + 1)
        tri[nt, 0], tri[nt, 1], tri[nt, 2] = poly[0], poly[q], poly[q + 1]
        out[n_out] = nt
        n_out += 1
        nt += 1
    return tri, nt, n_out


@nb.njit(cache=True, nogil=True, inline="always")
def _renormalise(att, v, col):
    x, y, z = att[v, col], att[v, col + 1], att[v, col + 2]
    r = 1.0 / max(np.sqrt(x * x + y * y + z * z), 1e-30)
    att[v, col], att[v, col + 1], att[v, col + 2] = x * r, y * r, z * r


def build(mesh: Mesh, progress: bool = True, seed: int = 0) -> BSPTree:
    """Build the BSP tree of ``mesh`` (see the module docstring).

    The compiled build runs on a worker thread (it holds no GIL) while this
    one shows a progress bar on a terminal once it takes more than
    ``PROGRESS_AFTER`` seconds.
    """
    start = time.perf_counter()
    cols = [mesh.normals]
    names = ["normals"] + [k for k in ("colors", "uvs", "tangents") if getattr(mesh, k) is not None]
    cols += [getattr(mesh, k) for k in names[1:]]
    widths = [c.shape[1] for c in cols]
    offsets = dict(zip(names, np.cumsum([0] + widths[:-1]).tolist()))
    attrs = np.ascontiguousarray(np.hstack([c.astype(np.float64) for c in cols]))
    span = np.ptp(mesh.positions, axis=0) if len(mesh.positions) else np.ones(3)
    eps = EPSILON * max(float(np.abs(span).max()), 1e-12)
    counter = np.zeros(1, np.int64)
    args = (np.ascontiguousarray(mesh.positions, np.float64), attrs, offsets["normals"], offsets.get("tangents", -1),
            np.ascontiguousarray(mesh.indices, np.int64), eps, seed, counter)
    result = []
    loading = not _build.signatures  # the first build in a process loads (or, the very first time, compiles) it
    worker = threading.Thread(target=lambda: result.append(_build(*args)), daemon=True)
    worker.start()
    shown, total = False, max(len(mesh.indices), 1)
    tty = progress and sys.stderr.isatty()
    next_line = start + PROGRESS_EVERY  # without a terminal: a plain line every PROGRESS_EVERY seconds
    while worker.is_alive():
        worker.join(0.1)
        now = time.perf_counter()
        if progress and not tty and worker.is_alive() and now > next_line:
            next_line = now + PROGRESS_EVERY
            # the count passes the mesh's own once triangles are split: each piece is placed
            sys.stderr.write(f"building the BSP tree of {mesh.name}: {int(counter[0])} triangles placed (the mesh "
                             f"has {total}, split pieces count too; {now - start:.0f} s)\n")
            sys.stderr.flush()
        if tty and worker.is_alive() and time.perf_counter() - start > PROGRESS_AFTER:
            shown = True
            placed = int(counter[0])
            bar = int(30 * min(placed / total, 1.0))
            what = "compiling the builder (once)" if loading and placed == 0 else f"{placed} triangles placed"
            sys.stderr.write(f"\rbuilding the BSP tree of {mesh.name}: [{'#' * bar}{'.' * (30 - bar)}] {what:<30}")
            sys.stderr.flush()
    if not result:
        raise RuntimeError(f"building the BSP tree of {mesh.name} failed")
    pos, att, tris, planes, fronts, backs, starts, counts, node_tris = result[0]
    seconds = time.perf_counter() - start
    if shown:
        sys.stderr.write("\n")
    elif progress and seconds > PROGRESS_AFTER:
        sys.stderr.write(f"built the BSP tree of {mesh.name} in {seconds:.1f} s\n")
    a = {k: att[:, o:o + w] for k, o, w in zip(names, offsets.values(), widths)}
    split_mesh = make_mesh(pos, a["normals"], tris, colors=a.get("colors"), uvs=a.get("uvs"),
                           name=f"{mesh.name} (bsp)", tangents=a.get("tangents"), textures=mesh.textures)
    return BSPTree(split_mesh, planes, fronts, backs, starts, counts, node_tris, 0 if len(planes) else -1,
                   seconds)


_trees: "weakref.WeakKeyDictionary[Mesh, BSPTree]" = weakref.WeakKeyDictionary()
_building = threading.Lock()  # one build at a time: the viewer's two paths ask for the same tree together


def tree_of(mesh: Mesh) -> BSPTree:
    """The cached tree of a mesh (built on first use)."""
    with _building:
        tree = _trees.get(mesh)
        if tree is None:
            tree = _trees[mesh] = build(mesh)
    return tree


def ordered_mesh(mesh: Mesh, model: np.ndarray, eye) -> Mesh:
    """``mesh`` split by its BSP tree, its triangles in back-to-front order from ``eye`` (world space)."""
    tree = tree_of(mesh)
    inv = np.linalg.inv(np.asarray(model, np.float64))
    eye_model = (inv @ np.append(np.asarray(eye, np.float64), 1.0))[:3]
    order = tree.back_to_front(eye_model) if tree.root >= 0 else np.zeros(0, np.int64)
    return replace(tree.mesh, indices=np.ascontiguousarray(tree.mesh.indices[order]))


# ---------------------------------------------------------------------------
# The method


def by_render_order(scene, draws) -> list[int]:
    """Opaque draws first; then transparent ones by ``render_order``, then from the farthest to the nearest."""
    opaque = [i for i, d in enumerate(draws) if d.opaque]
    rest = [i for i, d in enumerate(draws) if not d.opaque]
    return opaque + sorted(rest, key=lambda i: (scene.objects[draws[i].object_index].render_order,
                                               -eye_distance(scene, draws[i])))


def split_back_to_front(scene, mesh: Mesh, model: np.ndarray) -> Mesh:
    """A transparent mesh as ``bsp`` draws it: split by its tree, back to front from the scene's eye."""
    return ordered_mesh(mesh, model, scene.camera.eye)


BSP = Method(
    "bsp", "Transparent meshes split and drawn back to front through a BSP tree per mesh, objects by render_order "
           "then far to near: exact within a mesh, wrong where transparent objects interpenetrate.",
    order=by_render_order, software=draw_ordered, gl=IN_ORDER,
    order_independent=False, exact=False, blend_states="any", transparent_mesh=split_back_to_front)
