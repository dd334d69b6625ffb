"""Tests of scene export: round trips through load_mesh_file, validation, atomic writes."""

from __future__ import annotations

import json

import numpy as np
import pytest

from softrender.errors import SceneError
from softrender.scene import shapes
from softrender.scene.export import EXPORT_EXTENSIONS, export_meshes
from softrender.scene.loaders import load_mesh_file

#: glTF keeps colours as 8 bits, trimesh keeps base colours as 8 bits
COLOUR_TOL = 0.5 / 255 + 1e-6


def rotation(angle: float, axis) -> np.ndarray:
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    x, y, z = axis
    c, s = np.cos(angle), np.sin(angle)
    k = np.array([[0, -z, y], [z, 0, -x], [-y, x, 0]])
    m = np.eye(4)
    m[:3, :3] = np.eye(3) + s * k + (1 - c) * k @ k
    return m


def translation(offset) -> np.ndarray:
    m = np.eye(4)
    m[:3, 3] = offset
    return m


def world_corners(mesh, model=None) -> np.ndarray:
    """Triangle corners (m, 3, 3), moved by ``model`` when given."""
    p = mesh.positions.astype(np.float64)
    if model is not None:
        p = p @ model[:3, :3].T + model[:3, 3]
    return p[mesh.indices]


def corner_normals(mesh) -> np.ndarray:
    return mesh.normals.astype(np.float64)[mesh.indices]


def signed_volume(mesh) -> float:
    p = world_corners(mesh)
    return float(np.einsum("ij,ij->i", p[:, 0], np.cross(p[:, 1], p[:, 2])).sum() / 6.0)


def sample_parts():
    return [
        (shapes.cube(), translation([1, 2, 3]), (1.0, 0.0, 0.0, 1.0), "red_cube"),
        (shapes.sphere(16, 8), rotation(0.7, [1, 1, 0]) @ np.diag([2.0, 1.0, 0.5, 1.0]), (0.2, 0.4, 0.6, 0.5), "ball"),
        (shapes.torus(segments=12, sides=6), np.diag([-1.0, 1.0, 1.0, 1.0]) @ translation([3, 0, 0]),
         (1.0, 1.0, 1.0, 1.0), "mirrored torus"),
        (shapes.gizmo(), translation([0, 0, -2]), (1.0, 1.0, 1.0, 1.0), "gizmo"),
        (shapes.gizmo(), np.eye(4), (0.5, 0.5, 0.5, 1.0), "grey_gizmo"),
    ]


def loaded_by_name(path):
    parts = load_mesh_file(path)
    return {m.name.split(":", 1)[1]: m for m in parts}


@pytest.mark.parametrize("ext", EXPORT_EXTENSIONS)
def test_round_trip_positions_normals_colours(tmp_path, ext):
    parts = sample_parts()
    path = tmp_path / f"scene{ext}"
    export_meshes(parts, path)
    loaded = loaded_by_name(path)
    # COLLADA ids must be XML names: a name with a space comes back cleaned up
    names = {"mirrored torus": "mirrored_torus-2"} if ext == ".dae" else {}
    assert set(loaded) == {names.get(name, name) for *_, name in parts}

    for mesh, model, rgba, name in parts:
        got = loaded[names.get(name, name)]
        assert got.triangle_count == mesh.triangle_count
        expected = world_corners(mesh, model)
        corners, normals = world_corners(got), corner_normals(got)
        order = [0, 1, 2]
        if np.linalg.det(model[:3, :3]) < 0:  # the loader reverses mirrored triangles
            order = [0, 2, 1]
            corners, normals = corners[:, order], normals[:, order]
        assert np.allclose(corners, expected, atol=1e-5), name
        # normals: the model's inverse transpose applied to the mesh's normals
        want = mesh.normals.astype(np.float64) @ np.linalg.inv(model[:3, :3])
        want = (want / np.linalg.norm(want, axis=1, keepdims=True))[mesh.indices]
        assert np.allclose(normals, want, atol=1e-5), name
        # colours: the base colour times the vertex colours; white everywhere is no colour
        colours = np.ones((len(mesh.positions), 3)) if mesh.colors is None else mesh.colors.astype(float)
        colours = (colours * rgba[:3])[mesh.indices]
        if np.allclose(colours, 1.0):
            assert got.colors is None, name
        else:
            assert np.allclose(got.colors[got.indices][:, order], colours, atol=COLOUR_TOL), name
        if mesh.uvs is not None:
            assert np.allclose(got.uvs[got.indices][:, order], mesh.uvs[mesh.indices], atol=1e-6), name
        else:
            assert got.uvs is None, name


