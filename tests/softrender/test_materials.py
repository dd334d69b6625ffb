"""Reflectance models and the material shaders, in software and against the physics they claim (no GL here):
Oren-Nayar (Lambert at sigma = 0 bit for bit, the simplification against the full model), Cook-Torrance
(reciprocity, Beckmann's normalisation), the compiled loops against their numpy references, tangent frames
and normal mapping, declared choices and ranges, and custom shaders from outside the package."""

from __future__ import annotations

import math

import numpy as np
import pytest
from support import ROOT

import softrender
from softrender.errors import SceneError
from softrender.resolve import loads_scene
from softrender.scene.model import Camera, Light, Object, RenderState, Scene, TextureSpec
from softrender.scene.shapes import make_shape
from softrender.shading.lighting import COOK_TORRANCE, OREN_NAYAR, beckmann, cook_torrance_brdf, oren_nayar_factor
from softrender.shading.materials import (
    brdf_light,
    cook_torrance_reference,
    oren_nayar_ab,
    oren_nayar_full,
    oren_nayar_simplified,
    perturb_normal,
    reference_brdf_light,
    vertex_tangents,
)
from softrender.shading.shaders import SHADERS, get_shader, load_shader_module, object_uniforms, unregister_shader
from softrender_tools import cli

EXAMPLE = ROOT / "examples" / "cel_shading.py"
TEXTURES = ROOT / "scenes" / "textures"


def lit_scene(*objects) -> Scene:
    return Scene(render=RenderState(size=(96, 72)),
                 camera=Camera(eye=(0.0, -3.5, 1.8), target=(0.0, 0.0, 0.0), up=(0.0, 0.0, 1.0)),
                 lights=[Light("ambient", (0.1, 0.12, 0.1)), Light("directional", (0.7, 0.6, 0.5), 1.2, (0.2, -0.4, -1)),
                         Light("point", (0.5, 0.5, 0.9), 1.0, position=(1.0, -2.0, 1.5), attenuation=(1.0, 0.2, 0.05))],
                 objects=list(objects))


def uniforms(shader, **params):
    scene = lit_scene(Object(shape="sphere", shader=shader, params=params))
    return object_uniforms(scene, scene.objects[0])


def random_points(n=4000, seed=1):
    rng = np.random.default_rng(seed)
    world = rng.uniform(-2, 2, (n, 3)).astype(np.float32)
    normal = rng.normal(size=(n, 3)).astype(np.float32)
    color = rng.random((n, 3)).astype(np.float32)
    return world, normal, color


def varyings(world, normal, color):
    return {"world": world, "normal": normal, "color": color}


# --------------------------------------------------------------------------- Oren-Nayar


def test_oren_nayar_at_sigma_zero_is_lambert_bit_for_bit():
    v = varyings(*random_points())
    on = get_shader("oren_nayar").fragment(uniforms("oren_nayar", sigma=0.0), v)
    lam = get_shader("lambert_phong").fragment(uniforms("lambert_phong"), v)
    assert on.dtype == lam.dtype and np.array_equal(on, lam)
    assert oren_nayar_ab(0.0) == (1.0, 0.0)
    # whole images too: the same scene drawn with each shader
    a = softrender.render(lit_scene(Object(shape="torus", shader="oren_nayar", params={"sigma": 0.0})))
    b = softrender.render(lit_scene(Object(shape="torus", shader="lambert_phong")))
    assert np.array_equal(a, b) and (a != a[0, 0]).any()
    # and rougher is different (flatter, darker at the terminator)
    c = get_shader("oren_nayar").fragment(uniforms("oren_nayar", sigma=0.8), v)
    assert np.abs(c - lam).max() > 0.05


def _directions(theta_i, theta_r, dphi):
    """Unit n, L, V (float64) for polar angles theta_i, theta_r and azimuth difference dphi."""
    n = np.array([0.0, 0.0, 1.0])
    L = np.array([math.sin(theta_i), 0.0, math.cos(theta_i)])
    V = np.array([math.sin(theta_r) * math.cos(dphi), math.sin(theta_r) * math.sin(dphi), math.cos(theta_r)])
    return n, L, V


def test_compiled_oren_nayar_factor_is_the_simplified_model_in_vector_form():
    rng = np.random.default_rng(2)
    for _ in range(500):
        ti, tr, dphi, sigma = rng.uniform(0, 1.5), rng.uniform(0, 1.5), rng.uniform(0, np.pi), rng.uniform(0, 1)
        n, L, V = _directions(ti, tr, dphi)
        a, b = oren_nayar_ab(sigma)
        got = oren_nayar_factor(a, b, n @ L, n @ V, L @ V)
        assert got == pytest.approx(float(oren_nayar_simplified(sigma, ti, tr, dphi)), rel=1e-9, abs=1e-12)


