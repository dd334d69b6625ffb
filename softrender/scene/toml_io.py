"""Reading a scene from TOML, strictly, and writing it back: the scene model's file format.

Reading is strict (pbrt-v4's ``ReportUnused``): an unknown key, a value of
the wrong type or out of range is a :class:`~softrender.errors.SceneError`
naming the file, the dotted key and what is allowed. This module checks
everything a scene file says that does not depend on a registry, and imports
none: what only the shader, transparency method and algorithm registries, the
shapes and the mesh and image files can tell is checked by
``softrender.resolve.resolve_scene``, with the same kind of message. Until
then, four values are kept as the file gave them:

- ``RenderState.transparency`` (a method name, checked against the methods),
- ``RenderState.variants`` (the ``[render.variants]`` table, checked against the variation points),
- ``Object.params`` and ``Object.textures`` (their keys and values depend on the shader),
- ``Object.alpha_mode`` (the shader says which modes it has).

``softrender.load_scene`` (``softrender.resolve.load_scene``) is :func:`read_scene_file` then
``resolve_scene``: use it, not these, to get a scene ready to render. Each step stops at its first
problem, so in a file with several, those this step finds are reported before the registries' ones.
"""

from __future__ import annotations

import math
import os
import re
import tomllib
from dataclasses import fields
from typing import Any

from softrender.errors import SceneError
from softrender.image_io import atomic_write_bytes
from softrender.scene.blend import EQUATIONS, FACTORS, BlendState
from softrender.scene.model import (
    BLEND_KEYS,
    CAMERA_KEYS,
    CAMERA_RANGES,
    CULL_MODES,
    LIGHT_KINDS,
    OBJECT_KEYS,
    RENDER_KEYS,
    RENDER_MODES,
    TOLERANCE_KEYS,
    TOP_KEYS,
    Camera,
    Light,
    Object,
    RenderState,
    Scene,
    Tolerance,
)

#: The largest magnitude a position, translation, scale or camera distance may have. The software path works
#: in float32 (largest finite value about 3.4e38): coordinates up to 1e18 keep their squares and products with
#: a transform's entries finite there, so a value the reader accepts never becomes inf or NaN on the way.
COORD_LIMIT = 1e18

#: The smallest and largest vertical field of view, in degrees: ``tan(fov_y / 2)`` must neither underflow nor
#: lose every digit (a subnormal angle divides by zero in ``perspective``).
FOV_RANGE = (1e-6, 180.0 - 1e-6)

#: How deeply arrays and inline tables may nest in a scene file (a scene needs three levels; Python's TOML
#: reader recurses once per level and would overflow the stack near a thousand).
MAX_NESTING = 64

# ---------------------------------------------------------------------------
# Strict reading


