"""Writing files atomically: nothing half written is ever left behind."""

from __future__ import annotations

import io
import os
import tempfile
from pathlib import Path

import numpy as np


def _umask() -> int:
    # os.umask can only be read by setting it; set it straight back (one call pair, no file made between)
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def atomic_write_bytes(path, data: bytes, mode: int | None = None) -> None:
    """Write ``data`` to ``path`` through a temporary file in the same folder and a rename.

    ``mode``: the file's permissions less the umask (``0o666`` gives what ``open`` would, 0644 under the
    usual umask 022); None keeps ``mkstemp``'s 0600.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            if mode is not None:
                os.fchmod(f.fileno(), mode & ~_umask())  # before the rename: the file never shows 0600
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def png_bytes(image: np.ndarray) -> bytes:
    """Encode an ``(H, W, 3|4) uint8`` image (row 0 at the top) as PNG."""
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(image)).save(buf, format="PNG")
    return buf.getvalue()


def save_png(path, image: np.ndarray) -> None:
    """Write an image as PNG, atomically."""
    atomic_write_bytes(path, png_bytes(image))


def load_png(path) -> np.ndarray:
    """Read an image file into ``(H, W, 4) uint8``."""
    from PIL import Image

    with Image.open(path) as im:
        return np.asarray(im.convert("RGBA"))
