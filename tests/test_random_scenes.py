"""Scenes that are not in the repository: random shapes, transforms, cameras, lights and shaders,
compared software against OpenGL with the foundation's default tolerances."""

from __future__ import annotations

import numpy as np
import pytest
from support import assert_matches_gl

from softrender.scene.model import Camera, Light, Object, RenderState, Scene
from softrender.shading.shaders import SHADERS

pytestmark = pytest.mark.gl
SHAPES = ["cube", "sphere", "torus", "helix", "plane", "cylinder", "gizmo"]


def random_scene(seed: int, flat: bool = False, mode: str = "fill") -> Scene:
    rng = np.random.default_rng(seed)
    u = lambda lo, hi, n=None: rng.uniform(lo, hi, n).round(3).tolist() if n else round(float(rng.uniform(lo, hi)), 3)
    objects = []
    for _ in range(rng.integers(1, 5)):
        shader = "color" if flat else str(rng.choice(sorted(SHADERS)))
        params = {p.name: u(p.min, min(p.max, 64.0)) for p in SHADERS[shader].params}
        objects.append(Object(shape=str(rng.choice(SHAPES)), shader=shader, color=tuple(u(0.1, 1.0, 3)),
                              translate=tuple(u(-1.5, 1.5, 3)), rotate=tuple(u(-180, 180, 3)),
                              scale=tuple(u(0.3, 1.2, 3)), params=params))
    lights = [Light("ambient", tuple(u(0.0, 0.3, 3)))]
    for _ in range(rng.integers(1, 4)):
        if rng.random() < 0.5:
            lights.append(Light("directional", tuple(u(0.2, 0.9, 3)), u(0.5, 1.5), direction=tuple(u(-1, 1, 3))))
        else:
            lights.append(Light("point", tuple(u(0.2, 0.9, 3)), u(0.5, 1.5), position=tuple(u(-3, 3, 3)),
                                attenuation=(1.0, u(0, 0.3), u(0, 0.1))))
    distance = u(1.0, 5.0)  # close cameras clip against the near and side planes
    direction = np.array(u(-1, 1, 3)) + [0, 0, 1e-3]
    eye = tuple((direction / np.linalg.norm(direction) * distance).round(3).tolist())
    return Scene(render=RenderState(size=(160, 120), cull=str(rng.choice(["none", "back", "front"])), mode=mode),
                 camera=Camera(eye=eye, target=tuple(u(-0.3, 0.3, 3)), up=(0.0, 0.0, 1.0),
                               fov_y=u(25, 90), near=u(0.05, 0.6), far=u(4, 12)),
                 lights=lights, objects=objects)


@pytest.mark.parametrize("seed", range(12))
def test_random_lit_scene(seed, gl):
    assert_matches_gl(random_scene(seed), f"random-lit-{seed}")


@pytest.mark.parametrize("seed", range(100, 106))
def test_random_flat_scene(seed, gl):
    assert_matches_gl(random_scene(seed, flat=True), f"random-flat-{seed}")


@pytest.mark.parametrize("seed", range(200, 204))
def test_random_line_scene(seed, gl):
    assert_matches_gl(random_scene(seed, mode="line"), f"random-line-{seed}")
