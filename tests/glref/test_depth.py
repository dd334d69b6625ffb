"""Depth and images bit for bit against OpenGL (llvmpipe): every scene, and random soups with near ties.

The software path sets each triangle's depth plane up, evaluates it and
rounds it to 24 bits as llvmpipe does (``softrender.pipeline.planes``), so
the stored depth of every pixel must *equal* OpenGL's, read back as the
24-bit integers it stores (``GLRenderer.read_depth24``); no tolerance.

Varyings are interpolated as llvmpipe interpolates them (``planes.interpolate``),
so unlit scenes are the same image bit for bit, and lit ones differ only
where the lighting's own arithmetic does (float64 here, float32 and
llvmpipe's ``pow`` there): by at most 1/255.

Line scenes, drawn with the line algorithm that lights OpenGL's pixels, are
held to the same figures in ``tests/glref/test_lines.py`` (with these
helpers): a line's depth and varyings are its planes at the pixel, set up as
llvmpipe sets a line up (``lp_setup_line.c``, ``planes.line_setup``).

Triangles cut by clipping are exact too: the default clipper computes the
new vertices as llvmpipe's (``draw_pipe_clip.c``) does, in float32, and
emits the fan in its order (``softrender.pipeline.clip``).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from softrender import load_scene
from softrender.pipeline.draw import draw_frame
from softrender.scene.mesh import make_mesh
from softrender.scene.model import Camera, Object, RenderState, Scene
from tests.support import SCENES

pytestmark = pytest.mark.gl

SIZE = (160, 120)


@pytest.fixture(scope="module")
def gl():
    from glref.renderer import GLRenderer

    return GLRenderer()


def depth_pair(gl, scene):
    """(software, OpenGL) depth buffers as (H, W) uint32, row 0 at the top."""
    soft = draw_frame(scene).depth[::-1]
    gl.draw(scene)
    return soft, gl.read_depth24(scene)


def scene_named(name: str, size=SIZE, variants=None) -> Scene:
    """Scene ``name`` of ``scenes/`` at ``size``, with the algorithms ``variants`` (point -> name) selected."""
    scene = load_scene(SCENES / f"{name}.toml").with_size(*size)
    if variants:
        scene = replace(scene, render=replace(scene.render, variants={**scene.render.variants, **variants}))
    return scene


def image_diff(gl, scene) -> np.ndarray:
    """(H, W) the largest channel difference between the software image and OpenGL's."""
    import softrender

    return np.abs(softrender.render(scene).astype(int) - gl.render(scene).astype(int)).max(axis=2)


def assert_depth_is_opengls(gl, scene, name: str) -> None:
    soft, ref = depth_pair(gl, scene)
    differ = soft != ref
    assert not differ.any(), f"{name}: {differ.sum()} of {differ.size} depth values differ from OpenGL's"


def assert_within(gl, scene, name: str, step: int) -> None:
    """Every pixel within ``step`` / 255 of OpenGL's (0: the image bit for bit)."""
    diff = image_diff(gl, scene)
    assert diff.max() <= step, f"{name}: {(diff > step).sum()} pixels differ by more than {step}/255 " \
                               f"(largest {diff.max()})"


FILLED = sorted(p.stem for p in SCENES.glob("*.toml") if not p.stem.startswith("lines"))  # lines: test_lines.py
UNLIT = ["shader_color", "shader_lambert_gouraud", "shared_edges_flat"]
ONE_STEP = [n for n in FILLED if not n.startswith(("texture", "shader_texture", "transparency_bsp"))]


@pytest.mark.parametrize("name", FILLED)
def test_depth_buffer_equals_opengl(gl, name):
    assert_depth_is_opengls(gl, scene_named(name), name)


@pytest.mark.parametrize("name", UNLIT)
def test_unlit_scenes_are_opengls_image_bit_for_bit(gl, name):
    assert_within(gl, scene_named(name), name, 0)


@pytest.mark.parametrize("name", ONE_STEP)
def test_scenes_are_within_one_step_of_opengl_on_every_pixel(gl, name):
    assert_within(gl, scene_named(name), name, 1)


def soup_scene(tris: np.ndarray, colors: np.ndarray, monkeypatch, mode: str = "fill", variants=None) -> Scene:
    """A scene of triangles given in world space (n, 3, 3), seen from z = 1 down -z; ``colors`` (n, 3) one per
    triangle or (n, 3, 3) one per vertex; ``mode`` and ``variants`` the render state's."""
    n = len(tris)
    colors = np.asarray(colors).reshape(n, -1, 3)
    mesh = make_mesh(tris.reshape(-1, 3).astype(np.float32), np.tile([0.0, 0.0, 1.0], (3 * n, 1)),
                     np.arange(3 * n).reshape(-1, 3), colors=np.broadcast_to(colors, (n, 3, 3)).reshape(-1, 3))
    import softrender.scene.geometry as geometry

    real = geometry.object_meshes
    fake = lambda scene, obj, key=None: [mesh] if obj.name == "soup" else real(scene, obj, key)
    for module in ("softrender.scene.geometry", "softrender.pipeline.drawlist"):
        monkeypatch.setattr(f"{module}.object_meshes", fake)
    return Scene(render=RenderState(size=(96, 72), clear_color=(0.0, 0.0, 0.0, 1.0), cull="none", mode=mode,
                                    variants=dict(variants or {})),
                 camera=Camera(eye=(0, 0, 1), target=(0, 0, 0), up=(0, 1, 0), fov_y=90.0, near=0.25, far=4.0),
                 lights=[], objects=[Object(name="soup", shape="cube", shader="color", color=(1, 1, 1))])


