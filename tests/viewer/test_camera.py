"""Orbit, pan, zoom, move, turn and reset: pure maths on softrender.Camera."""

from __future__ import annotations

import math

import numpy as np
import pytest

from softrender import Camera
from viewer import camera as cam


def _v(x):
    return np.asarray(x, float)


def _angle_to_up(c):
    off = _v(c.eye) - _v(c.target)
    up = _v(c.up) / np.linalg.norm(c.up)
    return math.degrees(math.acos(np.dot(off, up) / np.linalg.norm(off)))


CAMS = [Camera(), Camera(eye=(1.25, 0.94, 1.56), up=(0.0, 1.0, 0.0)),
        Camera(eye=(3.0, 2.0, -1.0), target=(0.5, -0.25, 0.2), up=(0.0, 0.0, 2.0))]


@pytest.mark.parametrize("c", CAMS)
def test_orbit_keeps_distance_target_and_up(c):
    o = cam.orbit(c, 37.0, -12.0)
    assert o.target == c.target and o.up == c.up
    assert math.isclose(cam.distance(o), cam.distance(c), rel_tol=1e-12)
    assert not np.allclose(o.eye, c.eye)
    assert all(type(x) is float for x in o.eye)  # plain floats: the scene saves to TOML


@pytest.mark.parametrize("c", CAMS)
def test_orbit_azimuth_turns_about_up_and_elevation_tilts(c):
    # Azimuth alone keeps the angle to up; elevation alone changes it by exactly that much.
    a = cam.orbit(c, 50.0, 0.0)
    assert math.isclose(_angle_to_up(a), _angle_to_up(c), abs_tol=1e-9)
    e = cam.orbit(c, 0.0, 10.0)
    assert math.isclose(_angle_to_up(e), _angle_to_up(c) - 10.0, abs_tol=1e-9)
    # A full turn of azimuth comes back.
    assert np.allclose(cam.orbit(c, 360.0, 0.0).eye, c.eye, atol=1e-12)


def test_orbit_stops_short_of_the_poles():
    c = Camera()
    top = cam.orbit(c, 0.0, 500.0)
    assert math.isclose(_angle_to_up(top), cam.POLE_MARGIN_DEG, abs_tol=1e-9)
    bottom = cam.orbit(c, 0.0, -500.0)
    assert math.isclose(_angle_to_up(bottom), 180.0 - cam.POLE_MARGIN_DEG, abs_tol=1e-9)


def test_orbit_drag_direction():
    c = Camera()  # looks along +y (and down), up +z
    right = cam.orbit_drag(c, 10.0, 0.0)  # drag right: the scene turns right, the eye moves left
    _, r, _ = cam.basis(c)
    assert np.dot(_v(right.eye) - _v(c.eye), r) < 0
    down = cam.orbit_drag(c, 0.0, 10.0)   # drag down: the eye rises towards up
    assert _angle_to_up(down) < _angle_to_up(c)


@pytest.mark.parametrize("c", CAMS)
def test_pan_moves_eye_and_target_together(c):
    p = cam.pan(c, 30.0, -20.0, viewport_height=600)
    shift_eye = _v(p.eye) - _v(c.eye)
    shift_target = _v(p.target) - _v(c.target)
    assert np.allclose(shift_eye, shift_target, atol=1e-12)
    assert np.linalg.norm(shift_eye) > 0
    # The shift lies in the view plane: the direction of view is unchanged.
    f0, f1 = cam.basis(c)[0], cam.basis(p)[0]
    assert np.allclose(f0, f1, atol=1e-12)
    # One pixel of drag moves the target's depth plane one pixel's worth of world units.
    expected = math.hypot(30.0, 20.0) * cam.world_per_pixel(c, 600)
    assert math.isclose(np.linalg.norm(shift_eye), expected, rel_tol=1e-9)


def test_pan_follows_the_mouse():
    c = Camera()
    _, right, true_up = cam.basis(c)
    p = cam.pan(c, 10.0, 0.0, 600)   # drag right: the scene moves right, so the camera moves left
    assert np.dot(_v(p.eye) - _v(c.eye), right) < 0
    p = cam.pan(c, 0.0, 10.0, 600)   # drag down (y down): the camera moves up
    assert np.dot(_v(p.eye) - _v(c.eye), true_up) > 0


@pytest.mark.parametrize("c", CAMS)
def test_zoom_changes_distance_only(c):
    z = cam.zoom(c, 2.0)
    assert math.isclose(cam.distance(z), cam.distance(c) * cam.ZOOM_FACTOR ** 2, rel_tol=1e-12)
    assert z.target == c.target
    assert np.allclose(cam.basis(z)[0], cam.basis(c)[0], atol=1e-12)
    out = cam.zoom(c, -3.0)
    assert cam.distance(out) > cam.distance(c)


def test_zoom_never_reaches_the_target_nor_passes_far():
    c = Camera()
    assert cam.distance(cam.zoom(c, 1000.0)) >= max(cam.MIN_DISTANCE, c.near) * (1 - 1e-12)
    assert cam.distance(cam.zoom(c, -1000.0)) <= c.far * (1 + 1e-12)


def test_reset_restores_the_home_camera():
    home = Camera(eye=(1.0, 2.0, 3.0))
    moved = cam.pan(cam.zoom(cam.orbit(home, 30, 20), 3), 5, 5, 100)
    assert moved != home
    back = cam.reset(home)
    assert back == home and back is not home


def test_move_and_turn():
    c = Camera()
    f, r, u = cam.basis(c)
    m = cam.move(c, forward=0.5, right=0.25, up=-0.1)
    expected = 0.5 * f + 0.25 * r - 0.1 * u
    assert np.allclose(_v(m.eye) - _v(c.eye), expected) and np.allclose(_v(m.target) - _v(c.target), expected)
    t = cam.turn(c, yaw_deg=20.0)  # the eye stays, the target swings about it
    assert t.eye == c.eye
    assert math.isclose(cam.distance(t), cam.distance(c), rel_tol=1e-12)
    assert np.dot(_v(t.target) - _v(c.target), r) < 0  # positive yaw turns left