class Table:
    """One TOML table being read: every key must be taken, the rest is an error.

    ``softrender.resolve`` reads the tables this module keeps as the file gave them (an object's ``params``
    and ``textures``, ``[render.variants]``) with it too, so that both steps word their messages alike.
    """

    def __init__(self, data: Any, file: str | None, key: str):
        if not isinstance(data, dict):
            raise SceneError(f"must be a table, got {kind_of(data)}", file, key or None)
        self.data = dict(data)
        self.file = file
        self.key = key

    def _k(self, name: str) -> str:
        return f"{self.key}.{name}" if self.key else name

    def error(self, name: str, message: str) -> SceneError:
        return SceneError(message, self.file, self._k(name))

    def has(self, name: str) -> bool:
        return name in self.data

    def raw(self, name: str, default=None):
        return self.data.pop(name, default)

    def table(self, name: str) -> "Table":
        return Table(self.data.pop(name, {}), self.file, self._k(name))

    def raw_table(self, name: str) -> dict:
        """The table ``name`` (empty if absent) as the file gave it: only checked to be a table."""
        return self.table(name).data

    def number(self, name, default, lo=-math.inf, hi=math.inf, lo_open=False, hi_open=False, integer=False):
        if name not in self.data:
            return default
        v = self.data.pop(name)
        return _check_number(v, self.file, self._k(name), lo, hi, lo_open, hi_open, integer)

    def vector(self, name, default, n, lo=-math.inf, hi=math.inf, integer=False, allow_scalar=False):
        if name not in self.data:
            return default
        v = self.data.pop(name)
        key = self._k(name)
        if allow_scalar and not isinstance(v, list):
            x = _check_number(v, self.file, key, lo, hi, integer=integer)
            return (x,) * n
        if not isinstance(v, list) or len(v) != n:
            what = f"a number or a list of {n} numbers" if allow_scalar else f"a list of {n} numbers"
            raise SceneError(f"must be {what}, got {show(v)}", self.file, key)
        return tuple(_check_number(x, self.file, key, lo, hi, integer=integer) for x in v)

    def choice(self, name, default, allowed):
        if name not in self.data:
            return default
        return check_choice(self.data.pop(name), allowed, self.file, self._k(name))

    def string(self, name, default):
        if name not in self.data:
            return default
        v = self.data.pop(name)
        if not isinstance(v, str):
            raise SceneError(f"must be a string, got {show(v)}", self.file, self._k(name))
        return v

    def boolean(self, name, default):
        if name not in self.data:
            return default
        v = self.data.pop(name)
        if not isinstance(v, bool):
            raise SceneError(f"must be true or false, got {show(v)}", self.file, self._k(name))
        return v

    def finish(self, allowed: list[str] | tuple[str, ...] = ()):
        """Reject whatever keys were not taken."""
        if self.data:
            name = sorted(self.data)[0]
            hint = f" (allowed here: {', '.join(allowed)})" if allowed else ""
            raise SceneError(f"unknown key{hint}", self.file, self._k(name))


def check_choice(v, allowed, file, key):
    """``v`` if it is one of the strings ``allowed``, else the error naming them."""
    if not isinstance(v, str) or v not in allowed:
        raise SceneError(f"must be one of {', '.join(map(repr, allowed))}, got {show(v)}", file, key)
    return v


def kind_of(v) -> str:
    return {dict: "a table", list: "a list", str: "a string", bool: "a boolean"}.get(type(v), type(v).__name__)


def show(v) -> str:
    s = repr(v)
    return s if len(s) <= 60 else s[:57] + "..."


def _check_number(v, file, key, lo=-math.inf, hi=math.inf, lo_open=False, hi_open=False, integer=False):
    ok_type = isinstance(v, int) if integer else isinstance(v, (int, float))
    if isinstance(v, bool) or not ok_type:
        raise SceneError(f"must be {'an integer' if integer else 'a number'}, got {show(v)}", file, key)
    # TOML integers are unbounded in tomllib; math.isfinite(10**400) would overflow
    if isinstance(v, float) and not math.isfinite(v):
        raise SceneError(f"must be finite, got {v!r}", file, key)
    bad = (v <= lo if lo_open else v < lo) or (v >= hi if hi_open else v > hi)
    if bad:
        raise SceneError(f"must be {_range(lo, hi, lo_open, hi_open)}, got {show(v)}", file, key)
    if integer:
        return int(v)
    try:
        return float(v)
    except OverflowError:
        raise SceneError(f"must be a finite number, got an integer too large for a float ({show(v)})",
                         file, key) from None


def _range(lo, hi, lo_open=False, hi_open=False) -> str:
    """The allowed interval in words: ``in [0, 1]``, ``> 0``, ``>= 0``, ``finite``."""
    if lo == -math.inf and hi == math.inf:
        return "finite"
    if hi == math.inf:
        return f"{'>' if lo_open else '>='} {_num(lo)}"
    if lo == -math.inf:
        return f"{'<' if hi_open else '<='} {_num(hi)}"
    return f"in {'(' if lo_open else '['}{_num(lo)}, {_num(hi)}{')' if hi_open else ']'}"


