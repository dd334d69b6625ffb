"""The memory budget of a frame, stated once: what a render may allocate, checked before it allocates.

The budget is :data:`DEFAULT_BUDGET` (4 GiB: a 2-core, 24 GB machine keeps
room for its other work), or the environment variable
``SOFTRENDER_MEMORY_BUDGET`` (bytes, or a number with ``K``, ``M``, ``G``:
``2G``, ``512M``); the command line's ``--memory-budget`` sets that variable.
Each consumer states its figure with :func:`check`, which raises the one
:class:`~softrender.errors.SceneError` naming the key, the figure needed and
the budget:

- the framebuffer and the opaque pass: :data:`PIXEL_BYTES` per pixel
  (colour, depth, the visibility buffer and one layer of shading: measured at
  about 60 bytes per pixel at 16384 x 16384);
- the transparent fragments of the methods that keep every fragment of the
  frame (``ordered``, ``none``, ``sorted``, ``bsp``): :data:`FRAGMENT_BYTES`
  each (position, depth, barycentrics, triangle and float RGBA: about 60 bytes
  measured, 2000 quads at 320 x 240 take 9 GB) on top of the framebuffer;
- a texture: :data:`TEXEL_BYTES` per texel, from the image's header before it
  is decoded (the decoded image, its RGBA copy, the flipped copy, the mip chain
  and its packed copy: a 13000 x 13000 PNG was measured at 5.3 GB, 31 bytes a texel);
- a mesh file: :data:`MESH_BYTES_PER_FILE_BYTE` times its size (trimesh's
  parse, the float64 arrays and the Mesh);
- the blend grid: its image and one cell's frame.
"""

from __future__ import annotations

import os
import re

from softrender.errors import SceneError

DEFAULT_BUDGET = 4 << 30
ENV = "SOFTRENDER_MEMORY_BUDGET"
PIXEL_BYTES = 64
FRAGMENT_BYTES = 64
TEXEL_BYTES = 32
MESH_BYTES_PER_FILE_BYTE = 12

_UNITS = {"": 1, "B": 1, "K": 1 << 10, "M": 1 << 20, "G": 1 << 30, "T": 1 << 40}


def parse_budget(text: str) -> int:
    """Bytes from ``"4G"``, ``"512M"``, ``"1000000"``; ``ValueError`` saying what is allowed."""
    m = re.fullmatch(r"\s*(\d+(?:\.\d*)?)\s*([KMGT]?)(?:i?B)?\s*", str(text), re.IGNORECASE)
    if not m:
        raise ValueError(f"a memory budget is a number of bytes, or a number with K, M or G (e.g. 4G), "
                         f"got {text!r}")
    value = int(float(m.group(1)) * _UNITS[m.group(2).upper()])
    if value < 1 << 20:
        raise ValueError(f"a memory budget must be at least 1M, got {text!r}")
    return value


def memory_budget() -> int:
    """The budget in bytes: ``SOFTRENDER_MEMORY_BUDGET`` if set (an invalid value is a SceneError), else 4 GiB."""
    text = os.environ.get(ENV)
    if not text:
        return DEFAULT_BUDGET
    try:
        return parse_budget(text)
    except ValueError as e:
        raise SceneError(str(e), key=ENV) from None


def size_text(n: float) -> str:
    """``"4.0 GB"``, ``"512.0 MB"``: bytes in words, powers of 1024."""
    for unit, scale in (("GB", 1 << 30), ("MB", 1 << 20), ("kB", 1 << 10)):
        if n >= scale:
            return f"{n / scale:.1f} {unit}"
    return f"{int(n)} bytes"


def check(need: float, what: str, file=None, key=None, budget: int | None = None) -> None:
    """Raise the budget's SceneError if ``need`` bytes (for ``what``, e.g. ``"a 16384 x 16384 frame"``) exceed it."""
    budget = memory_budget() if budget is None else budget
    if need > budget:
        raise SceneError(f"{what} needs about {size_text(need)}, more than the memory budget of {size_text(budget)} "
                         f"(set {ENV} or --memory-budget to change it)", file, key)


def frame_bytes(width: int, height: int) -> int:
    """What the framebuffer and the opaque pass of a ``width x height`` frame take."""
    return int(width) * int(height) * PIXEL_BYTES


def check_frame(scene) -> None:
    """The frame of ``scene`` within the budget (the key: ``render.size``)."""
    w, h = scene.render.size
    check(frame_bytes(w, h), f"a {w} x {h} frame", scene.path, "render.size")


def fragment_cap(scene) -> int:
    """How many transparent fragments fit in the budget beside the frame of ``scene``."""
    w, h = scene.render.size
    return max(0, (memory_budget() - frame_bytes(w, h)) // FRAGMENT_BYTES)
