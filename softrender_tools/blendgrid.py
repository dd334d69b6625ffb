"""``softrender blendgrid``: every source/destination factor pair on a 3D scene, both paths, one picture.

The scene is rendered 15 x 15 times (rows: source factor, columns:
destination factor, for the chosen equation) in software and with OpenGL.
Each cell shows the software image; its frame is green where the two agree
within 1/255 and red where they do not, with the differing pixels painted
magenta. :func:`describe` writes the blend equation out per channel, for the
viewer's selected cell.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from softrender.scene.blend import EQUATIONS, FACTORS, BlendState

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


def blend_grid(scene, equation: str = "add", cell: tuple[int, int] = (96, 72)):
    """The grid image ``(H, W, 4) uint8`` and the number of cells where software and GL differ by more than 1/255."""
    import glref

    from softrender.pipeline.draw import render

    names = list(FACTORS)
    w, h = cell
    n = len(names)
    out = np.full((HEADER + n * (h + 2 * BORDER), LABEL + n * (w + 2 * BORDER), 4), 255, np.uint8)
    differing = 0
    for i, src in enumerate(names):
        for j, dst in enumerate(names):
            s = cell_scene(scene, src, dst, equation, cell)
            soft, gl = render(s), glref.render(s)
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
    from PIL import Image, ImageDraw

    w, h = cell
    im = Image.fromarray(out)
    draw = ImageDraw.Draw(im)
    draw.text((4, 2), f"src \\ dst ({equation})", fill=(0, 0, 0, 255))
    for k, name in enumerate(names):
        draw.text((4, HEADER + k * (h + 2 * BORDER) + h // 2), name, fill=(0, 0, 0, 255))
        draw.text((LABEL + k * (w + 2 * BORDER) + 2, 2 + (k % 2) * 8), name[:16], fill=(0, 0, 0, 255))
    out[...] = np.asarray(im)


_TERMS = {
    "zero": "0", "one": "1", "src_color": "S{c}", "one_minus_src_color": "(1 - S{c})",
    "dst_color": "D{c}", "one_minus_dst_color": "(1 - D{c})", "src_alpha": "Sa", "one_minus_src_alpha": "(1 - Sa)",
    "dst_alpha": "Da", "one_minus_dst_alpha": "(1 - Da)", "constant_color": "K{c}",
    "one_minus_constant_color": "(1 - K{c})", "constant_alpha": "Ka", "one_minus_constant_alpha": "(1 - Ka)",
    "src_alpha_saturate": "min(Sa, 1 - Da)",
}


def describe(blend: BlendState) -> list[str]:
    """The blend equation written out per channel, e.g. ``R = Sr * Sa + Dr * (1 - Sa)``."""
    s, d, sa, da, e, ea = blend.resolved()
    lines = []
    for c in "rgba":
        alpha = c == "a"
        fs, fd, eq = (sa, da, ea) if alpha else (s, d, e)
        S = _TERMS[fs].format(c=c) if not (alpha and fs == "src_alpha_saturate") else "1"
        D = _TERMS[fd].format(c=c) if not (alpha and fd == "src_alpha_saturate") else "1"
        src, dst = f"S{c} * {S}", f"D{c} * {D}"
        expr = {"add": f"{src} + {dst}", "subtract": f"{src} - {dst}", "reverse_subtract": f"{dst} - {src}",
                "min": f"min(S{c}, D{c})", "max": f"max(S{c}, D{c})"}[eq]
        lines.append(f"{c.upper()} = clamp({expr}, 0, 1)")
    return lines


EQUATION_NAMES = tuple(EQUATIONS)
