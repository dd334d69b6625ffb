"""The blend grid: every source/destination factor pair on a 3D scene, two renderers, one picture.

The scene is rendered 15 x 15 times (rows: source factor, columns:
destination factor, for the chosen equation) by two render functions, the
software one and a reference (the command line and the viewer pass
``glref.render``; this module imports neither back end's caller). Each cell
shows the first image; its frame is green where the two agree within the
tolerance ``softrender compare`` applies to the scene and red where they do
not, with the pixels beyond it painted magenta. Labels are the full factor
names where they fit, else short ones (:data:`SHORT`), column labels turned
vertical where a column is narrow: readable at any cell size.

The layout (``LABEL``, ``HEADER``, ``BORDER``, the factor order of
``softrender.scene.blend.FACTORS``) is declared here once; the viewer maps
grid pixels to cells with it.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from softrender.compare import compare_images, resolved_tolerance
from softrender.scene.blend import FACTORS

LABEL = 150   # pixels for the row labels
HEADER = 30   # pixels for the column labels: room for the short names turned vertical
BORDER = 2

# Short names for cells too small for the full ones: S source, D destination, K the blend colour; c colour, a alpha
SHORT = {
    "zero": "0", "one": "1", "src_color": "Sc", "one_minus_src_color": "1-Sc", "dst_color": "Dc",
    "one_minus_dst_color": "1-Dc", "src_alpha": "Sa", "one_minus_src_alpha": "1-Sa", "dst_alpha": "Da",
    "one_minus_dst_alpha": "1-Da", "constant_color": "Kc", "one_minus_constant_color": "1-Kc",
    "constant_alpha": "Ka", "one_minus_constant_alpha": "1-Ka", "src_alpha_saturate": "sat",
}


def _font(size: int):
    return ImageFont.load_default(size=max(6, min(12, size)))


def _widest(font, names) -> int:
    return max(font.getbbox(n)[2] - font.getbbox(n)[0] for n in names)


def layout(cell: tuple[int, int]):
    """How the labels fit cells of ``cell`` = (w, h): (row names, row font, column names, column font, whether
    the column labels are turned a quarter turn).

    Full factor names where they fit, else the short ones (:data:`SHORT`);
    a font no taller than a row; column labels turn vertical (in a smaller
    font if need be) where even the short ones are wider than a column, so
    no two labels overlap at any cell size.
    """
    w, h = cell
    pitch_x, pitch_y = w + 2 * BORDER, h + 2 * BORDER
    names = list(FACTORS)
    rows, row_font = [SHORT[n] for n in names], _font(pitch_y - 2)
    for size in range(min(12, pitch_y - 2), 7, -1):  # the full names in the largest font that fits, 8 px at least
        if _widest(_font(size), names) <= LABEL - 8:
            rows, row_font = names, _font(size)
            break
    col_font = _font(min(12, HEADER - 10))
    for cols in (names, [SHORT[n] for n in names]):
        if _widest(col_font, cols) <= pitch_x - 4:
            return rows, row_font, cols, col_font, False
    size = min(12, pitch_x - 2)
    while size > 6 and _widest(_font(size), cols) > HEADER - 6:
        size -= 1
    return rows, row_font, cols, _font(size), True


def cell_scene(scene, src: str, dst: str, equation: str, size: tuple[int, int]):
    """The scene with one blend state for every object, at the cell's size."""
    blend = replace(scene.render.blend, src=src, dst=dst, src_alpha=None, dst_alpha=None, equation=equation,
                    equation_alpha=None)
    objects = [replace(o, blend=None) for o in scene.objects]
    render = replace(scene.render, blend=blend, size=size,
                     transparency="ordered" if scene.render.transparency == "none" else scene.render.transparency)
    return replace(scene, render=render, objects=objects)


def compose_grid(scene, render_soft, render_ref, equation: str = "add", cell: tuple[int, int] = (96, 72)):
    """The grid image and the number of cells where the two renderers differ beyond the tolerance
    ``softrender compare`` applies to the scene (``compare.compare_images``: 1/255 for flat scenes, 2/255 on
    99.9 % of the covered pixels for lit ones, ...).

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
            # identical images agree whatever the comparison says of them (a cell of nothing but the clear
            # colour covers no pixel, which a lit comparison counts as failing)
            failed = not np.array_equal(soft, gl) and not compare_images(soft, gl, s).passed
            # the pixels beyond the per-channel tolerance, painted where the cell fails
            diff = np.abs(soft.astype(int) - gl.astype(int)).max(axis=2) > resolved_tolerance(s).color
            y0 = HEADER + i * (h + 2 * BORDER)
            x0 = LABEL + j * (w + 2 * BORDER)
            out[y0:y0 + h + 2 * BORDER, x0:x0 + w + 2 * BORDER] = (200, 40, 40, 255) if failed else \
                (60, 170, 60, 255)
            img = soft.copy()
            if failed:
                img[diff] = (255, 0, 255, 255)
            out[y0 + BORDER:y0 + BORDER + h, x0 + BORDER:x0 + BORDER + w] = img
            differing += failed
    _labels(out, cell, equation)
    return out, differing


def _labels(out: np.ndarray, cell, equation) -> None:
    w, h = cell
    rows, row_font, cols, col_font, rotated = layout(cell)
    im = Image.fromarray(out)
    draw = ImageDraw.Draw(im)
    draw.text((4, 2), f"src \\ dst ({equation})", fill=(0, 0, 0, 255), font=_font(12))
    for k, name in enumerate(rows):  # centred on its row
        y = HEADER + k * (h + 2 * BORDER) + (h + 2 * BORDER - row_font.size) // 2
        draw.text((4, y), name, fill=(0, 0, 0, 255), font=row_font)
    for k, name in enumerate(cols):
        x = LABEL + k * (w + 2 * BORDER)
        if not rotated:
            draw.text((x + 2, HEADER - col_font.size - 4), name, fill=(0, 0, 0, 255), font=col_font)
            continue
        # a quarter turn: reads bottom to top, its foot on the cells
        box = col_font.getbbox(name)
        strip = Image.new("RGBA", (box[2] + 2, col_font.size + 4), (255, 255, 255, 0))
        ImageDraw.Draw(strip).text((0, 0), name, fill=(0, 0, 0, 255), font=col_font)
        strip = strip.rotate(90, expand=True)
        im.alpha_composite(strip, (x + max(0, (w + 2 * BORDER - strip.width) // 2), max(0, HEADER - strip.height - 2)))
    out[...] = np.asarray(im)
