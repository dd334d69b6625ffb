"""Collada scenes: softrender's own files round-trip exactly; other tools' files load with their cameras and lights.

- every scene of ``scenes/`` is exported, read back and compared with the scene it came from, field by field,
  and both are rendered (software, small): the images must be byte-identical;
- the Collada elements written for other tools say what the scene says (read with pycollada and the mesh
  loader, which are not the code under test);
- a file made by trimesh's exporter and one shaped like Blender's exporter output load with their cameras,
  lights and objects, ``Y_UP`` turned to the scenes' z-up;
- a bad .dae is one line naming the file, exit status 2; entity declarations are refused.
"""

from __future__ import annotations

import copy
import math
import shutil
import subprocess
import sys
from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import softrender
from softrender.errors import SceneError
from softrender.pipeline.draw import render
from softrender.scene import collada_scene
from softrender.scene.export_scene import export_scene
from softrender.scene.geometry import object_meshes
from softrender.scene.loaders import load_mesh_file
from softrender.scene.model import default_lights
from softrender.transform import model_matrix
from softrender_tools import cli

ROOT = Path(__file__).resolve().parents[2]
SCENE_FILES = sorted((ROOT / "scenes").glob("*.toml"))
SMALL = (48, 36)


def normalised(scene):
    """A copy with the file paths (the scene's, its meshes' and images') made absolute: what they mean."""
    s = copy.deepcopy(scene)
    for obj in s.objects:
        if obj.mesh:
            obj.mesh = str((s.base_dir / obj.mesh).resolve())
        for spec in obj.textures.values():
            if spec.path:
                spec.path = str((s.base_dir / spec.path).resolve())
    s.path = None
    return s


def assert_same_scene(a, b):
    a, b = normalised(a), normalised(b)
    for f in fields(a):  # field by field, so that a failure names the part that differs
        if f.name == "objects":
            assert len(a.objects) == len(b.objects)
            for i, (x, y) in enumerate(zip(a.objects, b.objects)):
                for g in fields(x):
                    assert getattr(x, g.name) == getattr(y, g.name), f"objects[{i}].{g.name}"
        assert getattr(a, f.name) == getattr(b, f.name), f.name
    assert a == b


_VALIDATOR = r"""
import sys
from lxml import etree
from collada.schema import ColladaValidator
schema = ColladaValidator().COLLADA_SCHEMA_1_4_1_INSTANCE
for line in sys.stdin:
    ok = schema.validate(etree.parse(line.rstrip("\n")))
    print("valid" if ok else f"invalid: {schema.error_log.last_error}".replace("\n", " "), flush=True)
"""


@pytest.fixture(scope="module")
def collada_schema():
    """``validate(path) -> "valid" | "invalid: ..."`` against the Collada 1.4.1 schema (pycollada ships it).

    It runs in a Python of its own: once llvmpipe is loaded (a GL test earlier in the session), libLLVM has
    brought the system's libxml2 into the process, and lxml building an XMLSchema beside it crashes
    (segmentation fault; reading documents, as the scene reader does, is not affected).
    """
    proc = subprocess.Popen([sys.executable, "-c", _VALIDATOR], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                            text=True)

    def validate(path) -> str:
        proc.stdin.write(f"{path}\n")
        proc.stdin.flush()
        return proc.stdout.readline().strip() or "invalid: the validator ended"

    yield validate
    proc.stdin.close()
    proc.wait(timeout=30)


@pytest.mark.parametrize("path", SCENE_FILES, ids=[p.stem for p in SCENE_FILES])
def test_every_scene_round_trips_with_the_same_image(tmp_path, path, collada_schema):
    original = softrender.load_scene(path)
    out = tmp_path / "elsewhere" / f"{path.stem}.dae"  # another folder: mesh and image paths must follow
    out.parent.mkdir()
    export_scene(original, out)
    assert collada_schema(out) == "valid"
    back = softrender.load_scene(out)
    assert back.path == str(out)
    assert_same_scene(original, back)
    a, b = render(original.with_size(*SMALL)), render(back.with_size(*SMALL))
    assert a.tobytes() == b.tobytes()


def test_the_round_trip_can_fail(tmp_path):
    """The comparison sees a changed value: a hand-edited exact camera reads back as edited."""
    out = tmp_path / "d.dae"
    original = softrender.load_scene(ROOT / "scenes" / "default.toml")
    export_scene(original, out)
    text = out.read_text()
    assert text.count('<param name="fov_y" type="float">45.0</param>') == 1
    out.write_text(text.replace('<param name="fov_y" type="float">45.0</param>',
                                '<param name="fov_y" type="float">40.0</param>'))
    back = softrender.load_scene(out)
    assert back.camera.fov_y == 40.0
    with pytest.raises(AssertionError, match="camera"):
        assert_same_scene(original, back)


