"""Texture images: reading them, the modes they may have, and their mip chains (plain data, no sampling).

Images
------
Images load with Pillow (PNG, JPEG and the other formats it reads) and are kept
**linear**: RGBA8 unorm, texel value ``c / 255``, no sRGB decoding, on both
paths (glref uploads the same bytes as ``GL_RGBA8``). Row 0 of every level is
the *bottom* row of the image, so that ``t = 0`` is the bottom edge, as in
``glTexImage2D`` and as UVs of OBJ and glTF (trimesh flips glTF's) expect.

Pillow modes: ``RGBA`` as it is; ``RGB``, ``L``, ``LA``, ``1``, ``P``
(palette), ``PA``, ``RGBX`` and ``YCbCr`` (some JPEGs) convert to RGBA without
loss of meaning; everything else (16-bit ``I;16*``, 32-bit ``I`` and ``F``,
``CMYK``, ``LAB``, ``HSV``, premultiplied ``RGBa``/``La``) is refused with a
message that says how to convert it.

Mip chain
---------
Built here, in numpy, and uploaded level by level to OpenGL (never
``glGenerateMipmap``), so both paths filter the same texels. Level sizes are
OpenGL's: ``w_(i+1) = max(1, floor(w_i / 2))`` (and ``h`` alike) down to
1 x 1. Each texel of level ``i + 1`` is the rounded mean of the 2 x 2 block
``(2x, 2y) .. (2x + 1, 2y + 1)`` of level ``i`` (a 2 x 1 or 1 x 2 block where
one side is already 1); for odd sizes the last row or column is dropped.

How an image is sampled is ``softrender.shading.texture``'s.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from functools import cached_property, lru_cache
from pathlib import Path

import numpy as np
from PIL import Image, UnidentifiedImageError

from softrender.errors import SceneError

MAX_TEXTURE_SIZE = 16384  # GL_MAX_TEXTURE_SIZE of llvmpipe

# Pillow modes that convert to RGBA without losing or inventing anything
_SAFE_MODES = {"RGBA", "RGB", "RGBX", "L", "LA", "1", "P", "PA", "YCbCr"}
_HOW_TO_FIX = {
    "I;16": "16 bits per channel", "I;16B": "16 bits per channel", "I;16L": "16 bits per channel",
    "I;16N": "16 bits per channel", "I": "32-bit integer", "F": "32-bit float", "CMYK": "CMYK",
    "LAB": "L*a*b*", "HSV": "HSV", "RGBa": "premultiplied RGBA", "La": "premultiplied LA",
}


# ---------------------------------------------------------------------------
# Images and mip chains


def mip_sizes(width: int, height: int) -> list[tuple[int, int]]:
    """OpenGL's mip level sizes ``(w, h)`` from ``width x height`` down to 1 x 1."""
    sizes = [(int(width), int(height))]
    while sizes[-1] != (1, 1):
        w, h = sizes[-1]
        sizes.append((max(1, w // 2), max(1, h // 2)))
    return sizes


def downsample(level: np.ndarray) -> np.ndarray:
    """The next mip level of ``level`` ((h, w, 4) uint8): rounded 2 x 2 (or 2 x 1) box means."""
    h, w = level.shape[:2]
    nw, nh = max(1, w // 2), max(1, h // 2)
    x = level.astype(np.uint32)
    if w > 1:
        x = x[:, 0:2 * nw:2] + x[:, 1:2 * nw:2]
    if h > 1:
        x = x[0:2 * nh:2] + x[1:2 * nh:2]
    n = (2 if w > 1 else 1) * (2 if h > 1 else 1)
    return ((x + n // 2) // n).astype(np.uint8)


def mip_chain(level0: np.ndarray) -> tuple[np.ndarray, ...]:
    """Every level from ``level0`` ((h, w, 4) uint8) down to 1 x 1."""
    levels = [np.ascontiguousarray(level0, np.uint8)]
    while levels[-1].shape[:2] != (1, 1):
        levels.append(downsample(levels[-1]))
    return tuple(levels)


@dataclass(frozen=True, eq=False)
class Texture:
    """An RGBA8 image and its mip chain.

    Attributes
    ----------
    image : (h, w, 4) uint8, level 0, row 0 = the bottom row (t = 0)
    name : str, what messages call it (the file name)
    """

    image: np.ndarray
    name: str = "texture"

    def __post_init__(self):
        assert self.image.ndim == 3 and self.image.shape[2] == 4 and self.image.dtype == np.uint8

    @property
    def width(self) -> int:
        return int(self.image.shape[1])

    @property
    def height(self) -> int:
        return int(self.image.shape[0])

    @cached_property
    def levels(self) -> tuple[np.ndarray, ...]:
        """The mip chain, level 0 first: (h_i, w_i, 4) uint8 each, read-only."""
        levels = mip_chain(self.image)
        for level in levels:
            level.flags.writeable = False
        return levels

    @cached_property
    def packed(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The chain as the sampling kernel reads it: texels (N, 4) uint8, offsets, widths, heights (L,) int64."""
        levels = self.levels
        data = np.concatenate([lv.reshape(-1, 4) for lv in levels])
        offsets = np.cumsum([0] + [lv.shape[0] * lv.shape[1] for lv in levels[:-1]]).astype(np.int64)
        widths = np.array([lv.shape[1] for lv in levels], np.int64)
        heights = np.array([lv.shape[0] for lv in levels], np.int64)
        return data, offsets, widths, heights

    @cached_property
    def opaque(self) -> bool:
        """Whether every texel has alpha 255."""
        return bool((self.image[..., 3] == 255).all())


def _image_problem(image) -> str | None:
    """What makes a Pillow image unusable as a texture (to follow its name in a message), or None."""
    mode = image.mode
    if mode not in _SAFE_MODES:
        what = _HOW_TO_FIX.get(mode, f"mode {mode!r}")
        return (f"has an unsupported pixel format ({what}, Pillow mode {mode!r}); textures are 8 bits per "
                "channel: save it as 8-bit RGB or RGBA (PNG or JPEG)")
    w, h = image.size
    if not (0 < w <= MAX_TEXTURE_SIZE and 0 < h <= MAX_TEXTURE_SIZE):
        return f"is {w} x {h} texels; each side must be in [1, {MAX_TEXTURE_SIZE}]"
    return None


def texture_from_image(image, name: str = "texture", file=None, key=None) -> Texture:
    """A :class:`Texture` from a Pillow image (converting the modes that convert safely).

    Raises
    ------
    SceneError
        For an unsupported mode or size; the message names ``name``, ``file`` and ``key``.
    """
    problem = _image_problem(image)
    if problem:
        raise SceneError(f"image {name!r} {problem}", file, key)
    rgba = np.asarray(image.convert("RGBA"), np.uint8)
    rgba = np.ascontiguousarray(rgba[::-1])  # row 0 at the bottom: t = 0
    rgba.flags.writeable = False
    return Texture(rgba, name)


def load_texture(path, file=None, key=None) -> Texture:
    """Read an image file into a shared, cached :class:`Texture` (cache key: path, modification time, size).

    Raises
    ------
    SceneError
        When the file is missing, not a file, unreadable, not an image, or of
        an unsupported mode; the message names ``path``, ``file`` and ``key``.
    """
    from softrender.scene.files import file_problem

    path = Path(path)
    problem, stat = file_problem(path)  # a regular file of a bounded size, symlinks resolved
    if problem:
        raise SceneError(f"image file {str(path)!r} {problem}", file, key)
    try:
        return _load_cached(str(path.resolve()), stat.st_mtime_ns, stat.st_size)
    except _ImageProblem as e:
        raise SceneError(f"image file {str(path)!r} {e}", file, key) from None


class _ImageProblem(Exception):
    """What is wrong with an image file, without its name (added by the caller)."""


@lru_cache(maxsize=64)
def _load_cached(abspath: str, mtime_ns: int, size: int) -> Texture:
    # mtime and size only make the cache key: a changed file is a new entry
    import warnings

    import softrender.budget as budget

    try:
        with warnings.catch_warnings():
            # Pillow's decompression-bomb warning (more texels than its limit) is an error here, not a message
            warnings.simplefilter("error", Image.DecompressionBombWarning)
            with Image.open(abspath) as im:
                problem = _image_problem(im)
                if problem:
                    raise _ImageProblem(problem)
                w, h = im.size  # from the header: the budget is checked before anything is decoded
                need = w * h * budget.TEXEL_BYTES
                if need > budget.memory_budget():
                    raise _ImageProblem(f"is {w} x {h} texels, about {budget.size_text(need)} decoded with its mip "
                                        f"chain, more than the memory budget of "
                                        f"{budget.size_text(budget.memory_budget())} (set {budget.ENV} or "
                                        f"--memory-budget to change it)")
                im.load()
                return texture_from_image(im, os.path.basename(abspath))
    except UnidentifiedImageError:
        raise _ImageProblem("cannot be read: not an image Pillow recognises") from None
    except (Image.DecompressionBombWarning, Image.DecompressionBombError) as e:
        raise _ImageProblem(f"cannot be read: {e}") from None
    except (OSError, ValueError, SyntaxError) as e:
        raise _ImageProblem(f"cannot be read: {type(e).__name__}: {e}") from None
