"""Tests of the built-in shapes: geometry, orientation, UVs, and parameter validation."""

from __future__ import annotations

import inspect
from collections import Counter

import numpy as np
import pytest

from softrender.errors import SceneError
from softrender.scene import shapes
from softrender.scene.mesh import Mesh
from softrender.scene.shapes import SHAPES, make_shape

CLOSED = ["cube", "sphere", "torus", "cylinder"]
ALL = sorted(SHAPES)


def corners(mesh: Mesh) -> np.ndarray:
    """(m, 3, 3) float64 triangle corners."""
    return mesh.positions[mesh.indices].astype(np.float64)


def face_cross(mesh: Mesh) -> np.ndarray:
    """Cross products of the triangles' edges: direction of the front face, length twice the area."""
    p = corners(mesh)
    return np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])


def signed_volume(mesh: Mesh) -> float:
    p = corners(mesh)
    return float(np.einsum("ij,ij->i", p[:, 0], np.cross(p[:, 1], p[:, 2])).sum() / 6.0)


def directed_edges(indices: np.ndarray) -> list[tuple[int, int]]:
    return [(int(a), int(b)) for tri in indices for a, b in ((tri[0], tri[1]), (tri[1], tri[2]), (tri[2], tri[0]))]


def welded_indices(mesh: Mesh) -> np.ndarray:
    """Indices after merging vertices at the same position (to 1e-6)."""
    _, inverse = np.unique(np.round(mesh.positions.astype(np.float64), 6), axis=0, return_inverse=True)
    return inverse.reshape(-1)[mesh.indices]


def assert_closed_and_consistent(indices: np.ndarray) -> None:
    """Every directed edge once and its reverse once: closed, manifold, consistently wound."""
    edges = Counter(directed_edges(indices))
    assert max(edges.values()) == 1
    assert all((b, a) in edges for a, b in edges)


# --------------------------------------------------------------------------- every shape


@pytest.mark.parametrize("name", ALL)
def test_record_types_and_unit_normals(name):
    mesh = make_shape(name, {})
    assert isinstance(mesh, Mesh)
    assert mesh.positions.dtype == np.float32 and mesh.indices.dtype == np.int32
    assert np.allclose(np.linalg.norm(mesh.normals, axis=1), 1.0, atol=1e-6)
    assert mesh.indices.min() >= 0 and mesh.indices.max() < len(mesh.positions)
    assert len(np.unique(mesh.indices)) == len(mesh.positions), "unused vertices"
    assert np.isfinite(mesh.positions).all()


@pytest.mark.parametrize("name", ALL)
def test_no_degenerate_triangles(name):
    mesh = make_shape(name, {})
    idx = mesh.indices
    assert ((idx[:, 0] != idx[:, 1]) & (idx[:, 1] != idx[:, 2]) & (idx[:, 0] != idx[:, 2])).all()
    assert (np.linalg.norm(face_cross(mesh), axis=1) > 1e-7).all()


@pytest.mark.parametrize("name", ALL)
def test_front_faces_agree_with_vertex_normals(name):
    mesh = make_shape(name, {})
    dots = np.einsum("mj,mkj->mk", face_cross(mesh), mesh.normals[mesh.indices].astype(np.float64))
    assert (dots > 0).all()


@pytest.mark.parametrize("name", CLOSED)
def test_closed_shapes_are_closed_and_wound_outward(name):
    mesh = make_shape(name, {})
    assert signed_volume(mesh) > 0
    assert_closed_and_consistent(welded_indices(mesh))


@pytest.mark.parametrize("name", ALL)
def test_uvs_in_unit_square(name):
    mesh = make_shape(name, {})
    if name == "gizmo":
        assert mesh.uvs is None
        return
    assert mesh.uvs is not None and mesh.uvs.dtype == np.float32
    assert mesh.uvs.min() >= 0.0 and mesh.uvs.max() <= 1.0


@pytest.mark.parametrize("name", ALL)
def test_cached_and_read_only(name):
    mesh = make_shape(name, {})
    assert make_shape(name, SHAPES[name].defaults) is mesh
    with pytest.raises(ValueError):
        mesh.positions[0, 0] = 5.0
    with pytest.raises(ValueError):
        mesh.indices[0, 0] = 1


def test_public_functions_match_registry():
    for name, spec in SHAPES.items():
        function = getattr(shapes, name)
        signature = inspect.signature(function)
        assert {k: p.default for k, p in signature.parameters.items()} == spec.defaults, name
        assert function() is make_shape(name, {})


