"""Textures: images and their modes, the mip chain, OpenGL's sampling rules, llvmpipe's level of detail,
the scene keys, and perspective-correct UVs. Software only (the GL comparisons are in test_textured_scenes.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from PIL import Image
from support import ROOT

import softrender
from softrender.errors import SceneError
from softrender.resolve import loads_scene
from softrender.scene.model import Camera, Object, RenderState, Scene, TextureSpec
from softrender.scene.toml_io import dumps_scene
from softrender.shading.shaders import Shader, register_shader, unregister_shader
from softrender.shading.texture import (
    BoundTexture,
    Sampler,
    Texture,
    downsample,
    fast_log2,
    load_texture,
    mip_sizes,
    quad_lod,
    reference_lod,
    reference_sample,
    sample,
    texture_from_image,
)

TEXTURES = ROOT / "scenes" / "textures"


def random_texture(w, h, seed=0) -> Texture:
    rgba = np.random.default_rng(seed).integers(0, 256, (h, w, 4), dtype=np.uint8)
    return Texture(rgba, "random")


# --------------------------------------------------------------------------- mip chain


def test_mip_sizes_follow_opengl_for_non_power_of_two():
    assert mip_sizes(96, 40) == [(96, 40), (48, 20), (24, 10), (12, 5), (6, 2), (3, 1), (1, 1)]
    assert mip_sizes(64, 64) == [(64 >> i, 64 >> i) for i in range(7)]
    assert mip_sizes(1, 5) == [(1, 5), (1, 2), (1, 1)]
    assert mip_sizes(1, 1) == [(1, 1)]


def test_downsample_is_the_rounded_2x2_box_mean_dropping_odd_edges():
    tex = random_texture(7, 5)
    level = tex.image.astype(np.int64)
    got = downsample(tex.image)
    assert got.shape == (2, 3, 4)
    for y in range(2):
        for x in range(3):
            block = level[2 * y:2 * y + 2, 2 * x:2 * x + 2]
            assert (got[y, x] == (block.sum(axis=(0, 1)) + 2) // 4).all()
    column = downsample(random_texture(1, 4).image)  # one side already 1: 1 x 2 means
    src = random_texture(1, 4).image.astype(np.int64)
    assert column.shape == (2, 1, 4) and (column[:, 0] == (src[0::2, 0] + src[1::2, 0] + 1) // 2).all()
    levels = random_texture(96, 40).levels
    assert [lv.shape[1::-1] for lv in levels] == mip_sizes(96, 40)
    assert not levels[0].flags.writeable


# --------------------------------------------------------------------------- sampling against the specification


@pytest.mark.parametrize("filt", ["nearest", "linear", "linear_mipmap_linear"])
@pytest.mark.parametrize("wrap", ["repeat", "mirrored_repeat", "clamp_to_edge"])
def test_compiled_sampling_equals_the_reference(filt, wrap):
    tex = random_texture(13, 6, seed=3)  # odd sizes, a short chain: 13x6, 6x3, 3x1, 1x1
    bound = BoundTexture(tex, Sampler(filt, wrap))
    rng = np.random.default_rng(7)
    n = 400
    uv = rng.uniform(-2.3, 2.7, (n, 2)).astype(np.float32)
    lod = rng.uniform(-1.0, 4.5, n)
    from softrender.shading.texture import FILTER_CODES, WRAP_CODES, sample_points

    data, offsets, widths, heights = tex.packed
    fast = sample_points(data, offsets, widths, heights, uv, lod, FILTER_CODES[filt], WRAP_CODES[wrap],
                         WRAP_CODES[wrap])
    ref = np.array([reference_sample(bound, float(s), float(t), float(l)) for (s, t), l in zip(uv, lod)])
    np.testing.assert_allclose(fast, ref, atol=2e-6)


def test_texel_centres_and_bilinear_weights():
    img = np.zeros((2, 2, 4), np.uint8)
    img[..., 3] = 255
    img[0, 0, 0], img[0, 1, 0], img[1, 0, 0], img[1, 1, 0] = 0, 200, 100, 40
    lin = BoundTexture(Texture(img), Sampler("linear", "clamp_to_edge"))
    near = BoundTexture(Texture(img), Sampler("nearest", "clamp_to_edge"))
    uv = np.array([[0.25, 0.25], [0.75, 0.25], [0.5, 0.25], [0.5, 0.5], [0.0, 0.0], [0.49, 0.51]], np.float32)
    r = sample(lin, uv)[:, 0] * 255
    # at a texel centre: that texel; halfway between centres: the mean; beyond the edge: clamped
    np.testing.assert_allclose(r[:5], [0, 200, 100, (0 + 200 + 100 + 40) / 4, 0], atol=1e-4)
    assert sample(near, uv[5:])[0, 0] * 255 == pytest.approx(100)  # (0.49, 0.51): texel (0, 1)


def test_wrap_modes_on_integer_texel_indices():
    img = np.zeros((1, 4, 4), np.uint8)
    img[0, :, 0] = [10, 20, 30, 40]
    img[..., 3] = 255
    s = (np.arange(-8, 12) + 0.5) / 4  # the centres of texels -8 .. 11
    uv = np.stack([s, np.full_like(s, 0.5)], 1).astype(np.float32)
    got = {w: (sample(BoundTexture(Texture(img), Sampler("nearest", w)), uv)[:, 0] * 255).round().astype(int).tolist()
           for w in ("repeat", "mirrored_repeat", "clamp_to_edge")}
    assert got["repeat"] == [10, 20, 30, 40] * 5
    assert got["mirrored_repeat"] == [10, 20, 30, 40, 40, 30, 20, 10] * 2 + [10, 20, 30, 40]
    assert got["clamp_to_edge"] == [10] * 8 + [10, 20, 30, 40] + [40] * 8


def test_trilinear_blends_the_two_levels_by_the_fraction_of_lod():
    tex = random_texture(8, 8, seed=5)
    bound = BoundTexture(tex, Sampler("linear_mipmap_linear", "repeat"))
    uv = np.array([[0.3, 0.6]], np.float32)
    at = lambda lod: reference_sample(bound, 0.3, 0.6, lod)
    np.testing.assert_allclose(at(1.25), 0.75 * at(1.0) + 0.25 * at(2.0), atol=1e-12)
    np.testing.assert_allclose(at(-3.0), at(0.0))  # magnification: level 0, bilinear
    np.testing.assert_allclose(at(99.0), tex.levels[-1][0, 0] / 255.0)  # past the last level: 1 x 1
    quad = (uv, uv + np.float32([1 / 8 * 4, 0]), uv + np.float32([0, 1 / 8 * 4]))  # 4 texels per pixel: lod 2
    np.testing.assert_allclose(sample(bound, uv, quad)[0], at(2.0), atol=1e-6)


# --------------------------------------------------------------------------- level of detail (llvmpipe)


def test_fast_log2_is_gallivms_piecewise_linear_log2():
    for e in range(-20, 21):
        assert fast_log2(2.0 ** e) == e  # exact at powers of two
    x = np.exp(np.linspace(-10, 10, 20001))
    err = np.array([math.log2(v) - fast_log2(v) for v in x])
    assert err.min() >= -1e-12 and err.max() <= 0.0861  # below log2 by at most 1 - (1 + ln ln 2) / ln 2
    assert fast_log2(1.5) == 0.5 and fast_log2(3.0) == 1.5


def test_quad_lod_is_the_larger_footprint_axis():
    rng = np.random.default_rng(11)
    n = 1000
    uv0 = rng.uniform(0, 1, (n, 2)).astype(np.float32)
    d = rng.normal(0, 0.05, (n, 4)).astype(np.float32)
    uv1, uv2 = uv0 + d[:, :2], uv0 + d[:, 2:]
    lod = quad_lod(uv0, uv1, uv2, 256, 128)
    ref = np.array([reference_lod(a, b, c, 256, 128) for a, b, c in zip(uv0.astype(np.float64), uv1, uv2)])
    diff = ref - lod
    assert diff.min() >= -1e-4 and diff.max() <= 0.5 * 0.0861 + 1e-4  # fast_log2 of rho^2, halved
    # exact where rho^2 is a power of two: 2 texels per pixel along x, less along y: lod 1
    one = quad_lod(np.float32([[0.5, 0.5]]), np.float32([[0.5 + 2 / 256, 0.5]]), np.float32([[0.5, 0.5 + 1 / 128]]),
                   256, 128)
    assert one[0] == pytest.approx(1.0, abs=1e-6)


# --------------------------------------------------------------------------- images


def save(path, array, mode=None):
    Image.fromarray(array, mode).save(path)
    return path


def test_images_load_bottom_row_first_and_safe_modes_convert(tmp_path):
    rgb = np.zeros((3, 2, 3), np.uint8)
    rgb[0] = (255, 0, 0)  # the top row of the file
    tex = load_texture(save(tmp_path / "rgb.png", rgb))
    assert tex.image.shape == (3, 2, 4) and (tex.image[-1, :, :3] == (255, 0, 0)).all()  # top row = last row
    assert (tex.image[..., 3] == 255).all() and tex.opaque
    assert load_texture(save(tmp_path / "grey.png", np.full((2, 2), 77, np.uint8))).image[0, 0].tolist() == \
        [77, 77, 77, 255]
    pal = Image.fromarray(np.array([[0, 1], [1, 0]], np.uint8), "P")
    pal.putpalette([10, 20, 30, 200, 100, 50])
    pal.save(tmp_path / "pal.png")
    assert load_texture(tmp_path / "pal.png").image[0, 0].tolist() == [200, 100, 50, 255]
    rgba = np.zeros((2, 2, 4), np.uint8)
    rgba[..., 3] = 128
    assert not load_texture(save(tmp_path / "a.png", rgba)).opaque
    jpg = load_texture(TEXTURES / "marble.jpg")
    assert jpg.image.shape == (64, 64, 4)


def test_bad_images_are_clear_scene_errors(tmp_path):
    with pytest.raises(SceneError, match="does not exist"):
        load_texture(tmp_path / "missing.png", "scene.toml", "objects[0].textures.base")
    (tmp_path / "junk.png").write_bytes(b"not an image at all")
    with pytest.raises(SceneError, match="cannot be read") as e:
        load_texture(tmp_path / "junk.png", "scene.toml", "objects[0].textures.base")
    assert str(e.value).startswith("scene.toml: objects[0].textures.base: image file")
    Image.fromarray(np.arange(16, dtype=np.uint16).reshape(4, 4) * 4000).save(tmp_path / "deep.png")
    with pytest.raises(SceneError, match=r"unsupported pixel format \(16 bits per channel"):
        load_texture(tmp_path / "deep.png")
    with pytest.raises(SceneError, match="unsupported pixel format"):
        texture_from_image(Image.new("CMYK", (2, 2)))
    with pytest.raises(SceneError, match="is not a file"):
        load_texture(tmp_path)


# --------------------------------------------------------------------------- scene keys


SCENE = """\
# a texture scene for the key tests
[render]
size = [64, 48]
[[objects]]
shape = "plane"
shader = "texture"
[objects.params]
lighting = "lambert"
"""


def test_texture_keys_short_and_table_forms_round_trip():
    text = SCENE + """[objects.textures]
