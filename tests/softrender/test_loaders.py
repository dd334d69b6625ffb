"""Tests of mesh file loading: formats, transforms, normals, colours, UVs, errors, caching."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
import trimesh
from trimesh.visual.material import PBRMaterial
from trimesh.visual.texture import TextureVisuals

from softrender.errors import SceneError
from softrender.scene.loaders import MESH_EXTENSIONS, load_mesh_file, smooth_normals

MODELS = Path(__file__).resolve().parents[2] / ".." / "shared" / "models"


def model(name: str) -> Path:
    path = MODELS / name
    if not path.is_file():
        pytest.skip(f"test model {name} not found in ../shared/models/ (beside the project checkout)")
    return path


def face_cross(mesh) -> np.ndarray:
    p = mesh.positions[mesh.indices].astype(np.float64)
    return np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])


def signed_volume(mesh) -> float:
    p = mesh.positions[mesh.indices].astype(np.float64)
    return float(np.einsum("ij,ij->i", p[:, 0], np.cross(p[:, 1], p[:, 2])).sum() / 6.0)


def world_corners(mesh) -> np.ndarray:
    """The triangles' corners, (m, 3, 3): independent of how vertices are shared."""
    return mesh.positions[mesh.indices].astype(np.float64)


def write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


TRIANGLE_OBJ = "v 0 0 0\nv 1 0 0\nv 0 1 0\n"


# --------------------------------------------------------------------------- formats


def test_obj_normals_from_the_file_are_kept(tmp_path):
    # deliberately not the face normal (0, 0, 1), to see that they are not recomputed
    tilted = np.array([[0.6, 0.0, 0.8], [0.0, 0.6, 0.8], [0.0, 0.0, 1.0]])
    text = TRIANGLE_OBJ + "".join(f"vn {x} {y} {z}\n" for x, y, z in tilted) + "f 1//1 2//2 3//3\n"
    (mesh,) = load_mesh_file(write(tmp_path / "n.obj", text))
    assert np.allclose(mesh.normals, tilted, atol=1e-6)
    assert mesh.colors is None and mesh.uvs is None
    assert mesh.name == "n.obj"


def test_obj_without_normals_gets_smooth_area_weighted_ones(tmp_path):
    # two triangles folded along the x axis: area 1/2 facing +z, area 1 facing -y
    text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 -2\nf 1 2 3\nf 1 4 2\n"
    (mesh,) = load_mesh_file(write(tmp_path / "s.obj", text))
    at = {tuple(int(v) for v in p): n for p, n in zip(mesh.positions, mesh.normals)}
    shared = np.array([0.0, -1.0, 0.5]) / np.linalg.norm([0.0, -1.0, 0.5])  # weighted by area
    assert np.allclose(at[(0, 0, 0)], shared, atol=1e-6) and np.allclose(at[(1, 0, 0)], shared, atol=1e-6)
    assert np.allclose(at[(0, 1, 0)], [0, 0, 1], atol=1e-6)
    assert np.allclose(at[(0, 0, -2)], [0, -1, 0], atol=1e-6)


def test_smooth_normals_are_shared_across_seams():
    # the same corner twice (as at a UV seam): both copies get the same, combined normal
    positions = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 0], [0, 0, 1]], dtype=float)
    faces = np.array([[0, 1, 2], [3, 4, 1]])
    normals = smooth_normals(positions, faces)
    assert np.allclose(normals[0], normals[3])
    assert np.allclose(normals[0], np.array([0, 1, 1]) / np.sqrt(2))  # (0, 0, 1) + (0, 1, 0), equal areas
    assert np.allclose(normals[2], [0, 0, 1]) and np.allclose(normals[4], [0, 1, 0])


def test_obj_with_mtl_colours_per_material(tmp_path):
    write(tmp_path / "m.mtl", "newmtl red\nKd 1 0 0\nnewmtl white\nKd 1 1 1\n")
    text = "mtllib m.mtl\n" + TRIANGLE_OBJ + "v 0 0 1\nusemtl red\nf 1 2 3\nusemtl white\nf 1 3 4\n"
    parts = load_mesh_file(write(tmp_path / "m.obj", text))
    assert len(parts) == 2
    by_colour = {p.colors is None: p for p in parts}
    assert set(by_colour) == {True, False}  # the white part carries no colour
    assert np.allclose(by_colour[False].colors, [1, 0, 0])
    assert np.allclose(face_cross(by_colour[False])[0], [0, 0, 1])