def test_registry_defaults_are_valid():
    for spec in SHAPES.values():
        for param in spec.params:
            assert param.coerce(param.default) == param.default
            assert type(param.default) is param.type
            if param.type is not bool:
                assert param.min <= param.default <= param.max


# --------------------------------------------------------------------------- each shape


def test_cube():
    mesh = shapes.cube()
    assert len(mesh.positions) == 24 and mesh.triangle_count == 12
    assert np.allclose(np.abs(mesh.positions), 0.5)
    assert signed_volume(mesh) == pytest.approx(1.0, abs=1e-6)
    # flat: each face's four vertices have the same axis normal, and lie on that face
    for k in range(6):
        n = mesh.normals[4 * k: 4 * k + 4]
        assert np.allclose(n, n[0]) and np.isclose(np.abs(n[0]).max(), 1.0)
        assert np.allclose(mesh.positions[4 * k: 4 * k + 4] @ n[0], 0.5)
    assert signed_volume(shapes.cube(2.0)) == pytest.approx(8.0, abs=1e-5)


def test_sphere():
    segments, rings = 64, 32
    mesh = shapes.sphere()
    assert mesh.triangle_count == 2 * segments * (rings - 1)
    assert np.allclose(np.linalg.norm(mesh.positions, axis=1), 1.0, atol=1e-6)
    assert np.allclose(mesh.normals, mesh.positions, atol=1e-6)
    # an inscribed polyhedron: a little less than the ball's volume
    assert 0.99 * 4 / 3 * np.pi < signed_volume(mesh) < 4 / 3 * np.pi
    # pole fans: single triangles, each with exactly one corner on the pole
    at_pole = np.isclose(np.abs(mesh.positions[:, 2]), 1.0)[mesh.indices].sum(axis=1)
    assert at_pole.max() == 1 and (at_pole == 1).sum() == 2 * segments
    # standard parametrisation: u = longitude / 2pi, v = latitude from the south pole
    p, uv = mesh.positions.astype(np.float64), mesh.uvs.astype(np.float64)
    assert np.allclose(uv[:, 1], np.arcsin(np.clip(p[:, 2], -1, 1)) / np.pi + 0.5, atol=1e-5)
    inner = (np.abs(p[:, 2]) < 0.999) & (uv[:, 0] > 0) & (uv[:, 0] < 1)
    lon = np.mod(np.arctan2(p[inner, 1], p[inner, 0]), 2 * np.pi)
    assert np.allclose(uv[inner, 0], lon / (2 * np.pi), atol=1e-5)


def test_sphere_counts_follow_parameters():
    mesh = make_shape("sphere", {"segments": 5, "rings": 2})
    assert mesh.triangle_count == 2 * 5  # two pole fans, no band between
    assert signed_volume(mesh) > 0


def test_torus():
    segments, sides, major, minor = 64, 32, 1.0, 0.4
    mesh = shapes.torus()
    assert len(mesh.positions) == segments * sides
    assert mesh.triangle_count == 2 * segments * sides
    assert_closed_and_consistent(mesh.indices)  # watertight by index, no welding needed
    p = mesh.positions.astype(np.float64)
    ring = np.hypot(p[:, 0], p[:, 1])
    assert np.allclose(np.hypot(ring - major, p[:, 2]), minor, atol=1e-6)
    centre = np.column_stack([p[:, 0] / ring * major, p[:, 1] / ring * major, np.zeros(len(p))])
    assert np.allclose(mesh.normals, (p - centre) / minor, atol=1e-5)
    assert signed_volume(mesh) == pytest.approx(2 * np.pi**2 * major * minor**2, rel=0.01)
    thin = make_shape("torus", {"major": 2, "minor": 0.1, "segments": 8, "sides": 3})
    assert len(thin.positions) == 24 and signed_volume(thin) > 0


def test_helix():
    radius, tube, turns, height, segments, sides = 1.0, 0.2, 3.5, 2.0, 256, 16
    mesh = shapes.helix()
    assert len(mesh.positions) == (segments + 1) * (sides + 1)
    assert mesh.triangle_count == 2 * segments * sides
    rings = mesh.positions.astype(np.float64).reshape(segments + 1, sides + 1, 3)
    normals = mesh.normals.astype(np.float64).reshape(segments + 1, sides + 1, 3)
    t = np.arange(segments + 1) / segments
    phi = 2 * np.pi * turns * t
    path = np.column_stack([radius * np.cos(phi), radius * np.sin(phi), height * (t - 0.5)])
    assert np.allclose(rings[0, 0] - tube * normals[0, 0], [1.0, 0.0, -1.0], atol=1e-6)  # starts at z = -1
    assert np.allclose(np.linalg.norm(rings - path[:, None], axis=2), tube, atol=1e-5)
    assert np.allclose(rings - tube * normals, np.repeat(path[:, None], sides + 1, axis=1), atol=1e-5)
    # each cross-section is perpendicular to the path's tangent
    omega = 2 * np.pi * turns
    tangent = np.column_stack([-radius * omega * np.sin(phi), radius * omega * np.cos(phi), np.full_like(t, height)])
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    assert np.abs(np.einsum("ikj,ij->ik", normals, tangent)).max() < 1e-6
    # no twist: the frame turns with the path only, so vertex k's normal moves little per step
    step = np.einsum("ikj,ikj->ik", normals[1:], normals[:-1])
    assert step.min() > np.cos(2 * 2 * np.pi * turns / segments)
    # open: the two end rings are the only boundary
    edges = Counter(tuple(sorted(e)) for e in directed_edges(welded_indices(mesh)))
    assert sum(1 for count in edges.values() if count == 1) == 2 * sides


