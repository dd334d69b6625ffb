"""The shared real meshes (../shared/models) rendered in software and with OpenGL, compared."""

from __future__ import annotations

import pytest
from support import assert_matches_gl

from softrender.scene.model import Camera, Light, Object, RenderState, Scene

pytestmark = pytest.mark.gl


def model_scene(path, shader, camera, cull="none", mode="fill", size=(320, 240)):
    return Scene(render=RenderState(size=size, cull=cull, mode=mode, transparency="none"), camera=camera,
                 lights=[Light("ambient", (0.15, 0.15, 0.15)), Light("directional", (0.8, 0.8, 0.8), 1.0, (-0.4, -0.6, -0.7)),
                         Light("point", (0.4, 0.3, 0.3), 1.0, position=(1.0, 1.0, 2.0))],
                 objects=[Object(shape=None, mesh=str(path), shader=shader, color=(0.8, 0.7, 0.6))])


@pytest.mark.parametrize("shader", ["lambert_phong", "blinn_gouraud"])
def test_stanford_bunny(models, gl, shader):
    # 69,451 small triangles: mostly sub-pixel at this size
    scene = model_scene(models / "stanford-bunny.obj", shader,
                        Camera(eye=(-0.05, 0.2, 0.35), target=(-0.02, 0.1, 0.0), up=(0.0, 1.0, 0.0), near=0.01, far=5.0))
    assert assert_matches_gl(scene, f"bunny-{shader}").covered > 5000


@pytest.mark.parametrize("cull", ["none", "back"])
def test_utah_teapot(models, gl, cull):
    # open and self-overlapping from many views
    scene = model_scene(models / "teapot.obj", "blinn_phong",
                        Camera(eye=(4.0, 5.0, 6.0), target=(0.0, 1.2, 0.0), up=(0.0, 1.0, 0.0), near=0.5, far=30.0),
                        cull=cull)
    assert assert_matches_gl(scene, f"teapot-{cull}").covered > 10000


def test_spot_wireframe(models, gl):
    scene = model_scene(models / "spot.obj", "lambert_gouraud",
                        Camera(eye=(1.5, 1.0, 2.0), target=(0.0, 0.2, 0.0), up=(0.0, 1.0, 0.0)), cull="back", mode="line")
    assert assert_matches_gl(scene, "spot-lines").covered > 3000
