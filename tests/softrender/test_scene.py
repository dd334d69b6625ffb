"""The scene model: strict parsing of scene files, and writing them back (round trip).

Every bad input gets a :class:`SceneError` whose message names the file, the
dotted key and what is allowed (``file: key: message``).
"""

from __future__ import annotations

import math
import os
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import softrender.image_io
from softrender.errors import SceneError
from softrender.resolve import load_scene, loads_scene
from softrender.scene.geometry import object_meshes
from softrender.scene.model import (
    CULL_MODES,
    LIGHT_KINDS,
    RENDER_MODES,
    Camera,
    Light,
    Object,
    RenderState,
    Scene,
    Tolerance,
    default_lights,
)
from softrender.scene.shapes import SHAPES
from softrender.scene.toml_io import dumps_scene, save_scene
from softrender.shading.shaders import SHADERS

ROOT = Path(__file__).resolve().parents[2]
SCENE_FILES = sorted((ROOT / "scenes").glob("*.toml"))

TRIANGLE_OBJ = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"


def no_path(scene: Scene) -> Scene:
    return replace(scene, path=None)


def load_error(tmp_path: Path, text: str, files: dict[str, str | bytes] | None = None) -> tuple[SceneError, Path]:
    """Write ``text`` as a scene file (and ``files`` beside it), load it, return the SceneError and the path."""
    for name, content in (files or {}).items():
        target = tmp_path / name
        if isinstance(content, bytes):
            target.write_bytes(content)
        else:
            target.write_text(content)
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(SceneError) as info:
        load_scene(path)
    return info.value, path


def assert_names(err: SceneError, path: Path, key: str | None, *allowed: str) -> None:
    """The error names the file and the key, and its message says each of ``allowed``."""
    assert err.file == str(path)
    assert err.key == key
    text = str(err)
    assert text.startswith(f"{path}: {key}: " if key else f"{path}: "), text
    for fragment in allowed:
        assert fragment in err.message, f"{fragment!r} not in {err.message!r}"


# --------------------------------------------------------------------------- bad input

MALFORMED = "[render\nsize = [1, 2]\n"


def test_malformed_toml_names_the_file_and_the_line(tmp_path):
    err, path = load_error(tmp_path, MALFORMED)
    assert_names(err, path, None, "malformed TOML", "line 1")


def test_missing_scene_file_is_named(tmp_path):
    path = tmp_path / "nosuch.toml"
    with pytest.raises(SceneError) as info:
        load_scene(path)
    assert_names(info.value, path, None, "no such scene file")


def test_scene_file_that_is_a_directory(tmp_path):
    with pytest.raises(SceneError) as info:
        load_scene(tmp_path)
    assert_names(info.value, tmp_path, None, "directory")


