"""Keyboard moves of objects and lights, in the camera's frame (pure functions).

The original framework moved the camera, the selected object or the selected
light with the same keys. Here "forward", "right" and "up" are always the
camera's axes (:func:`viewer.camera.basis`), so that ``D`` moves whatever is
selected to the right on screen, whichever way the camera looks.

Rotations compose in world space, about the camera's axes
(``R_new = R_delta * R_old``), and are written back as the scene's Euler
angles: ``R = Rz(z) * Ry(y) * Rx(x)`` (degrees), which
:func:`euler_xyz_from_matrix` recovers from a rotation matrix.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from softrender.transform import rotate_x, rotate_y, rotate_z

from .camera import basis, rotate_about


def _tuple(v) -> tuple[float, float, float]:
    return tuple(float(x) for x in v)


def axis_angle_matrix(axis, degrees: float) -> np.ndarray:
    """The (3, 3) rotation about the unit ``axis`` by ``degrees``."""
    return np.stack([rotate_about(e, axis, degrees) for e in np.eye(3)], axis=1)


def euler_matrix(rotate_deg) -> np.ndarray:
    """``Rz * Ry * Rx`` (3, 3) of the scene's ``rotate = (x, y, z)`` degrees."""
    rx, ry, rz = rotate_deg
    return (rotate_z(rz) @ rotate_y(ry) @ rotate_x(rx))[:3, :3]


def euler_xyz_from_matrix(m: np.ndarray) -> tuple[float, float, float]:
    """Degrees ``(x, y, z)`` with ``Rz(z) Ry(y) Rx(x) = m``; at gimbal lock (``|y| = 90``) ``x`` takes it all.

    With ``R = Rz Ry Rx``: ``m[2, 0] = -sin y``, ``m[2, 1] / m[2, 2] = tan x``,
    ``m[1, 0] / m[0, 0] = tan z``.
    """
    sy = -float(m[2, 0])
    sy = max(-1.0, min(1.0, sy))
    y = math.asin(sy)
    if abs(sy) < 1.0 - 1e-9:
        x = math.atan2(m[2, 1], m[2, 2])
        z = math.atan2(m[1, 0], m[0, 0])
    else:  # cos y = 0: x and z turn about the same axis
        z = 0.0
        x = math.atan2(-m[1, 2], m[1, 1])
    return _tuple(math.degrees(a) for a in (x, y, z))


def translate_object(obj, cam, forward: float = 0.0, right: float = 0.0, up: float = 0.0):
    """``obj`` moved along the camera's axes (world units)."""
    f, r, u = basis(cam)
    return replace(obj, translate=_tuple(np.asarray(obj.translate, float) + forward * f + right * r + up * u))


def rotate_object(obj, cam, pitch: float = 0.0, yaw: float = 0.0, roll: float = 0.0):
    """``obj`` turned about its own origin: pitch about the camera's right axis, yaw about its up, roll about forward."""
    f, r, u = basis(cam)
    delta = axis_angle_matrix(r, pitch) @ axis_angle_matrix(u, yaw) @ axis_angle_matrix(f, roll)
    return replace(obj, rotate=euler_xyz_from_matrix(delta @ euler_matrix(obj.rotate)))


def move_light(light, cam, forward: float = 0.0, right: float = 0.0, up: float = 0.0):
    """A point light moved along the camera's axes; other kinds have no position and are returned as they are."""
    if light.kind != "point":
        return light
    f, r, u = basis(cam)
    return replace(light, position=_tuple(np.asarray(light.position, float) + forward * f + right * r + up * u))


def rotate_light(light, cam, pitch: float = 0.0, yaw: float = 0.0, roll: float = 0.0):
    """A directional light's direction turned about the camera's axes; a point light turned about the target."""
    f, r, u = basis(cam)
    m = axis_angle_matrix(r, pitch) @ axis_angle_matrix(u, yaw) @ axis_angle_matrix(f, roll)
    if light.kind == "directional":
        return replace(light, direction=_tuple(m @ np.asarray(light.direction, float)))
    if light.kind == "point":
        t = np.asarray(cam.target, float)
        return replace(light, position=_tuple(t + m @ (np.asarray(light.position, float) - t)))
    return light