def _num(x) -> str:
    return {math.inf: "inf", -math.inf: "-inf"}.get(x, f"{x:g}")


def _check_coords(t: Table, name: str, values) -> None:
    """Every one of ``values`` (the vector ``name`` of ``t``) within :data:`COORD_LIMIT` in magnitude."""
    if any(abs(v) > COORD_LIMIT for v in values):
        raise t.error(name, f"must have coordinates in [-{COORD_LIMIT:g}, {COORD_LIMIT:g}] (float32 range), "
                            f"got {show(list(values))}")


def _read_blend(t: Table, base: BlendState) -> BlendState:
    """A blend table: keys not given keep ``base``'s values."""
    factors, equations = tuple(FACTORS), tuple(EQUATIONS)
    b = BlendState(
        src=t.choice("src", base.src, factors),
        dst=t.choice("dst", base.dst, factors),
        src_alpha=t.choice("src_alpha", base.src_alpha, factors),
        dst_alpha=t.choice("dst_alpha", base.dst_alpha, factors),
        equation=t.choice("equation", base.equation, equations),
        equation_alpha=t.choice("equation_alpha", base.equation_alpha, equations),
        color=t.vector("color", base.color, 4, lo=0.0, hi=1.0),
    )
    t.finish(BLEND_KEYS)
    return b


def _read_render(t: Table) -> RenderState:
    d = RenderState()
    r = RenderState(
        size=t.vector("size", d.size, 2, lo=1, hi=16384, integer=True),
        clear_color=t.vector("clear_color", d.clear_color, 4, lo=0.0, hi=1.0),
        cull=t.choice("cull", d.cull, CULL_MODES),
        mode=t.choice("mode", d.mode, RENDER_MODES),
        transparency=t.raw("transparency", d.transparency),  # a method name: resolve checks it
        depth_test=t.boolean("depth_test", d.depth_test),
        depth_write=t.boolean("depth_write", d.depth_write),
        peel_layers=t.number("peel_layers", d.peel_layers, 0, 1024, integer=True),
        blend=_read_blend(t.table("blend"), d.blend),
        variants=t.raw_table("variants"),  # variation point -> algorithm: resolve checks them
    )
    t.finish(RENDER_KEYS)
    return r

def _read_camera(t: Table) -> Camera:
    d = Camera()
    c = Camera(
        eye=t.vector("eye", d.eye, 3),
        target=t.vector("target", d.target, 3),
        up=t.vector("up", d.up, 3),
        fov_y=t.number("fov_y", d.fov_y, *CAMERA_RANGES["fov_y"]),
        near=t.number("near", d.near, *CAMERA_RANGES["near"]),
        far=t.number("far", d.far),
    )
    if not FOV_RANGE[0] <= c.fov_y <= FOV_RANGE[1]:
        raise t.error("fov_y", f"must be in [{FOV_RANGE[0]:g}, {FOV_RANGE[1]:.6f}] degrees, got {c.fov_y!r}")
    for name in ("eye", "target", "up"):
        _check_coords(t, name, getattr(c, name))
    if c.far > COORD_LIMIT:
        raise t.error("far", f"must be at most {COORD_LIMIT:g} (float32 range), got {c.far:g}")
    if c.far <= c.near:
        raise t.error("far", f"must be greater than near ({c.near:g}), got {c.far:g}")
    view = [e - g for e, g in zip(c.eye, c.target)]
    if math.hypot(*view) == 0.0:
        raise t.error("target", "must differ from eye")
    if math.hypot(*view) < 1e-12 * max(1.0, *map(abs, c.eye)):
        raise t.error("target", f"must be farther from eye (at least 1e-12 times the size of eye's coordinates, "
                                f"or 1e-12), got {math.hypot(*view):g}")
    cross = (view[1] * c.up[2] - view[2] * c.up[1], view[2] * c.up[0] - view[0] * c.up[2],
             view[0] * c.up[1] - view[1] * c.up[0])
    if math.hypot(*cross) <= 1e-12 * math.hypot(*view) * max(math.hypot(*c.up), 1e-300):
        raise t.error("up", "must not be zero or parallel to the view direction (eye - target)")
    t.finish(CAMERA_KEYS)
    return c