def test_scene_file_not_utf8(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_bytes(b"[render]\n# \xff\xfe\n")
    with pytest.raises(SceneError) as info:
        load_scene(path)
    assert info.value.file == str(path)
    assert "UTF-8" in info.value.message or "malformed" in info.value.message


def test_loads_scene_names_the_given_file():
    with pytest.raises(SceneError) as info:
        loads_scene(MALFORMED, file="memory.toml")
    assert info.value.file == "memory.toml" and "malformed TOML" in info.value.message


UNKNOWN_KEYS = {
    "top": ("foo = 1\n", "foo", ["render", "camera", "lights", "objects", "tolerance"]),
    "render": ("[render]\nsizes = [1, 2]\n", "render.sizes", ["size", "clear_color", "cull", "mode"]),
    "camera": ("[camera]\nfov = 30.0\n", "camera.fov", ["eye", "target", "up", "fov_y", "near", "far"]),
    "ambient light": ("[[lights]]\nkind = 'ambient'\ndirection = [1.0, 0.0, 0.0]\n", "lights[0].direction",
                      ["kind, color, intensity)"]),
    "directional light": ("[[lights]]\nkind = 'directional'\nposition = [1.0, 0.0, 0.0]\n", "lights[0].position",
                          ["kind, color, intensity, direction)"]),
    "point light": ("[[lights]]\nkind = 'point'\ndirection = [1.0, 0.0, 0.0]\n", "lights[0].direction",
                    ["position", "attenuation"]),
    "second light": ("[[lights]]\nkind = 'ambient'\n[[lights]]\nkind = 'point'\nradius = 1\n", "lights[1].radius",
                     ["position"]),
    "object": ("[[objects]]\nshape = 'cube'\ncolour = [1.0, 1.0, 1.0]\n", "objects[0].colour",
               ["name", "shape", "mesh", "part", "shape_params", "shader", "color", "alpha", "translate", "rotate",
                "scale", "params", "visible"]),
    "params": ("[[objects]]\nshape = 'cube'\nshader = 'blinn_phong'\n[objects.params]\nshiny = 3.0\n",
               "objects[0].params.shiny", ["shininess", "specular"]),
    "params of a shader without any": ("[[objects]]\nshape = 'cube'\nshader = 'color'\n[objects.params]\n"
                                       "shininess = 3.0\n", "objects[0].params.shininess", ["no parameters"]),
    "shape_params": ("[[objects]]\nshape = 'torus'\n[objects.shape_params]\nradius = 3.0\n",
                     "objects[0].shape_params.radius", ["major, minor, segments, sides"]),
    "tolerance": ("[tolerance]\ncolour = 3\n", "tolerance.colour",
                  ["color", "within", "outlier", "outlier_fraction", "coverage_fraction"]),
}


@pytest.mark.parametrize("case", UNKNOWN_KEYS, ids=list(UNKNOWN_KEYS))
def test_unknown_key_at_every_level(tmp_path, case):
    text, key, allowed = UNKNOWN_KEYS[case]
    err, path = load_error(tmp_path, text)
    assert_names(err, path, key, "unknown", *allowed)


BAD_VALUES = {
    # wrong types
    "string for a number": ("[camera]\nfov_y = '45'\n", "camera.fov_y", ["a number", "'45'"]),
    "bool for a number": ("[camera]\nfov_y = true\n", "camera.fov_y", ["a number", "True"]),
    "bool in a vector": ("[camera]\neye = [0.0, true, 3.0]\n", "camera.eye", ["a number"]),
    "list of wrong length": ("[camera]\neye = [1.0, 2.0]\n", "camera.eye", ["a list of 3 numbers"]),
    "number for a list": ("[render]\nclear_color = 0.5\n", "render.clear_color", ["a list of 4 numbers"]),
    "float for an integer size": ("[render]\nsize = [800.0, 600]\n", "render.size", ["an integer", "800.0"]),
    "scale of wrong length": ("[[objects]]\nshape = 'cube'\nscale = [1.0, 2.0]\n", "objects[0].scale",
                              ["a number or a list of 3 numbers"]),
    "number for a bool": ("[[objects]]\nshape = 'cube'\nvisible = 1\n", "objects[0].visible", ["true or false"]),
    "number for a string": ("[[objects]]\nshape = 'cube'\nname = 3\n", "objects[0].name", ["a string"]),
    "table for render": ("render = 3\n", "render", ["a table"]),
    "table for lights": ("[lights]\nkind = 'ambient'\n", "lights", ["[[lights]]"]),
    "table for objects": ("[objects]\nshape = 'cube'\n", "objects", ["[[objects]]"]),
    "table for params": ("[[objects]]\nshape = 'cube'\nparams = 3\n", "objects[0].params", ["a table"]),
    "table for shape_params": ("[[objects]]\nshape = 'cube'\nshape_params = 3\n", "objects[0].shape_params",
                               ["a table"]),
    "float for an integer shape parameter": ("[[objects]]\nshape = 'sphere'\n[objects.shape_params]\n"
                                             "segments = 3.5\n", "objects[0].shape_params.segments",
                                             ["an integer from 3 to 1024"]),
    "float for an integer tolerance": ("[tolerance]\ncolor = 2.5\n", "tolerance.color", ["an integer"]),
    # out of range
    "fov 0": ("[camera]\nfov_y = 0.0\n", "camera.fov_y", ["(0, 180)"]),
    "fov 180": ("[camera]\nfov_y = 180\n", "camera.fov_y", ["(0, 180)"]),
    "fov negative": ("[camera]\nfov_y = -10.0\n", "camera.fov_y", ["(0, 180)"]),
    "fov nan": ("[camera]\nfov_y = nan\n", "camera.fov_y", ["finite"]),
    "fov huge integer": ("[camera]\nfov_y = " + "9" * 400 + "\n", "camera.fov_y", ["(0, 180)"]),
    "far huge integer": ("[camera]\nfar = " + "9" * 400 + "\n", "camera.far", ["finite"]),
    "near 0": ("[camera]\nnear = 0.0\n", "camera.near", ["> 0"]),
    "near negative": ("[camera]\nnear = -1.0\n", "camera.near", ["> 0"]),
    "near inf": ("[camera]\nnear = inf\n", "camera.near", ["finite"]),
    "far equal to near": ("[camera]\nnear = 1.0\nfar = 1.0\n", "camera.far", ["greater than near"]),
    "far below near": ("[camera]\nnear = 2.0\nfar = 1.0\n", "camera.far", ["greater than near"]),
    "near beyond the default far": ("[camera]\nnear = 30.0\n", "camera.far", ["greater than near"]),
    "size 0": ("[render]\nsize = [0, 10]\n", "render.size", ["[1, 16384]"]),
    "size negative": ("[render]\nsize = [10, -4]\n", "render.size", ["[1, 16384]"]),
    "clear colour above 1": ("[render]\nclear_color = [1.0, 1.0, 1.5, 1.0]\n", "render.clear_color", ["[0, 1]"]),
    "object colour below 0": ("[[objects]]\nshape = 'cube'\ncolor = [-0.1, 1.0, 1.0]\n", "objects[0].color",
                              ["[0, 1]"]),
    "alpha above 1": ("[[objects]]\nshape = 'cube'\nalpha = 1.5\n", "objects[0].alpha", ["[0, 1]"]),
    "light colour negative": ("[[lights]]\nkind = 'ambient'\ncolor = [0.1, -0.1, 0.1]\n", "lights[0].color",
                              [">= 0"]),
    "light intensity negative": ("[[lights]]\nkind = 'ambient'\nintensity = -1.0\n", "lights[0].intensity",
                                 [">= 0"]),
    "zero light direction": ("[[lights]]\nkind = 'directional'\ndirection = [0.0, 0.0, 0.0]\n",
                             "lights[0].direction", ["zero"]),
    "zero attenuation": ("[[lights]]\nkind = 'point'\nattenuation = [0.0, 0.0, 0.0]\n", "lights[0].attenuation",
                         ["all zero"]),
    "negative attenuation": ("[[lights]]\nkind = 'point'\nattenuation = [1.0, -1.0, 0.0]\n",
                             "lights[0].attenuation", [">= 0"]),
    "zero scale": ("[[objects]]\nshape = 'cube'\nscale = [1.0, 0.0, 1.0]\n", "objects[0].scale", ["not be zero"]),
    "shader param out of range": ("[[objects]]\nshape = 'cube'\nshader = 'blinn_phong'\n[objects.params]\n"
                                  "shininess = 0.5\n", "objects[0].params.shininess", ["[1, 256]"]),
    "shape param out of range": ("[[objects]]\nshape = 'torus'\n[objects.shape_params]\nminor = 3000.0\n",
                                 "objects[0].shape_params.minor", ["0.0001 to 1000"]),
    "shape params that contradict each other": ("[[objects]]\nshape = 'torus'\n[objects.shape_params]\n"
                                                "minor = 1.5\n", "objects[0].shape_params",
                                                ["must be smaller than major"]),
    "tolerance fraction above 1": ("[tolerance]\nwithin = 1.5\n", "tolerance.within", ["[0, 1]"]),
    "tolerance colour above 255": ("[tolerance]\ncolor = 256\n", "tolerance.color", ["[0, 255]"]),
    "negative part": ("[[objects]]\nmesh = 'm.obj'\npart = -1\n", "objects[0].part", [">= 0"]),
    # camera geometry
    "eye equal to target": ("[camera]\neye = [1.0, 2.0, 3.0]\ntarget = [1.0, 2.0, 3.0]\n", "camera.target",
                            ["differ from eye"]),
    "up parallel to view": ("[camera]\neye = [0.0, 0.0, 5.0]\ntarget = [0.0, 0.0, 0.0]\nup = [0.0, 0.0, -2.0]\n",
                            "camera.up", ["parallel"]),
    "up zero": ("[camera]\nup = [0.0, 0.0, 0.0]\n", "camera.up", ["zero"]),
}


@pytest.mark.parametrize("case", BAD_VALUES, ids=list(BAD_VALUES))
def test_bad_value(tmp_path, case):
    text, key, allowed = BAD_VALUES[case]
    err, path = load_error(tmp_path, text)
    assert_names(err, path, key, *allowed)


@pytest.mark.parametrize("key, text, valid", [
    ("objects[0].shader", "[[objects]]\nshape = 'cube'\nshader = 'toon'\n", SHADERS),
    ("render.cull", "[render]\ncull = 'both'\n", CULL_MODES),
    ("render.mode", "[render]\nmode = 'points'\n", RENDER_MODES),
    ("lights[0].kind", "[[lights]]\nkind = 'spot'\n", LIGHT_KINDS),
    ("lights[0].kind", "[[lights]]\ncolor = [1.0, 1.0, 1.0]\n", LIGHT_KINDS),  # kind missing
    ("objects[0].shape", "[[objects]]\nshape = 'teapot'\n", SHAPES),
], ids=["shader", "cull", "mode", "light kind", "light kind missing", "shape"])
def test_unknown_name_lists_the_valid_names(tmp_path, key, text, valid):
    err, path = load_error(tmp_path, text)
    assert_names(err, path, key, *valid)
    assert len(list(valid)) >= 2  # the check above is not vacuous


@pytest.mark.parametrize("body", ["shape = 'cube'\nmesh = 'm.obj'\n", "color = [1.0, 1.0, 1.0]\n"],
                         ids=["both", "neither"])
def test_shape_and_mesh_exactly_one(tmp_path, body):
    err, path = load_error(tmp_path, "[[objects]]\n" + body, {"m.obj": TRIANGLE_OBJ})
    assert_names(err, path, "objects[0].shape", "exactly one of 'shape'", "'mesh'")


def test_part_only_for_mesh_objects(tmp_path):
    err, path = load_error(tmp_path, "[[objects]]\nshape = 'cube'\npart = 0\n")
    assert_names(err, path, "objects[0].part", "'mesh'")


def test_shape_params_only_for_shape_objects(tmp_path):
    err, path = load_error(tmp_path, "[[objects]]\nmesh = 'm.obj'\n[objects.shape_params]\nsize = 2.0\n",
                           {"m.obj": TRIANGLE_OBJ})
    assert_names(err, path, "objects[0].shape_params", "'shape'")


def test_at_most_16_directional_and_point_lights(tmp_path):
    from softrender.shading.shaders import MAX_LIGHTS

    many = "[[lights]]\nkind = 'point'\n" * (MAX_LIGHTS + 1)
    err, path = load_error(tmp_path, many)
    assert_names(err, path, "lights", f"at most {MAX_LIGHTS}", f"got {MAX_LIGHTS + 1}")
    # ambient lights do not count
    scene = loads_scene("[[lights]]\nkind = 'ambient'\n" * 20 + "[[lights]]\nkind = 'point'\n" * MAX_LIGHTS)
    assert len(scene.lights) == 20 + MAX_LIGHTS


def test_error_in_a_later_object_names_its_index(tmp_path):
    err, path = load_error(tmp_path, "[[objects]]\nshape = 'cube'\n[[objects]]\nshape = 'cube'\nalpha = 2.0\n")
    assert_names(err, path, "objects[1].alpha", "[0, 1]")


# mesh files ----------------------------------------------------------------

def mesh_scene(name: str, extra: str = "") -> str:
    return f"[[objects]]\nmesh = '{name}'\nshader = 'color'\n{extra}"


MESH_PROBLEMS = {
    "missing": (None, "nosuch.obj", ["nosuch.obj", "does not exist"]),
    "corrupt bytes": (bytes(range(256)) * 8 + b"\x00garbage\xff" * 50, "junk.glb", ["junk.glb", "cannot be read"]),
    "corrupt ply": (b"ply\nformat nonsense\n\x00\x01\x02" * 20, "junk.ply", ["junk.ply", "cannot be read"]),
    "nan coordinates": ("v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n", "nan.obj", ["nan.obj", "NaN or infinite"]),
    "infinite coordinates": ("v 0 0 0\nv inf 0 0\nv 0 1 0\nf 1 2 3\n", "inf.obj", ["NaN or infinite"]),
    "no triangles": ("v 0 0 0\nv 1 0 0\nv 0 1 0\n", "empty.obj", ["empty.obj", "no triangles"]),
    "only degenerate triangles": ("v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\nf 1 1 2\n", "flat.obj", ["no triangles"]),
    "unknown extension": ("solid x\n", "m.xyz", ["unknown extension", ".obj", ".ply", ".stl", ".gltf", ".glb",
                                               ".dae"]),
}


@pytest.mark.parametrize("case", MESH_PROBLEMS, ids=list(MESH_PROBLEMS))
def test_bad_mesh_file(tmp_path, case):
    content, name, allowed = MESH_PROBLEMS[case]
    err, path = load_error(tmp_path, mesh_scene(name), {} if content is None else {name: content})
    assert_names(err, path, "objects[0].mesh", *allowed)


def test_mesh_part_out_of_range(tmp_path, two_box_glb):
    err, path = load_error(tmp_path, mesh_scene(two_box_glb.name, "part = 2\n"))
    assert_names(err, path, "objects[0].part", "[0, 1]")


def test_degenerate_triangles_are_skipped(tmp_path):
    # one proper triangle, one with a repeated index, one with collinear corners
    (tmp_path / "m.obj").write_text("v 0 0 0\nv 1 0 0\nv 2 0 0\nv 0 1 0\nf 1 2 3\nf 1 1 2\nf 1 2 4\n")
    path = tmp_path / "s.toml"
    path.write_text(mesh_scene("m.obj"))
    scene = load_scene(path)
    (mesh,) = object_meshes(scene, scene.objects[0])
    assert mesh.triangle_count == 1
    tri = mesh.positions[mesh.indices[0]]
    assert np.allclose(sorted(map(tuple, tri)), [(0, 0, 0), (0, 1, 0), (1, 0, 0)])


def test_mesh_path_is_relative_to_the_scene_file(tmp_path, monkeypatch):
    sub = tmp_path / "models"
    sub.mkdir()
    (sub / "m.obj").write_text(TRIANGLE_OBJ)
    path = tmp_path / "s.toml"
    path.write_text(mesh_scene("models/m.obj"))
    monkeypatch.chdir(sub)  # the working directory must not matter
    scene = load_scene(path)
    assert object_meshes(scene, scene.objects[0])[0].triangle_count == 1


# --------------------------------------------------------------------------- defaults

def test_empty_file_gives_the_documented_defaults(tmp_path):
    path = tmp_path / "empty.toml"
    path.write_text("")
    scene = load_scene(path)
    assert no_path(scene) == Scene()
    assert scene.render == RenderState(size=(800, 600), clear_color=(0.95, 0.95, 0.95, 1.0), cull="none",
                                       mode="fill")
    assert scene.camera == Camera(eye=(0.0, -1.2, 3.4), target=(0.0, 0.0, 0.0), up=(0.0, 0.0, 1.0), fov_y=45.0,
                                  near=0.1, far=20.0)
    assert scene.tolerance == Tolerance()
    assert scene.objects == []
    assert scene.path == str(path)


def test_absent_lights_give_the_default_lights_and_empty_lights_none():
    assert loads_scene("").lights == default_lights()
    assert [(l.kind, l.color) for l in default_lights()] == [("ambient", (0.15, 0.15, 0.15)),
                                                              ("directional", (0.85, 0.85, 0.85))]
    assert loads_scene("lights = []\n").lights == []


def test_scale_may_be_a_number():
    scene = loads_scene("[[objects]]\nshape = 'cube'\nscale = 2\n")
    assert scene.objects[0].scale == (2.0, 2.0, 2.0)


def test_integers_are_accepted_for_floats_and_stored_as_floats():
    scene = loads_scene("[camera]\nfov_y = 60\nnear = 1\nfar = 10\n")
    assert scene.camera.fov_y == 60.0 and isinstance(scene.camera.fov_y, float)


def test_object_defaults():
    (obj,) = loads_scene("[[objects]]\nshape = 'cube'\n").objects
    assert obj == Object(shape="cube", mesh=None, part=None, shape_params={}, name="", shader="lambert_phong",
                         color=(0.8, 0.8, 0.8), alpha=1.0, translate=(0.0, 0.0, 0.0), rotate=(0.0, 0.0, 0.0),
                         scale=(1.0, 1.0, 1.0), params={}, visible=True)


# --------------------------------------------------------------------------- round trip

def assert_round_trip(scene: Scene) -> str:
    text = dumps_scene(scene)
    again = loads_scene(text, file=scene.path)
    assert no_path(again) == no_path(scene)
    assert dumps_scene(again) == text
    return text


@pytest.mark.parametrize("path", SCENE_FILES, ids=[p.stem for p in SCENE_FILES])
def test_every_scene_file_round_trips(path):
    scene = load_scene(path)
    text = assert_round_trip(scene)
    assert "[render]" in text and "[camera]" in text
    assert text.count("[[objects]]") == len(scene.objects)


def test_scene_files_exist():
    assert len(SCENE_FILES) >= 10
    for name in ("default", "cube", "torus", "helix"):
        assert ROOT / "scenes" / f"{name}.toml" in SCENE_FILES


def test_round_trip_keeps_non_default_values():
    scene = Scene(
        render=RenderState(size=(31, 17), clear_color=(0.0, 0.25, 0.5, 0.75), cull="front", mode="line"),
        camera=Camera(eye=(1.0, 2.0, 3.0), target=(0.5, 0.0, 0.0), up=(0.0, 1.0, 0.0), fov_y=30.0, near=0.5,
                      far=9.0),
        lights=[Light(kind="point", color=(2.0, 1.0, 0.5), intensity=3.0, position=(1.0, 2.0, 3.0),
                      attenuation=(1.0, 0.5, 0.25))],
        objects=[Object(shape="torus", shape_params={"major": 2.0, "segments": 12}, name='a "quoted"\\ name\n',
                        shader="blinn_gouraud", color=(0.1, 0.2, 0.3), alpha=0.5, translate=(1.0, -2.0, 3.0),
                        rotate=(10.0, 20.0, 30.0), scale=(1.0, -2.0, 0.5), params={"specular": 0.25},
                        visible=False)],
        tolerance=Tolerance(color=3, within=0.5, outlier=9, outlier_fraction=0.01, coverage_fraction=0.02),
    )
    text = assert_round_trip(scene)
    assert "cull = \"front\"" in text and "coverage_fraction = 0.02" in text


def test_control_characters_in_names_round_trip():
    name = "tab\tcr\rnul\x00bell\x07del\x7f \u00e9\u4e2d \"q\" \\b"
    assert_round_trip(Scene(objects=[Object(shape="cube", name=name)]))


def test_empty_lights_round_trip():
    text = assert_round_trip(Scene(lights=[], objects=[Object(shape="cube")]))
    assert "lights = []" in text


def test_dumps_rejects_values_no_scene_file_can_hold():
    with pytest.raises(ValueError, match="spot"):
        dumps_scene(Scene(lights=[Light(kind="spot")]))
    with pytest.raises(TypeError):
        dumps_scene(Scene(objects=[Object(shape="cube", params={"shininess": object()})]))


# hypothesis: random scenes --------------------------------------------------

finite = st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False)
unit = st.floats(0.0, 1.0)
vec3 = st.tuples(finite, finite, finite)
nonneg3 = st.tuples(*[st.floats(0.0, 10.0)] * 3)


