"""Variation points: the pipeline stages whose algorithm is chosen at run time.

Each variation point has a registry of algorithms; the first registered is
the default. A scene selects them under ``[render.variants]`` (``POINT =
"NAME"``), the command line with ``--variant POINT=NAME``, the viewer from a list.
An algorithm is one module that builds its record and calls :func:`register`,
plus one import line in ``softrender/algorithms/__init__.py``; nothing else
changes. Names are only ever looked up in the registry, never imported.

The records say what each stage must provide:

``line`` (:class:`LineAlgorithm`)
    ``stream(tris, edges, bound, cap) -> FragmentStream``: the fragments of the
    flagged edges, in submission order, nearer than ``bound``. An algorithm
    with ``antialiased = True`` gives its stream ``coverage``, which scales
    the fragments' alpha; its draws are then blended (never the opaque path).
``fill`` (:class:`FillAlgorithm`)
    ``fill(tris, vis)``: rasterize with the depth test into a visibility buffer;
    ``stream(tris, bound, cap) -> FragmentStream``: every fragment, in order.
``clip`` (:class:`ClipAlgorithm`)
    ``clip(clip, indices, width, height) -> ClippedTriangles``.
``cull`` (:class:`CullAlgorithm`)
    ``mask(screen, clip, mode) -> (k,) bool``: which window-space triangles
    survive (``clip`` holds their clip-space vertices, (k, 3, 4)); degenerate
    triangles never do.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable


@dataclass(frozen=True)
class LineAlgorithm:
    name: str
    stream: Callable
    doc: str = ""
    antialiased: bool = False  # its fragments carry coverage, so its draws are blended


@dataclass(frozen=True)
class FillAlgorithm:
    name: str
    fill: Callable
    stream: Callable
    doc: str = ""


@dataclass(frozen=True)
class ClipAlgorithm:
    name: str
    clip: Callable
    doc: str = ""


@dataclass(frozen=True)
class CullAlgorithm:
    name: str
    mask: Callable
    doc: str = ""


RECORDS = {"line": LineAlgorithm, "fill": FillAlgorithm, "clip": ClipAlgorithm, "cull": CullAlgorithm}
POINTS = tuple(RECORDS)
_REGISTRY: dict[str, dict[str, object]] = {p: {} for p in POINTS}


def register(point: str, algorithm) -> None:
    """Add an algorithm (its record) to a variation point; duplicate names are rejected."""
    if point not in _REGISTRY:
        raise ValueError(f"unknown variation point {point!r}; valid: {', '.join(POINTS)}")
    if not isinstance(algorithm, RECORDS[point]):
        raise TypeError(f"a {point} algorithm must be a {RECORDS[point].__name__}")
    if algorithm.name in _REGISTRY[point]:
        raise ValueError(f"a {point} algorithm named {algorithm.name!r} is already registered")
    _REGISTRY[point][algorithm.name] = algorithm


def _loaded() -> dict[str, dict[str, object]]:
    # Full: importing this module ran softrender/algorithms/__init__.py first, which imports (and so
    # registers) every algorithm module.
    return _REGISTRY


def names(point: str) -> list[str]:
    """The algorithms of a variation point, the default first."""
    return list(_loaded()[point])


def default(point: str) -> str:
    return names(point)[0]


def get(point: str, name: str | None = None):
    """The algorithm record ``name`` (default: the point's default) of ``point``.

    Raises
    ------
    KeyError
        For an unknown point or name, listing the valid ones.
    """
    registry = _loaded()
    if point not in registry:
        raise KeyError(f"unknown variation point {point!r}; valid: {', '.join(POINTS)}")
    name = name or default(point)
    try:
        return registry[point][name]
    except KeyError:
        raise KeyError(f"unknown {point} algorithm {name!r}; valid: {', '.join(registry[point])}") from None


def selected(scene, point: str):
    """The algorithm ``scene`` selects for ``point``."""
    return get(point, scene.render.variants.get(point))


def compiled(call, *probes):
    """``call()``, a compiled kernel; if numba cannot type it, run the ``probes`` first, then re-raise.

    A course handout replaces an algorithm's code by ``raise
    NotImplementedError("TODO ...")``; numba then types the stub as returning
    nothing and the kernel that uses its result fails to compile, with a
    message about types (a ``TypingError``; a ``TypeError``, "mismatch of
    return type", where the kernel takes the function as a first-class
    function of a declared signature, as the line driver does). Each probe
    runs one such function as plain Python (``function.py_func(...)``) on a
    small input, so that the stub's own ``NotImplementedError`` is what the
    student sees.
    """
    from numba.core.errors import TypingError

    try:
        return call()
    except (TypingError, TypeError):
        for probe in probes:
            probe()
        raise
