"""Camera navigation: orbit, pan, zoom and keyboard moves, as pure functions on :class:`softrender.Camera`.

Every function returns a new ``Camera`` (``dataclasses.replace``) with plain
Python floats, so that the result saves to TOML and renders the same on both
back ends. Nothing here knows about windows or mice beyond pixel counts.

Conventions (``gluLookAt``)
---------------------------
``forward = normalize(target - eye)``, ``right = normalize(forward x up)``,
``true_up = right x forward``. The scene's ``up`` vector is never changed:
orbiting turns the eye about the ``up`` axis through the target (azimuth) and
tilts it towards or away from ``up`` (elevation), keeping the distance to the
target. Elevation stops :data:`POLE_MARGIN_DEG` short of the poles, where
``forward`` would become parallel to ``up`` and ``gluLookAt`` undefined.

Mouse mappings ("the scene follows the mouse")
----------------------------------------------
- orbit: dragging right turns the scene right (the eye moves left, azimuth
  ``-dx``); dragging down tilts its top towards the viewer (the eye rises).
- pan: the point at the target's depth moves with the cursor, one pixel per
  pixel: ``world_per_pixel = 2 * distance * tan(fov_y / 2) / viewport_height``.
- zoom: each wheel step multiplies the distance by :data:`ZOOM_FACTOR`.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

POLE_MARGIN_DEG = 1.0     # closest the view direction gets to +-up while orbiting or turning
ZOOM_FACTOR = 0.9         # distance multiplier per wheel step towards the target
ORBIT_DEG_PER_PIXEL = 0.4
MIN_DISTANCE = 1e-3       # the eye never reaches the target (gluLookAt needs eye != target)


def _vec(v) -> np.ndarray:
    return np.asarray(v, dtype=np.float64)


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v)
    return v / n if n > 0 else v


def _tuple(v) -> tuple[float, float, float]:
    return tuple(float(x) for x in v)


def rotate_about(v, axis, degrees: float) -> np.ndarray:
    """Rodrigues' rotation of ``v`` about the unit ``axis`` by ``degrees`` (right-handed)."""
    v, k = _vec(v), _unit(_vec(axis))
    a = math.radians(degrees)
    c, s = math.cos(a), math.sin(a)
    return v * c + np.cross(k, v) * s + k * np.dot(k, v) * (1.0 - c)


def basis(cam) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(forward, right, true_up)``: the camera's unit axes in world space, as ``gluLookAt`` builds them."""
    f = _unit(_vec(cam.target) - _vec(cam.eye))
    r = _unit(np.cross(f, _vec(cam.up)))
    return f, r, np.cross(r, f)


def distance(cam) -> float:
    """Distance from the eye to the target."""
    return float(np.linalg.norm(_vec(cam.eye) - _vec(cam.target)))


def orbit(cam, azimuth_deg: float, elevation_deg: float):
    """Turn the eye about the target: ``azimuth_deg`` about ``up``, ``elevation_deg`` towards ``up``.

    The distance to the target and ``up`` stay as they are; the polar angle
    between ``eye - target`` and ``up`` is clamped to
    ``[POLE_MARGIN_DEG, 180 - POLE_MARGIN_DEG]``.
    """
    target, up = _vec(cam.target), _unit(_vec(cam.up))
    offset = _vec(cam.eye) - target
    r = np.linalg.norm(offset)
    polar = math.acos(max(-1.0, min(1.0, float(np.dot(offset / r, up)))))
    planar = offset - np.dot(offset, up) * up
    if np.linalg.norm(planar) < 1e-12 * r:  # on a pole already: pick the camera's own right-hand side
        planar = np.cross(up, basis(cam)[1])
    planar = rotate_about(_unit(planar), up, azimuth_deg)
    lo, hi = math.radians(POLE_MARGIN_DEG), math.radians(180.0 - POLE_MARGIN_DEG)
    polar = min(max(polar - math.radians(elevation_deg), lo), hi)
    eye = target + r * (math.cos(polar) * up + math.sin(polar) * planar)
    return replace(cam, eye=_tuple(eye))


def orbit_drag(cam, dx_px: float, dy_px: float, degrees_per_pixel: float = ORBIT_DEG_PER_PIXEL):
    """Orbit for a mouse drag of ``(dx_px, dy_px)`` window pixels (y down)."""
    return orbit(cam, -dx_px * degrees_per_pixel, dy_px * degrees_per_pixel)


def world_per_pixel(cam, viewport_height: int) -> float:
    """World units per window pixel at the target's depth."""
    return 2.0 * distance(cam) * math.tan(math.radians(cam.fov_y) / 2.0) / max(int(viewport_height), 1)


def pan(cam, dx_px: float, dy_px: float, viewport_height: int):
    """Slide eye and target together so that the target's depth plane follows a drag of ``(dx_px, dy_px)``."""
    _, right, true_up = basis(cam)
    s = world_per_pixel(cam, viewport_height)
    shift = (-dx_px * right + dy_px * true_up) * s
    return replace(cam, eye=_tuple(_vec(cam.eye) + shift), target=_tuple(_vec(cam.target) + shift))


def zoom(cam, steps: float, factor: float = ZOOM_FACTOR):
    """Move the eye along the view direction: the distance is multiplied by ``factor ** steps``.

    Positive ``steps`` (wheel forward) come closer. The distance stays in
    ``[max(MIN_DISTANCE, near), far]`` so that the target never leaves the
    view volume on either side.
    """
    d = distance(cam) * factor ** steps
    d = min(max(d, MIN_DISTANCE, cam.near), max(cam.far, MIN_DISTANCE))
    forward = basis(cam)[0]
    return replace(cam, eye=_tuple(_vec(cam.target) - d * forward))


def move(cam, forward: float = 0.0, right: float = 0.0, up: float = 0.0):
    """Translate eye and target together along the camera's own axes (world units)."""
    f, r, u = basis(cam)
    shift = forward * f + right * r + up * u
    return replace(cam, eye=_tuple(_vec(cam.eye) + shift), target=_tuple(_vec(cam.target) + shift))


def turn(cam, yaw_deg: float = 0.0, pitch_deg: float = 0.0):
    """Look around from a fixed eye: the target turns about the eye (yaw about ``up``, pitch up/down).

    Positive yaw turns left, positive pitch looks up; the view direction stays
    :data:`POLE_MARGIN_DEG` away from ``+-up``.
    """
    eye, up = _vec(cam.eye), _unit(_vec(cam.up))
    view = _vec(cam.target) - eye
    r = np.linalg.norm(view)
    view = rotate_about(view, up, yaw_deg)
    polar = math.acos(max(-1.0, min(1.0, float(np.dot(view / r, up)))))
    planar = view - np.dot(view, up) * up
    if np.linalg.norm(planar) < 1e-12 * r:  # looking along +-up: keep the camera's own forward side
        planar = np.cross(basis(cam)[1], up)
    planar = _unit(planar)
    lo, hi = math.radians(POLE_MARGIN_DEG), math.radians(180.0 - POLE_MARGIN_DEG)
    polar = min(max(polar - math.radians(pitch_deg), lo), hi)
    target = eye + r * (math.cos(polar) * up + math.sin(polar) * planar)
    return replace(cam, target=_tuple(target))


def reset(home):
    """The camera to go back to: a copy of ``home`` (the one the scene was loaded with)."""
    return replace(home)
