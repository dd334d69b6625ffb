"""Matrices in the OpenGL conventions: column vectors, ``p' = M @ p``, right-handed world.

All matrices are float64 (4, 4); the back ends round them to float32 once,
so that the software path and OpenGL start from the very same numbers.
"""

from __future__ import annotations

import math

import numpy as np


def translate(t) -> np.ndarray:
    ### BEGIN SOLUTION
    m = np.eye(4)
    m[:3, 3] = t
    return m
    ### END SOLUTION


def scale(s) -> np.ndarray:
    ### BEGIN SOLUTION
    return np.diag([s[0], s[1], s[2], 1.0])
    ### END SOLUTION


def rotate_x(deg: float) -> np.ndarray:
    ### BEGIN SOLUTION
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1]], dtype=np.float64)
    ### END SOLUTION


def rotate_y(deg: float) -> np.ndarray:
    ### BEGIN SOLUTION
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[c, 0, s, 0], [0, 1, 0, 0], [-s, 0, c, 0], [0, 0, 0, 1]], dtype=np.float64)
    ### END SOLUTION


def rotate_z(deg: float) -> np.ndarray:
    ### BEGIN SOLUTION
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]], dtype=np.float64)
    ### END SOLUTION


def model_matrix(translate_, rotate_deg, scale_) -> np.ndarray:
    """``M = T * Rz * Ry * Rx * S``: scale, then rotate about x, y, z (degrees), then translate."""
    ### BEGIN SOLUTION
    rx, ry, rz = rotate_deg
    return translate(translate_) @ rotate_z(rz) @ rotate_y(ry) @ rotate_x(rx) @ scale(scale_)
    ### END SOLUTION


def look_at(eye, target, up) -> np.ndarray:
    """``gluLookAt``: world to eye space, the camera looking down -z."""
    ### BEGIN SOLUTION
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
    ### END SOLUTION


def perspective(fov_y_deg: float, aspect: float, near: float, far: float) -> np.ndarray:
    """``gluPerspective``: eye space to clip space, depth range mapped to NDC [-1, 1]."""
    ### BEGIN SOLUTION
    f = 1.0 / math.tan(math.radians(fov_y_deg) / 2.0)
    m = np.zeros((4, 4))
    m[0, 0] = f / aspect
    m[1, 1] = f
    m[2, 2] = (far + near) / (near - far)
    m[2, 3] = 2.0 * far * near / (near - far)
    m[3, 2] = -1.0
    return m
    ### END SOLUTION


def normal_matrix(model: np.ndarray) -> np.ndarray:
    """The inverse transpose of the model matrix's upper 3 x 3: how normals transform."""
    ### BEGIN SOLUTION
    return np.linalg.inv(model[:3, :3]).T
    ### END SOLUTION
