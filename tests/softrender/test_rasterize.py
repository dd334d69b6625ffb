"""The compiled rasterizer against the slow reference, the fill rule on shared edges, and determinism."""

from __future__ import annotations

import os
import subprocess
import sys

import numba
import numpy as np
import pytest

import softrender
from softrender.pipeline.rasterize import VisibilityBuffer, rasterize_fill, rasterize_reference
from softrender.pipeline.viewport import FIXED_ONE, ScreenTriangles, signed_area2


def screen_tris(xy: np.ndarray, z: np.ndarray | None = None) -> ScreenTriangles:
    """ScreenTriangles from window positions (n, 3, 2) in pixels, snapped to 1/256."""
    n = len(xy)
    x = np.rint(xy[:, :, 0] * FIXED_ONE).astype(np.int64)
    y = np.rint(xy[:, :, 1] * FIXED_ONE).astype(np.int64)
    z = np.full((n, 3), 0.5) if z is None else z
    keep = signed_area2(x, y) != 0
    x, y, z = x[keep], y[keep], z[keep]
    return ScreenTriangles(x, y, z, np.ones((len(x), 3)), np.arange(len(x)), signed_area2(x, y))


@pytest.mark.parametrize("seed", range(4))
def test_kernel_equals_reference(seed):
    rng = np.random.default_rng(seed)
    w, h = 23, 17
    xy = rng.random((40, 3, 2)) * [w + 6, h + 6] - 3  # partly outside the window too
    xy[:10] = np.round(xy[:10] * 2) / 2              # some corners on the half-pixel grid: ties
    tris = screen_tris(xy, rng.random((40, 3)))
    vis = VisibilityBuffer.empty(w, h)
    rasterize_fill(tris, vis)
    ref = rasterize_reference(tris, w, h)
    np.testing.assert_array_equal(vis.tri, ref.tri)
    np.testing.assert_array_equal(vis.depth, ref.depth)
    drawn = ref.tri >= 0  # barycentrics mean something only where a triangle was drawn
    np.testing.assert_allclose(vis.b1[drawn], ref.b1[drawn], atol=1e-6)
    np.testing.assert_allclose(vis.b2[drawn], ref.b2[drawn], atol=1e-6)
    assert (vis.tri >= 0).sum() > 50


def coverage_counts(tris: ScreenTriangles, w: int, h: int) -> np.ndarray:
    """How many triangles cover each pixel (each rasterized on its own)."""
    counts = np.zeros((h, w), int)
    for t in range(len(tris)):
        vis = VisibilityBuffer.empty(w, h)
        rasterize_fill(tris.take(np.array([t])), vis)
        counts += vis.tri >= 0
    return counts


@pytest.mark.parametrize("offset", [0.0, 0.5, 0.25, 1 / 256])
def test_shared_edges_cover_each_pixel_exactly_once(offset):
    """A grid of quads split both ways, and a fan around a pixel centre: no pixel twice, no hole."""
    w = h = 24
    tris = []
    step = 4.0
    for i in range(5):
        for j in range(5):
            x0, y0 = 2 + i * step + offset, 2 + j * step + offset
            a, b, c, d = (x0, y0), (x0 + step, y0), (x0 + step, y0 + step), (x0, y0 + step)
            tris += [(a, b, c), (a, c, d)] if (i + j) % 2 else [(a, b, d), (b, c, d)]
    grid = screen_tris(np.array(tris))
    counts = coverage_counts(grid, w, h)
    assert counts.max() == 1
    inside = slice(int(np.ceil(2 + offset - 0.5)), int(np.floor(22 + offset - 0.5)))
    assert (counts[inside, inside] == 1).all(), "a hole inside the tiled square"

    centre = np.array([12.5, 12.5]) + offset
    ring = [centre + 8 * np.array([np.cos(a), np.sin(a)]) for a in np.linspace(0, 2 * np.pi, 13)[:-1]]
    fan = screen_tris(np.array([(centre, ring[k], ring[(k + 1) % 12]) for k in range(12)]))
    assert coverage_counts(fan, w, h).max() == 1


def test_clockwise_triangles_cover_the_same_pixels():
    rng = np.random.default_rng(5)
    xy = rng.random((30, 3, 2)) * 20
    a, b = VisibilityBuffer.empty(20, 20), VisibilityBuffer.empty(20, 20)
    rasterize_fill(screen_tris(xy), a)
    rasterize_fill(screen_tris(xy[:, ::-1]), b)
    np.testing.assert_array_equal(a.tri, b.tri)


def test_equal_depth_keeps_the_first_triangle():
    xy = np.array([[(0, 0), (10, 0), (0, 10)]] * 2, float)
    vis = VisibilityBuffer.empty(10, 10)
    rasterize_fill(screen_tris(xy), vis)
    assert set(np.unique(vis.tri)) == {-1, 0}


SCRIPT = """
import sys, numba, numpy as np, softrender
numba.set_num_threads(int(sys.argv[1]))
img = softrender.render(softrender.load_scene(sys.argv[2]))
sys.stdout.buffer.write(img.tobytes())
"""


def render_with_threads(n: int, path) -> bytes:
    """The frame's bytes rendered with ``n`` threads: in this process where numba has that many (quick: the kernels
    are already loaded), else in a fresh one started with two."""
    if n <= numba.config.NUMBA_NUM_THREADS:
        before = numba.get_num_threads()
        try:
            numba.set_num_threads(n)
            return softrender.render(softrender.load_scene(path)).tobytes()
        finally:
            numba.set_num_threads(before)
    return subprocess.run([sys.executable, "-c", SCRIPT, str(n), str(path)], capture_output=True, check=True,
                          env={**os.environ, "NUMBA_NUM_THREADS": "2"}).stdout


@pytest.mark.parametrize("scene", ["overlap", "shared_edges_flat", "lines", "transparency_helix",
                                   "transparency_intersecting"])
def test_same_image_whatever_the_number_of_threads(scene):
    from support import SCENES

    out = [render_with_threads(n, SCENES / f"{scene}.toml") for n in (1, 2)]
    assert len(out[0]) > 0 and out[0] == out[1]