def test_obj_vertex_colours(tmp_path):
    text = "v 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 0 1 0 0 0 1\nf 1 2 3\n"
    (mesh,) = load_mesh_file(write(tmp_path / "c.obj", text))
    for p, c in zip(mesh.positions, mesh.colors):
        expect = {(0, 0, 0): (1, 0, 0), (1, 0, 0): (0, 1, 0), (0, 1, 0): (0, 0, 1)}[tuple(int(v) for v in p)]
        assert np.allclose(c, expect)


def test_obj_uvs_without_material_get_no_grey(tmp_path):
    """trimesh gives such a part a default grey material; it must not become a colour."""
    text = TRIANGLE_OBJ + "vt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n"
    (mesh,) = load_mesh_file(write(tmp_path / "uv.obj", text))
    assert mesh.colors is None
    assert mesh.uvs is not None and np.allclose(mesh.uvs, mesh.positions[:, :2])


def test_ply_with_normals_and_face_colours(tmp_path):
    box = trimesh.creation.box()
    box.visual.face_colors = np.tile([[255, 0, 0, 255], [0, 0, 255, 255]], (6, 1))
    box.export(tmp_path / "box.ply")
    (mesh,) = load_mesh_file(tmp_path / "box.ply")
    assert mesh.triangle_count == 12
    assert len(mesh.positions) == 36  # face colours: every triangle has its own vertices
    colours = mesh.colors[mesh.indices]
    assert np.allclose(colours[0::2], [1, 0, 0]) and np.allclose(colours[1::2], [0, 0, 1])
    assert signed_volume(mesh) == pytest.approx(1.0, abs=1e-6)


def test_ply_vertex_normals_and_colours(tmp_path):
    sphere = trimesh.creation.icosphere(subdivisions=2)
    fake = np.tile([0.0, 0.0, 1.0], (len(sphere.vertices), 1))
    sphere.vertex_normals = fake  # stored normals: different from what would be computed
    sphere.visual.vertex_colors = [0, 255, 0, 255]
    sphere.export(tmp_path / "s.ply", vertex_normal=True)
    (mesh,) = load_mesh_file(tmp_path / "s.ply")
    assert np.allclose(mesh.normals, fake, atol=1e-6)
    assert np.allclose(mesh.colors, [0, 1, 0])


def test_stl_is_smooth_shaded_across_its_unshared_corners(tmp_path):
    sphere = trimesh.creation.icosphere(subdivisions=3)
    sphere.export(tmp_path / "s.stl")
    (mesh,) = load_mesh_file(tmp_path / "s.stl")
    assert len(mesh.positions) == 3 * mesh.triangle_count  # STL shares no vertices
    # smooth: close to radial (0.011 at most here), where flat normals are up to 0.09 off
    assert np.abs(mesh.normals - mesh.positions).max() < 0.02
    assert signed_volume(mesh) > 4.0


