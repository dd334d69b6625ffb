"""What widget edits a dataclass field, and how an edit reaches it: the panels are generic over the scene model.

Later issues add render-state fields (algorithm variants, blend functions and
equations, a transparency method, ...); the render-state panel shows each
without code of its own, and so does the objects panel for object fields it
does not lay out by hand. A field's widget follows from its current value
(bool, int, float, str, a tuple of numbers, a colour, a nested dataclass, a
``dict`` of named choices) and, for strings, from its allowed values, found
in this order:

1. the field's metadata: ``field(..., metadata={"choices": (...)})``;
2. a module-level tuple (or registry dict, whose keys count) named after the
   field, in the dataclass's module or in ``softrender``:
   ``<FIELD><SUFFIX>`` or ``<CLASS>_<FIELD><SUFFIX>`` with the class name less
   ``State``: ``RenderState.cull`` -> ``CULL_MODES``, ``RenderState.mode`` ->
   ``RENDER_MODES``, ``Light.kind`` -> ``LIGHT_KINDS``, ``BlendState.equation``
   -> ``EQUATIONS`` (suffixes: :data:`SUFFIXES`); or a registry named by a
   suffix alone in a ``softrender`` module named after the field
   (``transparency`` -> ``softrender.transparency.methods.METHODS``);
3. the strict scene reader itself (:func:`probe_choices`): the field is set to
   a value no reader accepts and the reader's "must be one of ..." message
   lists what it does accept. The same probe finds the keys of a ``dict`` of
   choices (``variants``: "unknown key (allowed here: ...)").

Numbers take their range from the field's metadata (``metadata={"min": ..,
"max": ..}``) or from the table the strict reader checks them against, a
module-level dict ``<CLASS>_RANGES`` in the dataclass's module (``Camera.fov_y``
-> ``CAMERA_RANGES["fov_y"] = (lo, hi, lo_open, hi_open)``), so a widget
offers what the reader accepts; otherwise the reader decides, when the edit is
checked, what is allowed.
"""

from __future__ import annotations

import ast
import copy
import dataclasses
import importlib
import re
import sys
import typing
from dataclasses import dataclass

SUFFIXES = ("_MODES", "S", "_KINDS", "_METHODS", "_CHOICES", "_OPTIONS", "_VALUES", "_FUNCS", "_FUNCTIONS",
            "_EQUATIONS", "_FACTORS", "_VARIANTS", "_ALGORITHMS", "_TYPES", "_NAMES")
PROBE = "__viewer_probe__"


@dataclass(frozen=True)
class FieldSpec:
    """How to edit one field.

    Attributes
    ----------
    name : str
    widget : str, one of ``bool``, ``int``, ``float``, ``choice``, ``text``,
        ``ints`` (a tuple of ints), ``floats``, ``color``, ``choices`` (a
        tuple of strings, each with allowed values), ``group`` (a nested
        dataclass), ``dict`` (named choices, ``keys``), ``groups`` (a dict
        of nested dataclasses, ``keys``), ``optional`` (None
        now: ``choices`` to pick from, or ``factory`` to create one),
        ``readonly``
    choices : tuple of str or None
    keys : tuple of str, for ``dict``: the names it may hold
    length : int, the tuple length for the tuple widgets
    min, max : float or None, from the field's metadata or the module's ``<CLASS>_RANGES``
    lo_open, hi_open : bool, ``min`` / ``max`` themselves are not allowed
    doc : str, from the field's metadata
    factory : callable or None, for an ``optional`` dataclass field: builds the default value
    """

    name: str
    widget: str
    choices: tuple | None = None
    keys: tuple = ()
    length: int = 0
    min: float | None = None
    max: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    doc: str = ""
    factory: typing.Callable | None = None


# -- paths: "render.blend.src", "objects[0].color", "render.variants.line" ------

_TOKEN = re.compile(r"([A-Za-z_]\w*)(?:\[(\d+)\])?")


def _tokens(dotted: str):
    out = []
    for part in dotted.split("."):
        m = _TOKEN.fullmatch(part)
        if m is None:
            raise KeyError(f"bad field path {dotted!r}")
        out.append((m.group(1), None if m.group(2) is None else int(m.group(2))))
    return out


def get_path(root, dotted: str):
    obj = root
    for name, index in _tokens(dotted):
        obj = obj[name] if isinstance(obj, dict) else getattr(obj, name)
        if index is not None:
            obj = obj[index]
    return obj


