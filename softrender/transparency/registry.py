"""The registry of transparency methods: each method's facts, in one declaration that every reader shares.

A method is one module in ``softrender/transparency/`` that builds its
:class:`Method`, plus one :func:`register_method` line in
``softrender/transparency/methods.py`` (the order of those lines is the order
the names are listed in, in messages and menus); nothing else changes. The
scene reader checks ``render.transparency`` against :func:`methods`; the
software render loop, the pixel inspector, glref, bench, the viewer and
``scenes/README.md`` read the facts, never a method's name.

This module imports no method (and nothing of the pipeline): the methods are
loaded the first time the registry is read, so that the render loop can
import it while the methods import the render loop's stages.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

BLEND_STATES = ("any", "over", "none")
"""What ``Method.blend_states`` may say: every blend state is honoured; only the *over* operator (``src_alpha,
one_minus_src_alpha``), whatever the scene sets; no blending at all, so the blend state is never used."""

IN_ORDER = "in_order"
"""``Method.gl`` of the methods OpenGL draws with its own blending, draw after draw in the method's order."""


@dataclass(frozen=True)
class Method:
    """A transparency method and its facts.

    Attributes
    ----------
    name : str, the value of ``render.transparency``
    summary : str, what it does, in one sentence (the documentation's table, the viewer's tooltip)
    order : ``(scene, draws) -> list[int]``
        the order the frame's draws are drawn in (indices into ``draws``; a
        draw needs ``opaque``, ``object_index``, ``mesh`` and ``model``)
    software : ``(scene, draws, order, fb) -> None`` or None
        the software implementation: draws ``draws[i] for i in order`` (every
        draw after the leading run of opaque ones) into the framebuffer ``fb``;
        None: the software path has none and draws the method ``stand_in``
    gl : str or None
        the OpenGL implementation: :data:`IN_ORDER` (OpenGL blending, draw by
        draw), or the name of an order-independent pass that glref keeps
        (``glref.oit.PASSES``); None: OpenGL has none and draws ``stand_in``
    order_independent : bool
        resolves every pixel's fragments whatever order the transparent draws
        come in (an OIT method: it draws the opaque ones first, then all the
        transparent ones at once); False: the draws are blended one after the
        other in the order ``order`` gives, as OpenGL does
    exact : bool
        gives, on any scene, the image of blending each pixel's fragments
        back to front (the A-buffer's), up to rounding; False for an
        approximation, or for an order that is only right on some scenes
    blend_states : str, one of :data:`BLEND_STATES`: which blend states it honours
    stand_in : str or None
        the method a path without an implementation of its own draws instead:
        one whose image this one must equal
    transparent_mesh : ``(scene, mesh, model) -> Mesh`` or None
        what the method makes of a transparent mesh before it is drawn
        (``bsp``: the mesh split and ordered back to front); None: the mesh
    """

    name: str
    summary: str
    order: Callable
    software: Callable | None
    gl: str | None
    order_independent: bool
    exact: bool
    blend_states: str
    stand_in: str | None = None
    transparent_mesh: Callable | None = None

    def __post_init__(self):
        if self.blend_states not in BLEND_STATES:
            raise ValueError(f"transparency method {self.name!r}: blend_states must be one of "
                             f"{', '.join(BLEND_STATES)}, got {self.blend_states!r}")
        if (self.software is None or self.gl is None) and self.stand_in is None:
            raise ValueError(f"transparency method {self.name!r}: a path without an implementation needs a stand_in")

    @property
    def blends(self) -> bool:
        """Whether transparent fragments are blended at all (``none``: every fragment replaces)."""
        return self.blend_states != "none"

    def facts(self) -> dict[str, str]:
        """The facts in words, by heading: the columns of ``scenes/README.md``'s table, the viewer's tooltip."""
        if self.software is None:
            software = f"as {self.stand_in}"
        else:
            software = f"{self.software.__module__.rsplit('.', 1)[-1]}.{self.software.__name__}"
        if self.gl is None:
            gl = f"as {self.stand_in}"
        else:
            gl = "blending in order" if self.gl == IN_ORDER else f"{self.gl} pass"
        return {"order-independent": "yes" if self.order_independent else "no",
                "exact": "yes" if self.exact else "no",
                "blend states": self.blend_states,
                "software": software,
                "OpenGL": gl}

    def describe(self) -> str:
        """The summary, then the facts, one per line."""
        return "\n".join([self.summary] + [f"{k}: {v}" for k, v in self.facts().items()])


_METHODS: dict[str, Method] = {}


def register_method(method: Method) -> Method:
    """Add ``method`` to the registry (a second method of the same name is an error)."""
    if method.name in _METHODS:
        raise ValueError(f"a transparency method named {method.name!r} is already registered")
    _METHODS[method.name] = method
    return method


def methods() -> dict[str, Method]:
    """Every registered method by name, in the order they are listed in (``methods.py``)."""
    from softrender.transparency import methods as _  # noqa: F401 - importing registers every method

    return _METHODS


def get_method(name: str) -> Method:
    """The method named ``name``; an unknown name is a ``KeyError`` listing the valid ones."""
    registered = methods()
    try:
        return registered[name]
    except KeyError:
        raise KeyError(f"unknown transparency method {name!r}; valid: {', '.join(registered)}") from None


def software_of(method: Method) -> Callable:
    """What the software path draws ``method``'s transparent draws with: its own implementation or its stand-in's."""
    return method.software if method.software is not None else get_method(method.stand_in).software


def gl_of(method: Method) -> str:
    """The OpenGL pass ``method`` is drawn with: its own or its stand-in's."""
    return method.gl if method.gl is not None else get_method(method.stand_in).gl