def test_multi_mesh_glb_with_transforms_and_colours(tmp_path):
    red_box = trimesh.creation.box(extents=(1, 2, 3))
    red_box.visual = TextureVisuals(material=PBRMaterial(baseColorFactor=[255, 0, 0, 255]))
    green_ball = trimesh.creation.icosphere(subdivisions=2)
    green_ball.visual.vertex_colors = [0, 255, 0, 255]
    plain = trimesh.creation.box()

    translate = trimesh.transformations.translation_matrix([1, 2, 3])
    turn_scale = trimesh.transformations.rotation_matrix(0.5, [0, 0, 1]) @ np.diag([2.0, 2.0, 2.0, 1.0])
    mirror = np.diag([-1.0, 1.0, 1.0, 1.0]) @ trimesh.transformations.translation_matrix([3, 0, 0])
    scene = trimesh.Scene()
    scene.add_geometry(red_box, node_name="red", geom_name="red", transform=translate)
    scene.add_geometry(green_ball, node_name="green", geom_name="green", transform=turn_scale)
    scene.add_geometry(plain, node_name="plain", geom_name="plain", transform=mirror)
    scene.export(tmp_path / "multi.glb")

    parts = {m.name.split(":")[-1]: m for m in load_mesh_file(tmp_path / "multi.glb", file="a.toml", key="k")}
    assert set(parts) == {"red", "green", "plain"}
    for name, source, matrix in (("red", red_box, translate), ("green", green_ball, turn_scale), ("plain", plain, mirror)):
        mesh = parts[name]
        expected = trimesh.transform_points(source.vertices, matrix)[source.faces]
        got = world_corners(mesh)
        if np.linalg.det(matrix) < 0:
            got = got[:, [0, 2, 1]]  # the mirrored part's winding was reversed
        assert np.allclose(got, expected, atol=1e-6), name
        # still closed, wound outward, normals outward
        assert signed_volume(mesh) > 0, name
        assert np.allclose(np.linalg.norm(mesh.normals, axis=1), 1, atol=1e-6)
        dots = np.einsum("mj,mkj->mk", face_cross(mesh), mesh.normals[mesh.indices])
        assert (dots > 0).mean() > 0.99, name
    assert np.allclose(parts["red"].colors, [1, 0, 0])
    assert np.allclose(parts["green"].colors, [0, 1, 0])
    assert parts["plain"].colors is None
    assert signed_volume(parts["green"]) == pytest.approx(8 * signed_volume_of(green_ball), rel=1e-6)


def signed_volume_of(tm: trimesh.Trimesh) -> float:
    p = tm.vertices[tm.faces]
    return float(np.einsum("ij,ij->i", p[:, 0], np.cross(p[:, 1], p[:, 2])).sum() / 6.0)


def test_glb_normals_transformed_by_inverse_transpose(tmp_path):
    # a plane tilted 45 degrees about y, then squashed along x: normals must stay perpendicular
    quad = trimesh.Trimesh(vertices=[[0, 0, 0], [1, 0, 1], [1, 1, 1], [0, 1, 0]], faces=[[0, 1, 2], [0, 2, 3]],
                           process=False)
    quad.vertex_normals = np.tile(np.array([-1.0, 0.0, 1.0]) / np.sqrt(2), (4, 1))
    squash = np.diag([0.25, 1.0, 1.0, 1.0])
    scene = trimesh.Scene()
    scene.add_geometry(quad, node_name="q", transform=squash)
    scene.export(tmp_path / "q.glb", include_normals=True)
    (mesh,) = load_mesh_file(tmp_path / "q.glb")
    face_normal = face_cross(mesh)[0] / np.linalg.norm(face_cross(mesh)[0])
    assert np.allclose(mesh.normals, face_normal, atol=1e-6)
    assert not np.allclose(face_normal, [-1 / np.sqrt(2), 0, 1 / np.sqrt(2)])  # the transform did change it


def test_gltf_uvs_are_kept(tmp_path):
    quad = trimesh.Trimesh(vertices=[[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], faces=[[0, 1, 2], [0, 2, 3]],
                           process=False)
    uv = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=float) * 0.5 + 0.25
    quad.visual = TextureVisuals(uv=uv, material=PBRMaterial())
    quad.export(tmp_path / "uv.glb")
    (mesh,) = load_mesh_file(tmp_path / "uv.glb")
    assert np.allclose(mesh.uvs, uv, atol=1e-6)
    assert mesh.colors is None  # a material without a base colour is white