base = "textures/checker.png"
[objects.textures.normal]
path = "textures/bumps_normal.png"
filter = "nearest"
wrap = "clamp_to_edge"
"""
    scene = loads_scene(text, str(ROOT / "scenes" / "inline.toml"))
    t = scene.objects[0].textures
    assert t["base"] == TextureSpec("textures/checker.png", "linear_mipmap_linear", "repeat")
    assert t["normal"] == TextureSpec("textures/bumps_normal.png", "nearest", "clamp_to_edge")
    assert scene.objects[0].params == {"lighting": "lambert"}
    again = loads_scene(dumps_scene(scene), scene.path)
    assert again == scene


@pytest.mark.parametrize("extra, key, message", [
    ('[objects.textures]\nbase = "textures/nope.png"\n', "objects[0].textures.base", "does not exist"),
    ('[objects.textures]\nglow = "textures/checker.png"\n', "objects[0].textures.glow", "allowed here: base, normal"),
    ('[objects.textures.base]\npath = "textures/checker.png"\nfilter = "cubic"\n', "objects[0].textures.base.filter",
     "must be one of 'nearest', 'linear', 'linear_mipmap_linear'"),
    ('[objects.textures.base]\npath = "textures/checker.png"\nwrap = "clamp"\n', "objects[0].textures.base.wrap",
     "must be one of 'repeat', 'mirrored_repeat', 'clamp_to_edge'"),
    ('[objects.textures.base]\npath = "textures/checker.png"\nsize = 3\n', "objects[0].textures.base.size",
     "unknown key"),
    ('[objects.textures.base]\nfilter = "nearest"\n', "objects[0].textures.base", "no path given"),
    ('[objects.textures]\nbase = 3\n', "objects[0].textures.base", "must be a path"),
    ('[objects.textures]\nbase = ""\n', "objects[0].textures.base", "must not be empty"),
])
def test_bad_texture_keys_name_the_file_and_key(extra, key, message):
    path = str(ROOT / "scenes" / "inline.toml")
    with pytest.raises(SceneError, match=message) as e:
        loads_scene(SCENE + extra, path)
    assert e.value.file == path and e.value.key == key


def test_a_choice_is_checked_and_textures_need_a_shader_with_slots():
    path = "x.toml"
    with pytest.raises(SceneError, match="must be one of 'unlit', 'lambert', 'blinn'") as e:
        loads_scene(SCENE.replace('"lambert"', '"phong"'), path)
    assert e.value.key == "objects[0].params.lighting"
    with pytest.raises(SceneError, match="samples no textures") as e:
        loads_scene(SCENE.replace('"texture"', '"lambert_phong"').replace('lighting = "lambert"\n', "")
                    + '[objects.textures]\nbase = "a.png"\n', path)
    assert e.value.key == "objects[0].textures.base"


def test_uvs_are_required_only_with_a_texture_to_sample():
    gizmo = SCENE.replace('"plane"', '"gizmo"')  # the gizmo has no UVs
    loads_scene(gizmo, str(ROOT / "scenes" / "inline.toml"))  # no texture: nothing to sample, fine
    with pytest.raises(SceneError, match=r"shape 'gizmo' has no texture coordinates \(UVs\)") as e:
        loads_scene(gizmo + '[objects.textures]\nbase = "textures/checker.png"\n', str(ROOT / "scenes" / "x.toml"))
    assert e.value.key == "objects[0].shape"


# --------------------------------------------------------------------------- perspective-correct UVs


class _UVColor(Shader):
    """Test shader: the interpolated UV as red and green."""

    name = "test_uv_color"
    varyings = (("uv", 2),)

    def vertex(self, u, mesh):
        from softrender.shading.shaders import common_vertex

        return common_vertex(u, mesh)[3], mesh.uvs.copy()

    def fragment(self, u, v):
        uv = v["uv"]
        return np.hstack([uv, np.zeros((len(uv), 1), np.float32), np.ones((len(uv), 1), np.float32)])


@pytest.fixture()
def uv_shader():
    register_shader(_UVColor)
    yield
    unregister_shader(_UVColor.name)


def test_uvs_are_interpolated_perspective_correctly(uv_shader):
    """A plane at a steep angle: each pixel's UV equals the UV where the ray through its centre meets the plane."""
    w, h = 96, 72
    cam = Camera(eye=(0.0, -2.2, 0.9), target=(0.0, 0.6, 0.0), up=(0.0, 0.0, 1.0), fov_y=60.0, near=0.1, far=20.0)
    scene = Scene(render=RenderState(size=(w, h), clear_color=(0, 0, 1, 1)), camera=cam,
                  objects=[Object(shape="plane", shader="test_uv_color", scale=(1.0, 1.5, 1.0))])
    fb = softrender.draw_frame(scene)
    covered = fb.color[..., 2] == 0
    ys, xs = np.nonzero(covered)
    assert len(ys) > 1500
    # the ray through pixel centre (x + 1/2, y + 1/2), window y up
    from softrender.shading.shaders import camera_matrices

    view, proj = camera_matrices(scene)
    inv = np.linalg.inv(proj @ view)
    ndc = np.stack([(xs + 0.5) / w * 2 - 1, (ys + 0.5) / h * 2 - 1], 1)
    near = np.c_[ndc, -np.ones(len(ndc)), np.ones(len(ndc))] @ inv.T
    far = np.c_[ndc, np.ones(len(ndc)), np.ones(len(ndc))] @ inv.T
    near, far = near[:, :3] / near[:, 3:], far[:, :3] / far[:, 3:]
    t = near[:, 2] / (near[:, 2] - far[:, 2])
    hit = near + t[:, None] * (far - near)
    expect_u, expect_v = (hit[:, 0] + 1) / 2, (hit[:, 1] / 1.5 + 1) / 2
    got = fb.color[ys, xs, :2] / 255.0
    # 8-bit output: within half a step, plus a little for the sub-pixel snapping of the vertices
    assert np.abs(got[:, 0] - expect_u).max() <= 0.6 / 255 + 2e-3
    assert np.abs(got[:, 1] - expect_v).max() <= 0.6 / 255 + 2e-3
    # an affine (screen-space) interpolation of the same triangles would be far off on this plane
    from softrender.scene.shapes import make_shape

    mesh = make_shape("plane", {})
    corners = np.c_[mesh.positions * [1.0, 1.5, 1.0], np.ones(len(mesh.positions))] @ (proj @ view).T
    screen = (corners[:, :2] / corners[:, 3:] + 1) / 2 * [w, h]
    affine = np.full(len(xs), np.inf)
    for tri in mesh.indices:
        a, b, c = screen[tri]
        m = np.array([[b[0] - a[0], c[0] - a[0]], [b[1] - a[1], c[1] - a[1]]])
        l1, l2 = np.linalg.solve(m, np.stack([xs + 0.5 - a[0], ys + 0.5 - a[1]]))
        inside = (l1 >= -1e-6) & (l2 >= -1e-6) & (l1 + l2 <= 1 + 1e-6)
        v = (1 - l1 - l2) * mesh.uvs[tri[0], 1] + l1 * mesh.uvs[tri[1], 1] + l2 * mesh.uvs[tri[2], 1]
        affine = np.where(inside & np.isinf(affine), v, affine)
    found = np.isfinite(affine)
    assert found.mean() > 0.99 and np.abs(affine - expect_v)[found].max() > 0.05