def _coerce(old, value):
    """Keep a field's type: tuples stay tuples (of floats where they were floats), ints become floats for floats."""
    if isinstance(old, tuple) and isinstance(value, (list, tuple)):
        if len(value) == len(old):
            return tuple(float(v) if isinstance(o, float) and isinstance(v, (int, float)) and not isinstance(v, bool)
                         else v for o, v in zip(old, value))
        return tuple(value)
    if isinstance(old, float) and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    return value


def _with(obj, name: str, value):
    """``obj`` with ``name`` set: in place for mutable dataclasses and dicts, a new copy for frozen dataclasses.

    In a dict, ``None`` removes the key (back to the default).
    """
    if isinstance(obj, dict):
        if value is None:
            obj.pop(name, None)
        else:
            obj[name] = value
        return obj
    if not hasattr(obj, name):
        raise KeyError(f"{type(obj).__name__} has no field {name!r}")
    value = _coerce(getattr(obj, name), value)
    params = getattr(type(obj), "__dataclass_params__", None)
    if params is not None and params.frozen:
        return dataclasses.replace(obj, **{name: value})
    setattr(obj, name, value)
    return obj


def set_path(root, dotted: str, value) -> None:
    """Assign the field at ``dotted`` under the (mutable) ``root``, rebuilding frozen dataclasses on the way."""
    toks = _tokens(dotted)

    def assign(obj, toks):
        (name, index), rest = toks[0], toks[1:]
        if index is None and not rest:
            return _with(obj, name, value)
        child = obj[name] if isinstance(obj, dict) else getattr(obj, name)
        if index is not None:
            child[index] = value if not rest else assign(child[index], rest)
            return obj
        return _with(obj, name, assign(child, rest))

    assign(root, toks)


# -- allowed values ------------------------------------------------------------

def _as_choices(value) -> tuple | None:
    if isinstance(value, dict):
        value = tuple(value)
    if isinstance(value, (tuple, list)) and value and all(isinstance(v, str) for v in value):
        return tuple(value)
    return None


def _namespaces(cls):
    mod = sys.modules.get(cls.__module__)
    if mod is not None:
        yield mod
    try:
        yield importlib.import_module("softrender")
    except ImportError:  # pragma: no cover - the viewer always has softrender
        pass


def named_values(cls, field: dataclasses.Field) -> tuple | None:
    """Allowed values from the field's metadata or by the naming convention (steps 1 and 2 above)."""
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
    module = sys.modules.get(f"softrender.{field.name}")  # a module named after the field: its registry
    if module is not None:
        for s in SUFFIXES:
            choices = _as_choices(getattr(module, s.strip("_"), None))
            if choices is not None:
                return choices
    return None


def named_range(cls, field: dataclasses.Field) -> tuple:
    """``(lo, hi, lo_open, hi_open)`` of a number field (None where unbounded): the field's metadata, else the
    ``<CLASS>_RANGES`` table of its module (the one the reader checks)."""
    meta = field.metadata
    if "min" in meta or "max" in meta:
        return meta.get("min"), meta.get("max"), False, False
    mod = sys.modules.get(cls.__module__)
    table = getattr(mod, f"{cls.__name__.upper()}_RANGES", None) if mod is not None else None
    if isinstance(table, dict) and field.name in table:
        lo, hi, lo_open, hi_open = table[field.name]
        finite = lambda x: None if x is None or abs(x) == float("inf") else x
        return finite(lo), finite(hi), bool(lo_open), bool(hi_open)
    return None, None, False, False


def widget_range(spec: FieldSpec, step: float) -> tuple:
    """The closed ``(lo, hi)`` a widget may produce (None: unbounded): an open bound moved inward by ``step``."""
    lo = None if spec.min is None else spec.min + (step if spec.lo_open else 0.0)
    hi = None if spec.max is None else spec.max - (step if spec.hi_open else 0.0)
    return lo, hi


_ONE_OF = re.compile(r"must be one of (.+?), got ")
_ALLOWED_KEYS = re.compile(r"allowed here: ([^)]*)\)")
_probe_cache: dict[tuple, tuple | None] = {}


def _probe_error(scene, dotted: str, value) -> str | None:
    from softrender import SceneError

    from .state import validate

    trial = copy.deepcopy(scene)
    try:
        set_path(trial, dotted, value)
        validate(trial)
    except SceneError as e:
        return str(e)
    except (TypeError, ValueError, KeyError, AttributeError):
        return None
    return None