def write_obj(path: Path) -> None:
    path.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0.5 0.5 1\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvt 0.5 0.5\n"
                    "f 1/1 2/2 5/5\nf 2/2 3/3 5/5\nf 3/3 4/4 5/5\nf 4/4 1/1 5/5\nf 1/1 4/4 3/3 2/2\n")


def test_mesh_files_and_images_keep_pointing_at_their_files(tmp_path, collada_schema):
    src = tmp_path / "project"
    (src / "models").mkdir(parents=True)
    write_obj(src / "models" / "pyramid.obj")
    shutil.copy(ROOT / "scenes" / "textures" / "checker.png", src / "checker.png")
    scene_file = src / "s.toml"
    scene_file.write_text("""
[render]
size = [64, 48]
transparency = "abuffer"
[render.blend]
src = "one"
[render.variants]
[camera]
eye = [2.0, -3.0, 2.0]
target = [0.5, 0.5, 0.3]
[[lights]]
kind = "point"
position = [1.0, -1.0, 3.0]
intensity = 2.5
attenuation = [1.0, 0.1, 0.01]
[[objects]]
name = "pyramid, textured"
mesh = "models/pyramid.obj"
shader = "texture"
alpha = 0.6
render_order = 3
translate = [0.1, 0.2, 0.3]
rotate = [10.0, 20.0, 30.0]
scale = [1.0, 2.0, 0.5]
textures = { base = { path = "checker.png", filter = "nearest", wrap = "clamp_to_edge" } }
[[objects]]
shape = "sphere"
visible = false
[objects.blend]
dst = "one"
[tolerance]
color = 3
""")
    original = softrender.load_scene(scene_file)
    out = tmp_path / "exports" / "deep" / "p.dae"
    out.parent.mkdir(parents=True)
    assert export_scene(original, out) == 1  # the invisible sphere has no geometry in the file
    assert collada_schema(out) == "valid"  # names cleaned
    text = out.read_text()
    assert '"../../project/models/pyramid.obj"' not in text  # a typed param, not TOML text
    assert ">../../project/models/pyramid.obj</param>" in text and ">../../project/checker.png</param>" in text
    back = softrender.load_scene(out)
    assert back.objects[0].mesh == "../../project/models/pyramid.obj"
    assert_same_scene(original, back)
    assert render(original).tobytes() == render(back).tobytes()


def test_other_tools_see_the_scene(tmp_path):
    """The Collada elements, read by pycollada and the mesh loader, hold the camera, lights, materials and
    the placed geometry."""
    import collada

    scene = softrender.load_scene(ROOT / "scenes" / "default.toml")
    out = tmp_path / "d.dae"
    export_scene(scene, out)
    dae = collada.Collada(str(out))
    assert dae.assetInfo.upaxis == "Z_UP"
    (camera,) = list(dae.scene.objects("camera"))
    eye, target = np.array(scene.camera.eye), np.array(scene.camera.target)
    assert np.allclose(camera.position, eye)
    assert np.allclose(camera.direction, (target - eye) / np.linalg.norm(target - eye))
    assert camera.original.yfov == pytest.approx(scene.camera.fov_y)
    assert camera.original.aspect_ratio == pytest.approx(800 / 600)
    lights = list(dae.scene.objects("light"))
    assert [type(b).__name__ for b in lights] == ["BoundAmbientLight", "BoundDirectionalLight", "BoundPointLight"]
    for bound, light in zip(lights, scene.lights):
        assert np.allclose(bound.color, np.array(light.color) * light.intensity)
    d = np.array(scene.lights[1].direction)
    assert np.allclose(lights[1].direction, d / np.linalg.norm(d))
    assert np.allclose(lights[2].position, scene.lights[2].position)
    effects = {m.name: m.effect for m in dae.materials}
    assert effects["torus"].shadingtype == "blinn" and effects["cube"].shadingtype == "lambert"
    assert np.allclose(effects["sphere"].diffuse[:3], scene.objects[1].color)

    parts = {m.name.split(":", 1)[1]: m for m in load_mesh_file(out)}
    assert len(parts) == len(scene.objects)
    for i, obj in enumerate(scene.objects):
        (mesh,) = object_meshes(scene, obj)
        m = model_matrix(obj.translate, obj.rotate, obj.scale)
        world = mesh.positions.astype(np.float64) @ m[:3, :3].T + m[:3, 3]
        got = parts[f"geometry-{i}-0"]  # one vertex per triangle corner, as trimesh reads Collada
        assert np.allclose(got.positions[got.indices], world[mesh.indices], atol=1e-5), obj.name


