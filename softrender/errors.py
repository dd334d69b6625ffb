"""The one error type for bad input: scene files, mesh files, keys and values."""

from __future__ import annotations


class SceneError(ValueError):
    """Bad input, reported as ``file: key: what is wrong (what is allowed)``.

    Parameters
    ----------
    message : str
        What is wrong and what is allowed.
    file : str or None
        The file that holds the bad input, if any.
    key : str or None
        The dotted key inside that file, e.g. ``objects[2].shader``.
    """

    def __init__(self, message: str, file: str | None = None, key: str | None = None):
        self.message = message
        self.file = None if file is None else str(file)
        self.key = key
        where = ": ".join(p for p in (self.file, key) if p)
        super().__init__(f"{where}: {message}" if where else message)
