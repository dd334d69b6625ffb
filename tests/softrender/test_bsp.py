"""BSP trees: the split mesh covers the same surface, and the traversal is back to front."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

import softrender
from softrender.compare import compare_images
from softrender.scene import shapes
from softrender.transparency import bsp


def areas(mesh) -> np.ndarray:
    p = mesh.positions[mesh.indices].astype(np.float64)
    return 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)


@pytest.fixture(scope="module")
def torus_tree():
    return shapes.make_shape("torus", {"segments": 24, "sides": 12}), bsp.build(
        shapes.make_shape("torus", {"segments": 24, "sides": 12}), progress=False)


def test_split_mesh_covers_the_same_surface(torus_tree):
    mesh, tree = torus_tree
    assert len(tree.node_tris) > len(mesh.indices)          # a torus cannot be ordered without splits
    # (the split mesh stores float32 positions, like every mesh)
    assert areas(tree.mesh)[tree.node_tris].sum() == pytest.approx(areas(mesh).sum(), rel=1e-6)
    assert len(np.unique(tree.node_tris)) == len(tree.node_tris)


def subtree(tree, node) -> set[int]:
    if node < 0:
        return set()
    own = set(tree.node_tris[tree.tri_start[node]:tree.tri_start[node] + tree.tri_count[node]].tolist())
    return own | subtree(tree, tree.front[node]) | subtree(tree, tree.back[node])


@pytest.mark.parametrize("eye", [(0.0, 0.0, 5.0), (3.0, -2.0, 0.5), (0.2, 0.1, 0.0), (-4.0, 1.0, -2.0)])
def test_traversal_is_back_to_front_at_every_node(torus_tree, eye):
    _, tree = torus_tree
    order = tree.back_to_front(np.array(eye))
    assert sorted(order.tolist()) == sorted(tree.node_tris.tolist())
    position = {t: k for k, t in enumerate(order.tolist())}
    for node in range(tree.node_count):
        side = tree.plane[node, :3] @ np.array(eye) + tree.plane[node, 3]
        far, near = (tree.back[node], tree.front[node]) if side >= 0 else (tree.front[node], tree.back[node])
        own = tree.node_tris[tree.tri_start[node]:tree.tri_start[node] + tree.tri_count[node]]
        far_set, near_set = subtree(tree, far), subtree(tree, near)
        if far_set and len(own):
            assert max(position[t] for t in far_set) < min(position[t] for t in own)
        if near_set and len(own):
            assert min(position[t] for t in near_set) > max(position[t] for t in own)


def ray_hits(origin, direction, p):
    """Distances along the ray to the triangles ``p`` (k, 3, 3) it hits (Moeller-Trumbore), inf where it misses."""
    e1, e2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    h = np.cross(direction, e2)
    a = np.einsum("kc,kc->k", e1, h)
    with np.errstate(divide="ignore", invalid="ignore"):
        f = 1.0 / a
        s = origin - p[:, 0]
        u = f * np.einsum("kc,kc->k", s, h)
        q = np.cross(s, e1)
        v = f * (q @ direction)
        t = f * np.einsum("kc,kc->k", e2, q)
    hit = (np.abs(a) > 1e-12) & (u > 1e-6) & (v > 1e-6) & (u + v < 1 - 1e-6) & (t > 1e-9)
    return np.where(hit, t, np.inf)


def test_along_any_ray_farther_triangles_come_first():
    """The property blending needs: wherever triangles overlap on screen, the farther one is drawn first."""
    mesh = shapes.make_shape("torus", {"segments": 24, "sides": 12})
    tree = bsp.build(mesh, progress=False)
    rng = np.random.default_rng(4)
    for eye in (np.array([2.0, -3.0, 1.5]), np.array([0.3, 0.2, 4.0])):
        order = tree.back_to_front(eye)
        p = tree.mesh.positions[tree.mesh.indices[order]].astype(np.float64)
        checked = 0
        for _ in range(150):
            target = rng.uniform(-1.4, 1.4, 3) * [1, 1, 0.4]
            direction = (target - eye) / np.linalg.norm(target - eye)
            t = ray_hits(eye, direction, p)
            hits = np.flatnonzero(np.isfinite(t))       # positions in the drawing order
            if len(hits) > 1:
                checked += 1
                assert (np.diff(t[hits]) < 1e-9).all(), "a nearer triangle is drawn before a farther one"
        assert checked > 50


def test_bsp_agrees_with_the_abuffer_without_intersections_and_not_with_them():
    from support import SCENES

    separate = softrender.load_scene(SCENES / "transparency_bsp.toml")
    a = softrender.render(separate)
    b = softrender.render(replace(separate, render=replace(separate.render, transparency="abuffer")))
    assert compare_images(a, b, separate).passed

    crossing = softrender.load_scene(SCENES / "transparency_bsp_intersecting.toml")
    a = softrender.render(crossing)
    b = softrender.render(replace(crossing, render=replace(crossing.render, transparency="abuffer")))
    diff = np.abs(a.astype(int) - b.astype(int)).max(axis=2)
    assert (diff > 8).sum() > 200, "interpenetrating transparent objects should come out wrong with BSP order"


def test_split_vertices_carry_every_attribute_interpolated():
    """Attributes that are linear in the position stay so at the new vertices; normals and tangents stay unit,
    and a tangent keeps its handedness."""
    from softrender.scene.mesh import make_mesh

    torus = shapes.make_shape("torus", {"segments": 24, "sides": 12})
    p = torus.positions.astype(np.float64)
    linear = lambda q: np.stack([q[:, 0] + 2 * q[:, 1], q[:, 2] - q[:, 0], 0.5 * q[:, 1]], axis=1)
    handed = np.where(p[:, 0] > 0, 1.0, -1.0)
    mesh = make_mesh(p, torus.normals, torus.indices, colors=linear(p), uvs=linear(p)[:, :2],
                     tangents=np.concatenate([torus.normals[:, [1, 2, 0]], handed[:, None]], axis=1), name="attrs")
    tree = bsp.build(mesh, progress=False)
    out = tree.mesh
    assert len(out.positions) > len(p)                                  # splits made new vertices
    q = out.positions.astype(np.float64)
    np.testing.assert_allclose(out.colors, linear(q), atol=1e-5)
    np.testing.assert_allclose(out.uvs, linear(q)[:, :2], atol=1e-5)
    np.testing.assert_allclose(np.linalg.norm(out.normals, axis=1), 1.0, atol=1e-6)
    np.testing.assert_allclose(np.linalg.norm(out.tangents[:, :3], axis=1), 1.0, atol=1e-6)
    assert set(np.unique(out.tangents[:, 3]).tolist()) == {-1.0, 1.0}


class _Terminal:
    def __init__(self):
        self.text = ""

    def isatty(self):
        return True

    def write(self, s):
        self.text += s

    def flush(self):
        pass


def test_a_build_reports_itself_on_a_terminal_past_the_threshold(monkeypatch):
    helix = shapes.make_shape("helix", {})
    term = _Terminal()
    monkeypatch.setattr(bsp.sys, "stderr", term)
    monkeypatch.setattr(bsp, "PROGRESS_AFTER", 0.0)
    tree = bsp.build(helix)
    assert f"the BSP tree of {helix.name}" in term.text and tree.node_count > 0
    term.text = ""
    bsp.build(helix, progress=False)
    assert term.text == ""


def test_the_same_tree_every_build():
    mesh = shapes.make_shape("torus", {"segments": 24, "sides": 12})
    a, b = bsp.build(mesh, progress=False), bsp.build(mesh, progress=False)
    for f in ("plane", "front", "back", "tri_start", "tri_count", "node_tris"):
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f))
    np.testing.assert_array_equal(a.mesh.indices, b.mesh.indices)