def test_dae_node_transforms_normals_and_colours(tmp_path):
    import collada
    from collada import geometry, material, scene, source

    doc = collada.Collada()
    effect = material.Effect("e", [], "phong", diffuse=(0.0, 0.0, 1.0, 1.0))
    mat = material.Material("m", "blue", effect)
    doc.effects.append(effect)
    doc.materials.append(mat)
    positions = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], dtype=np.float32)
    normals = np.array([[0, 0, 1], [0, 0.6, 0.8], [0, 0, 1]], dtype=np.float32)
    inputs = source.InputList()
    inputs.addInput(0, "VERTEX", "#p")
    inputs.addInput(1, "NORMAL", "#n")
    geom = geometry.Geometry(doc, "tri", "tri", [source.FloatSource("p", positions.ravel(), ("X", "Y", "Z")),
                                                 source.FloatSource("n", normals.ravel(), ("X", "Y", "Z"))])
    geom.primitives.append(geom.createTriangleSet(np.repeat(np.arange(3), 2), inputs, "mat"))
    doc.geometries.append(geom)
    shift = np.array([[1, 0, 0, 5], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]], dtype=np.float32)
    node = scene.Node("n", children=[scene.GeometryNode(geom, [scene.MaterialNode("mat", mat, [])])],
                      transforms=[scene.MatrixTransform(shift.ravel())])
    doc.scenes.append(scene.Scene("s", [node]))
    doc.scene = doc.scenes[0]
    doc.write(str(tmp_path / "t.dae"))

    (mesh,) = load_mesh_file(tmp_path / "t.dae")
    assert np.allclose(world_corners(mesh)[0], positions + [5, 0, 0])
    assert np.allclose(mesh.normals[mesh.indices[0]], normals, atol=1e-6)  # from the file, not flat
    assert np.allclose(mesh.colors, [0, 0, 1])


# --------------------------------------------------------------------------- degenerate input


def test_degenerate_triangles_are_dropped(tmp_path):
    text = TRIANGLE_OBJ + "v 2 0 0\nf 1 2 3\nf 1 1 2\nf 1 2 4\n"  # good, repeated index, collinear
    (mesh,) = load_mesh_file(write(tmp_path / "d.obj", text))
    assert mesh.triangle_count == 1
    assert np.allclose(sorted(map(tuple, world_corners(mesh)[0])), [(0, 0, 0), (0, 1, 0), (1, 0, 0)])


def test_only_degenerate_triangles_is_an_error(tmp_path):
    path = write(tmp_path / "dd.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\nf 1 1 2\n")
    with pytest.raises(SceneError, match="no triangles"):
        load_mesh_file(path)


def test_nan_coordinates_are_an_error(tmp_path):
    path = write(tmp_path / "nan.obj", "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n")
    with pytest.raises(SceneError, match="NaN or infinite") as err:
        load_mesh_file(path, file="scenes/a.toml", key="objects[0].mesh")
    assert str(path) in str(err.value) and err.value.key == "objects[0].mesh"


def test_infinite_coordinates_are_an_error(tmp_path):
    box = trimesh.creation.box()
    box.vertices[0] = [np.inf, 0, 0]
    box.export(tmp_path / "inf.ply")
    with pytest.raises(SceneError, match="NaN or infinite"):
        load_mesh_file(tmp_path / "inf.ply")


@pytest.mark.parametrize("name", ["empty.obj", "empty.stl"])
def test_empty_file_holds_no_triangles(tmp_path, name):
    (tmp_path / name).write_bytes(b"")
    with pytest.raises(SceneError, match="holds no triangles") as err:
        load_mesh_file(tmp_path / name, file="s.toml", key="objects[3].mesh")
    assert name in str(err.value) and "s.toml: objects[3].mesh" in str(err.value)


