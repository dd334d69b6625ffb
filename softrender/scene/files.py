"""The files a scene reads (the scene itself, meshes, images, a mesh's buffers): regular files only, of a bounded size.

A FIFO would block a read forever, ``/dev/zero`` would fill memory, a
directory or a device is no input at all: every input file is checked with
``os.stat`` after its symlinks are resolved (so a link is judged by what it
points to) and must be a regular file of at most :data:`MAX_FILE_BYTES`. Paths
with a NUL character (which no file system can hold) are refused before any
system call, with the same kind of message.
"""

from __future__ import annotations

import errno
import os
import stat as st

#: The largest input file read (bytes): 1 GiB, far above any scene, mesh or image a frame can use.
MAX_FILE_BYTES = 1 << 30

#: The largest scene file read (bytes): scenes are a few kB of TOML.
MAX_SCENE_BYTES = 16 << 20

_KINDS = ((st.S_ISDIR, "a directory"), (st.S_ISFIFO, "a FIFO (named pipe)"), (st.S_ISCHR, "a character device"),
          (st.S_ISBLK, "a block device"), (st.S_ISSOCK, "a socket"))


def special_kind(mode: int) -> str | None:
    """What a non-regular file is, in words (``"a FIFO (named pipe)"``), or None for a regular file."""
    if st.S_ISREG(mode):
        return None
    return next((what for test, what in _KINDS if test(mode)), "not a regular file")


def file_problem(path, limit: int = MAX_FILE_BYTES) -> tuple[str | None, os.stat_result | None]:
    """``(what is wrong, None)`` or ``(None, stat)`` for the input file ``path`` (symlinks resolved).

    The problem is a phrase to follow the path in a message: ``does not exist``,
    ``is not a file (a FIFO (named pipe))``, ``is 2.1 GB, more than ...``.
    """
    text = os.fspath(path)
    if isinstance(text, str) and "\0" in text or isinstance(text, bytes) and b"\0" in text:
        return "is not a valid path (it holds a NUL character)", None
    try:
        info = os.stat(text)  # follows symlinks: the file that would be opened
    except FileNotFoundError:
        return "does not exist", None
    except (OSError, ValueError) as exc:
        return f"cannot be read ({getattr(exc, 'strerror', None) or exc})", None
    kind = special_kind(info.st_mode)
    if kind == "a directory":
        return "is not a file", None
    if kind is not None:
        return f"is not a regular file ({kind})", None
    if info.st_size > limit:
        return f"is {info.st_size / 1e9:.1f} GB, more than the {limit / 1e9:.1f} GB an input file may have", None
    return None, info


class NotARegularFile(OSError):
    """An input that is no regular file of a bounded size; ``strerror`` is a phrase to follow the path."""


def read_bytes(path, limit: int = MAX_FILE_BYTES) -> bytes:
    """The bytes of a regular input file; ``OSError`` (with ``filename``) for anything else."""
    problem, _ = file_problem(path, limit)
    if problem:
        raise NotARegularFile(0, problem, os.fspath(path))
    return read_regular(path, limit)


def read_regular(path, limit: int = MAX_FILE_BYTES) -> bytes:
    """The bytes of ``path`` if what it opens is a regular file of at most ``limit`` bytes.

    The check is on the open file, not on the name (which may be swapped for a FIFO between a check and the
    open: an editor saving, a symlink changed while the viewer reloads), and the open does not block
    (``O_NONBLOCK``: opening a FIFO for reading would wait for a writer). A missing file is the usual
    ``FileNotFoundError``, a directory ``IsADirectoryError``, anything else not regular
    :class:`NotARegularFile`.
    """
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    with open(fd, "rb") as f:
        info = os.fstat(fd)
        kind = special_kind(info.st_mode)
        if kind == "a directory":
            raise IsADirectoryError(errno.EISDIR, os.strerror(errno.EISDIR), os.fspath(path))
        if kind is not None:
            raise NotARegularFile(0, f"is not a regular file ({kind})", os.fspath(path))
        if info.st_size > limit:
            raise NotARegularFile(0, f"is {info.st_size / 1e9:.1f} GB, more than the {limit / 1e9:.1f} GB an "
                                     "input file may have", os.fspath(path))
        return f.read(limit + 1)


def read_scene_bytes(path: str, limit: int) -> bytes:
    """The bytes of the scene file ``path``, read as a regular file of at most ``limit`` bytes.

    Every failure is one :class:`~softrender.errors.SceneError` naming the file, in the words both scene
    readers (TOML and Collada) use; the file is checked again on the open file, since the name may have
    changed since the caller's ``file_problem`` check.
    """
    from softrender.errors import SceneError

    try:
        return read_regular(path, limit)
    except NotARegularFile as e:
        raise SceneError(e.strerror, path) from None
    except FileNotFoundError:
        raise SceneError("no such scene file", path) from None
    except IsADirectoryError:
        raise SceneError("is a directory, not a scene file", path) from None
    except PermissionError:
        raise SceneError("cannot be read (permission denied)", path) from None
    except OSError as e:
        raise SceneError(f"cannot be read ({e.strerror or e})", path) from None