# --------------------------------------------------------------------------- other tools' files


def rx(deg):
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def rz(deg):
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def affine(rotation, translation) -> np.ndarray:
    m = np.eye(4)
    m[:3, :3], m[:3, 3] = rotation, translation
    return m


def row_major(m) -> str:
    return " ".join(f"{v:.9g}" for v in np.asarray(m).reshape(-1))


# Blender's default camera: at (7.36, -6.93, 4.96), rotated 63.6 degrees about x, then 46.7 about z
CAMERA_EYE = np.array([7.3589, -6.9258, 4.9583])
CAMERA_ROTATION = rz(46.692) @ rx(63.559)
POINT_POSITION = np.array([4.076, 1.005, 5.904])
CUBE_VERTICES = np.array([[1, 1, 1], [1, 1, -1], [1, -1, 1], [1, -1, -1], [-1, 1, 1], [-1, 1, -1], [-1, -1, 1],
                          [-1, -1, -1]], dtype=float)
CUBE_QUADS = [(0, 4, 6, 2), (3, 7, 5, 1), (0, 2, 3, 1), (4, 5, 7, 6), (0, 1, 5, 4), (2, 6, 7, 3)]
CUBE_OFFSET = np.array([0.5, 0.0, 1.0])


def blender_file(up_axis="Z_UP") -> str:
    """A Collada file in the shape Blender's exporter writes (2.8x): ids ``NAME-camera``, ``-light``,
    ``-effect``, ``-material``, ``-mesh``; ``<matrix sid="transform">`` or ``<translate>/<rotate>/<scale>``
    nodes; a camera with ``xfov`` and ``aspect_ratio``; light colours with the energy folded in."""
    p = " ".join(f"{v} {k}" for k, quad in enumerate(CUBE_QUADS) for v in quad)
    normals = "0 0 1 0 0 -1 1 0 0 -1 0 0 0 1 0 0 -1 0"
    return f"""<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1"
         xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance">
  <asset>
    <contributor><author>Blender User</author><authoring_tool>Blender 2.93.1</authoring_tool></contributor>
    <created>2021-07-01T10:00:00</created><modified>2021-07-01T10:00:00</modified>
    <unit name="meter" meter="1"/>
    <up_axis>{up_axis}</up_axis>
  </asset>
  <library_cameras>
    <camera id="Camera-camera" name="Camera">
      <optics><technique_common><perspective>
        <xfov sid="xfov">39.59775</xfov><aspect_ratio>1.777778</aspect_ratio>
        <znear sid="znear">0.1</znear><zfar sid="zfar">100</zfar>
      </perspective></technique_common></optics>
      <extra><technique profile="blender"><shiftx sid="shiftx" type="float">0</shiftx>
        <dof_distance sid="dof_distance" type="float">10</dof_distance></technique></extra>
    </camera>
  </library_cameras>
  <library_lights>
    <light id="Sun-light" name="Sun">
      <technique_common><directional><color sid="color">3 3 3</color></directional></technique_common>
      <extra><technique profile="blender"><type sid="type" type="int">1</type></technique></extra>
    </light>
    <light id="Point-light" name="Point">
      <technique_common><point><color sid="color">10 8 6</color>
        <constant_attenuation>1</constant_attenuation><linear_attenuation>0</linear_attenuation>
        <quadratic_attenuation>0.00111109</quadratic_attenuation></point></technique_common>
    </light>
    <light id="Spot-light" name="Spot">
      <technique_common><spot><color sid="color">1 1 1</color>
        <constant_attenuation>1</constant_attenuation><linear_attenuation>0.5</linear_attenuation>
        <quadratic_attenuation>0</quadratic_attenuation>
        <falloff_angle sid="fall_off_angle">45</falloff_angle>
        <falloff_exponent sid="fall_off_exponent">0.15</falloff_exponent></spot></technique_common>
    </light>
  </library_lights>
  <library_effects>
    <effect id="Red-effect">
      <profile_COMMON><technique sid="common"><phong>
        <emission><color sid="emission">0 0 0 1</color></emission>
        <diffuse><color sid="diffuse">0.8 0.1 0.1 1</color></diffuse>
        <specular><color sid="specular">0.5 0.5 0.5 1</color></specular>
        <shininess><float sid="shininess">50</float></shininess>
        <index_of_refraction><float sid="ior">1.45</float></index_of_refraction>
      </phong></technique></profile_COMMON>
    </effect>
    <effect id="Green-effect">
      <profile_COMMON><technique sid="common"><lambert>
        <diffuse><color sid="diffuse">0.1 0.7 0.2 1</color></diffuse>
        <transparent opaque="A_ONE"><color>1 1 1 0.5</color></transparent>
        <transparency><float sid="transparency">1</float></transparency>
      </lambert></technique></profile_COMMON>
    </effect>
  </library_effects>
  <library_images/>
  <library_materials>
    <material id="Red-material" name="Red"><instance_effect url="#Red-effect"/></material>
    <material id="Green-material" name="Green"><instance_effect url="#Green-effect"/></material>
  </library_materials>
  <library_geometries>
    <geometry id="Cube-mesh" name="Cube">
      <mesh>
        <source id="Cube-mesh-positions">
          <float_array id="Cube-mesh-positions-array" count="24">{row_major(CUBE_VERTICES)}</float_array>
          <technique_common><accessor source="#Cube-mesh-positions-array" count="8" stride="3">
            <param name="X" type="float"/><param name="Y" type="float"/><param name="Z" type="float"/>
          </accessor></technique_common>
        </source>
        <source id="Cube-mesh-normals">
          <float_array id="Cube-mesh-normals-array" count="18">{normals}</float_array>
          <technique_common><accessor source="#Cube-mesh-normals-array" count="6" stride="3">
            <param name="X" type="float"/><param name="Y" type="float"/><param name="Z" type="float"/>
          </accessor></technique_common>
        </source>
        <vertices id="Cube-mesh-vertices"><input semantic="POSITION" source="#Cube-mesh-positions"/></vertices>
        <polylist material="Red-material" count="6">
          <input semantic="VERTEX" source="#Cube-mesh-vertices" offset="0"/>
          <input semantic="NORMAL" source="#Cube-mesh-normals" offset="1"/>
          <vcount>4 4 4 4 4 4</vcount>
          <p>{p}</p>
        </polylist>
      </mesh>
    </geometry>
    <geometry id="Plane-mesh" name="Plane">
      <mesh>
        <source id="Plane-mesh-positions">
          <float_array id="Plane-mesh-positions-array" count="12">-1 -1 0 1 -1 0 1 1 0 -1 1 0</float_array>
          <technique_common><accessor source="#Plane-mesh-positions-array" count="4" stride="3">
            <param name="X" type="float"/><param name="Y" type="float"/><param name="Z" type="float"/>
          </accessor></technique_common>
        </source>
        <vertices id="Plane-mesh-vertices"><input semantic="POSITION" source="#Plane-mesh-positions"/></vertices>
        <triangles material="Green-material" count="2">
          <input semantic="VERTEX" source="#Plane-mesh-vertices" offset="0"/>
          <p>0 1 2 0 2 3</p>
        </triangles>
      </mesh>
    </geometry>
  </library_geometries>
  <library_visual_scenes>
    <visual_scene id="Scene" name="Scene">
      <node id="Camera" name="Camera" type="NODE">
        <matrix sid="transform">{row_major(affine(CAMERA_ROTATION, CAMERA_EYE))}</matrix>
        <instance_camera url="#Camera-camera"/>
      </node>
      <node id="Sun" name="Sun" type="NODE">
        <translate sid="location">4 1 6</translate>
        <rotate sid="rotationZ">0 0 1 0</rotate>
        <rotate sid="rotationY">0 1 0 0</rotate>
        <rotate sid="rotationX">1 0 0 30</rotate>
        <scale sid="scale">1 1 1</scale>
        <instance_light url="#Sun-light"/>
      </node>
      <node id="Point" name="Point" type="NODE">
        <matrix sid="transform">{row_major(affine(np.eye(3), POINT_POSITION))}</matrix>
        <instance_light url="#Point-light"/>
      </node>
      <node id="Spot" name="Spot" type="NODE">
        <translate sid="location">0 0 4</translate>
        <instance_light url="#Spot-light"/>
      </node>
      <node id="Cube" name="Cube" type="NODE">
        <matrix sid="transform">{row_major(affine(np.eye(3), CUBE_OFFSET))}</matrix>
        <instance_geometry url="#Cube-mesh" name="Cube">
          <bind_material><technique_common>
            <instance_material symbol="Red-material" target="#Red-material"/>
          </technique_common></bind_material>
        </instance_geometry>
      </node>
      <node id="Plane" name="Plane" type="NODE">
        <translate sid="location">0 0 -1</translate>
        <scale sid="scale">3 3 1</scale>
        <instance_geometry url="#Plane-mesh" name="Plane">
          <bind_material><technique_common>
            <instance_material symbol="Green-material" target="#Green-material"/>
          </technique_common></bind_material>
        </instance_geometry>
      </node>
    </visual_scene>
  </library_visual_scenes>
  <scene><instance_visual_scene url="#Scene"/></scene>
</COLLADA>
"""


