"""Matrices in the OpenGL conventions: column vectors, ``p' = M @ p``, right-handed world.

All matrices are float64 (4, 4); the back ends round them to float32 once,
so that the software path and OpenGL start from the very same numbers.
"""

from __future__ import annotations

import math

import numpy as np


def translate(t) -> np.ndarray:
    m = np.eye(4)
    m[:3, 3] = t
    return m


def scale(s) -> np.ndarray:
    return np.diag([s[0], s[1], s[2], 1.0])


def rotate_x(deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1]], dtype=np.float64)


def rotate_y(deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[c, 0, s, 0], [0, 1, 0, 0], [-s, 0, c, 0], [0, 0, 0, 1]], dtype=np.float64)


def rotate_z(deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]], dtype=np.float64)


def model_matrix(translate_, rotate_deg, scale_) -> np.ndarray:
    """``M = T * Rz * Ry * Rx * S``: scale, then rotate about x, y, z (degrees), then translate."""
    rx, ry, rz = rotate_deg
    return translate(translate_) @ rotate_z(rz) @ rotate_y(ry) @ rotate_x(rx) @ scale(scale_)


def look_at(eye, target, up) -> np.ndarray:
    """``gluLookAt``: world to eye space, the camera looking down -z."""
    eye, target, up = (np.asarray(v, dtype=np.float64) for v in (eye, target, up))
    f = target - eye
    f /= np.linalg.norm(f)
    s = np.cross(f, up)
    s /= np.linalg.norm(s)
    u = np.cross(s, f)
    m = np.eye(4)
    m[0, :3], m[1, :3], m[2, :3] = s, u, -f
    m[:3, 3] = -m[:3, :3] @ eye
    return m


def perspective(fov_y_deg: float, aspect: float, near: float, far: float) -> np.ndarray:
    """``gluPerspective``: eye space to clip space, depth range mapped to NDC [-1, 1]."""
    f = 1.0 / math.tan(math.radians(fov_y_deg) / 2.0)
    m = np.zeros((4, 4))
    m[0, 0] = f / aspect
    m[1, 1] = f
    m[2, 2] = (far + near) / (near - far)
    m[2, 3] = 2.0 * far * near / (near - far)
    m[3, 2] = -1.0
    return m


def normal_matrix(model: np.ndarray) -> np.ndarray:
    """The inverse transpose of the model matrix's upper 3 x 3: how normals transform."""
    return np.linalg.inv(model[:3, :3]).T
