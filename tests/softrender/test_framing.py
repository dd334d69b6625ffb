"""frame_bounds: a camera that sees the whole box, in both directions, for any aspect."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from softrender.scene.framing import frame_bounds


def corners(lo, hi) -> np.ndarray:
    return np.array(list(itertools.product(*zip(lo, hi))), dtype=float)


@pytest.mark.parametrize("aspect", [0.4, 1.0, 4 / 3, 2.5])
@pytest.mark.parametrize("box", [((-1, -1, -1), (1, 1, 1)), ((10, 0, -3), (14, 0.5, 9)), ((0, 0, 0), (1e-3, 2e-3, 0))])
def test_every_corner_is_in_view(aspect, box):
    camera = frame_bounds(*box, aspect)
    eye, target, up = (np.array(v, dtype=float) for v in (camera.eye, camera.target, camera.up))
    assert np.allclose(target, np.add(*box) / 2)
    # the camera's frame, as gluLookAt builds it (independently of softrender.transform)
    forward = (target - eye) / np.linalg.norm(target - eye)
    right = np.cross(forward, up)
    right /= np.linalg.norm(right)
    true_up = np.cross(right, forward)
    half_y = math.tan(math.radians(camera.fov_y) / 2)
    for p in corners(*box):
        depth = np.dot(p - eye, forward)
        assert camera.near < depth < camera.far
        assert abs(np.dot(p - eye, true_up)) / depth <= half_y + 1e-9
        assert abs(np.dot(p - eye, right)) / depth <= half_y * aspect + 1e-9


def test_a_point_is_framed_as_a_unit_sphere():
    camera = frame_bounds((2, 3, 4), (2, 3, 4), 1.0)
    distance = np.linalg.norm(np.subtract(camera.eye, camera.target))
    assert distance == pytest.approx(1 / math.sin(math.radians(22.5)))
