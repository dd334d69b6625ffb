"""Keyboard moves of objects and lights in the camera's frame."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from softrender import Camera, Light, Object
from viewer import camera as cam
from viewer import motion


@pytest.mark.parametrize("angles", [(10, 20, 30), (-45, 60, 170), (0, 0, 0), (90, 10, -20), (5, 89.0, 7)])
def test_euler_round_trip(angles):
    m = motion.euler_matrix(angles)
    back = motion.euler_xyz_from_matrix(m)
    assert np.allclose(motion.euler_matrix(back), m, atol=1e-9)


def test_euler_matches_softrender_model_matrix():
    from softrender.transform import model_matrix

    for a in itertools.product((0, 30), (0, -40), (0, 75)):
        assert np.allclose(model_matrix((0, 0, 0), a, (1, 1, 1))[:3, :3], motion.euler_matrix(a))


def test_translate_object_along_camera_axes():
    c = Camera()
    o = Object(shape="cube", translate=(1.0, 2.0, 3.0))
    moved = motion.translate_object(o, c, right=0.5)
    assert np.allclose(np.subtract(moved.translate, o.translate), 0.5 * cam.basis(c)[1])
    assert o.translate == (1.0, 2.0, 3.0)  # the original is untouched


def test_rotate_object_composes_in_world_space():
    c = Camera()
    o = Object(shape="cube", rotate=(10.0, 20.0, 30.0))
    r = motion.rotate_object(o, c, yaw=15.0)
    _, _, up = cam.basis(c)
    expected = motion.axis_angle_matrix(up, 15.0) @ motion.euler_matrix(o.rotate)
    assert np.allclose(motion.euler_matrix(r.rotate), expected, atol=1e-9)


def test_lights_move_by_kind():
    c = Camera()
    point = Light(kind="point", position=(1.0, 0.0, 0.0))
    assert motion.move_light(point, c, up=1.0).position != point.position
    d = Light(kind="directional", direction=(0.0, 0.0, -1.0))
    assert motion.move_light(d, c, up=1.0) == d  # no position to move
    turned = motion.rotate_light(d, c, pitch=90.0)
    assert np.isclose(np.linalg.norm(turned.direction), 1.0)
    assert not np.allclose(turned.direction, d.direction)
    amb = Light(kind="ambient")
    assert motion.rotate_light(amb, c, yaw=10) == amb