def world_positions(scene, obj) -> np.ndarray:
    (mesh,) = object_meshes(scene, obj)
    m = model_matrix(obj.translate, obj.rotate, obj.scale)
    return mesh.positions.astype(np.float64) @ m[:3, :3].T + m[:3, 3]


def unique_rows(points) -> np.ndarray:
    return np.unique(np.round(points, 5), axis=0)


def test_a_blender_file_loads_with_its_camera_lights_and_objects(tmp_path):
    path = tmp_path / "blender.dae"
    path.write_text(blender_file())
    scene = softrender.load_scene(path)

    camera = scene.camera
    assert np.allclose(camera.eye, CAMERA_EYE)
    view = np.subtract(camera.target, camera.eye)
    assert np.allclose(view / np.linalg.norm(view), CAMERA_ROTATION @ [0, 0, -1])
    assert np.allclose(camera.up, CAMERA_ROTATION @ [0, 1, 0])
    # the horizontal 39.6 degrees of a 16:9 image
    assert camera.fov_y == pytest.approx(math.degrees(2 * math.atan(math.tan(math.radians(39.59775) / 2) / 1.777778)))
    assert (camera.near, camera.far) == (0.1, 100.0)
    assert scene.render.size == (800, 450)
    # the target lies on the view axis, level with the centre of the geometry
    centre = np.array([0.0, 0.0, 0.5])  # the cube reaches z = 2, the plane lies at z = -1
    assert np.dot(np.subtract(camera.target, camera.eye), view) == pytest.approx(np.dot(centre - CAMERA_EYE, view))

    assert [light.kind for light in scene.lights] == ["directional", "point", "point"]  # the spot is a point light
    sun, point, spot = scene.lights
    assert np.allclose(sun.direction, rx(30) @ [0, 0, -1]) and sun.color == (3.0, 3.0, 3.0)
    assert np.allclose(point.position, POINT_POSITION) and point.color == (10.0, 8.0, 6.0)
    assert point.attenuation == pytest.approx((1.0, 0.0, 0.00111109))
    assert np.allclose(spot.position, [0, 0, 4]) and spot.attenuation == (1.0, 0.5, 0.0)
    assert all(light.intensity == 1.0 for light in scene.lights)

    cube, plane = scene.objects
    assert (cube.name, cube.shader, cube.alpha, cube.mesh, cube.part) == ("Cube", "blinn_phong", 1.0, "blender.dae", 0)
    assert (plane.name, plane.shader, plane.alpha, plane.part) == ("Plane", "lambert_phong", 0.5, 1)
    assert np.allclose(unique_rows(world_positions(scene, cube)), unique_rows(CUBE_VERTICES + CUBE_OFFSET))
    assert np.allclose(unique_rows(world_positions(scene, plane)),
                       unique_rows([[-3, -3, -1], [3, -3, -1], [3, 3, -1], [-3, 3, -1]]))
    # the diffuse colours reach the image through the meshes' colours (the objects are white)
    assert cube.color == (1.0, 1.0, 1.0)
    assert np.allclose(object_meshes(scene, cube)[0].colors, [0.8, 0.1, 0.1], atol=1 / 255)
    image = render(scene.with_size(64, 36))
    assert (image[..., 0] > image[..., 1] + 40).any()  # some red cube in view


