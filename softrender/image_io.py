"""Writing files atomically: nothing half written is ever left behind.

A file is written to a temporary file in its destination folder and renamed
into place, so a reader sees the old file or the whole new one. The temporary
files being written are kept in a registry: :func:`remove_pending` deletes
them, which the command line's SIGINT and SIGTERM handlers call before they
exit. The new file gets the mode a plain ``open`` would give it (``0o666``
less the umask: 0644 under the usual umask 022), not ``mkstemp``'s 0600.
"""

from __future__ import annotations

import io
import os
import signal
import tempfile
import threading
from pathlib import Path

import numpy as np

_PENDING: set[str] = set()  # temporary files being written, removed on a signal
_SIGNALS = {signal.SIGINT, signal.SIGTERM}


def _umask() -> int:
    mask = os.umask(0o022)  # reading the umask means setting it: put it straight back
    os.umask(mask)
    return mask


def umask_mode(mode: int = 0o666) -> int:
    """``mode`` less the umask: what ``open`` (``0o666``) or ``mkdir`` (``0o777``) would give a new file or folder.

    ``mkstemp`` and ``mkdtemp`` make theirs private (0600, 0700); what they make becomes an output through a
    rename, so it gets this mode first.
    """
    return mode & ~_umask()


def remove_pending() -> None:
    """Delete every temporary file (or folder) still being written (a signal handler's cleanup; safe any time)."""
    import shutil

    for tmp in list(_PENDING):
        try:
            if os.path.isdir(tmp) and not os.path.islink(tmp):
                shutil.rmtree(tmp, ignore_errors=True)
            else:
                os.unlink(tmp)
        except OSError:
            pass
        _PENDING.discard(tmp)


def register_temporary(path) -> None:
    """Have :func:`remove_pending` delete ``path`` (a staging file or folder) if a signal ends the run."""
    _PENDING.add(str(path))


def forget_temporary(path) -> None:
    """``path`` is renamed into place or removed: no longer :func:`remove_pending`'s."""
    _PENDING.discard(str(path))


def _block_signals(block: bool) -> None:
    """Hold SIGINT and SIGTERM back (or let them in) so that a temporary file is registered as it is made."""
    if threading.current_thread() is threading.main_thread():
        signal.pthread_sigmask(signal.SIG_BLOCK if block else signal.SIG_UNBLOCK, _SIGNALS)


def atomic_write_bytes(path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file in the same folder and a rename.

    An ``OSError`` names ``path`` (never the temporary file), which is removed on every way out.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    _block_signals(True)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
        _PENDING.add(tmp)
    finally:
        _block_signals(False)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.chmod(tmp, umask_mode(0o666))
        os.replace(tmp, path)
    except BaseException as e:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        if isinstance(e, OSError):  # name the user's path, not the temporary file
            raise OSError(e.errno, e.strerror, str(path)) from None
        raise
    finally:
        _PENDING.discard(tmp)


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