def shape_param_strategy(p):
    if p.type is bool:
        return st.booleans()
    if p.type is int:
        # the whole declared range is valid, but large counts only make the test slow
        return st.integers(int(p.min), int(min(p.max, p.min + 24)))
    return st.floats(p.min, p.max)


@st.composite
def objects(draw):
    name = draw(st.sampled_from(sorted(SHAPES)))
    spec = SHAPES[name]
    shape_params = draw(st.fixed_dictionaries({}, optional={p.name: shape_param_strategy(p) for p in spec.params})
                        .filter(lambda v: spec.check is None or spec.check({**spec.defaults, **v}) is None))
    shader = SHADERS[draw(st.sampled_from(sorted(SHADERS)))]
    params = draw(st.fixed_dictionaries({}, optional={p.name: st.floats(p.min, p.max) for p in shader.params}))
    scale = draw(st.one_of(st.tuples(*[finite.filter(lambda s: s != 0.0)] * 3),
                           finite.filter(lambda s: s != 0.0).map(lambda s: (s, s, s))))
    return Object(shape=name, shape_params=shape_params, name=draw(st.text(max_size=12)), shader=shader.name,
                  color=draw(st.tuples(unit, unit, unit)), alpha=draw(unit), translate=draw(vec3),
                  rotate=draw(vec3), scale=scale, params=params, visible=draw(st.booleans()))


