"""Blend conformance over dEQP's set (es3fBlendTests): every equation with every pair of source and
destination factors, separate colour and alpha factors and equations, the blend colour
(0.2, 0.4, 0.6, 0.8), overlapping quads of varied colours and alphas over a non-uniform background,
depth test off; and chains of ``dst_color`` / ``one_minus_dst_color`` factors through four layers whose
colours fall between unorm8 steps. Software equals OpenGL within 1/255 per channel (dEQP allows 4/255)."""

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


def cells_mesh(path, n: int, size: float, z: float, seed: int):
    """A square of n x n flat-coloured cells (random multiples of 1/255) at depth ``z``, written to ``path``."""
    step = size / n
    rng = np.random.default_rng(seed)
    vertices, faces, colors = [], [], []
    for j in range(n):
        for i in range(n):
            x, y = -size / 2 + i * step, -size / 2 + j * step
            a = len(vertices)
            vertices += [(x, y, z), (x + step, y, z), (x + step, y + step, z), (x, y + step, z)]
            faces += [(a, a + 1, a + 2), (a, a + 2, a + 3)]
            colors += [tuple(rng.integers(0, 256, 3)) + (255,)] * 4
    trimesh.Trimesh(np.array(vertices), np.array(faces), vertex_colors=np.array(colors, np.uint8),
                    process=False).export(path)
    return str(path)


@pytest.fixture(scope="module")
def chain_scene(base_scene, tmp_path_factory):
    """Four layers of flat-coloured cells, about one a pixel, over an opaque layer of such cells: every pixel
    is a chain of four blends of its own colours, each factor of the next blend reading the destination
    the previous one rounded.

    That is the case ``dst_color`` and ``one_minus_dst_color`` make sensitive to the exact unorm8 product
    (``d * dst_color`` doubles a difference of one where ``d`` is large): rounding ``a b / 255`` to nearest
    instead of llvmpipe's way takes some of these chains 2/255 away from OpenGL.
    """
    folder = tmp_path_factory.mktemp("chain")
    objects = [Object(shape=None, mesh=cells_mesh(folder / "cells0.ply", 48, 2.8, -0.5, 5), shader="color",
                      color=(1.0, 1.0, 1.0), alpha=1.0)]
    for k, alpha in enumerate((124, 166, 226, 125)):
        objects.append(Object(shape=None, mesh=cells_mesh(folder / f"cells{k + 1}.ply", 48, 2.6, 0.1 * k, 6 + k),
                              shader="color", color=(1.0, 1.0, 1.0), alpha=alpha / 255))
    return replace(base_scene, objects=objects)


DST_COLOR_PAIRS = [(s, d) for s, d in itertools.product(FACTORS, FACTORS)
                   if {"dst_color", "one_minus_dst_color"} & {s, d}]


@pytest.mark.parametrize("equation", ["add", "subtract", "reverse_subtract"])
def test_dst_color_chains_through_four_layers(equation, chain_scene, gl):
    """Every factor pair with ``dst_color`` or ``one_minus_dst_color``, for the colour and for alpha, four layers
    deep: OpenGL's products round as llvmpipe's, not as ``round(a b / 255)`` (with that, 1/255 per
    blend grows to several through the chain)."""
    bad = []
    for src, dst in DST_COLOR_PAIRS:
        d = worst_difference(with_blend(chain_scene, src=src, dst=dst, equation=equation),
                             f"chain-{equation}-{src}-{dst}")
        if d > 1:
            bad.append(f"{src}/{dst}: {d}/255")
    assert not bad, f"{len(bad)} of {len(DST_COLOR_PAIRS)} factor pairs differ by more than 1/255: {bad[:8]}"


def test_dst_color_chains_with_separate_alpha(chain_scene, gl):
    """Colour and alpha each with a destination-colour factor and their own equation (alpha's chain feeds
    the next layer's ``dst_alpha`` and ``src_alpha_saturate``)."""
    rng = np.random.default_rng(11)
    names, equations = list(FACTORS), ["add", "subtract", "reverse_subtract"]
    bad = []
    for k in range(40):
        s, d = DST_COLOR_PAIRS[rng.integers(len(DST_COLOR_PAIRS))]
        sa, da = DST_COLOR_PAIRS[rng.integers(len(DST_COLOR_PAIRS))]
        e, ea = (equations[i] for i in rng.integers(0, 3, 2))
        if k % 2:
            da = names[rng.integers(len(names))]
        diff = worst_difference(with_blend(chain_scene, src=s, dst=d, src_alpha=sa, dst_alpha=da, equation=e,
                                           equation_alpha=ea), f"chain-separate-{k}")
        if diff > 1:
            bad.append(f"{s},{d},{sa},{da},{e},{ea}: {diff}/255")
    assert not bad, bad[:8]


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


@pytest.mark.parametrize("cell", [(6, 6), (12, 10), (24, 24), (48, 36), (96, 72), (200, 150)])
def test_blendgrid_labels_fit_their_rows_and_columns(cell):
    """No two labels overlap at any cell size: each fits its row's height and its column's width (turned a
    quarter turn where the column is narrow, then fitting the header's height)."""
    from softrender.transparency.blendgrid import BORDER, HEADER, LABEL, layout

    rows, row_font, cols, col_font, rotated = layout(cell)
    pitch_x, pitch_y = cell[0] + 2 * BORDER, cell[1] + 2 * BORDER
    width = lambda font, text: font.getbbox(text)[2] - font.getbbox(text)[0]
    assert max(width(row_font, r) for r in rows) <= LABEL - 4
    assert row_font.size <= max(pitch_y - 2, 6) or pitch_y < 8
    if rotated:
        assert max(width(col_font, c) for c in cols) <= HEADER - 6
        assert col_font.size <= max(pitch_x - 2, 6)
    else:
        assert max(width(col_font, c) for c in cols) <= pitch_x - 4
    assert len(set(rows)) == len(set(cols)) == 15  # abbreviations stay distinct