def _cache_key(dotted: str) -> str:
    return re.sub(r"\[\d+\]", "[]", dotted)  # the same for every object or light


def probe_choices(scene, dotted: str) -> tuple | None:
    """The values the strict reader accepts for the string field at ``dotted``, from its error message."""
    key = ("choices", _cache_key(dotted))
    if key not in _probe_cache:
        msg = _probe_error(scene, dotted, PROBE)
        found = None
        m = _ONE_OF.search(msg or "")
        if m:
            try:
                found = tuple(ast.literal_eval(f"[{m.group(1)}]"))
            except (ValueError, SyntaxError):
                found = None
        _probe_cache[key] = found if found and all(isinstance(v, str) for v in found) else None
    return _probe_cache[key]


def probe_keys(scene, dotted: str) -> tuple:
    """The keys the strict reader accepts in the ``dict`` field at ``dotted``."""
    key = ("keys", _cache_key(dotted))
    if key not in _probe_cache:
        msg = _probe_error(scene, f"{dotted}.{PROBE}", PROBE) or ""
        m = _ALLOWED_KEYS.search(msg)
        _probe_cache[key] = tuple(k.strip() for k in m.group(1).split(",") if k.strip()) if m else ()
    return _probe_cache[key]


_factories: dict = {}   # (class, field name) -> _optional_factory's answer (a class's annotations do not change)


def _optional_factory(cls, field):
    """For a field typed ``SomeDataclass | None``: ``SomeDataclass``, to create one; else None.

    Cached per class and field: the panels ask for every field each frame, and ``typing.get_type_hints``
    evaluates the class's annotations anew at each call."""
    key = (cls, field.name)
    if key not in _factories:
        _factories[key] = _resolve_factory(cls, field)
    return _factories[key]


def _resolve_factory(cls, field):
    try:
        hint = typing.get_type_hints(cls).get(field.name)
    except Exception:  # unresolvable annotations: no factory
        return None
    for arg in typing.get_args(hint):
        if dataclasses.is_dataclass(arg):
            return arg
    return None


def field_spec(cls, field: dataclasses.Field, value, scene=None, path: str | None = None) -> FieldSpec:
    """The widget for ``field`` holding ``value`` now; with ``scene`` and ``path`` the reader may be probed."""
    meta = field.metadata
    lo, hi, lo_open, hi_open = named_range(cls, field)
    kw = dict(min=lo, max=hi, lo_open=lo_open, hi_open=hi_open, doc=meta.get("doc", ""))
    full = f"{path}.{field.name}" if path else field.name

    def choices():
        found = named_values(cls, field)
        if found is None and scene is not None:
            found = probe_choices(scene, full)
        return found

    if value is None:
        factory = _optional_factory(cls, field)
        return FieldSpec(field.name, "optional", None if factory else choices(), factory=factory, **kw)
    if dataclasses.is_dataclass(value):  # factory set: the field may also be None (an override)
        return FieldSpec(field.name, "group", factory=_optional_factory(cls, field), **kw)
    if isinstance(value, bool):
        return FieldSpec(field.name, "bool", **kw)
    if isinstance(value, int):
        return FieldSpec(field.name, "int", **kw)
    if isinstance(value, float):
        return FieldSpec(field.name, "float", **kw)
    if isinstance(value, str):
        found = choices()
        return FieldSpec(field.name, "choice" if found else "text", found, **kw)
    if isinstance(value, dict) and value and all(dataclasses.is_dataclass(v) for v in value.values()):
        return FieldSpec(field.name, "groups", keys=tuple(value), **kw)  # e.g. texture slot -> TextureSpec
    if isinstance(value, dict):
        keys = probe_keys(scene, full) if scene is not None else ()
        keys = tuple(dict.fromkeys(keys + tuple(value)))
        if keys and all(isinstance(v, str) for v in value.values()):
            return FieldSpec(field.name, "dict", keys=keys, **kw)
        return FieldSpec(field.name, "readonly", **kw)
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
            return FieldSpec(field.name, "choices", choices(), length=n, **kw)
    return FieldSpec(field.name, "readonly", **kw)


def specs(obj, scene=None, path: str | None = None, skip=()) -> list[FieldSpec]:
    """One :class:`FieldSpec` per field of the dataclass instance ``obj`` (at ``path`` in ``scene``), in order."""
    return [field_spec(type(obj), f, getattr(obj, f.name), scene, path)
            for f in dataclasses.fields(obj) if f.name not in skip]