@st.composite
def lights(draw):
    kind = draw(st.sampled_from(LIGHT_KINDS))
    light = Light(kind=kind, color=draw(nonneg3), intensity=draw(st.floats(0.0, 10.0)))
    if kind == "directional":
        light.direction = draw(vec3.filter(lambda v: math.hypot(*v) > 0.0))
    if kind == "point":
        light.position = draw(vec3)
        light.attenuation = draw(nonneg3.filter(lambda a: any(a)))
    return light


@st.composite
def cameras(draw):
    eye, target, up = draw(vec3), draw(vec3), draw(vec3)
    view = np.subtract(eye, target)
    assume(np.linalg.norm(view) > 1e-3)
    assume(np.linalg.norm(np.cross(view, up)) > 1e-6 * np.linalg.norm(view) * np.linalg.norm(up))
    near = draw(st.floats(1e-3, 100.0))
    far = near + draw(st.floats(1e-3, 1e4))
    return Camera(eye=eye, target=target, up=up, fov_y=draw(st.floats(0.01, 179.99)), near=near, far=far)


def optional(strategy):
    return st.one_of(st.none(), strategy)


scenes = st.builds(
    Scene,
    render=st.builds(RenderState, size=st.tuples(st.integers(1, 16384), st.integers(1, 16384)),
                     clear_color=st.tuples(unit, unit, unit, unit), cull=st.sampled_from(CULL_MODES),
                     mode=st.sampled_from(RENDER_MODES)),
    camera=cameras(),
    lights=st.one_of(st.just(default_lights()), st.lists(lights(), max_size=4)),
    objects=st.lists(objects(), max_size=3),
    tolerance=st.builds(Tolerance, color=optional(st.integers(0, 255)), within=optional(unit),
                        outlier=optional(st.integers(0, 255)), outlier_fraction=optional(unit),
                        coverage_fraction=optional(unit)),
)


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(scenes)
def test_random_scene_round_trips(scene):
    assert_round_trip(scene)