@pytest.mark.parametrize("ext", EXPORT_EXTENSIONS)
def test_mirrored_part_stays_outward(tmp_path, ext):
    path = tmp_path / f"m{ext}"
    export_meshes([(shapes.cube(), np.diag([-1.0, 2.0, 1.0, 1.0]), (1, 1, 1, 1), "m")], path)
    (mesh,) = load_mesh_file(path)
    assert signed_volume(mesh) == pytest.approx(2.0, abs=1e-5)
    p = world_corners(mesh)
    face = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    assert (np.einsum("mj,mkj->mk", face, corner_normals(mesh)) > 0).all()


def test_gltf_is_one_file_with_nodes_and_materials(tmp_path):
    path = tmp_path / "s.gltf"
    export_meshes(sample_parts(), path)
    assert [p.name for p in tmp_path.iterdir()] == ["s.gltf"]  # buffers embedded
    tree = json.loads(path.read_text())
    nodes = {n["name"]: n for n in tree["nodes"] if "mesh" in n}
    assert set(nodes) == {"red_cube", "ball", "mirrored torus", "gizmo", "grey_gizmo"}
    factors = sorted(tuple(round(v, 3) for v in m["pbrMetallicRoughness"]["baseColorFactor"]) for m in tree["materials"])
    assert (0.2, 0.4, 0.6, 0.502) in factors or (0.2, 0.4, 0.6, 0.498) in factors
    blend = [m for m in tree["materials"] if m.get("alphaMode") == "BLEND"]
    assert len(blend) == 1


def test_dae_writes_matrices_and_diffuse(tmp_path):
    import collada

    path = tmp_path / "s.dae"
    model = translation([1, 2, 3]) @ rotation(0.3, [0, 0, 1])
    export_meshes([(shapes.cube(), model, (0.25, 0.5, 0.75, 1.0), "c")], path)
    doc = collada.Collada(str(path))
    (node,) = doc.scene.nodes
    assert np.allclose(node.matrix, model, atol=1e-6)
    assert np.allclose(doc.materials[0].effect.diffuse, (0.25, 0.5, 0.75, 1.0))


def test_names_are_made_unique(tmp_path):
    path = tmp_path / "u.glb"
    export_meshes([(shapes.cube(), np.eye(4), (1, 0, 0, 1), "a"), (shapes.cube(), translation([2, 0, 0]), (0, 1, 0, 1), "a")], path)
    loaded = loaded_by_name(path)
    assert set(loaded) == {"a", "a_1"}
    assert np.allclose(loaded["a_1"].colors, [0, 1, 0])
    assert np.allclose(loaded["a_1"].positions.min(axis=0), [1.5, -0.5, -0.5])


def test_unknown_extension(tmp_path):
    with pytest.raises(SceneError) as err:
        export_meshes(sample_parts(), tmp_path / "s.obj")
    assert "s.obj" in str(err.value)
    for ext in EXPORT_EXTENSIONS:
        assert ext in str(err.value)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("bad, message", [
    ([], "no parts"),
    ([("not a mesh", np.eye(4), (1, 1, 1, 1), "x")], "expected a Mesh"),
    ([(shapes.cube(), np.eye(3), (1, 1, 1, 1), "x")], "4x4"),
    ([(shapes.cube(), np.full((4, 4), np.nan), (1, 1, 1, 1), "x")], "4x4"),
    ([(shapes.cube(), np.eye(4), (1, 1, 1), "x")], "rgba"),
    ([(shapes.cube(), np.eye(4), (2, 0, 0, 1), "x")], "rgba"),
    ([(shapes.cube(), np.eye(4))], "must be"),
])
def test_bad_parts(tmp_path, bad, message):
    with pytest.raises(SceneError, match=message):
        export_meshes(bad, tmp_path / "s.glb")
    assert list(tmp_path.iterdir()) == []


def test_failure_leaves_the_old_file_and_no_temporary(tmp_path, monkeypatch):
    path = tmp_path / "s.glb"
    path.write_bytes(b"old contents")
    import softrender.scene.export as export

    def broken_replace(src, dst):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(export.os, "replace", broken_replace)
    with pytest.raises(SceneError, match="cannot be written"):
        export_meshes(sample_parts(), path)
    assert path.read_bytes() == b"old contents"
    assert [p.name for p in tmp_path.iterdir()] == ["s.glb"]


def test_missing_directory(tmp_path):
    with pytest.raises(SceneError, match="cannot be written"):
        export_meshes(sample_parts(), tmp_path / "nope" / "s.glb")


def test_overwrites_and_has_normal_permissions(tmp_path):
    path = tmp_path / "s.glb"
    path.write_bytes(b"old")
    export_meshes(sample_parts()[:1], path)
    assert path.read_bytes()[:4] == b"glTF"
    assert path.stat().st_mode & 0o644 == 0o644