@st.composite
def soups(draw):
    """Triangles inside the view volume (no clipping), half of them near ties: a copy of an earlier one with
    its vertices moved by a few float32 steps in depth, or a second triangle through two of its corners."""
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    n = draw(st.integers(2, 24))
    # at z in [-0.6, 0.6] the view is |x|, |y| < 1 - z (fov 90, eye at z = 1): keep inside it
    z = rng.uniform(-0.6, 0.6, size=(n, 3))
    xy = rng.uniform(-1, 1, size=(n, 3, 2)) * (1 - z[..., None]) * 0.95
    tris = np.concatenate([xy, z[..., None]], axis=2).astype(np.float32)
    for i in range(1, n):
        if rng.random() < 0.5:
            j = rng.integers(0, i)
            tris[i] = tris[j]
            if rng.random() < 0.5:  # the same triangle nudged in depth by a few float32 steps
                steps = rng.integers(-4, 5, size=3).astype(np.int32)
                tris[i, :, 2] = (tris[j, :, 2].view(np.int32) + steps).view(np.float32)
            else:  # a triangle through two corners of it, crossing it (the third corner kept in view)
                k = rng.integers(0, 3)
                znew = -0.6 + 1.2 * rng.random()
                tris[i, k, :2] *= np.float32((1 - znew) / (1 - tris[j, k, 2]))
                tris[i, k, 2] = np.float32(znew)
    colors = rng.integers(20, 236, size=(n, 3)) / 255.0
    return tris, colors


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(soups())
def test_random_soups_with_near_ties_have_opengls_depth_and_image(gl, monkeypatch, soup):
    """Depth equal to OpenGL's at every pixel, so the same triangle wins every near tie, and the image is
    OpenGL's bit for bit (the colours interpolated as llvmpipe interpolates them)."""
    import softrender

    scene = soup_scene(*soup, monkeypatch)
    soft, ref = depth_pair(gl, scene)
    assert (soft == ref).all(), f"{(soft != ref).sum()} depth values differ"
    diff = np.abs(softrender.render(scene).astype(int) - gl.render(scene).astype(int))
    assert diff.max() == 0, f"{(diff > 0).any(axis=2).sum()} pixels differ (largest {diff.max()})"


@st.composite
def clipped_soups(draw):
    """Triangles with a colour per vertex that cross the near plane and the sides of the view (the eye at
    z = 1, near at z = 0.75), so that clipping makes new vertices, with their colours."""
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    n = draw(st.integers(2, 16))
    tris = np.concatenate([rng.uniform(-2.5, 2.5, (n, 3, 2)), rng.uniform(-2, 0.95, (n, 3, 1))], axis=2)
    return tris.astype(np.float32), rng.uniform(0, 1, (n, 3, 3))


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(clipped_soups())
def test_clipped_soups_have_opengls_depth_and_are_within_one_step(gl, monkeypatch, soup):
    """Clipped triangles: the depth is OpenGL's at every pixel; the colours are within 1/255.

    Not bit for bit: a vertex made by clipping takes its colour from its clip weights on the source triangle
    in float64 (``planes.setup_varyings``), while llvmpipe's clipper interpolates the colour in float32 from
    the two ends of the clipped edge (``draw_pipe_clip.c``, ``interp``), one edge after another; the last
    bit of the colour differs now and then (measured: 1 pixel by 1/255 in 30 such soups of 96 x 72).
    """
    scene = soup_scene(*soup, monkeypatch)
    assert_depth_is_opengls(gl, scene, "soup")
    assert_within(gl, scene, "soup", 1)


# The largest difference from OpenGL of each texture scene at SIZE, measured (at 320 x 240: 2, 1, 2, 1, 0
# and 4). The cause as far as Mesa's source tells: llvmpipe filters RGBA8 textures in fixed point (gallivm's
# AoS sampling, lp_bld_sample_aos.c: texel weights of 8 bits, lerps of 8-bit values), the software in float64,
# so a linear filter's result can differ in its last bit; mipmapping lerps two such levels, and the normal
# map's lighting magnifies the error of its normals. Nearest sampling takes one texel: exact.
TEXTURE_BOUND = {"shader_texture": 1, "texture_linear": 1, "texture_lod": 1, "texture_mipmap": 2,
                 "texture_nearest": 0, "texture_normal_map": 3}


@pytest.mark.parametrize("name", sorted(TEXTURE_BOUND))
def test_texture_scenes_within_their_measured_bound(gl, name):
    assert_within(gl, scene_named(name), name, TEXTURE_BOUND[name])


def test_every_texture_scene_has_a_bound():
    assert set(TEXTURE_BOUND) == {p.stem for p in SCENES.glob("*.toml") if "texture" in p.stem}
