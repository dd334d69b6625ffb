"""Depth and images bit for bit against OpenGL (llvmpipe): every scene, and random soups with near ties.

The software path sets each triangle's depth plane up, evaluates it and
rounds it to 24 bits as llvmpipe does (``softrender.pipeline.planes``), so
the stored depth of every pixel must *equal* OpenGL's, read back as the
24-bit integers it stores (``GLRenderer.read_depth24``); no tolerance.

Varyings are interpolated as llvmpipe interpolates them (``planes.interpolate``),
so unlit scenes are the same image bit for bit, and lit ones differ only
where the lighting's own arithmetic does (float64 here, float32 and
llvmpipe's ``pow`` there): by at most 1/255.

Known exceptions, each an expected failure that must keep failing
(``strict``) until it is fixed, so that a fix shows:

- lines: llvmpipe sets lines up differently (``lp_setup_line.c``), not
  reproduced here.

Triangles cut by clipping are exact too: the default clipper computes the
new vertices as llvmpipe's (``draw_pipe_clip.c``) does, in float32, and
emits the fan in its order (``softrender.pipeline.clip``).
"""

from __future__ import annotations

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
# scenes with lines
NOT_YET = {"lines", "lines_clip", "lines_grid", "lines_lit", "lines_slopes"}


@pytest.fixture(scope="module")
def gl():
    from glref.renderer import GLRenderer

    return GLRenderer()


def depth_pair(gl, scene):
    """(software, OpenGL) depth buffers as (H, W) uint32, row 0 at the top."""
    soft = draw_frame(scene).depth[::-1]
    gl.draw(scene)
    return soft, gl.read_depth24(scene)


def _scene_params():
    for path in sorted(SCENES.glob("*.toml")):
        marks = [pytest.mark.xfail(strict=True, reason="lines")] \
            if path.stem in NOT_YET else []
        yield pytest.param(path.stem, marks=marks, id=path.stem)


@pytest.mark.parametrize("name", list(_scene_params()))
def test_depth_buffer_equals_opengl(gl, name):
    scene = load_scene(SCENES / f"{name}.toml").with_size(*SIZE)
    soft, ref = depth_pair(gl, scene)
    differ = soft != ref
    assert not differ.any(), f"{name}: {differ.sum()} of {differ.size} depth values differ from OpenGL's"


UNLIT = ["shader_color", "shader_lambert_gouraud", "shared_edges_flat"]
FILLED = sorted(p.stem for p in SCENES.glob("*.toml")
                if not p.stem.startswith(("lines", "texture", "shader_texture", "transparency_bsp")))


@pytest.mark.parametrize("name", UNLIT)
def test_unlit_scenes_are_opengls_image_bit_for_bit(gl, name):
    import softrender

    scene = load_scene(SCENES / f"{name}.toml").with_size(*SIZE)
    diff = np.abs(softrender.render(scene).astype(int) - gl.render(scene).astype(int)).max(axis=2)
    assert (diff == 0).all(), f"{name}: {(diff > 0).sum()} pixels differ (largest {diff.max()})"


@pytest.mark.parametrize("name", FILLED)
def test_filled_scenes_are_within_one_step_of_opengl_on_every_pixel(gl, name):
    import softrender

    scene = load_scene(SCENES / f"{name}.toml").with_size(*SIZE)
    diff = np.abs(softrender.render(scene).astype(int) - gl.render(scene).astype(int)).max(axis=2)
    assert diff.max() <= 1, f"{name}: {(diff > 1).sum()} pixels differ by more than 1/255 (largest {diff.max()})"


def soup_scene(tris: np.ndarray, colors: np.ndarray, monkeypatch) -> Scene:
    """A scene of flat-coloured triangles given in world space (n, 3, 3), seen from z = 1 down -z."""
    n = len(tris)
    mesh = make_mesh(tris.reshape(-1, 3).astype(np.float32), np.tile([0.0, 0.0, 1.0], (3 * n, 1)),
                     np.arange(3 * n).reshape(-1, 3), colors=np.repeat(colors, 3, axis=0))
    import softrender.scene.geometry as geometry

    real = geometry.object_meshes
    fake = lambda scene, obj, key=None: [mesh] if obj.name == "soup" else real(scene, obj, key)
    for module in ("softrender.scene.geometry", "softrender.pipeline.drawlist"):
        monkeypatch.setattr(f"{module}.object_meshes", fake)
    return Scene(render=RenderState(size=(96, 72), clear_color=(0.0, 0.0, 0.0, 1.0), cull="none"),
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