# multi-mesh files -------------------------------------------------------------

@pytest.fixture()
def two_box_glb(tmp_path) -> Path:
    """A GLB holding two unit boxes under translated nodes, red at (2, 0, 0) and blue at (0, 3, 0)."""
    trimesh = pytest.importorskip("trimesh")
    from trimesh.visual.material import PBRMaterial

    scene = trimesh.Scene()
    for name, rgba, offset in (("red", [255, 0, 0, 255], [2.0, 0.0, 0.0]), ("blue", [0, 0, 255, 255], [0.0, 3.0, 0.0])):
        box = trimesh.creation.box(extents=[1.0, 1.0, 1.0])
        box.visual = trimesh.visual.TextureVisuals(material=PBRMaterial(baseColorFactor=rgba))
        scene.add_geometry(box, node_name=f"node_{name}", geom_name=f"box_{name}",
                           transform=trimesh.transformations.translation_matrix(offset))
    path = tmp_path / "two.glb"
    scene.export(path)
    return path


def test_multi_mesh_file_becomes_one_object_per_part(tmp_path, two_box_glb):
    path = tmp_path / "s.toml"
    path.write_text(mesh_scene("two.glb", "color = [1.0, 1.0, 1.0]\n"))
    scene = load_scene(path)
    assert [(o.mesh, o.part) for o in scene.objects] == [("two.glb", 0), ("two.glb", 1)]
    assert all(o.shader == "color" and o.color == (1.0, 1.0, 1.0) for o in scene.objects)
    assert scene.objects[0].name != scene.objects[1].name
    centres, colours = [], []
    for obj in scene.objects:
        (mesh,) = object_meshes(scene, obj)
        assert mesh.triangle_count == 12
        centres.append(mesh.positions.mean(axis=0))
        colours.append(mesh.colors.mean(axis=0))
    assert np.allclose(sorted(map(tuple, centres)), [(0.0, 3.0, 0.0), (2.0, 0.0, 0.0)], atol=1e-6)
    # each part carries its own base colour, the node transform is baked into its positions
    by_centre = {tuple(np.round(c, 3)): col for c, col in zip(centres, colours)}
    assert np.allclose(by_centre[(2.0, 0.0, 0.0)], (1.0, 0.0, 0.0), atol=1 / 255)
    assert np.allclose(by_centre[(0.0, 3.0, 0.0)], (0.0, 0.0, 1.0), atol=1 / 255)

    text = assert_round_trip(scene)
    assert "part = 0" in text and "part = 1" in text
    # saved next to the original, the mesh path stays valid
    copy = tmp_path / "copy.toml"
    save_scene(scene, copy)
    assert no_path(load_scene(copy)) == no_path(scene)