def test_simplified_oren_nayar_stays_within_the_stated_bound_of_the_full_model():
    """The stated bound, in radiance units of rho E0 / pi (so the factors times cos(theta_i)), over
    theta_i, theta_r in [0, 89] degrees and dphi in [0, 180] degrees, against the full model's direct
    term alone and with its interreflection term (rho = 0.5 and 1):

        |L_simplified - L_full| <= 0.3 s^2 / (s^2 + 0.09)      (0 at s = 0, 0.028 at 0.1, 0.28 at 1)

    Measured maxima: 0.029 (s = 0.1), 0.117 (0.25), 0.210 (0.5), 0.263 (1), all at dphi = 180 degrees
    (light and viewer on opposite sides), where the simplification drops the negative C2 branch and C3.
    """
    t = np.radians(np.linspace(0.0, 89.0, 90))
    ti, tr, dphi = np.meshgrid(t, t, np.radians(np.linspace(0.0, 180.0, 37)), indexing="ij")
    worst = {}
    for sigma in (0.0, 0.1, 0.25, 0.5, 0.75, 1.0):
        bound = 0.3 * sigma ** 2 / (sigma ** 2 + 0.09)
        simple = oren_nayar_simplified(sigma, ti, tr, dphi) * np.cos(ti)
        for rho in (None, 0.5, 1.0):
            full = oren_nayar_full(sigma, ti, tr, dphi, rho) * np.cos(ti)
            err = np.abs(simple - full).max()
            worst[sigma, rho] = err
            assert err <= bound + 1e-12, (sigma, rho, err, bound)
    assert worst[0.0, None] == 0.0 and worst[1.0, None] > 0.2  # the bound is not vacuous
    # on the same side (dphi <= 90 degrees) the two stay closer: 0.167 at s = 1
    same = dphi <= np.pi / 2
    err = (np.abs(oren_nayar_simplified(1.0, ti, tr, dphi) - oren_nayar_full(1.0, ti, tr, dphi)) * np.cos(ti))[same]
    assert err.max() <= 0.17


# --------------------------------------------------------------------------- Cook-Torrance


def _unit(rng, n):
    v = rng.normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def _ct_compiled(n, l, v, m, f0):
    h = (l + v) / np.linalg.norm(l + v)
    return cook_torrance_brdf(n @ l, n @ v, n @ h, v @ h, m, f0)


def test_cook_torrance_specular_is_reciprocal():
    rng = np.random.default_rng(3)
    n = np.array([0.0, 0.0, 1.0])
    count = 0
    for l, v in zip(_unit(rng, 2000), _unit(rng, 2000)):
        l, v = l * np.sign(l[2]), v * np.sign(v[2])  # above the surface
        for m, f0 in ((0.1, 0.04), (0.35, 0.5), (1.0, 0.95)):
            a, b = _ct_compiled(n, l, v, m, f0), _ct_compiled(n, v, l, m, f0)
            assert a == pytest.approx(b, rel=1e-12, abs=1e-300)
            ra = cook_torrance_reference(n[None], l[None], v[None], m, f0)[0]
            rb = cook_torrance_reference(n[None], v[None], l[None], m, f0)[0]
            # (the compiled D stops at exp(-80); the reference goes on to 1e-300)
            assert ra == pytest.approx(rb, rel=1e-12, abs=1e-300) and ra == pytest.approx(a, rel=1e-9, abs=1e-30)
            count += a > 0
    assert count > 3000


@pytest.mark.parametrize("m", [0.05, 0.1, 0.2, 0.3, 0.5, 0.75, 1.0])
def test_beckmann_distribution_integrates_to_one_projected_on_the_normal(m):
    """integral over the hemisphere of D(h) (n.h) d omega = 2 pi integral_0^{pi/2} D(t) cos t sin t dt = 1."""
    t = np.linspace(0.0, np.pi / 2, 400001)
    d = np.array([beckmann(c, m) for c in np.cos(t)])
    f = d * np.cos(t) * np.sin(t)
    h = t[1] - t[0]
    integral = 2 * np.pi * h / 3 * (f[0] + f[-1] + 4 * f[1:-1:2].sum() + 2 * f[2:-1:2].sum())  # Simpson
    assert integral == pytest.approx(1.0, abs=1e-3)


def test_cook_torrance_terms():
    n = np.array([0.0, 0.0, 1.0])
    # at normal incidence and view: F = f0, G = 1, D = 1 / (pi m^2)
    assert _ct_compiled(n, n, n, 0.3, 0.25) == pytest.approx(0.25 / (np.pi * 0.09) / 4)
    # no specular where the light or the eye is below the surface
    below = np.array([0.6, 0.0, -0.8])
    assert _ct_compiled(n, below, n, 0.3, 0.04) == 0.0 and _ct_compiled(n, n, below, 0.3, 0.04) == 0.0