def _read_light(t: Table) -> Light:
    kind = t.choice("kind", None, LIGHT_KINDS)
    if kind is None:
        raise t.error("kind", f"is required: one of {', '.join(map(repr, LIGHT_KINDS))}")
    d = Light()
    light = Light(kind=kind, color=t.vector("color", d.color, 3, lo=0.0),
                  intensity=t.number("intensity", 1.0, lo=0.0))
    if max(light.color) * light.intensity > COORD_LIMIT:  # the radiance, in float32 on the software path
        raise t.error("intensity", f"times the largest colour component must be at most {COORD_LIMIT:g} "
                                   f"(float32 range), got {max(light.color) * light.intensity:g}")
    if kind == "directional":
        light.direction = t.vector("direction", d.direction, 3)
        length = math.hypot(*light.direction)
        if not (length > 0.0 and all(math.isfinite(c / length) for c in light.direction)):
            raise t.error("direction", "must not be the zero vector")
    if kind == "point":
        light.position = t.vector("position", d.position, 3)
        _check_coords(t, "position", light.position)
        light.attenuation = t.vector("attenuation", d.attenuation, 3, lo=0.0)
        if light.attenuation[0] == 0.0 and light.attenuation[1] == 0.0 and light.attenuation[2] == 0.0:
            raise t.error("attenuation", "must not be all zero (it divides the light)")
    allowed = {"ambient": ("kind", "color", "intensity"),
               "directional": ("kind", "color", "intensity", "direction"),
               "point": ("kind", "color", "intensity", "position", "attenuation")}[kind]
    t.finish(allowed)
    return light


def _read_object(t: Table) -> Object:
    shape = t.string("shape", None)
    mesh = t.string("mesh", None)
    if (shape is None) == (mesh is None):
        raise t.error("shape", "exactly one of 'shape' (a built-in shape) and 'mesh' (a file) must be given")
    part = t.number("part", None, lo=0, integer=True)
    if part is not None and mesh is None:
        raise t.error("part", "only applies to 'mesh' objects")
    shape_params = t.raw("shape_params", {})
    if not isinstance(shape_params, dict):
        raise t.error("shape_params", f"must be a table, got {kind_of(shape_params)}")
    if shape_params and shape is None:
        raise t.error("shape_params", "only applies to 'shape' objects")
    d = Object()
    obj = Object(
        shape=shape, mesh=mesh, part=part, shape_params=dict(shape_params),
        shader=t.string("shader", d.shader),
        # the shader declares these: kept as given, resolve checks them
        params=t.raw_table("params"),
        textures=t.raw_table("textures") if t.has("textures") else {},
        name=t.string("name", ""),
        color=t.vector("color", d.color, 3, lo=0.0, hi=1.0),
        alpha=t.number("alpha", 1.0, 0.0, 1.0),
        alpha_mode=t.raw("alpha_mode", "constant"),
        translate=t.vector("translate", d.translate, 3),
        rotate=t.vector("rotate", d.rotate, 3),
        scale=t.vector("scale", d.scale, 3, allow_scalar=True),
        visible=t.boolean("visible", True),
        # a whole blend state of its own: keys it leaves out take the defaults, as in [render.blend]
        blend=_read_blend(t.table("blend"), BlendState()) if t.has("blend") else None,
        render_order=t.number("render_order", 0, integer=True),
    )
    if any(s == 0.0 for s in obj.scale):
        raise t.error("scale", f"must not be zero, got {list(obj.scale)}")
    _check_coords(t, "translate", obj.translate)
    _check_coords(t, "scale", obj.scale)
    t.finish(OBJECT_KEYS)
    return obj


