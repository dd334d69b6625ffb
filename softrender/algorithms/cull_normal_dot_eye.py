"""Culling by the face normal against the direction to the eye.

The textbook test, in eye space: a triangle ``v0, v1, v2`` with face normal
``n = (v1 - v0) x (v2 - v0)`` (counter-clockwise corners give the normal of
the right-hand rule) faces the eye when the normal points towards it::

    front  <=>  n . (eye - v0) > 0

The stage sees clip-space positions. For a projection matrix ``P``, the
coordinates ``u = (x, y, -w)`` are a linear image of the eye-space position
(``x = P00 x_e + P02 z_e``, ``y = P11 y_e + P12 z_e``, ``-w = z_e``) whose
determinant ``P00 P11`` is positive, with the eye at the origin. A linear map
of positive determinant keeps the sign of ``n . (eye - v0)`` (it is the triple
product ``-v0 . (v1 x v2)``, scaled by the determinant), so the test is made
on ``u`` directly: no matrix needed, and vertices behind the eye are no
special case. Triangles that cover no area after snapping never survive,
whatever their normal says.
"""

import numpy as np

from softrender.algorithms.variants import CullAlgorithm, register


def facing(clip: np.ndarray) -> np.ndarray:
    """``n . (eye - v0)`` for (k, 3, 4) clip-space triangles: > 0 for front faces."""
    ### BEGIN SOLUTION
    u = np.stack([clip[:, :, 0], clip[:, :, 1], -clip[:, :, 3]], axis=2)  # eye space up to a linear map
    n = np.cross(u[:, 1] - u[:, 0], u[:, 2] - u[:, 0])
    to_eye = -u[:, 0]  # the eye is the origin
    return np.einsum("ij,ij->i", n, to_eye)
    ### END SOLUTION


def mask(screen, clip, mode):
    """Which triangles survive ``mode`` (``"none"``, ``"back"``, ``"front"``)."""
    keep = screen.area2 != 0
    if mode == "none":
        return keep
    f = facing(np.asarray(clip, np.float64))
    if mode == "back":
        return keep & (f > 0)
    if mode == "front":
        return keep & (f < 0)
    raise ValueError(f"unknown cull mode {mode!r}")


register("cull", CullAlgorithm("normal_dot_eye", mask, "the face normal against the direction to the eye"))