def test_helix_uvs_run_along_the_path():
    mesh = shapes.helix()
    uv = mesh.uvs.reshape(257, 17, 2)
    assert np.allclose(uv[:, 0, 0], np.arange(257) / 256)
    assert np.allclose(uv[0, :, 1], np.arange(17) / 16)


def test_plane():
    mesh = shapes.plane()
    assert mesh.triangle_count == 2 and len(mesh.positions) == 4
    assert np.allclose(mesh.normals, [0, 0, 1])
    assert np.allclose(mesh.positions[:, 2], 0) and np.allclose(np.abs(mesh.positions[:, :2]), 1)
    assert (face_cross(mesh)[:, 2] > 0).all()  # counter-clockwise seen from +z
    assert np.allclose(mesh.uvs, (mesh.positions[:, :2] + 1) / 2)
    fine = make_shape("plane", {"size": 4, "divisions": 4})
    assert len(fine.positions) == 25 and fine.triangle_count == 32
    assert np.allclose(fine.uvs, (fine.positions[:, :2] + 2) / 4)
    assert np.abs(face_cross(fine)[:, 2]).sum() / 2 == pytest.approx(16.0)


def test_cylinder():
    segments = 64
    mesh = shapes.cylinder()
    assert mesh.triangle_count == 4 * segments
    p, n = mesh.positions.astype(np.float64), mesh.normals.astype(np.float64)
    cap = np.isclose(np.abs(n[:, 2]), 1.0)
    side = ~cap
    assert np.allclose(np.hypot(p[side, 0], p[side, 1]), 1.0, atol=1e-6)
    assert np.allclose(n[side, 2], 0) and np.allclose(n[side, :2], p[side, :2], atol=1e-6)
    assert np.allclose(n[cap, 2], p[cap, 2])  # +z on top, -z below
    assert np.allclose(np.abs(p[:, 2]), 1.0)
    prism = segments / 2 * np.sin(2 * np.pi / segments) * 2.0
    assert signed_volume(mesh) == pytest.approx(prism, rel=1e-5)
    # side UVs: u around, v up
    assert np.allclose(mesh.uvs[side, 1], (p[side, 2] + 1) / 2)


def test_cylinder_without_caps_is_an_open_tube():
    mesh = shapes.cylinder(caps=False)
    assert mesh.triangle_count == 2 * 64
    assert np.allclose(mesh.normals[:, 2], 0)
    edges = Counter(tuple(sorted(e)) for e in directed_edges(welded_indices(mesh)))
    assert sum(1 for count in edges.values() if count == 1) == 2 * 64


def test_gizmo_axes_colours_and_extent():
    length, width = 1.0, 0.02
    mesh = shapes.gizmo()
    assert mesh.colors is not None and mesh.triangle_count == 3 * 12
    for axis in range(3):
        mine = np.all(mesh.colors == np.eye(3)[axis], axis=1)
        assert mine.sum() == 24
        p = mesh.positions[mine]
        others = [k for k in range(3) if k != axis]
        assert np.allclose(p[:, axis].max(), length) and p[:, axis].min() >= 0
        assert np.abs(p[:, others]).max() <= width / 2 + 1e-7
    # every triangle has one colour
    assert (mesh.colors[mesh.indices] == mesh.colors[mesh.indices][:, :1]).all()


def test_gizmo_axes_show_from_every_side():
    """From any direction not along the axis, each axis shows front faces of real area."""
    mesh = shapes.gizmo()
    cross = face_cross(mesh)
    colour = mesh.colors[mesh.indices[:, 0]]
    rng = np.random.default_rng(1)
    for view in rng.normal(size=(200, 3)):
        view /= np.linalg.norm(view)  # from the eye towards the scene
        for axis in range(3):
            if abs(view[axis]) > 0.9:
                continue
            facing = (cross @ -view) * np.all(colour == np.eye(3)[axis], axis=1)
            visible_area = facing[facing > 0].sum() / 2
            assert visible_area > 0.2 * 1.0 * 0.02