def test_y_up_is_turned_to_z_up(tmp_path):
    """The same file saying Y_UP: the camera, the lights and the objects all turn by +90 degrees about x."""
    z_up, y_up = tmp_path / "z.dae", tmp_path / "y.dae"
    z_up.write_text(blender_file("Z_UP"))
    y_up.write_text(blender_file("Y_UP"))
    a, b = softrender.load_scene(z_up), softrender.load_scene(y_up)
    turn = np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]])  # y -> z, z -> -y
    assert np.allclose(b.camera.eye, turn @ a.camera.eye)
    assert np.allclose(b.camera.target, turn @ a.camera.target)
    assert np.allclose(b.camera.up, turn @ a.camera.up)
    assert np.allclose(b.lights[0].direction, turn @ a.lights[0].direction)
    assert np.allclose(b.lights[1].position, turn @ a.lights[1].position)
    for x, y in zip(a.objects, b.objects):
        assert y.rotate == (90.0, 0.0, 0.0)
        assert np.allclose(world_positions(b, y), world_positions(a, x) @ turn.T)


def test_x_up_turns_x_to_z():
    m = model_matrix((0, 0, 0), collada_scene.UP_ROTATIONS["X_UP"], (1, 1, 1))[:3, :3]
    # X_UP: up +x, right -y, in +z (Collada 1.4.1, asset); Z_UP: up +z, right +x, in -y
    assert np.allclose(m @ [1, 0, 0], [0, 0, 1]) and np.allclose(m @ [0, -1, 0], [1, 0, 0])
    assert np.allclose(m @ [0, 0, 1], [0, -1, 0])


