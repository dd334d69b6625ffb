"""The fill rule and the snapping, established against OpenGL (llvmpipe) on pixel-exact geometry.

The camera looks straight at the z = 0 plane from distance 1 with a 90 degree
field of view on a square viewport, so world x, y map to window coordinates
exactly: ``window = (world + 1) * size / 2``. Triangles with corners on the
half-pixel grid put many pixel centres exactly on edges, where only the fill
rule decides; each triangle has its own flat colour, so a pixel drawn by the
wrong triangle, or twice, shows.
"""

from __future__ import annotations

import numpy as np
import pytest

import softrender
import softrender.pipeline.rasterize as R
from softrender.scene.mesh import make_mesh
from softrender.scene.model import Camera, Object, RenderState, Scene

pytestmark = pytest.mark.gl
SIZE = 64


def flat_triangles_scene(window_xy: np.ndarray, monkeypatch, seed=0) -> Scene:
    """A scene drawing triangles given in window coordinates (n, 3, 2), one flat colour each."""
    n = len(window_xy)
    world = np.zeros((n, 3, 3))
    world[:, :, :2] = window_xy / (SIZE / 2) - 1.0
    colors = np.random.default_rng(seed).integers(20, 236, size=(n, 3)) / 255.0
    mesh = make_mesh(world.reshape(-1, 3), np.tile([0.0, 0.0, 1.0], (3 * n, 1)), np.arange(3 * n).reshape(-1, 3),
                     colors=np.repeat(colors, 3, axis=0))
    import softrender.scene.geometry as geometry

    real = geometry.object_meshes
    fake = lambda scene, obj, key=None: [mesh] if obj.name == "triangles" else real(scene, obj, key)
    for module in ("softrender.scene.geometry", "softrender.pipeline.drawlist"):
        monkeypatch.setattr(f"{module}.object_meshes", fake)
    return Scene(render=RenderState(size=(SIZE, SIZE), clear_color=(0.0, 0.0, 0.0, 1.0)),
                 camera=Camera(eye=(0, 0, 1), target=(0, 0, 0), up=(0, 1, 0), fov_y=90.0, near=0.5, far=2.0),
                 lights=[], objects=[Object(name="triangles", shape="cube", shader="color", color=(1, 1, 1))])


def random_grid_triangles(rng, n):
    return rng.integers(0, 2 * SIZE + 1, size=(n, 3, 2)) / 2.0


def horizontal_edge_triangles(rng):
    """Small triangles in separate cells, each with a horizontal edge on a row of pixel centres."""
    tris = []
    for i in range(8):
        for j in range(8):
            x0, y0 = i * 8 + 1.5, j * 8 + 1.5
            apex = x0 + rng.integers(0, 5)
            t = [(x0, y0 + 5), (apex, y0), (x0 + 5, y0 + 5)] if rng.random() < 0.5 else \
                [(x0, y0), (x0 + 5, y0), (apex, y0 + 5)]
            tris.append(t[::-1] if rng.random() < 0.5 else t)  # both windings
    return np.array(tris, float)


def mismatches(scene, gl, **rule) -> int:
    """Pixels where the software image differs from GL's, with the given tie-break rule."""
    import os

    if rule:
        # the other tie-breaks are a knob of rasterize_fill only: the fused path (which has GL's rule built in)
        # is turned off for them
        defaults = R.rasterize_fill.__defaults__
        R.rasterize_fill.__defaults__ = (R.BAND_ROWS, rule["left"], rule["horizontal"])
        fused = os.environ.get("SOFTRENDER_FUSED")
        os.environ["SOFTRENDER_FUSED"] = "0"
    try:
        soft = softrender.render(scene)
    finally:
        if rule:
            R.rasterize_fill.__defaults__ = defaults
            if fused is None:
                del os.environ["SOFTRENDER_FUSED"]
            else:
                os.environ["SOFTRENDER_FUSED"] = fused
    return int((np.abs(soft.astype(int) - gl.render(scene).astype(int)).max(axis=2) > 1).sum())


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_ties_on_random_grid_triangles_match_gl(seed, gl, monkeypatch):
    scene = flat_triangles_scene(random_grid_triangles(np.random.default_rng(seed), 300), monkeypatch, seed)
    assert mismatches(scene, gl) == 0


def test_horizontal_edge_rule_matches_gl_and_the_others_do_not(gl, monkeypatch):
    scene = flat_triangles_scene(horizontal_edge_triangles(np.random.default_rng(7)), monkeypatch)
    assert mismatches(scene, gl) == 0
    # The test can tell the rules apart: each other choice of tie-breaks disagrees with GL.
    for left, horizontal in [(True, False), (False, True), (False, False)]:
        assert mismatches(scene, gl, left=left, horizontal=horizontal) > 0


def test_sub_pixel_positions_snap_like_gl(gl, monkeypatch):
    """Corners anywhere (not on the grid): the snapping to 1/256 pixel decides, and agrees with GL."""
    rng = np.random.default_rng(11)
    scene = flat_triangles_scene(rng.random((400, 3, 2)) * SIZE, monkeypatch)
    assert mismatches(scene, gl) <= 1  # float rounding of the vertex transform may move one sample
