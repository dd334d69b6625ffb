"""The blend grid: every source/destination factor pair on a 3D scene, two renderers, one picture.

The scene is rendered 15 x 15 times (rows: source factor, columns:
destination factor, for the chosen equation) by two render functions, the
software one and a reference (the command line and the viewer pass
``glref.render``; this module imports neither back end's caller). Each cell
shows the first image; its frame is green where the two agree within 1/255
and red where they do not, with the differing pixels painted magenta.

The layout (``LABEL``, ``HEADER``, ``BORDER``, the factor order of
``softrender.scene.blend.FACTORS``) is declared here once; the viewer maps
grid pixels to cells with it.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from PIL import Image, ImageDraw

from softrender.scene.blend import FACTORS

LABEL = 150   # pixels for the row labels
HEADER = 18   # pixels for the column labels
BORDER = 2


def cell_scene(scene, src: str, dst: str, equation: str, size: tuple[int, int]):
    """The scene with one blend state for every object, at the cell's size."""
    blend = replace(scene.render.blend, src=src, dst=dst, src_alpha=None, dst_alpha=None, equation=equation,
                    equation_alpha=None)
    objects = [replace(o, blend=None) for o in scene.objects]
    render = replace(scene.render, blend=blend, size=size,
                     transparency="ordered" if scene.render.transparency == "none" else scene.render.transparency)
    return replace(scene, render=render, objects=objects)


def compose_grid(scene, render_soft, render_ref, equation: str = "add", cell: tuple[int, int] = (96, 72)):
    """The grid image and the number of cells where the two renderers differ by more than 1/255.

    Parameters
    ----------
    scene : Scene, its blend state and object overrides replaced per cell (``cell_scene``)
    render_soft, render_ref : callables Scene -> (h, w, 4) uint8; each cell calls ``render_soft`` and then
        ``render_ref`` once (a caller may count the second calls as progress)
    equation : str, one of ``softrender.scene.blend.EQUATIONS``, for colour and alpha
    cell : (int, int), each cell's ``(w, h)`` in pixels

    Returns
    -------
    (H, W, 4) uint8, the grid; int, the number of differing cells
    """
    names = list(FACTORS)
    w, h = cell
    n = len(names)
    out = np.full((HEADER + n * (h + 2 * BORDER), LABEL + n * (w + 2 * BORDER), 4), 255, np.uint8)
    differing = 0
    for i, src in enumerate(names):
        for j, dst in enumerate(names):
            s = cell_scene(scene, src, dst, equation, cell)
            soft, gl = render_soft(s), render_ref(s)
            diff = np.abs(soft.astype(int) - gl.astype(int)).max(axis=2) > 1
            y0 = HEADER + i * (h + 2 * BORDER)
            x0 = LABEL + j * (w + 2 * BORDER)
            out[y0:y0 + h + 2 * BORDER, x0:x0 + w + 2 * BORDER] = (200, 40, 40, 255) if diff.any() else \
                (60, 170, 60, 255)
            img = soft.copy()
            img[diff] = (255, 0, 255, 255)
            out[y0 + BORDER:y0 + BORDER + h, x0 + BORDER:x0 + BORDER + w] = img
            differing += bool(diff.any())
    _labels(out, names, cell, equation)
    return out, differing


def _labels(out: np.ndarray, names, cell, equation) -> None:
    w, h = cell
    im = Image.fromarray(out)
    draw = ImageDraw.Draw(im)
    draw.text((4, 2), f"src \\ dst ({equation})", fill=(0, 0, 0, 255))
    for k, name in enumerate(names):
        draw.text((4, HEADER + k * (h + 2 * BORDER) + h // 2), name, fill=(0, 0, 0, 255))
        draw.text((LABEL + k * (w + 2 * BORDER) + 2, 2 + (k % 2) * 8), name[:16], fill=(0, 0, 0, 255))
    out[...] = np.asarray(im)