def test_a_trimesh_file_loads_framed_with_the_default_lights(tmp_path):
    trimesh = pytest.importorskip("trimesh")
    from trimesh.exchange.dae import export_collada

    box = trimesh.creation.box(extents=(1.0, 2.0, 0.5))
    box.apply_translation((2.0, 0.0, 0.0))
    box.visual.face_colors = (255, 0, 0, 255)
    ball = trimesh.creation.icosphere(subdivisions=1, radius=0.5)
    path = tmp_path / "trimesh.dae"
    path.write_bytes(export_collada([box, ball]))
    scene = softrender.load_scene(path)

    assert scene.lights == default_lights()
    assert [(o.mesh, o.part, o.rotate) for o in scene.objects] == [("trimesh.dae", 0, (90.0, 0.0, 0.0)),
                                                                   ("trimesh.dae", 1, (90.0, 0.0, 0.0))]
    turn = np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]])  # pycollada writes Y_UP
    points = np.concatenate([world_positions(scene, o) for o in scene.objects])
    expected = np.concatenate([box.vertices, ball.vertices]) @ turn.T
    assert np.allclose(unique_rows(points), unique_rows(expected))
    # no camera in the file: one that frames the geometry, every vertex inside the narrower field of view
    camera = scene.camera
    lo, hi = expected.min(axis=0), expected.max(axis=0)
    assert np.allclose(camera.target, (lo + hi) / 2)
    axis = np.subtract(camera.target, camera.eye)
    axis /= np.linalg.norm(axis)
    rays = points - camera.eye
    angles = np.degrees(np.arccos(rays @ axis / np.linalg.norm(rays, axis=1)))
    assert angles.max() < camera.fov_y / 2
    assert render(scene.with_size(48, 36)).shape == (36, 48, 4)


def test_a_file_with_only_a_camera_has_no_objects(tmp_path):
    text = blender_file()
    start, end = text.index('<node id="Cube"'), text.index("</visual_scene>")
    path = tmp_path / "camera.dae"
    path.write_text(text[:start] + text[end:])
    scene = softrender.load_scene(path)
    assert scene.objects == [] and np.allclose(scene.camera.eye, CAMERA_EYE)
    ahead = np.linalg.norm(np.subtract(scene.camera.target, scene.camera.eye))
    assert ahead == pytest.approx(1.0)  # no geometry to look at: one unit ahead


def test_a_mesh_only_dae_in_a_toml_scene_stays_a_mesh(tmp_path):
    out = tmp_path / "d.dae"
    export_scene(softrender.load_scene(ROOT / "scenes" / "default.toml"), out)
    (tmp_path / "s.toml").write_text('[[objects]]\nmesh = "d.dae"\n')
    scene = softrender.load_scene(tmp_path / "s.toml")
    assert [o.part for o in scene.objects] == [0, 1, 2, 3]  # its four meshes, as parts


# --------------------------------------------------------------------------- bad files

BOMB = ('<?xml version="1.0"?>\n<!DOCTYPE COLLADA [\n<!ENTITY a0 "lol">\n'
        + "".join(f'<!ENTITY a{i} "{("&a%d;" % (i - 1)) * 10}">\n' for i in range(1, 10))
        + ']>\n<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">'
          '<asset><contributor><author>&a9;</author></contributor></asset></COLLADA>')
XXE = ('<?xml version="1.0"?>\n<!DOCTYPE COLLADA [<!ENTITY x SYSTEM "file:///etc/passwd">]>\n'
       '<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">'
       '<asset><contributor><author>&x;</author></contributor></asset></COLLADA>')