def _read_tolerance(t: Table) -> Tolerance:
    tol = Tolerance(
        color=t.number("color", None, 0, 255, integer=True),
        within=t.number("within", None, 0.0, 1.0),
        outlier=t.number("outlier", None, 0, 255, integer=True),
        outlier_fraction=t.number("outlier_fraction", None, 0.0, 1.0),
        coverage_fraction=t.number("coverage_fraction", None, 0.0, 1.0),
    )
    t.finish(TOLERANCE_KEYS)
    return tol


def read_scene(data: dict, file: str | None = None) -> Scene:
    """Build a :class:`Scene` from parsed TOML, checking every key that needs no registry.

    Parameters
    ----------
    data : dict
        The TOML document.
    file : str or None
        Where it came from: named in errors, and mesh paths are relative to it.

    Returns
    -------
    Scene, not yet resolved: the values listed in the module docstring are as the file gave them.
    """
    top = Table(data, file, "")
    scene = Scene(path=None if file is None else str(file))
    scene.render = _read_render(top.table("render"))
    scene.camera = _read_camera(top.table("camera"))
    if top.has("lights"):
        lights = top.raw("lights")
        if not isinstance(lights, list):
            raise SceneError("must be an array of tables ([[lights]])", file, "lights")
        scene.lights = [_read_light(Table(x, file, f"lights[{i}]")) for i, x in enumerate(lights)]
    objects = top.raw("objects", [])
    if not isinstance(objects, list):
        raise SceneError("must be an array of tables ([[objects]])", file, "objects")
    scene.objects = [_read_object(Table(x, file, f"objects[{i}]")) for i, x in enumerate(objects)]
    scene.tolerance = _read_tolerance(top.table("tolerance"))
    top.finish(TOP_KEYS)
    return scene


# strings and comments (skipped: roughly, basic strings' escapes included) or one bracket
_TOKENS = re.compile(r'"""[\s\S]*?"""|\'\'\'[\s\S]*?\'\'\'|"(?:[^"\\\n]|\\.)*"|\'[^\'\n]*\'|#[^\n]*|[\[\]{}]')


def nesting_depth(text: str) -> int:
    """How deeply arrays and inline tables nest in TOML ``text``, roughly: a check before parsing.

    Counts the open ``[`` and ``{`` outside strings and comments (a table header ``[[a]]``
    counts two). Malformed text may be misjudged either way; the reader then still
    catches the parser's ``RecursionError`` (:func:`toml_of_text`).
    """
    if text.count("[") + text.count("{") <= MAX_NESTING:
        return 0  # cannot nest deeper: skip the scan
    depth = deepest = 0
    for m in _TOKENS.finditer(text):
        c = m.group()
        if c in ("[", "{"):
            depth += 1
            deepest = max(deepest, depth)
        elif c in ("]", "}"):
            depth = max(0, depth - 1)
    return deepest


def _loads(text: str, file: str | None) -> dict:
    """``tomllib.loads`` with the nesting limited to :data:`MAX_NESTING` (one error naming ``file``)."""
    if nesting_depth(text) > MAX_NESTING:
        raise SceneError(f"arrays and inline tables nest more than {MAX_NESTING} deep", file)
    try:
        return tomllib.loads(text)
    except RecursionError:  # the bound above is rough: what it lets through may still be too deep
        raise SceneError(f"arrays and inline tables nest too deeply (at most {MAX_NESTING} levels)", file) from None


def toml_of_file(path: str | os.PathLike) -> dict:
    """The TOML document of a scene file; any failure to read it is one :class:`SceneError` naming the file."""
    from softrender.scene.files import MAX_SCENE_BYTES, file_problem, read_scene_bytes

    path = str(path)
    problem, _ = file_problem(path, MAX_SCENE_BYTES)  # only a regular file: a FIFO or /dev/zero would never end
    if problem and not problem.startswith(("does not exist", "is not a file", "cannot be read")):
        raise SceneError(problem, path)
    data = read_scene_bytes(path, MAX_SCENE_BYTES)
    try:
        return _loads(data.decode("utf-8"), path)
    except UnicodeDecodeError as e:
        raise SceneError(f"is not UTF-8 text: {e.reason}", path) from None
    except tomllib.TOMLDecodeError as e:
        raise SceneError(f"malformed TOML: {e}", path) from None


