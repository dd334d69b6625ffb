"""Blend conformance over dEQP's set (es3fBlendTests): every equation with every pair of source and
destination factors, separate colour and alpha factors and equations, the blend colour
(0.2, 0.4, 0.6, 0.8), overlapping quads of varied colours and alphas over a non-uniform background,
depth test off. Software equals OpenGL within 1/255 per channel (dEQP allows 4/255)."""

from __future__ import annotations

import itertools
from dataclasses import replace

import numpy as np
import pytest
import trimesh

from support import dump_images
from softrender.scene.blend import EQUATIONS, FACTORS, BlendState
from softrender.scene.model import Camera, Object, RenderState, Scene

pytestmark = pytest.mark.gl
CONSTANT = (0.2, 0.4, 0.6, 0.8)


@pytest.fixture(scope="module")
def base_scene(tmp_path_factory):
    """A background of flat-coloured cells (alpha 0.6) and three overlapping flat quads, unlit.

    Every colour is a multiple of 1/255 and constant over its triangles, so
    interpolation adds no error: what is compared is the blend arithmetic.
    """
    folder = tmp_path_factory.mktemp("blend")
    n, step = 6, 2.4 / 6
    rng = np.random.default_rng(3)
    vertices, faces, colors = [], [], []
    for j in range(n):
        for i in range(n):
            x, y = -1.2 + i * step, -1.2 + j * step
            a = len(vertices)
            vertices += [(x, y, -0.5), (x + step, y, -0.5), (x + step, y + step, -0.5), (x, y + step, -0.5)]
            faces += [(a, a + 1, a + 2), (a, a + 2, a + 3)]
            colors += [tuple(rng.integers(0, 256, 3)) + (255,)] * 4
    grid = trimesh.Trimesh(np.array(vertices), np.array(faces), vertex_colors=np.array(colors, np.uint8),
                           process=False)
    path = folder / "background.ply"
    grid.export(path)
    u8 = lambda *v: tuple(x / 255 for x in v)
    quads = [(u8(230, 51, 26), 179 / 255, (-0.3, -0.2, 0.0)), (u8(26, 204, 77), 115 / 255, (0.25, 0.1, 0.1)),
             (u8(51, 77, 242), 230 / 255, (0.0, 0.35, 0.2))]
    objects = [Object(shape=None, mesh=str(path), shader="color", color=(1.0, 1.0, 1.0), alpha=153 / 255)]
    objects += [Object(shape="plane", shader="color", color=c, alpha=a, translate=t, scale=(0.55, 0.55, 1.0))
                for c, a, t in quads]
    return Scene(render=RenderState(size=(48, 48), clear_color=(77 / 255, 128 / 255, 179 / 255, 128 / 255), transparency="ordered",
                                    depth_test=False),
                 camera=Camera(eye=(0.0, 0.0, 3.0), target=(0.0, 0.0, 0.0), up=(0.0, 1.0, 0.0)),
                 lights=[], objects=objects)


def worst_difference(scene, name):
    import glref
    import softrender

    soft, gl = softrender.render(scene), glref.render(scene)
    diff = int(np.abs(soft.astype(int) - gl.astype(int)).max())
    if diff > 1:
        dump_images(name, soft, gl, scene)
    return diff


def with_blend(scene, **kw):
    return replace(scene, render=replace(scene.render, blend=BlendState(color=CONSTANT, **kw)))


@pytest.mark.parametrize("equation", list(EQUATIONS))
def test_every_factor_pair(equation, base_scene, gl):
    bad = []
    for src, dst in itertools.product(FACTORS, FACTORS):
        d = worst_difference(with_blend(base_scene, src=src, dst=dst, equation=equation), f"blend-{equation}-{src}-{dst}")
        if d > 1:
            bad.append(f"{src}/{dst}: {d}/255")
    assert not bad, f"{len(bad)} of 225 factor pairs differ by more than 1/255: {bad[:8]}"


def test_separate_factors_and_equations(base_scene, gl):
    rng = np.random.default_rng(1)
    names, equations = list(FACTORS), list(EQUATIONS)
    bad = []
    for k in range(120):
        s, d, sa, da = (names[i] for i in rng.integers(0, len(names), 4))
        e, ea = (equations[i] for i in rng.integers(0, len(equations), 2))
        diff = worst_difference(with_blend(base_scene, src=s, dst=d, src_alpha=sa, dst_alpha=da, equation=e,
                                           equation_alpha=ea), f"blend-separate-{k}")
        if diff > 1:
            bad.append(f"{s},{d},{sa},{da},{e},{ea}: {diff}/255")
    assert not bad, bad[:8]


def test_the_scene_blends_at_all(base_scene, gl):
    """The check can fail: blending really changes the image, and a wrong factor shows."""
    import softrender

    over = softrender.render(with_blend(base_scene))
    add = softrender.render(with_blend(base_scene, src="one", dst="one"))
    assert np.abs(over.astype(int) - add.astype(int)).max() > 40


def test_blendgrid_marks_no_cell_on_the_flat_scene_and_shows_every_pair(base_scene, gl, tmp_path):
    from softrender_tools.blendgrid import HEADER, LABEL, blend_grid, describe

    grid, differing = blend_grid(base_scene, "add", (24, 24))
    assert differing == 0
    assert grid.shape[0] > HEADER + 15 * 24 and grid.shape[1] > LABEL + 15 * 24
    # the cells differ from each other: the grid really shows different factor pairs
    cells = {grid[HEADER + 2 + i * 28:HEADER + 2 + i * 28 + 24, LABEL + 2:LABEL + 26].tobytes() for i in range(15)}
    assert len(cells) > 8
    assert describe(BlendState())[0] == "R = clamp(Sr * Sa + Dr * (1 - Sa), 0, 1)"
    assert describe(BlendState(src="src_alpha_saturate", dst="zero"))[3] == "A = clamp(Sa * 1 + Da * 0, 0, 1)"