SMALL_ENTITY = ('<?xml version="1.0"?>\n<!DOCTYPE COLLADA [<!ENTITY n "Cube">]>\n'
                '<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">'
                '<asset><contributor><author>&n;</author></contributor></asset></COLLADA>')


def exported(tmp_path) -> str:
    out = tmp_path / "e.dae"
    export_scene(softrender.load_scene(ROOT / "scenes" / "cube.toml"), out)
    return out.read_text()


BAD = {
    "not xml": (lambda t: "this is not XML", "not well-formed XML"),
    "unfinished": (lambda t: "<COLLADA><unfinished", "not well-formed XML"),
    "bomb": (lambda t: BOMB, "XML"),
    "xxe": (lambda t: XXE, "declares XML entities"),
    "entity": (lambda t: SMALL_ENTITY, "declares XML entities"),
    "other root": (lambda t: "<scene/>", "root element is <scene>, not <COLLADA>"),
    "bad up axis": (lambda t: blender_file("W_UP"), "asset.up_axis: must be one of"),
    "bad value": (lambda t: exported(t).replace('name="fov_y" type="float">45.0<', 'name="fov_y" type="float">0.0<'),
                  "camera.fov_y: must be"),
    "bad type": (lambda t: exported(t).replace('name="fov_y" type="float"', 'name="fov_y" type="double"'),
                 "unknown type 'double'"),
    "not a number": (lambda t: exported(t).replace('name="fov_y" type="float">45.0<', 'name="fov_y" type="float">wide<'),
                     "'wide' is not of type 'float'"),
    "unknown key": (lambda t: exported(t).replace('<param name="fov_y"', '<param name="fov_x" type="float">1.0</param>'
                                                                        '<param name="fov_y"'), "camera.fov_x: unknown key"),
    "twice": (lambda t: exported(t).replace('<param name="fov_y"', '<param name="fov_y" type="float">1.0</param>'
                                                                  '<param name="fov_y"'), "'fov_y' is given twice"),
    "deep": (lambda t: exported(t).replace('<param name="format"', '<table name="x">' * 70 + '</table>' * 70
                                           + '<param name="format"'), "nest more than 64 deep"),
    "newer format": (lambda t: exported(t).replace('name="format" type="int">1<', 'name="format" type="int">7<'),
                     "format 7: this softrender reads format 1"),
}


@pytest.mark.parametrize("case", BAD, ids=list(BAD))
def test_a_bad_dae_is_one_line_naming_the_file(capsys, tmp_path, case):
    make, fragment = BAD[case]
    path = tmp_path / "bad.dae"
    path.write_text(make(tmp_path))
    rc = cli.main(["render", str(path), "-o", str(tmp_path / "out.png")])
    out, err = capsys.readouterr()
    assert rc == 2 and "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and str(path) in lines[0] and fragment in lines[0], err
    assert not (tmp_path / "out.png").exists()


@pytest.mark.parametrize("text", [BOMB, XXE], ids=["bomb", "xxe"])
def test_the_mesh_loader_refuses_entities_too(tmp_path, text):
    path = tmp_path / "m.dae"
    path.write_text(text)
    with pytest.raises(SceneError, match="cannot be read") as err:
        load_mesh_file(path)
    assert "passwd" not in str(err.value) and "root:" not in str(err.value)


def test_a_missing_dae(tmp_path):
    with pytest.raises(SceneError, match="no such scene file") as err:
        softrender.load_scene(tmp_path / "none.dae")
    assert err.value.file == str(tmp_path / "none.dae")


def test_strings_xml_cannot_hold_are_refused_before_writing(tmp_path):
    scene = softrender.load_scene(ROOT / "scenes" / "cube.toml")
    scene.objects[0].name = "bell\x07"
    out = tmp_path / "x.dae"
    with pytest.raises(SceneError, match="control character"):
        export_scene(scene, out)
    assert not out.exists()


# --------------------------------------------------------------------------- the command line


def test_export_then_render_the_dae_gives_the_same_png(capsys, tmp_path):
    out = tmp_path / "d.dae"
    assert cli.main(["export", "default", str(out)]) == 0
    assert "wrote" in capsys.readouterr().out
    for name, scene in (("a.png", "default"), ("b.png", str(out))):
        assert cli.main(["render", scene, "-o", str(tmp_path / name), "--size", "64x48"]) == 0
    assert (tmp_path / "a.png").read_bytes() == (tmp_path / "b.png").read_bytes()


