"""Make the small images the texture scenes sample; the PNGs and the JPEG next to this file are its output.

Run from anywhere: ``python scenes/textures/make_textures.py``. Everything is
procedural and deterministic (numpy and Pillow only), so the files can be made
again at will; they are committed so that the scenes load without running this.

- ``checker.png``   64 x 64 RGBA: a checker of 4-texel cells whose colours change across the
                    image and a red corner mark (bottom left, texel (0, 0)), so that orientation,
                    wrap modes (clamp_to_edge streaks the edge cells) and mip levels all show.
- ``grid_npot.png`` 96 x 40 RGB, non-power-of-two (mip chain 96x40, 48x20, 24x10, 12x5, 6x2, 3x1, 1x1):
                    thin grid lines over a diagonal colour ramp.
- ``bumps_normal.png`` 128 x 64 RGB tangent-space normal map (+z out of the surface, x along u,
                    y along v): a 4 x 2 array of round bumps and a ridge along u.
- ``marble.jpg``    64 x 64 JPEG (quality 90): smooth bands, to load a JPEG.
- ``palette.png``   32 x 32 palette (mode P) image: Pillow converts it to RGBA on load.
- ``fine_checker.png`` 256 x 256 RGB: green-blue 1-texel checker (level 0 only: grey from level 1 on) and
                    red 2-texel checker (levels 0 and 1), so that every error in the level of detail shows.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image

HERE = Path(__file__).resolve().parent


def checker(n: int = 64, cell: int = 4) -> np.ndarray:
    y, x = np.mgrid[0:n, 0:n]
    odd = ((x // cell) + (y // cell)) % 2 == 1
    u, v = x / (n - 1), y / (n - 1)
    light = np.stack([0.55 + 0.45 * u, 0.85 - 0.3 * v, 0.35 + 0.5 * v], -1)
    dark = np.stack([0.15 + 0.2 * v, 0.1 + 0.25 * u, 0.35 - 0.2 * u], -1)
    rgb = np.where(odd[..., None], dark, light)
    rgb[(x < 6) & (y < 6)] = (0.9, 0.1, 0.1)   # the corner of texel (0, 0): bottom left once flipped
    img = np.concatenate([rgb, np.ones((n, n, 1))], -1)
    return np.round(img * 255).astype(np.uint8)[::-1]  # row 0 of the file is the top of the image


def grid_npot(w: int = 96, h: int = 40) -> np.ndarray:
    y, x = np.mgrid[0:h, 0:w]
    t = (x / (w - 1) + y / (h - 1)) / 2
    rgb = np.stack([0.2 + 0.7 * t, 0.6 - 0.4 * t, 0.9 - 0.6 * t], -1)
    lines = (x % 8 == 0) | (y % 8 == 0)
    rgb[lines] = (0.95, 0.95, 0.85)
    return np.round(rgb * 255).astype(np.uint8)[::-1]


def bumps_normal(w: int = 128, h: int = 64) -> np.ndarray:
    y, x = np.mgrid[0:h, 0:w] + 0.5
    # height field: round bumps on a 4 x 2 grid plus a ridge along u at v = 0.5
    cx, cy = (x % 32) - 16, (y % 32) - 16
    r2 = (cx ** 2 + cy ** 2) / 144.0
    bump = np.where(r2 < 1, np.sqrt(np.clip(1 - r2, 0, 1)), 0.0) * 3.0
    ridge = 2.0 * np.exp(-((y - h / 2) / 3.0) ** 2)
    height = bump + ridge
    dx = np.gradient(height, axis=1)
    dy = np.gradient(height, axis=0)
    n = np.stack([-dx, -dy, np.ones_like(dx)], -1)
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    rgb = np.round((n * 0.5 + 0.5) * 255).astype(np.uint8)
    return rgb[::-1]  # y of the normal points along +v, and v = 0 is the bottom row


def marble(n: int = 64) -> np.ndarray:
    y, x = np.mgrid[0:n, 0:n] / n
    s = 0.5 + 0.5 * np.sin(2 * np.pi * (3 * x + 1.5 * np.sin(2 * np.pi * y)))
    rgb = np.stack([0.7 + 0.25 * s, 0.65 + 0.2 * s, 0.55 + 0.3 * s], -1)
    return np.round(rgb * 255).astype(np.uint8)


def palette() -> Image.Image:
    y, x = np.mgrid[0:32, 0:32]
    idx = ((x // 8) + 4 * (y // 8)).astype(np.uint8)
    im = Image.fromarray(idx, mode="P")
    colours = [(int(40 + 13 * i), int(200 - 11 * i), int(90 + 9 * (i % 5) * 3)) for i in range(16)]
    im.putpalette([c for rgb in colours for c in rgb])
    return im


def fine_checker(n: int = 256) -> np.ndarray:
    y, x = np.mgrid[0:n, 0:n]
    rgb = np.zeros((n, n, 3), np.uint8)
    rgb[..., 1] = rgb[..., 2] = np.where((x + y) % 2 == 1, 255, 0)
    rgb[..., 0] = np.where((x // 2 + y // 2) % 2 == 1, 255, 0)
    return rgb


def main() -> None:
    Image.fromarray(checker(), "RGBA").save(HERE / "checker.png", optimize=True)
    Image.fromarray(grid_npot(), "RGB").save(HERE / "grid_npot.png", optimize=True)
    Image.fromarray(bumps_normal(), "RGB").save(HERE / "bumps_normal.png", optimize=True)
    Image.fromarray(marble(), "RGB").save(HERE / "marble.jpg", quality=90)
    palette().save(HERE / "palette.png")
    Image.fromarray(fine_checker(), "RGB").save(HERE / "fine_checker.png", optimize=True)
    for p in sorted(HERE.glob("*.*")):
        if p.suffix != ".py":
            print(f"wrote {p.name} ({p.stat().st_size} bytes)")


if __name__ == "__main__":
    main()
