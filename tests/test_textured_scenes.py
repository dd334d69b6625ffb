"""Textured and material scenes that are not in scenes/, software against OpenGL: the textured spot model of
../shared/models for each filter, textures from OBJ and glTF materials, texture alpha under blending, and
the custom cel-shading example. (The conformance scenes in scenes/ run in test_conformance.py.)

Tolerances: within 2/255 on 99.5 % of the covered pixels for nearest and linear sampling and for the
shaders, within 4/255 on 99 % for linear_mipmap_linear (the issue's figures)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import ROOT, assert_matches_gl
from PIL import Image

import softrender
from softrender.scene.model import Camera, Light, Object, RenderState, Scene, TextureSpec, Tolerance

pytestmark = pytest.mark.gl
TEXTURES = ROOT / "scenes" / "textures"
TIGHT = Tolerance(color=2, within=0.995, outlier_fraction=0.005)
MIPMAP = Tolerance(color=4, within=0.99, outlier_fraction=0.01)


def spot_scene(models, obj_path=None, **texture) -> Scene:
    mesh = str(obj_path or models / "spot.obj")
    textures = {"base": TextureSpec(**texture)} if texture else {}
    lighting = {"nearest": "unlit", "linear": "lambert"}.get(texture.get("filter"), "blinn")
    return Scene(render=RenderState(size=(320, 240)),
                 camera=Camera(eye=(2.6, 1.2, 1.0), target=(0.0, 0.0, 0.05), up=(0.0, 0.0, 1.0), fov_y=40.0),
                 objects=[Object(shape=None, mesh=mesh, shader="texture", color=(1.0, 1.0, 1.0), rotate=(90.0, 0.0, 0.0),
                                 params={"lighting": lighting}, textures=textures)],
                 tolerance=MIPMAP if texture.get("filter", "linear_mipmap_linear") == "linear_mipmap_linear" else TIGHT)


@pytest.mark.parametrize("filt", ["nearest", "linear", "linear_mipmap_linear"])
def test_textured_spot_matches_gl(filt, models, gl):
    scene = spot_scene(models, path=str(models / "spot_texture.png"), filter=filt, wrap="repeat")
    result = assert_matches_gl(scene, f"spot-{filt}")
    assert result.covered > 10000


def test_spot_texture_from_an_obj_material(models, gl, tmp_path):
    """spot.obj with an .mtl naming its texture (map_Kd): the image comes from the material, no scene path."""
    import shutil

    # trimesh only resolves map_Kd inside the .mtl's folder (no links out of it): a temporary copy
    shutil.copy(models / "spot_texture.png", tmp_path / "spot_texture.png")
    (tmp_path / "spot.mtl").write_text("newmtl spot\nKd 1 1 1\nmap_Kd spot_texture.png\n")
    (tmp_path / "spot.obj").write_text("mtllib spot.mtl\nusemtl spot\n" + (models / "spot.obj").read_text())
    scene = spot_scene(models, tmp_path / "spot.obj")
    from softrender.scene.geometry import object_meshes

    (mesh,) = object_meshes(scene, scene.objects[0])
    expect = np.asarray(Image.open(models / "spot_texture.png").convert("RGBA"))[::-1]
    assert np.array_equal(mesh.textures["base"].image, expect)
    soft = assert_matches_gl(scene, "spot-obj-material")
    # the same picture as naming the image in the scene
    named = softrender.render(spot_scene(models, path=str(models / "spot_texture.png")))
    assert soft.covered > 10000 and np.array_equal(softrender.render(scene), named)


@pytest.fixture()
def textured_glb(tmp_path):
    """A GLB sphere whose material has a base colour texture and a normal texture."""
    import trimesh
    from trimesh.visual import TextureVisuals
    from trimesh.visual.material import PBRMaterial

    from softrender.scene.shapes import make_shape

    mesh = make_shape("sphere", {"segments": 48, "rings": 24})
    tm = trimesh.Trimesh(mesh.positions, mesh.indices, vertex_normals=mesh.normals, process=False)
    base = Image.open(TEXTURES / "checker.png").convert("RGBA")
    normal = Image.open(TEXTURES / "bumps_normal.png").convert("RGB")
    tm.visual = TextureVisuals(uv=mesh.uvs, material=PBRMaterial(baseColorTexture=base, normalTexture=normal))
    path = tmp_path / "textured.glb"
    tm.export(path)
    return path


def test_gltf_material_textures_match_gl(textured_glb, gl):
    scene = Scene(render=RenderState(size=(240, 180)),
                  camera=Camera(eye=(0.0, -3.2, 1.6), target=(0.0, 0.0, 0.0), up=(0.0, 0.0, 1.0)),
                  lights=[Light("ambient", (0.1, 0.1, 0.1)), Light("directional", (0.8, 0.8, 0.8), 1.0, (-0.5, 0.7, -0.5))],
                  objects=[Object(shape=None, mesh=str(textured_glb), shader="texture", color=(1.0, 1.0, 1.0),
                                  textures={"normal": TextureSpec(filter="linear")})],  # sampling set, image from the file
                  tolerance=MIPMAP)
    from softrender.shading.materials import object_textures

    bound = object_textures(scene, scene.objects[0])
    assert set(bound) == {"base", "normal"} and bound["normal"].sampler.filter == "linear"
    assert bound["base"].sampler.filter == "linear_mipmap_linear"
    assert assert_matches_gl(scene, "gltf-material-textures").covered > 10000


def test_texture_alpha_blends_the_same(gl, tmp_path):
    """A texture with alpha < 1 makes the object transparent (blended after the opaque ones) on both paths."""
    rgba = np.asarray(Image.open(TEXTURES / "checker.png").convert("RGBA")).copy()
    rgba[..., 3] = np.where((np.arange(64)[:, None] // 8 + np.arange(64)[None] // 8) % 2, 255, 90)
    Image.fromarray(rgba).save(tmp_path / "holes.png")
    scene = Scene(render=RenderState(size=(240, 180)),
                  camera=Camera(eye=(0.0, -3.0, 2.0), target=(0.0, 0.0, 0.0), up=(0.0, 0.0, 1.0)),
                  objects=[Object(shape="plane", shader="texture", color=(1.0, 1.0, 1.0), rotate=(30.0, 0.0, 0.0),
                                  translate=(0.0, -0.5, 0.3), params={"lighting": "lambert"},
                                  textures={"base": TextureSpec(str(tmp_path / "holes.png"), "linear", "repeat")}),
                           Object(shape="sphere", shader="blinn_phong", color=(0.9, 0.4, 0.3), scale=(0.6, 0.6, 0.6),
                                  translate=(0.0, 0.6, 0.0))],
                  tolerance=TIGHT)
    from softrender.shading.shaders import get_shader, object_uniforms

    assert not get_shader("texture").opaque(object_uniforms(scene, scene.objects[0]))
    assert_matches_gl(scene, "texture-alpha")


def test_cel_shading_example_matches_gl(gl):
    from softrender.shading.shaders import load_shader_module, unregister_shader

    load_shader_module(ROOT / "examples" / "cel_shading.py")
    try:
        scene = softrender.load_scene(ROOT / "examples" / "cel_shading.toml")
        assert assert_matches_gl(scene, "cel-shading").covered > 10000
    finally:
        unregister_shader("cel_shading")


def write_gltf_plane(path, tangent):
    """A glTF quad (z = 0, normal +z, UVs 0..1 along x and y) whose TANGENT attribute is ``tangent``."""
    import base64
    import json

    pos = np.float32([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]])
    nrm = np.tile(np.float32([0, 0, 1]), (4, 1))
    uv = np.float32([[0, 1], [1, 1], [1, 0], [0, 0]])  # glTF's v runs down the image
    tan = np.tile(np.float32(tangent), (4, 1))
    idx = np.uint16([0, 1, 2, 0, 2, 3, 0, 0])  # padded to 4 bytes
    blobs = [pos, nrm, uv, tan, idx]
    data, views, offset = b"", [], 0
    for b in blobs:
        views.append({"buffer": 0, "byteOffset": offset, "byteLength": b.nbytes})
        data += b.tobytes()
        offset += b.nbytes
    acc = [{"bufferView": i, "componentType": 5126, "count": 4, "type": t}
           for i, t in enumerate(("VEC3", "VEC3", "VEC2", "VEC4"))]
    acc[0].update(min=[-1, -1, 0], max=[1, 1, 0])
    acc.append({"bufferView": 4, "componentType": 5123, "count": 6, "type": "SCALAR"})
    doc = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
           "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2, "TANGENT": 3},
                                       "indices": 4, "material": 0}]}],
           "materials": [{"pbrMetallicRoughness": {"baseColorFactor": [1, 1, 1, 1]}}],  # trimesh keeps UVs only then
           "accessors": acc, "bufferViews": views,
           "buffers": [{"byteLength": len(data), "uri": "data:application/octet-stream;base64,"
                        + base64.b64encode(data).decode()}]}
    path.write_text(json.dumps(doc))
    return path


def test_tangents_from_a_gltf_file_are_used_on_both_paths(gl, tmp_path):
    from softrender.scene.geometry import object_meshes
    from softrender.shading.materials import tangents_of, vertex_tangents

    path = write_gltf_plane(tmp_path / "plane.gltf", [0.0, 1.0, 0.0, -1.0])  # not what the UVs would give

    def scene(mesh):
        return Scene(render=RenderState(size=(160, 120)),
                     camera=Camera(eye=(0.0, -2.0, 2.4), target=(0.0, 0.0, 0.0), up=(0.0, 0.0, 1.0)),
                     lights=[Light("ambient", (0.1, 0.1, 0.1)), Light("directional", (0.9, 0.9, 0.9), 1.0, (-0.8, 0.3, -0.6))],
                     objects=[Object(shape=None, mesh=str(mesh), shader="texture", color=(0.6, 0.7, 0.9),
                                     textures={"normal": TextureSpec(str(TEXTURES / "bumps_normal.png"), "linear")})],
                     tolerance=TIGHT)

    s = scene(path)
    (mesh,) = object_meshes(s, s.objects[0])
    np.testing.assert_allclose(mesh.tangents, np.tile([0.0, 1.0, 0.0, -1.0], (4, 1)))
    assert tangents_of(mesh) is mesh.tangents
    np.testing.assert_allclose(vertex_tangents(mesh.positions, mesh.normals, mesh.uvs, mesh.indices)[:, :3],
                               np.tile([1.0, 0.0, 0.0], (4, 1)), atol=1e-6)  # the UVs' own frame differs
    with_file = assert_matches_gl(s, "gltf-tangents")
    plain = write_gltf_plane(tmp_path / "plain.gltf", [1.0, 0.0, 0.0, 1.0])  # the UVs' frame, spelled out
    assert with_file.covered > 5000
    assert np.abs(softrender.render(s).astype(int) - softrender.render(scene(plain)).astype(int)).max() > 30


def test_level_of_detail_is_llvmpipes(gl, monkeypatch):
    """texture_lod.toml shows every error in the level of detail (a 1-texel checker that mipmapping turns
    grey): llvmpipe's lod (rho from both axes, fast_log2) matches within 2/255 nearly everywhere, while
    the exact log2 would already put about 3 % of the pixels beyond 2/255."""
    import glref
    import softrender.shading.texture as texture
    from softrender.compare import compare_images

    scene = softrender.load_scene(ROOT / "scenes" / "texture_lod.toml")
    scene.tolerance = Tolerance(color=2, within=0.999, outlier_fraction=0.0)
    ref = glref.render(scene)
    ours = compare_images(softrender.render(scene), ref, scene)
    assert ours.passed, ours.summary()

    def exact(uv0, uv1, uv2, width, height):
        d = [(b - uv0).astype(np.float64) * [width, height] for b in (uv1, uv2)]
        rho2 = np.maximum((d[0] ** 2).sum(1), (d[1] ** 2).sum(1))
        with np.errstate(divide="ignore"):
            return 0.5 * np.log2(rho2)

    monkeypatch.setattr(texture, "quad_lod", exact)
    assert compare_images(softrender.render(scene), ref, scene).within_fraction < 0.99