@pytest.mark.parametrize("name, data", [
    ("empty.glb", b""),
    ("bad.glb", b"glTF\x02\x00\x00\x00not really a glb file"),
    ("bad.ply", b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nend_header\n1 2\n"),
    ("bad.dae", b"<COLLADA><unfinished"),
    ("bad.obj", bytes(range(256)) * 8),
    ("bad.gltf", b"{ this is not json"),
])
def test_corrupt_file_cannot_be_read(tmp_path, name, data):
    (tmp_path / name).write_bytes(data)
    with pytest.raises(SceneError, match="cannot be read") as err:
        load_mesh_file(tmp_path / name, file="s.toml", key="objects[0].mesh")
    assert name in err.value.message and err.value.file == "s.toml"


def test_points_and_lines_only_hold_no_triangles(tmp_path):
    trimesh.PointCloud(np.random.default_rng(0).random((10, 3))).export(tmp_path / "points.ply")
    write(tmp_path / "lines.obj", TRIANGLE_OBJ + "l 1 2 3\n")
    for name in ("points.ply", "lines.obj"):
        with pytest.raises(SceneError, match="holds no triangles"):
            load_mesh_file(tmp_path / name)


# --------------------------------------------------------------------------- path errors


def test_unknown_extension_lists_the_allowed_ones(tmp_path):
    path = write(tmp_path / "mesh.xyz", "0 0 0\n")
    with pytest.raises(SceneError) as err:
        load_mesh_file(path, file="scenes/a.toml", key="objects[0].mesh")
    text = str(err.value)
    assert text.startswith("scenes/a.toml: objects[0].mesh: ")
    assert str(path) in text and ".xyz" in text
    for ext in MESH_EXTENSIONS:
        assert ext in text


def test_missing_file(tmp_path):
    with pytest.raises(SceneError, match="does not exist") as err:
        load_mesh_file(tmp_path / "nope.obj", file="scenes/a.toml", key="objects[0].mesh")
    assert "nope.obj" in err.value.message and err.value.file == "scenes/a.toml"


def test_a_folder_is_not_a_file(tmp_path):
    (tmp_path / "dir.obj").mkdir()
    with pytest.raises(SceneError, match="not a file"):
        load_mesh_file(tmp_path / "dir.obj")


def test_extension_is_case_insensitive(tmp_path):
    (mesh,) = load_mesh_file(write(tmp_path / "UPPER.OBJ", TRIANGLE_OBJ + "f 1 2 3\n"))
    assert mesh.triangle_count == 1


# --------------------------------------------------------------------------- caching


def test_results_are_cached_until_the_file_changes(tmp_path):
    path = write(tmp_path / "c.obj", TRIANGLE_OBJ + "f 1 2 3\n")
    first = load_mesh_file(path)
    assert load_mesh_file(str(path))[0] is first[0]
    with pytest.raises(ValueError):
        first[0].positions[0, 0] = 1.0  # shared, so read-only
    write(path, TRIANGLE_OBJ + "v 0 0 1\nf 1 2 3\nf 1 3 4\n")
    os.utime(path, ns=(1, 1))  # a different modification time, whatever the clock
    second = load_mesh_file(path)
    assert second[0] is not first[0] and second[0].triangle_count == 2


def test_errors_carry_the_callers_file_and_key_even_when_cached(tmp_path):
    path = write(tmp_path / "n.obj", "v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    for key in ("a", "b"):
        with pytest.raises(SceneError) as err:
            load_mesh_file(path, key=key)
        assert err.value.key == key


# --------------------------------------------------------------------------- real models


def test_spot_has_uvs_and_outward_normals():
    (mesh,) = load_mesh_file(model("spot.obj"))
    assert mesh.triangle_count == 5856
    assert mesh.uvs is not None and mesh.uvs.shape == (len(mesh.positions), 2)
    assert np.isfinite(mesh.uvs).all()
    assert mesh.colors is None
    assert signed_volume(mesh) > 0
    dots = np.einsum("mj,mkj->mk", face_cross(mesh), mesh.normals[mesh.indices])
    assert (dots > 0).mean() > 0.99
    # smooth across the UV seams: copies of a position share one normal
    _, group = np.unique(mesh.positions, axis=0, return_inverse=True)
    group = group.reshape(-1)
    first = np.zeros((group.max() + 1, 3), dtype=np.float32)
    first[group] = mesh.normals
    assert np.allclose(first[group], mesh.normals)


def test_bunny_and_teapot_load():
    (bunny,) = load_mesh_file(model("stanford-bunny.obj"))
    assert bunny.triangle_count == 69451
    assert np.allclose(np.linalg.norm(bunny.normals, axis=1), 1, atol=1e-5)
    (teapot,) = load_mesh_file(model("teapot.obj"))
    assert teapot.triangle_count == 6320
    assert np.isfinite(teapot.normals).all()
