"""Vector and matrix maths in OpenGL's conventions, against pyrr and against what each matrix must do."""

from __future__ import annotations

import math

import numpy as np
import pyrr
import pytest

from softrender import transform as T


def test_translate_scale_rotate():
    p = np.array([1.0, 2.0, 3.0, 1.0])
    np.testing.assert_allclose(T.translate([1.0, -2.0, 0.5]) @ p, [2.0, 0.0, 3.5, 1.0])
    np.testing.assert_allclose(T.scale([2.0, 3.0, -1.0]) @ p, [2.0, 6.0, -3.0, 1.0])
    # a quarter turn about each axis takes one axis to the next (right-handed, counter-clockwise)
    np.testing.assert_allclose(T.rotate_x(90) @ [0, 1, 0, 1], [0, 0, 1, 1], atol=1e-12)
    np.testing.assert_allclose(T.rotate_y(90) @ [0, 0, 1, 1], [1, 0, 0, 1], atol=1e-12)
    np.testing.assert_allclose(T.rotate_z(90) @ [1, 0, 0, 1], [0, 1, 0, 1], atol=1e-12)
    for r in (T.rotate_x(33), T.rotate_y(-71), T.rotate_z(200)):
        np.testing.assert_allclose(r[:3, :3] @ r[:3, :3].T, np.eye(3), atol=1e-12)
        assert np.linalg.det(r[:3, :3]) == pytest.approx(1.0)


# pyrr is the independent reference. Its matrices are for row vectors (``p' = p @ M``), so the
# transpose of one of them is the OpenGL matrix: translation, scale, axis rotation, look-at and
# perspective all follow that rule. Its ``create_from_{x,y,z}_rotation`` and ``create_from_quaternion``
# break it (they are the transposes of its axis rotations: with row vectors they turn the other way),
# so rotations are checked against ``create_from_axis_rotation`` and against quaternions applied to
# vectors, which have no matrix convention at all.
AXES = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}


def pyrr_gl(m) -> np.ndarray:
    """A pyrr (row-vector) matrix as the OpenGL (column-vector) matrix: its transpose, in float64."""
    return np.asarray(m, np.float64).T


@pytest.mark.parametrize("v", [(1.0, -2.0, 0.5), (0.0, 0.0, 0.0), (-3.25, 7.5, 1e3)])
def test_translate_and_scale_match_pyrr(v):
    np.testing.assert_allclose(T.translate(v), pyrr_gl(pyrr.matrix44.create_from_translation(np.array(v))),
                               rtol=0, atol=0)
    np.testing.assert_allclose(T.scale(v), pyrr_gl(pyrr.matrix44.create_from_scale(np.array(v))), rtol=0, atol=0)


@pytest.mark.parametrize("axis", sorted(AXES))
@pytest.mark.parametrize("deg", [0.0, 33.0, 90.0, -71.0, 200.0, 359.0])
def test_rotations_match_pyrr(axis, deg):
    ours = getattr(T, f"rotate_{axis}")(deg)
    rad = math.radians(deg)
    ref = pyrr_gl(pyrr.matrix44.create_from_axis_rotation(np.array(AXES[axis]), rad))
    np.testing.assert_allclose(ours, ref, rtol=0, atol=1e-12)
    q = pyrr.quaternion.create_from_axis_rotation(np.array(AXES[axis]), rad)
    for v in np.random.default_rng(int(deg) % 97).normal(size=(8, 3)):
        np.testing.assert_allclose(ours[:3, :3] @ v, pyrr.quaternion.apply_to_vector(q, v), rtol=0, atol=1e-12)


def test_model_matrix_matches_pyrr():
    """Scale, then rotate about x, y and z, then translate: with row vectors the product reads left to right."""
    t, r, s = (1.0, 2.0, 3.0), (10.0, 20.0, 30.0), (2.0, 0.5, 1.5)
    rot = [pyrr.matrix44.create_from_axis_rotation(np.array(AXES[a]), math.radians(d)) for a, d in zip("xyz", r)]
    row = (pyrr.matrix44.create_from_scale(np.array(s)) @ rot[0] @ rot[1] @ rot[2]
           @ pyrr.matrix44.create_from_translation(np.array(t)))
    np.testing.assert_allclose(T.model_matrix(t, r, s), pyrr_gl(row), rtol=0, atol=1e-12)


def test_model_matrix_order():
    t, r, s = (1.0, 2.0, 3.0), (10.0, 20.0, 30.0), (2.0, 0.5, 1.5)
    expected = T.translate(t) @ T.rotate_z(30) @ T.rotate_y(20) @ T.rotate_x(10) @ T.scale(s)
    np.testing.assert_allclose(T.model_matrix(t, r, s), expected)
    c, si = math.cos(math.radians(30)), math.sin(math.radians(30))
    np.testing.assert_allclose(T.rotate_z(30)[:2, :2], [[c, -si], [si, c]], atol=1e-12)


@pytest.mark.parametrize("eye,target,up", [((0, -1.2, 3.4), (0, 0, 0), (0, 0, 1)), ((1.25, 0.94, 1.56), (0, 0, 0),
                                                                                    (0, 1, 0)),
                                           ((-3, 2, 1), (1, 1, -2), (0.2, 1, 0.1))])
def test_look_at_matches_glu(eye, target, up):
    m = T.look_at(eye, target, up)
    ref = pyrr_gl(pyrr.matrix44.create_look_at(eye, target, up))
    np.testing.assert_allclose(m, ref, atol=1e-12)
    np.testing.assert_allclose(m @ [*eye, 1.0], [0, 0, 0, 1], atol=1e-12)  # the eye at the origin
    d = m @ [*target, 1.0]
    assert d[2] < 0 and abs(d[0]) < 1e-12 and abs(d[1]) < 1e-12  # looking down -z


def test_perspective_matches_glu_and_maps_near_far_to_minus_one_one():
    m = T.perspective(45.0, 4 / 3, 0.1, 20.0)
    ref = pyrr_gl(pyrr.matrix44.create_perspective_projection(45.0, 4 / 3, 0.1, 20.0))
    np.testing.assert_allclose(m, ref, rtol=1e-12, atol=1e-12)
    for z, ndc in ((-0.1, -1.0), (-20.0, 1.0)):
        c = m @ [0.0, 0.0, z, 1.0]
        assert c[2] / c[3] == pytest.approx(ndc)


def test_normal_matrix_keeps_normals_perpendicular():
    m = T.model_matrix((1, 2, 3), (10, 40, 70), (2.0, 0.5, 3.0))
    rng = np.random.default_rng(0)
    for _ in range(20):
        a, b = rng.normal(size=3), rng.normal(size=3)
        n = np.cross(a, b)
        ta, tb = m[:3, :3] @ a, m[:3, :3] @ b
        assert abs(np.dot(T.normal_matrix(m) @ n, ta)) < 1e-9 * np.linalg.norm(n) * np.linalg.norm(ta) * 10
        assert abs(np.dot(T.normal_matrix(m) @ n, tb)) < 1e-9 * np.linalg.norm(n) * np.linalg.norm(tb) * 10
