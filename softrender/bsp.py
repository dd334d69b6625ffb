"""Binary space partitioning trees: transparent meshes drawn back to front, triangle by triangle.

Build (Fuchs, Kedem and Naylor 1980), once per mesh, cached
----------------------------------------------------------
Pick a splitting plane among the node's triangles (the candidate, of a few
sampled, that splits the fewest triangles and balances best); triangles in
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

from .mesh import Mesh, make_mesh

EPSILON = 1e-6          # relative to the mesh's size
CANDIDATES = 6          # splitting planes tried per node
SAMPLE = 64             # triangles each candidate is scored on
PROGRESS_AFTER = 1.0    # seconds before a build shows a progress bar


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


@nb.njit(cache=True, nogil=True)
def _distances(positions, triangles, tris, plane, eps):
    """Signed distances (n, 3) of the vertices of triangles ``tris`` to ``plane``, 0 within ``eps``."""
    d = np.empty((tris.shape[0], 3))
    for k in range(tris.shape[0]):
        for j in range(3):
            p = positions[triangles[tris[k], j]]
            v = plane[0] * p[0] + plane[1] * p[1] + plane[2] * p[2] + plane[3]
            d[k, j] = 0.0 if abs(v) <= eps else v
    return d


class _Growing:
    """A numpy array that grows by rows (amortised doubling)."""

    def __init__(self, rows: np.ndarray):
        self.data = np.array(rows, copy=True)
        self.n = len(rows)

    def append(self, row) -> int:
        if self.n == len(self.data):
            self.data = np.concatenate([self.data, np.empty_like(self.data[: max(self.n, 16)])])
        self.data[self.n] = row
        self.n += 1
        return self.n - 1

    @property
    def rows(self) -> np.ndarray:
        return self.data[: self.n]


class _Builder:
    """Holds the growing vertex and triangle arrays while triangles are split."""

    def __init__(self, mesh: Mesh, seed: int = 0):
        self.attrs = {"positions": _Growing(mesh.positions.astype(np.float64)),
                      "normals": _Growing(mesh.normals.astype(np.float64))}
        if mesh.colors is not None:
            self.attrs["colors"] = _Growing(mesh.colors.astype(np.float64))
        if mesh.uvs is not None:
            self.attrs["uvs"] = _Growing(mesh.uvs.astype(np.float64))
        if mesh.tangents is not None:
            self.attrs["tangents"] = _Growing(mesh.tangents.astype(np.float64))
        self.tris = _Growing(mesh.indices.astype(np.int64))
        self.rng = np.random.default_rng(seed)
        span = np.ptp(mesh.positions, axis=0) if len(mesh.positions) else np.ones(3)
        self.eps = EPSILON * max(float(np.abs(span).max()), 1e-12)

    def lerp_vertex(self, a: int, b: int, t: float) -> int:
        for name, arr in self.attrs.items():
            v = (1.0 - t) * arr.data[a] + t * arr.data[b]
            if name == "normals":
                v = v / max(np.linalg.norm(v), 1e-30)
            elif name == "tangents":  # keep the handedness w of the first vertex, renormalise the direction
                v = np.append(v[:3] / max(np.linalg.norm(v[:3]), 1e-30), arr.data[a][3])
            k = arr.append(v)
        return k

    def split(self, t: int, d: np.ndarray, front: list, back: list) -> None:
        """Cut triangle ``t`` (signed distances ``d`` of its vertices, snapped to 0 within eps) along the plane."""
        v = self.tris.data[t].tolist()
        poly_f, poly_b = [], []
        for i in range(3):  # Sutherland-Hodgman against the plane, both sides at once
            j = (i + 1) % 3
            a, b, da, db = v[i], v[j], d[i], d[j]
            if da >= 0:
                poly_f.append(a)
            if da <= 0:
                poly_b.append(a)
            if (da > 0 and db < 0) or (da < 0 and db > 0):
                m = self.lerp_vertex(a, b, da / (da - db))
                poly_f.append(m)
                poly_b.append(m)
        for poly, out in ((poly_f, front), (poly_b, back)):
            for k in range(1, len(poly) - 1):
                out.append(self.tris.append((poly[0], poly[k], poly[k + 1])))

    def planes_of(self, tris: np.ndarray):
        """Unit planes (k, 4) of triangles, and which are degenerate."""
        p = self.attrs["positions"].data[self.tris.data[tris]]
        n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
        length = np.linalg.norm(n, axis=1)
        ok = length > 0
        n[ok] /= length[ok, None]
        return np.concatenate([n, -np.einsum("ij,ij->i", n, p[:, 0])[:, None]], axis=1), ok

    def distances(self, tris: np.ndarray, plane: np.ndarray) -> np.ndarray:
        return _distances(self.attrs["positions"].data, self.tris.data, tris, plane, self.eps)

    def choose(self, tris: np.ndarray):
        """The candidate plane with the fewest splits, then the best balance, scored on a sample.

        Returns (plane, distances of all ``tris``) or None when every triangle is degenerate.
        """
        picks = tris if len(tris) <= CANDIDATES else tris[self.rng.integers(0, len(tris), CANDIDATES)]
        sample = tris if len(tris) <= SAMPLE else tris[self.rng.integers(0, len(tris), SAMPLE)]
        planes, ok = self.planes_of(picks)
        best = None
        for plane in planes[ok]:
            d = self.distances(sample, plane)
            n_front = int(((d >= 0).all(axis=1) & (d > 0).any(axis=1)).sum())
            n_back = int(((d <= 0).all(axis=1) & (d < 0).any(axis=1)).sum())
            n_split = int(((d > 0).any(axis=1) & (d < 0).any(axis=1)).sum())
            score = 8 * n_split + abs(n_front - n_back)
            if best is None or score < best[0]:
                best = (score, plane)
        return None if best is None else (best[1], self.distances(tris, best[1]))


def build(mesh: Mesh, progress: bool = True) -> BSPTree:
    """Build the BSP tree of ``mesh`` (see the module docstring)."""
    start = time.perf_counter()
    b = _Builder(mesh)
    total = len(mesh.indices)
    planes, fronts, backs, starts, counts, node_tris = [], [], [], [], [], []
    all_tris = np.arange(total)
    _, ok = b.planes_of(all_tris)
    # Each stack entry: (triangles, parent node, which side of the parent: 0 front, 1 back)
    stack = [(all_tris[ok], -1, 0)]
    shown, placed, last = False, 0, 0.0
    tty = progress and sys.stderr.isatty()
    while stack:
        tris, parent, side = stack.pop()
        if len(tris) == 0:
            continue
        chosen = b.choose(tris)
        if chosen is None:  # only degenerate triangles left (pieces of splits)
            continue
        plane, d = chosen
        node = len(planes)
        planes.append(plane)
        fronts.append(-1)
        backs.append(-1)
        if parent >= 0:
            (fronts if side == 0 else backs)[parent] = node
        on_plane = (d == 0).all(axis=1)
        in_front = ~on_plane & (d >= 0).all(axis=1)
        behind = ~on_plane & (d <= 0).all(axis=1)
        straddle = ~(on_plane | in_front | behind)
        front, back = [], []  # the pieces of the straddling triangles
        for t, dt in zip(tris[straddle], d[straddle]):
            b.split(int(t), dt, front, back)
        on = tris[on_plane]
        starts.append(len(node_tris))
        counts.append(len(on))
        node_tris.extend(on.tolist())
        placed += len(on)
        stack.append((np.concatenate([tris[behind], np.array(back, np.int64)]), node, 1))
        stack.append((np.concatenate([tris[in_front], np.array(front, np.int64)]), node, 0))
        now = time.perf_counter()
        if tty and now - start > PROGRESS_AFTER and now - last > 0.1:
            shown, last = True, now
            bar = int(30 * min(placed / max(total, 1), 1.0))
            sys.stderr.write(f"\rbuilding the BSP tree of {mesh.name}: [{'#' * bar}{'.' * (30 - bar)}] "
                             f"{placed} triangles placed")
            sys.stderr.flush()
    seconds = time.perf_counter() - start
    if shown:
        sys.stderr.write("\n")
    elif progress and seconds > PROGRESS_AFTER:
        sys.stderr.write(f"built the BSP tree of {mesh.name} in {seconds:.1f} s\n")
    a = {k: v.rows for k, v in b.attrs.items()}
    split_mesh = make_mesh(a["positions"], a["normals"], b.tris.rows, colors=a.get("colors"), uvs=a.get("uvs"),
                           name=f"{mesh.name} (bsp)", tangents=a.get("tangents"), textures=mesh.textures)
    as_i64 = lambda x: np.array(x, np.int64)
    return BSPTree(split_mesh, np.array(planes, np.float64).reshape(-1, 4), as_i64(fronts), as_i64(backs),
                   as_i64(starts), as_i64(counts), as_i64(node_tris), 0 if planes else -1,
                   time.perf_counter() - start)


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