@pytest.mark.parametrize("shader, model, params", [
    ("oren_nayar", OREN_NAYAR, {"sigma": 0.7}),
    ("cook_torrance", COOK_TORRANCE, {"roughness": 0.25, "f0": 0.3, "specular": 0.6}),
])
def test_compiled_reflectance_equals_reference(shader, model, params):
    world, normal, color = random_points(5000, seed=4)
    u = uniforms(shader, **params)
    fast = brdf_light(model, u, world, normal, color)
    ref = reference_brdf_light(model, u, world, normal, color)
    np.testing.assert_allclose(fast, ref, atol=2e-5)
    assert fast[:, :3].std() > 0.05


@pytest.mark.parametrize("shader, key, value, message", [
    ("oren_nayar", "sigma", 1.5, r"must be in \[0, 1\]"),
    ("cook_torrance", "roughness", 0.0, r"must be in \[0.02, 1\]"),
    ("cook_torrance", "f0", -0.1, r"must be in \[0, 1\]"),
    ("texture", "uv_scale", 100.0, r"must be in \[-64, 64\]"),
])
def test_parameters_out_of_their_declared_range_are_scene_errors(shader, key, value, message, tmp_path, capsys):
    text = f'# bad\n[[objects]]\nshape = "sphere"\nshader = "{shader}"\n[objects.params]\n{key} = {value}\n'
    with pytest.raises(SceneError, match=message) as e:
        loads_scene(text, "bad.toml")
    assert e.value.file == "bad.toml" and e.value.key == f"objects[0].params.{key}"
    path = tmp_path / "bad.toml"
    path.write_text(text)
    assert cli.main(["render", str(path), "-o", str(tmp_path / "out.png")]) == 2
    assert f"objects[0].params.{key}: must be in" in capsys.readouterr().err
    assert not (tmp_path / "out.png").exists()


def test_every_new_shader_declares_ranges_and_a_twin():
    from glref.programs import GLSL_DIR

    for name in ("texture", "oren_nayar", "cook_torrance"):
        shader = SHADERS[name]
        assert (GLSL_DIR / f"{name}.glsl").exists()
        for p in shader.params:
            assert p.min <= p.default <= p.max and p.doc
    assert get_shader("texture").choices[0].options == ("unlit", "lambert", "blinn")
    u = uniforms("texture", lighting="lambert")
    assert u["lighting"] == 1 and u["lighting"].dtype == np.int32 and u["has_base_map"] == 0


# --------------------------------------------------------------------------- tangent frames and normal mapping


def test_tangents_follow_the_uvs_and_their_handedness():
    plane = make_shape("plane", {})
    t = vertex_tangents(plane.positions, plane.normals, plane.uvs, plane.indices)
    np.testing.assert_allclose(t, np.tile([1.0, 0.0, 0.0, 1.0], (len(t), 1)), atol=1e-6)
    flipped = plane.uvs * [-1.0, 1.0]  # u runs along -x: the tangent turns round, the frame is left-handed
    t = vertex_tangents(plane.positions, plane.normals, flipped, plane.indices)
    np.testing.assert_allclose(t, np.tile([-1.0, 0.0, 0.0, -1.0], (len(t), 1)), atol=1e-6)
    sphere = make_shape("sphere", {"segments": 24, "rings": 12})
    t = vertex_tangents(sphere.positions, sphere.normals, sphere.uvs, sphere.indices)
    assert np.allclose(np.linalg.norm(t[:, :3], axis=1), 1.0, atol=1e-5)
    assert np.abs(np.einsum("ij,ij->i", t[:, :3], sphere.normals)).max() < 1e-5
    assert set(np.unique(t[:, 3])) <= {-1.0, 1.0}


def test_flat_normal_map_texel_keeps_the_normal():
    rng = np.random.default_rng(5)
    n = rng.normal(size=(100, 3)).astype(np.float32)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    t = np.cross(n, rng.normal(size=(100, 3))).astype(np.float32)
    tangent = np.hstack([t, np.ones((100, 1), np.float32)])
    flat = np.tile(np.float32([0.5, 0.5, 1.0]), (100, 1))
    np.testing.assert_allclose(perturb_normal(n, tangent, flat, 1.0), n, atol=1e-6)
    tilted = np.tile(np.float32([1.0, 0.5, 0.5]), (100, 1))  # +x in tangent space: towards the tangent
    out = perturb_normal(n, tangent, tilted, 1.0)
    t_unit = t / np.linalg.norm(t, axis=1, keepdims=True)
    np.testing.assert_allclose(out, t_unit, atol=1e-6)


