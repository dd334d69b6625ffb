"""What widget edits a dataclass field: the render-state panel is generic over :class:`softrender.RenderState`.

Later issues add render-state fields (algorithm variants, blend functions and
equations, a transparency method); the viewer shows each without code of its
own. A field's widget follows from its current value and, for strings, its
allowed values, found in this order:

1. the field's metadata: ``field(..., metadata={"choices": (...)})``;
2. a module-level tuple (or registry dict, whose keys count) named by
   convention after the field, in the dataclass's module and then in the
   ``softrender`` package: ``<FIELD><SUFFIX>`` or ``<CLASS>_<FIELD><SUFFIX>``
   with the class name less ``State``, so ``RenderState.cull`` -> ``CULL_MODES``,
   ``RenderState.mode`` -> ``RENDER_MODES``, ``Light.kind`` -> ``LIGHT_KINDS``.
   Tried suffixes: see :data:`SUFFIXES`.

Numbers may carry ``metadata={"min": .., "max": ..}``; otherwise the strict
scene reader decides what is allowed when the edit is checked.
"""

from __future__ import annotations

import dataclasses
import importlib
import sys
from dataclasses import dataclass

SUFFIXES = ("_MODES", "S", "_KINDS", "_METHODS", "_CHOICES", "_OPTIONS", "_VALUES", "_FUNCS", "_FUNCTIONS",
            "_EQUATIONS", "_FACTORS", "_VARIANTS", "_ALGORITHMS", "_ALGOS", "_TYPES", "_NAMES")


@dataclass(frozen=True)
class FieldSpec:
    """How to edit one field.

    Attributes
    ----------
    name : str
    widget : str, one of ``bool``, ``int``, ``float``, ``choice``, ``text``,
        ``ints`` (a tuple of ints), ``floats``, ``color``, ``choices`` (a
        tuple of strings each with allowed values), ``group`` (a nested
        dataclass), ``optional`` (None now), ``readonly``
    choices : tuple of str or None
    length : int, the tuple length for the tuple widgets
    min, max : float or None, from the field's metadata
    doc : str, from the field's metadata
    """

    name: str
    widget: str
    choices: tuple | None = None
    length: int = 0
    min: float | None = None
    max: float | None = None
    doc: str = ""


def _namespaces(cls):
    mod = sys.modules.get(cls.__module__)
    if mod is not None:
        yield mod
    try:
        yield importlib.import_module("softrender")
    except ImportError:  # pragma: no cover - the viewer always has softrender
        pass


def _as_choices(value) -> tuple | None:
    if isinstance(value, dict):
        value = tuple(value)
    if isinstance(value, (tuple, list, frozenset, set)) and value and all(isinstance(v, str) for v in value):
        return tuple(value)
    return None


def allowed_values(cls, field: dataclasses.Field) -> tuple | None:
    """The allowed string values of ``field`` of dataclass ``cls``, or None when unconstrained."""
    for key in ("choices", "allowed"):
        if key in field.metadata:
            return _as_choices(field.metadata[key])
    base = field.name.upper()
    prefix = cls.__name__.upper().removesuffix("STATE")
    names = [base + s for s in SUFFIXES] + [f"{prefix}_{base}{s}" for s in SUFFIXES]
    for ns in _namespaces(cls):
        for n in names:
            choices = _as_choices(getattr(ns, n, None))
            if choices is not None:
                return choices
    return None


def field_spec(cls, field: dataclasses.Field, value) -> FieldSpec:
    """The widget for ``field`` holding ``value`` now."""
    meta = field.metadata
    kw = dict(min=meta.get("min"), max=meta.get("max"), doc=meta.get("doc", ""))
    if value is None:
        return FieldSpec(field.name, "optional", allowed_values(cls, field), **kw)
    if dataclasses.is_dataclass(value):
        return FieldSpec(field.name, "group", **kw)
    if isinstance(value, bool):
        return FieldSpec(field.name, "bool", **kw)
    if isinstance(value, int):
        return FieldSpec(field.name, "int", **kw)
    if isinstance(value, float):
        return FieldSpec(field.name, "float", **kw)
    if isinstance(value, str):
        choices = allowed_values(cls, field)
        return FieldSpec(field.name, "choice" if choices else "text", choices, **kw)
    if isinstance(value, (tuple, list)) and value:
        n = len(value)
        if all(isinstance(v, bool) for v in value):
            return FieldSpec(field.name, "readonly", length=n, **kw)
        if all(isinstance(v, int) for v in value):
            return FieldSpec(field.name, "ints", length=n, **kw)
        if all(isinstance(v, (int, float)) for v in value):
            is_color = "color" in field.name.lower() or "colour" in field.name.lower()
            return FieldSpec(field.name, "color" if is_color and n in (3, 4) else "floats", length=n, **kw)
        if all(isinstance(v, str) for v in value):
            return FieldSpec(field.name, "choices", allowed_values(cls, field), length=n, **kw)
    return FieldSpec(field.name, "readonly", **kw)


def specs(obj) -> list[FieldSpec]:
    """One :class:`FieldSpec` per field of the dataclass instance ``obj``, in declaration order."""
    return [field_spec(type(obj), f, getattr(obj, f.name)) for f in dataclasses.fields(obj)]