def toml_of_text(text: str, file: str | None = None) -> dict:
    """The TOML document of scene text (``file``, if given, is named in the error)."""
    try:
        return _loads(text, file)
    except tomllib.TOMLDecodeError as e:
        raise SceneError(f"malformed TOML: {e}", file) from None


def read_scene_file(path: str | os.PathLike) -> Scene:
    """Read a scene file (TOML, see ``scenes/README.md``), not yet resolved (see :func:`read_scene`)."""
    return read_scene(toml_of_file(path), str(path))


def read_scene_text(text: str, file: str | None = None) -> Scene:
    """Read a scene from TOML text, not yet resolved (see :func:`read_scene`)."""
    return read_scene(toml_of_text(text, file), file)


# ---------------------------------------------------------------------------
# Writing


# A TOML basic string may not hold '"', '\\' or control characters other than tab.
_TOML_ESCAPES = {chr(c): f"\\u{c:04x}" for c in (*range(0x20), 0x7F)}
_TOML_ESCAPES.update({'"': '\\"', "\\": "\\\\", "\n": "\\n", "\t": "\\t", "\r": "\\r"})


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, str):
        return '"' + "".join(_TOML_ESCAPES.get(c, c) for c in v) + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def _dataclass_lines(obj, skip=()) -> list[str]:
    lines = []
    for f in fields(obj):
        v = getattr(obj, f.name)
        if f.name in skip or v is None or isinstance(v, (dict, BlendState)):
            continue  # None: unset; tables are written by the caller
        lines.append(f"{f.name} = {_toml_value(v)}")
    return lines


def dumps_scene(scene: Scene) -> str:
    """The scene as TOML text, every value written out; ``loads_scene`` reads it back to an equal scene.

    Raises
    ------
    ValueError or TypeError
        For a value no scene file can hold (an unknown light kind, a value of
        a type TOML cannot write).
    """
    out = ["# softrender scene"]
    if not scene.lights:
        out.append("lights = []")  # a top-level key: TOML wants it before the first table
    out += ["", "[render]", *_dataclass_lines(scene.render), "",
            "[render.blend]", *_dataclass_lines(scene.render.blend), "",
            *(["[render.variants]", *(f"{k} = {_toml_value(v)}" for k, v in scene.render.variants.items()), ""]
              if scene.render.variants else []),
            "[camera]", *_dataclass_lines(scene.camera), ""]
    tol = _dataclass_lines(scene.tolerance)
    if tol:
        out += ["[tolerance]", *tol, ""]
    skip_by_kind = {"ambient": ("direction", "position", "attenuation"),
                    "directional": ("position", "attenuation"), "point": ("direction",)}
    for light in scene.lights:
        if light.kind not in skip_by_kind:
            raise ValueError(f"unknown light kind {light.kind!r} (allowed: {', '.join(LIGHT_KINDS)})")
        out += ["[[lights]]", *_dataclass_lines(light, skip=skip_by_kind[light.kind]), ""]
    for obj in scene.objects:
        out += ["[[objects]]", *_dataclass_lines(obj, skip=("shape" if obj.mesh else "mesh",))]
        if obj.shape_params:
            out += ["[objects.shape_params]", *(f"{_toml_key(k)} = {_toml_value(v)}" for k, v in obj.shape_params.items())]
        if obj.params:
            out += ["[objects.params]", *(f"{_toml_key(k)} = {_toml_value(v)}" for k, v in obj.params.items())]
        for slot, spec in obj.textures.items():
            out += [f"[objects.textures.{_toml_key(slot)}]", *_dataclass_lines(spec)]
        if obj.blend is not None:
            out += ["[objects.blend]", *_dataclass_lines(obj.blend)]
        out.append("")
    return "\n".join(out)