def test_choosing_one_part(tmp_path, two_box_glb):
    path = tmp_path / "s.toml"
    path.write_text(mesh_scene("two.glb", "part = 1\n"))
    scene = load_scene(path)
    assert [o.part for o in scene.objects] == [1]
    assert len(object_meshes(scene, scene.objects[0])) == 1


# --------------------------------------------------------------------------- save_scene

SCENE = Scene(objects=[Object(shape="torus", name="t")])


def leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


def test_save_scene_writes_what_dumps_gives(tmp_path):
    path = tmp_path / "out.toml"
    save_scene(SCENE, path)
    assert path.read_text() == dumps_scene(SCENE)
    assert no_path(load_scene(path)) == SCENE
    assert leftovers(tmp_path) == ["out.toml"]


def test_save_scene_into_a_folder_that_cannot_be_made(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(SceneError) as info:
        save_scene(SCENE, blocker / "out.toml")
    assert info.value.file == str(blocker / "out.toml") and "cannot be written" in info.value.message
    assert leftovers(tmp_path) == ["file"] and blocker.read_text() == "x"


def test_save_scene_into_a_read_only_folder(tmp_path):
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o500)
    try:
        if os.access(folder, os.W_OK):
            pytest.skip("running as a user who may write anywhere (root): see the os.replace test instead")
        with pytest.raises(SceneError):
            save_scene(SCENE, folder / "out.toml")
        assert leftovers(folder) == []
    finally:
        folder.chmod(0o700)


