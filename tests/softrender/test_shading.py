"""Shaders: the compiled lighting loop against the numpy reference, declarations, the registry."""

from __future__ import annotations

import numpy as np
import pytest

import softrender
from softrender.scene.model import Light, Object, Scene
from softrender.shading.lighting import BLINN, LAMBERT
from softrender.shading.shaders import SHADERS, Param, Shader, light, object_uniforms, reference_light, register_shader


def uniforms(shader="blinn_phong", **params):
    scene = Scene(lights=[Light("ambient", (0.1, 0.12, 0.1)), Light("directional", (0.7, 0.6, 0.5), 1.2, (0.2, -0.4, -1)),
                          Light("point", (0.5, 0.5, 0.9), 1.0, position=(1.0, -2.0, 1.5), attenuation=(1.0, 0.2, 0.05))])
    return object_uniforms(scene, Object(shape="sphere", shader=shader, params=params))


@pytest.mark.parametrize("model", [LAMBERT, BLINN])
def test_compiled_lighting_equals_reference(model):
    rng = np.random.default_rng(1)
    n = 5000
    world = rng.uniform(-2, 2, (n, 3)).astype(np.float32)
    normal = rng.normal(size=(n, 3)).astype(np.float32)
    color = rng.random((n, 3)).astype(np.float32)
    u = uniforms(shininess=17.0, specular=0.7)
    fast = light(model, u, world, normal, color)
    ref = reference_light(model, u, world, normal, color)
    np.testing.assert_allclose(fast, ref, atol=2e-5)
    assert fast[:, :3].std() > 0.05  # lit, not constant


def test_specular_only_where_the_light_reaches():
    u = uniforms(shininess=8.0, specular=1.0)
    u["ambient"][:] = 0
    world = np.zeros((1, 3), np.float32)
    back = -np.asarray(u["light_vector"][0], np.float32)[None]  # facing away from the directional light
    u["light_count"] = 1
    out = light(BLINN, u, world, back, np.ones((1, 3), np.float32))
    assert (out[:, :3] == 0).all()


def test_declared_params_are_clamped_and_defaulted():
    u = uniforms(shininess=1e6)
    assert u["shininess"] == 256.0 and u["specular"] == 0.5


def test_registry_rejects_duplicates_and_lists_names():
    with pytest.raises(ValueError, match="already registered"):
        register_shader(type("Again", (Shader,), {"name": "color"}))
    with pytest.raises(KeyError, match="lambert_phong"):
        softrender.get_shader("nope")


def test_every_shader_declares_params_with_sane_ranges():
    assert {"color", "lambert_gouraud", "blinn_gouraud", "lambert_phong", "blinn_phong"} <= set(SHADERS)
    for shader in SHADERS.values():
        for p in shader.params:
            assert isinstance(p, Param) and p.min <= p.default <= p.max, (shader.name, p)
        assert shader.varying_width > 0


def test_view_angle_alpha_is_opaque_at_grazing_angles():
    from softrender.shading.shaders import surface_alpha

    u = uniforms("lambert_phong")
    u["alpha_mode"] = np.int32(1)
    eye = u["eye"].astype(np.float32)
    world = np.zeros((3, 3), np.float32)
    to_eye = eye / np.linalg.norm(eye)
    side = np.cross(to_eye, [0.0, 0.0, 1.0]).astype(np.float32)
    normals = np.stack([to_eye, side / np.linalg.norm(side), -to_eye]).astype(np.float32)
    rgba = np.full((3, 4), 0.25, np.float32)
    out = surface_alpha(u, rgba, normals, world)
    np.testing.assert_allclose(out[:, 3], [0.25, 1.0, 0.25], atol=1e-6)  # facing, grazing, facing away
    u["alpha_mode"] = np.int32(0)
    assert (surface_alpha(u, np.full((3, 4), 0.25, np.float32), normals, world)[:, 3] == 0.25).all()


def test_view_angle_needs_a_fragment_normal():
    with pytest.raises(softrender.SceneError, match="alpha_mode.*constant"):
        softrender.loads_scene('[[objects]]\nshape = "cube"\nshader = "lambert_gouraud"\nalpha_mode = "view_angle"\n')