def _toml_key(k) -> str:
    if not isinstance(k, str):
        raise TypeError(f"cannot write a {type(k).__name__} key to TOML")
    bare = k and all(c.isascii() and (c.isalnum() or c in "_-") for c in k)
    return k if bare else _toml_value(k)


def _merge(doc, base, new) -> None:
    """Bring the tomlkit table ``doc`` (the user's file) from ``base`` (what the file meant) to ``new``.

    A three-way merge keyed by name: a key whose value is the same in ``base`` and ``new`` is left exactly as
    the file has it (its spelling, its comments, or its absence when the file relied on the default); a key
    that changed is written, one that went away is removed. Tables recurse; arrays of tables recurse element
    by element while the counts agree and are replaced whole when objects or lights were added or removed.
    """
    import tomlkit

    for key in [k for k in doc if k not in new]:
        del doc[key]
    for key, value in new.items():
        old = base.get(key)
        if old == value and key in doc:
            continue
        if key not in doc:
            if old == value:
                continue  # the file left it to the default and it is still the default
            doc[key] = value
        elif isinstance(value, dict) and isinstance(old, dict) and hasattr(doc[key], "items"):
            _merge(doc[key], old, value)
        elif (isinstance(value, list) and isinstance(old, list) and len(value) == len(old) == len(doc[key])
              and all(isinstance(v, dict) for v in value) and isinstance(doc[key], tomlkit.items.AoT)):
            for item, b, v in zip(doc[key], old, value):
                _merge(item, b, v)
        else:
            doc[key] = value


def _kept_text(scene: Scene, source: str) -> str | None:
    """The file ``source`` with only what changed between its scene and ``scene`` rewritten (comments, key
    order and formatting kept), or None when that cannot be done faithfully (no tomlkit, a file that is not a
    readable scene, a merge that would not read back to ``scene``)."""
    try:
        import tomlkit
    except ImportError:
        return None
    try:
        with open(source, encoding="utf-8") as f:
            text = f.read()
        base = tomllib.loads(dumps_scene(read_scene_text(text, source)))
        new = tomllib.loads(dumps_scene(scene))
        doc = tomlkit.parse(text)
        _merge(doc, base, new)
        merged = tomlkit.dumps(doc)
        # the one contract: the file reads back to the scene being saved, else the canonical text is written
        if dumps_scene(read_scene_text(merged, source)) != dumps_scene(scene):
            return None
        return merged
    except (OSError, UnicodeDecodeError, SceneError, ValueError, TypeError, tomllib.TOMLDecodeError,
            tomlkit.exceptions.TOMLKitError):
        return None


def save_scene(scene: Scene, path: str | os.PathLike) -> None:
    """Write the scene to a TOML file (atomically: a temporary file renamed into place, mode 0666 less the
    umask, as a plain ``open`` would make it).

    Where the scene came from a file (``scene.path``, else an existing ``path``), that file's text is kept:
    only the values that changed are rewritten, so its comments, key order and omitted defaults stay (with
    tomlkit installed; otherwise, or when the file cannot be merged faithfully, the canonical
    :func:`dumps_scene` text is written). Mesh paths are written as they are, relative to the scene's
    original folder; save next to the original file to keep them valid. The text is made before anything is
    written, so a scene that cannot be dumped leaves no file behind.

    Raises
    ------
    SceneError
        When the file cannot be written (the target is left as it was).
    ValueError or TypeError
        From :func:`dumps_scene`, for a value no scene file can hold.
    """
    text = dumps_scene(scene)  # raises before anything is touched
    for source in (scene.path, path):
        if source and str(source).endswith(".toml") and os.path.isfile(source):
            kept = _kept_text(scene, str(source))
            if kept is not None:
                text = kept
            break
    try:
        atomic_write_bytes(path, text.encode())
    except OSError as e:
        raise SceneError(f"cannot be written ({e.strerror or e})", str(path)) from None
    return scene