def test_command_line_reports_bad_images_and_missing_uvs_with_exit_2(tmp_path, capsys):
    from softrender_tools import cli

    Image.fromarray(np.zeros((4, 4), np.uint16)).save(tmp_path / "deep.png")
    import trimesh

    trimesh.creation.box().export(tmp_path / "box.stl")  # STL: no UVs
    cases = {  # image paths are shown resolved against the scene file's folder
        'base = "nope.png"': f"s.toml: objects[0].textures.base: image file '{tmp_path}/nope.png' does not exist",
        'base = "deep.png"': f"s.toml: objects[0].textures.base: image file '{tmp_path}/deep.png' "
                             "has an unsupported pixel format (16 bits per channel",
    }
    for line, message in cases.items():
        scene = tmp_path / "s.toml"
        scene.write_text(SCENE + "[objects.textures]\n" + line + "\n")
        assert cli.main(["render", str(scene), "-o", str(tmp_path / "out.png")]) == 2
        assert message in capsys.readouterr().err
    scene.write_text(SCENE.replace('shape = "plane"', 'mesh = "box.stl"')
                     + '[objects.textures]\nbase = "' + str(TEXTURES / "checker.png") + '"\n')
    assert cli.main(["render", str(scene), "-o", str(tmp_path / "out.png")]) == 2
    err = capsys.readouterr().err
    assert "objects[0].mesh: mesh file 'box.stl' has no texture coordinates (UVs)" in err and "Traceback" not in err
    assert not (tmp_path / "out.png").exists()
