"""The BSP build on large convex meshes: median planes keep the tree shallow (O(n log n), not one triangle peeled
per node), the tree stays a valid BSP tree, and a build without a terminal reports its progress in plain lines."""

from __future__ import annotations

import numpy as np
import pytest

from softrender.scene.shapes import make_shape
from softrender.transparency import bsp


def _depth_and_check(tree) -> int:
    """The tree's depth; asserts every triangle lies on its side of every ancestor's plane (within the epsilon).

    The nodes in depth-first order, so that the nodes below a child are one span of that order: each node's plane
    is checked against the corners of all the triangles in its front span and in its back span at once (the same
    (triangle, ancestor plane, side) checks as walking each node's ancestors, in numpy instead of one Python step
    per node and ancestor)."""
    pos = tree.mesh.positions
    tris = tree.mesh.indices
    eps = 1e-5 * float(np.ptp(pos, axis=0).max())
    order, depth_of, span_end = [], {}, {}
    deepest = 0
    stack = [(tree.root, 0, False)]
    while stack:
        node, depth, done = stack.pop()
        if node < 0:
            continue
        if done:
            span_end[node] = len(order)
            continue
        depth_of[node] = len(order)
        order.append(node)
        deepest = max(deepest, depth)
        stack.append((node, depth, True))
        stack.append((tree.back[node], depth + 1, False))
        stack.append((tree.front[node], depth + 1, False))
    own = [tree.node_tris[tree.tri_start[n]:tree.tri_start[n] + tree.tri_count[n]] for n in order]
    first = np.concatenate([[0], np.cumsum([len(o) for o in own])])  # the rows of each node's triangles, in order
    corners = pos[tris[np.concatenate(own)]]  # (rows, 3 corners, xyz)
    for node in order:
        plane = tree.plane[node]
        for child, sign in ((tree.front[node], 1.0), (tree.back[node], -1.0)):
            if child < 0:
                continue
            rows = corners[first[depth_of[child]]:first[span_end[child]]]
            d = rows @ plane[:3] + plane[3]
            assert (sign * d >= -eps).all()
    return deepest


def test_a_sphere_builds_a_shallow_valid_tree():
    mesh = make_shape("sphere", {"segments": 128, "rings": 64})  # 16128 triangles, all of them convex
    tree = bsp.build(mesh, progress=False)
    depth = _depth_and_check(tree)
    # peeling one triangle per node (the triangles' own planes only) gave a chain of about n / 2 nodes
    assert depth < 200, depth
    order = tree.back_to_front(np.array([0.0, -5.0, 0.5]))
    assert len(np.unique(order)) == len(order) < 3 * len(mesh.indices)  # each piece once; splits stay few
    # the pieces drawn cover the sphere exactly: their area is the mesh's (a straddling triangle's row stays in
    # the split mesh, unused, beside its pieces)
    assert np.isclose(_area(tree.mesh.positions, tree.mesh.indices[order]), _area(mesh.positions, mesh.indices),
                      rtol=1e-6)


def _area(pos, tris) -> float:
    p = np.asarray(pos, np.float64)[tris]
    return float(np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1).sum() / 2)


def test_progress_lines_without_a_terminal(capsys, monkeypatch):
    monkeypatch.setattr(bsp, "PROGRESS_EVERY", 0.0)
    monkeypatch.setattr(bsp, "PROGRESS_AFTER", 0.0)
    bsp.build(make_shape("sphere", {"segments": 8, "rings": 4}), progress=False)  # loads the builder
    bsp.build(make_shape("sphere", {"segments": 512, "rings": 256}), progress=True)
    err = capsys.readouterr().err
    assert "building the BSP tree of" in err and "triangles placed" in err, err


@pytest.mark.slow
def test_a_million_triangle_sphere_builds_in_under_25_cpu_seconds():
    """Issue 15: the 1M-triangle sphere builds in under 30 s. Timed in CPU seconds of this process (the build's
    thread included), not wall-clock, which the shared machine's load stretches; the build was 5.3 s of CPU."""
    import time

    bsp.build(make_shape("sphere", {"segments": 8, "rings": 4}), progress=False)  # loads the builder
    mesh = make_shape("sphere", {"segments": 1024, "rings": 512})
    assert len(mesh.indices) > 1_000_000
    start = time.process_time()
    tree = bsp.build(mesh, progress=False)
    seconds = time.process_time() - start
    assert seconds < 25, seconds
    assert len(tree.back_to_front(np.array([0.0, -5.0, 0.5]))) >= len(mesh.indices)
