"""A camera that frames a box: for scenes whose file has no camera (a Collada file, a bare mesh)."""

from __future__ import annotations

import math

import numpy as np

from softrender.scene.model import Camera

#: Where a framing camera looks from, seen from the target: in front (-y) and above (+z), the scenes' z-up
#: convention, like the default camera.
VIEW_FROM = (0.0, -1.0, 0.5)


def frame_bounds(bounds_min, bounds_max, aspect: float, fov_y: float = 45.0, up=(0.0, 0.0, 1.0),
                 view_from=VIEW_FROM) -> Camera:
    """A camera looking at the box ``[bounds_min, bounds_max]`` from ``view_from``, the whole box in view.

    The box's bounding sphere (centre ``c``, radius ``r``) fits the narrower of the two fields of view:
    half-angle ``a = min(fov_y / 2, atan(tan(fov_y / 2) * aspect))``, so the eye sits ``d = r / sin(a)`` from
    ``c``. ``near = d / 100`` and ``far = 2 (d + r)`` hold the sphere with room for orbiting. An empty box (a
    point) is framed as a sphere of radius 1.

    Parameters
    ----------
    bounds_min, bounds_max : (3,) float
        Opposite corners of the box, world space.
    aspect : float
        Width over height of the image.
    fov_y : float
        Vertical field of view of the camera, degrees.
    up : (3,) float
        The camera's up vector (a y-up model: ``(0, 1, 0)``).
    view_from : (3,) float
        Where the eye is, seen from the box's centre (a direction, not along ``up``).
    """
    lo, hi = np.asarray(bounds_min, dtype=np.float64), np.asarray(bounds_max, dtype=np.float64)
    centre = (lo + hi) / 2.0
    radius = float(np.linalg.norm(hi - lo)) / 2.0
    if not radius > 0.0:
        radius = 1.0
    half = math.radians(fov_y) / 2.0
    half = min(half, math.atan(math.tan(half) * aspect))
    distance = radius / math.sin(half)
    towards = np.asarray(view_from, dtype=np.float64) / np.linalg.norm(view_from)
    eye = centre + distance * towards
    return Camera(eye=tuple(float(v) for v in eye), target=tuple(float(v) for v in centre),
                  up=tuple(float(v) for v in up),
                  fov_y=float(fov_y), near=distance / 100.0, far=2.0 * (distance + radius))