@pytest.fixture(scope="module")
def symmetric_bumps(tmp_path_factory):
    """The bump map made exactly mirror-symmetric in u: the right half is the left half mirrored,
    its x channel c replaced by 255 - c (which decodes to exactly -x)."""
    from PIL import Image

    rgb = np.asarray(Image.open(TEXTURES / "bumps_normal.png").convert("RGB")).copy()
    half = rgb.shape[1] // 2
    right = rgb[:, :half][:, ::-1].copy()
    right[..., 0] = 255 - right[..., 0]
    rgb[:, half:] = right
    path = tmp_path_factory.mktemp("bumps") / "symmetric.png"
    Image.fromarray(rgb).save(path)
    return str(path)


def normal_mapped_plane(scale, bumps):
    obj = Object(shape="plane", shader="texture", scale=scale, color=(0.6, 0.7, 0.9),
                 params={"lighting": "blinn", "shininess": 16.0},
                 textures={"normal": TextureSpec(bumps, "linear", "repeat")})
    return Scene(render=RenderState(size=(96, 72)),
                 camera=Camera(eye=(0.0, -2.0, 2.4), target=(0.0, 0.0, 0.0), up=(0.0, 0.0, 1.0)),
                 lights=[Light("ambient", (0.1, 0.1, 0.1)), Light("directional", (0.9, 0.9, 0.9), 1.0, (-0.8, 0.3, -0.6))],
                 objects=[obj])


def test_normal_map_under_a_mirroring_scale_looks_the_same(monkeypatch, symmetric_bumps):
    """The plane and its bump map are symmetric in x: mirrored, the surface is the same, so the picture
    must be too; only right if the bitangent flips with the mirror (tangent_sign)."""
    plain = softrender.render(normal_mapped_plane((1.0, 1.0, 1.0), symmetric_bumps))
    mirrored = softrender.render(normal_mapped_plane((-1.0, 1.0, 1.0), symmetric_bumps))
    diff = np.abs(plain.astype(int) - mirrored.astype(int)).max(axis=2)
    assert diff.max() <= 2
    from softrender.shading.materials import TextureShader

    right = TextureShader.extra_uniforms
    monkeypatch.setattr(TextureShader, "extra_uniforms", lambda self, scene, obj: {**right(self, scene, obj),
                                                                                    "tangent_sign": np.float32(1.0)})
    wrong = softrender.render(normal_mapped_plane((-1.0, 1.0, 1.0), symmetric_bumps))
    assert np.abs(plain.astype(int) - wrong.astype(int)).max() > 30  # what a missing flip looks like
    flat = normal_mapped_plane((1.0, 1.0, 1.0), symmetric_bumps)
    flat.objects[0].textures = {}
    assert np.abs(softrender.render(flat).astype(int) - plain.astype(int)).max() > 40  # the bumps show


# --------------------------------------------------------------------------- custom shaders


@pytest.fixture()
def cel_shader():
    yield load_shader_module(EXAMPLE)
    unregister_shader("cel_shading")


def test_custom_shader_module_registers_its_shader_once(cel_shader):
    assert cel_shader == ("cel_shading",)
    assert load_shader_module(EXAMPLE) == ("cel_shading",)  # loading again is a no-op
    shader = get_shader("cel_shading")
    assert shader.glsl_path.endswith("cel_shading.glsl")
    scene = softrender.load_scene(ROOT / "examples" / "cel_shading.toml")
    img = softrender.render(scene)
    assert len(np.unique(img.reshape(-1, 4), axis=0)) > 8


def test_a_scene_never_loads_code():
    with pytest.raises(SceneError, match="unknown shader 'cel_shading'"):
        softrender.load_scene(ROOT / "examples" / "cel_shading.toml")
    assert "cel_shading" not in SHADERS


def test_cli_shader_module(tmp_path, capsys):
    scene = ROOT / "examples" / "cel_shading.toml"
    out = tmp_path / "cel.png"
    try:
        assert cli.main(["render", str(scene), "--shader-module", str(EXAMPLE), "-o", str(out)]) == 0
        assert out.exists()
    finally:
        unregister_shader("cel_shading")
    capsys.readouterr()
    assert cli.main(["render", str(scene), "-o", str(tmp_path / "x.png")]) == 2
    assert "unknown shader 'cel_shading'" in capsys.readouterr().err
    broken = tmp_path / "broken.py"
    broken.write_text("raise RuntimeError('oops')\n")
    empty = tmp_path / "empty.py"
    empty.write_text("x = 1\n")
    for module, message in ((tmp_path / "missing.py", "no such file"), (broken, "cannot be loaded: RuntimeError: oops"),
                            (empty, "registers no shader"), (scene, "must be a Python file")):
        assert cli.main(["render", str(scene), "--shader-module", str(module), "-o", str(tmp_path / "x.png")]) == 2
        err = capsys.readouterr().err
        assert f"{module}: --shader-module: {message}" in err, err
    assert not (tmp_path / "x.png").exists()