def test_save_scene_failing_at_the_rename_keeps_the_old_file(tmp_path, monkeypatch):
    path = tmp_path / "out.toml"
    path.write_text("old")

    def refuse(src, dst):
        raise PermissionError(13, "Permission denied", str(dst))

    monkeypatch.setattr(softrender.image_io.os, "replace", refuse)
    with pytest.raises(SceneError):
        save_scene(SCENE, path)
    assert path.read_text() == "old"
    assert leftovers(tmp_path) == ["out.toml"]  # no temporary file left behind


def test_save_scene_failing_to_dump_writes_nothing(tmp_path):
    path = tmp_path / "out.toml"
    with pytest.raises(ValueError):
        save_scene(Scene(lights=[Light(kind="spot")]), path)
    with pytest.raises(TypeError):
        save_scene(Scene(objects=[Object(shape="cube", params={"shininess": object()})]), path)
    assert leftovers(tmp_path) == []
    path.write_text("old")
    with pytest.raises(ValueError):
        save_scene(Scene(lights=[Light(kind="spot")]), path)
    assert path.read_text() == "old" and leftovers(tmp_path) == ["out.toml"]


COMMENTED = """\
# My scene: a torus under one light. Keep this comment!
[camera]
eye = [0.0, -3.0, 2.0]   # looking down a little
target = [0.0, 0.0, 0.0]

[render]
size = [64, 48]
cull = "none"

# the only light
[[lights]]
kind = "directional"
direction = [0.0, 0.0, -1.0]

[[objects]]
name = "ring"   # the one object
shape = "torus"
color = [0.8, 0.2, 0.2]
"""


def umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def test_save_scene_keeps_the_files_comments_and_order(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text(COMMENTED)
    scene = load_scene(path)
    changed = replace(scene, objects=[replace(scene.objects[0], color=(0.1, 0.9, 0.3))],
                      camera=replace(scene.camera, fov_y=35.0))
    save_scene(changed, path)
    text = path.read_text()
    for comment in ("# My scene: a torus under one light. Keep this comment!", "# looking down a little",
                    "# the only light", "# the one object"):
        assert comment in text, text
    # the sections in the file's order ([camera] before [render]), defaults the file left out still left out
    assert text.index("[camera]") < text.index("[render]") < text.index("[[lights]]") < text.index("[[objects]]")
    assert "[render.blend]" not in text and "near" not in text
    assert "color = [0.1, 0.9, 0.3]" in text and "fov_y = 35.0" in text
    back = load_scene(path)
    assert back.objects[0].color == (0.1, 0.9, 0.3) and back.camera.fov_y == 35.0
    assert no_path(back) == no_path(changed)
    assert (path.stat().st_mode & 0o777) == 0o666 & ~umask()
    assert leftovers(tmp_path) == ["mine.toml"]


def test_save_scene_with_an_object_added_and_a_light_removed(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text(COMMENTED)
    scene = load_scene(path)
    changed = replace(scene, lights=[], objects=[*scene.objects, Object(shape="cube", name="box")])
    save_scene(changed, path)
    text = path.read_text()
    assert "# My scene: a torus under one light. Keep this comment!" in text
    assert no_path(load_scene(path)) == no_path(changed)


def test_save_scene_mode_follows_the_umask(tmp_path):
    old = os.umask(0o027)
    try:
        save_scene(SCENE, tmp_path / "a.toml")
    finally:
        os.umask(old)
    assert ((tmp_path / "a.toml").stat().st_mode & 0o777) == 0o640
    save_scene(SCENE, tmp_path / "b.toml")
    assert ((tmp_path / "b.toml").stat().st_mode & 0o777) == 0o666 & ~umask()


# --------------------------------------------------------------------------- scenes/README.md


def test_readme_documents_every_key_shape_shader_and_scene():
    """scenes/README.md keeps up with the parser, the shape and shader registries and the folder."""
    import softrender.scene.model as sc
    from softrender.compare import DEFAULTS

    readme = (ROOT / "scenes" / "README.md").read_text()
    key_lists = [getattr(sc, n) for n in dir(sc) if n.endswith("_KEYS") and isinstance(getattr(sc, n), tuple)]
    assert len(key_lists) >= 6
    for key in {k for keys in key_lists for k in keys}:
        assert f"`{key}`" in readme or f"[{key}]" in readme or f".{key}]" in readme, key
    for name in (*CULL_MODES, *RENDER_MODES, *LIGHT_KINDS):
        assert f'"{name}"' in readme, name
    from softrender.scene.blend import EQUATIONS, FACTORS
    from softrender.transparency.methods import METHODS

    for name in METHODS:
        assert f'"{name}"' in readme, f"transparency method {name}"
    for name in (*FACTORS, *EQUATIONS):
        assert f"`{name}`" in readme, f"blend factor or equation {name}"
    from softrender.algorithms import variants

    for point in variants.POINTS:
        assert f'| `{point}` | `"{variants.default(point)}"` |' in readme, f"variation point {point}"
    for name, spec in SHAPES.items():
        for i, p in enumerate(spec.params):
            def g(x):
                return str(x).lower() if isinstance(x, bool) else f"{x:g}"
            rng = "true / false" if p.type is bool else f"{g(p.min)} to {g(p.max)}"
            row = (f"| {f'`{name}`' if i == 0 else ''} | `{p.name}` | {p.type.__name__} | {g(p.default)} | "
                   f"{rng} | {p.doc} |")
            assert row in readme, row
    for name, shader in SHADERS.items():
        assert f"| `{name}` | {shader.doc} |" in readme, name
        for p in shader.params:
            assert f"`{p.name}` = {p.default:g}, in [{p.min:g}, {p.max:g}]" in readme, (name, p.name)
    for kind, t in DEFAULTS.items():
        assert (f"| {kind} | {t.color} | {t.within:g} | {t.outlier} | {t.outlier_fraction:g} | "
                f"{t.coverage_fraction:g} |") in readme, kind
    for path in SCENE_FILES:
        assert f"[`{path.name}`]({path.name})" in readme, f"{path.name} is not in the table of scenes/README.md"
        assert path.read_text().startswith("#"), f"{path.name} does not start with a comment saying what it tests"


def test_readme_table_of_transparency_methods_says_what_the_registry_says():
    """One row per registered method, in the registry's order, each cell the method's fact."""
    from softrender.transparency.methods import METHODS

    lines = (ROOT / "scenes" / "README.md").read_text().splitlines()
    heads = list(next(iter(METHODS.values())).facts())
    head = "| method | " + " | ".join(heads) + " | what it does |"
    assert head in lines, head
    rows = []
    for line in lines[lines.index(head) + 2:]:
        if not line.startswith("| "):
            break
        rows.append(line)
    expected = [f"| `{m.name}` | " + " | ".join(m.facts().values()) + f" | {m.summary} |" for m in METHODS.values()]
    for row in expected:
        assert row in rows, f"scenes/README.md should have the row\n{row}"
    assert rows == expected, "the table has a row for a method that is not registered, or rows out of order"