def test_gizmo_axes_do_not_overlap():
    """The prisms of two axes share at most an edge (no z-fighting at the origin)."""
    mesh = shapes.gizmo()
    for a in range(3):
        for b in range(3):
            if a == b:
                continue
            pa = mesh.positions[np.all(mesh.colors == np.eye(3)[a], axis=1)]
            pb = mesh.positions[np.all(mesh.colors == np.eye(3)[b], axis=1)]
            # along axis a, axis a's prism starts where axis b's prism ends (half a width out)
            assert pa[:, a].min() == pytest.approx(0.01) and pb[:, a].max() == pytest.approx(0.01)


# --------------------------------------------------------------------------- validation


def test_unknown_shape_lists_valid_names():
    with pytest.raises(SceneError) as err:
        make_shape("sphear", {}, file="scenes/a.toml", key="objects[0].shape")
    text = str(err.value)
    assert "sphear" in text and "scenes/a.toml" in text and "objects[0].shape" in text
    for name in ALL:
        assert name in text


def test_unknown_parameter_names_the_key_and_the_valid_ones():
    with pytest.raises(SceneError) as err:
        make_shape("sphere", {"segmentz": 3}, file="a.toml", key="objects[1].params")
    assert err.value.key == "objects[1].params.segmentz"
    assert "segments" in err.value.message and "rings" in err.value.message


@pytest.mark.parametrize("value", [3.0, 10.5, "8", True, None, [8]])
def test_int_parameter_rejects_non_integers(value):
    with pytest.raises(SceneError) as err:
        make_shape("sphere", {"segments": value}, key="k")
    assert err.value.key == "k.segments"
    assert "an integer from 3 to 1024" in err.value.message


@pytest.mark.parametrize("value", [True, False, "1.0", None])
def test_float_parameter_rejects_bool_and_text(value):
    with pytest.raises(SceneError, match="a number from"):
        make_shape("torus", {"major": value})


@pytest.mark.parametrize("shape, param, value", [
    ("sphere", "segments", 2), ("sphere", "segments", 1025), ("sphere", "rings", 1),
    ("torus", "minor", 0.0), ("helix", "turns", -1.0), ("plane", "divisions", 0),
    ("cube", "size", float("nan")), ("cube", "size", float("inf")),
])
def test_out_of_range_states_the_range(shape, param, value):
    with pytest.raises(SceneError) as err:
        make_shape(shape, {param: value}, key="s")
    spec = SHAPES[shape].param(param)
    assert "out of range" in err.value.message and spec.allowed() in err.value.message


def test_bool_parameter_takes_only_bool():
    assert make_shape("cylinder", {"caps": False}).triangle_count == 128
    assert make_shape("cylinder", {"caps": np.bool_(True)}).triangle_count == 256
    for value in (0, 1, "true", 1.0):
        with pytest.raises(SceneError, match="true or false"):
            make_shape("cylinder", {"caps": value})


def test_accepted_numbers():
    assert make_shape("torus", {"major": 2}) is make_shape("torus", {"major": 2.0})  # int for float
    assert make_shape("sphere", {"segments": np.int64(8)}) is make_shape("sphere", {"segments": 8})


def test_parameters_that_contradict_each_other():
    with pytest.raises(SceneError, match="minor"):
        make_shape("torus", {"major": 0.5, "minor": 0.5}, key="t")
    with pytest.raises(SceneError, match="curvature"):
        make_shape("helix", {"tube_radius": 1.5})
    with pytest.raises(SceneError, match="width"):
        make_shape("gizmo", {"length": 0.01, "width": 0.02})


def test_params_must_be_a_table():
    with pytest.raises(SceneError, match="table"):
        make_shape("cube", [("size", 2.0)])


def test_gizmo_axes_are_closed_prisms_wound_outward():
    """Each axis alone is a closed, consistently wound box of positive volume (visible with any culling)."""
    from softrender.scene.mesh import make_mesh

    mesh = shapes.gizmo()
    for axis in range(3):
        tri = np.all(mesh.colors[mesh.indices[:, 0]] == np.eye(3)[axis], axis=1)
        part = make_mesh(mesh.positions, mesh.normals, mesh.indices[tri])
        assert signed_volume(part) == pytest.approx((1.0 - 0.01) * 0.02 * 0.02, rel=1e-4)
        assert_closed_and_consistent(welded_indices(part))