def test_compare_a_dae(tmp_path, gl_context, capsys):
    out = tmp_path / "d.dae"
    assert cli.main(["export", "default", str(out)]) == 0
    blender = tmp_path / "blender.dae"
    blender.write_text(blender_file("Y_UP"))
    for path in (out, blender):  # both back ends draw them alike (within the lit scenes' tolerance)
        assert cli.main(["compare", str(path), "--out", str(tmp_path / "cmp"), "--size", "160x90"]) == 0
        assert f"{path.name}: PASS" in capsys.readouterr().out


def test_view_a_bad_dae_is_one_line(capsys, tmp_path):
    path = tmp_path / "bad.dae"
    path.write_text("<COLLADA><unfinished")
    rc = cli.main(["view", str(path), "--frames", "1"])
    err = capsys.readouterr().err
    assert rc == 2 and len(err.strip().splitlines()) == 1 and str(path) in err and "not well-formed" in err


def test_a_scene_read_from_another_tools_file_is_not_written_over_it(tmp_path):
    path = tmp_path / "blender.dae"
    path.write_text(blender_file())
    scene = softrender.load_scene(path)
    with pytest.raises(SceneError, match="meshes come from this file"):
        export_scene(scene, path)
    assert path.read_text() == blender_file()
    export_scene(scene, tmp_path / "copy.dae")  # elsewhere it is a scene whose objects name blender.dae
    again = softrender.load_scene(tmp_path / "copy.dae")
    assert [o.mesh for o in again.objects] == ["blender.dae", "blender.dae"]
    assert render(again.with_size(32, 18)).tobytes() == render(scene.with_size(32, 18)).tobytes()


def test_large_documents_parse_beyond_the_xml_limits_only_without_entities():
    from softrender.scene.collada_xml import parse_collada

    body = b'<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema"><a>' + b"1.0 " * 2_600_000 + b"</a></COLLADA>"
    assert len(body) > 10_000_000  # one text node over libxml2's 10 MB: a mesh of about a million vertices
    assert len(parse_collada(body)[0].text) == 4 * 2_600_000
    # Refused either way; the reason depends on which libxml2 lxml runs on: its own, or the system's that
    # libLLVM brings in once llvmpipe is loaded (a GL test earlier in the session), which reports the entity
    # declaration first and the size as "Huge input lookup".
    with pytest.raises(SceneError, match="too large|declares XML entities"):
        parse_collada(b'<!DOCTYPE COLLADA [<!ENTITY n "x">]>' + body)
    with pytest.raises(SceneError, match="too large|Huge input"):
        parse_collada(body.decode().encode("utf-16"))


@pytest.fixture(scope="module")
def seed_files(tmp_path_factory) -> list[bytes]:
    out = tmp_path_factory.mktemp("seeds") / "cube.dae"
    export_scene(softrender.load_scene(ROOT / "scenes" / "cube.toml"), out)
    return [out.read_bytes(), blender_file().encode(), blender_file("Y_UP").encode()]


@settings(max_examples=80, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_a_damaged_dae_is_a_scene_or_one_scene_error(tmp_path, seed_files, data):
    """Bytes changed, cut out or copied elsewhere, in softrender's files and Blender's: nothing but a SceneError."""
    text = bytearray(data.draw(st.sampled_from(seed_files)))
    for _ in range(data.draw(st.integers(1, 4))):
        i = data.draw(st.integers(0, len(text) - 1))
        how = data.draw(st.sampled_from(["replace", "cut", "copy"]))
        if how == "replace":
            text[i] = data.draw(st.sampled_from(b'0123456789-.e<>/ "xyzNnaIf'))
        elif how == "cut":
            del text[i:i + data.draw(st.integers(1, 40))]
        else:
            j = data.draw(st.integers(0, len(text) - 1))
            text[i:i] = text[j:j + data.draw(st.integers(1, 60))]
    path = tmp_path / "damaged.dae"
    path.write_bytes(bytes(text))
    try:
        softrender.load_scene(path)
    except SceneError as e:
        assert e.file == str(path) or str(path) in e.message


def test_a_fifo_or_a_folder_named_dae_is_one_error_not_a_hang(tmp_path):
    import os

    os.mkfifo(tmp_path / "pipe.dae")
    (tmp_path / "folder.dae").mkdir()
    for name, what in (("pipe.dae", "FIFO"), ("folder.dae", "not a file")):
        with pytest.raises(SceneError, match=what) as err:
            softrender.load_scene(tmp_path / name)
        assert err.value.file == str(tmp_path / name)
