"""The scene model: plain, editable dataclasses, read strictly from TOML and written back.

Both back ends render a :class:`Scene`; nothing in here knows how. Every key a
scene file may hold is documented in ``scenes/README.md``. Parsing is strict
(pbrt-v4's ``ReportUnused``): an unknown key, a value of the wrong type or out
of range is a :class:`~softrender.errors.SceneError` naming the file, the key
and what is allowed.

Conventions
-----------
- World space is right-handed; the camera follows ``gluLookAt`` and
  ``gluPerspective`` with ``aspect = width / height``.
- An object's model matrix is ``M = T * Rz * Ry * Rx * S`` (column vectors),
  rotations in degrees.
- Colours are linear floats in [0, 1].
"""

from __future__ import annotations

import math
import os
import tomllib
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from softrender.scene.blend import EQUATIONS, FACTORS, BlendState
from softrender.errors import SceneError

CULL_MODES = ("none", "back", "front")
RENDER_MODES = ("fill", "line")
LIGHT_KINDS = ("ambient", "directional", "point")
TEXTURE_FILTERS = ("nearest", "linear", "linear_mipmap_linear")
TEXTURE_WRAPS = ("repeat", "mirrored_repeat", "clamp_to_edge")


@dataclass
class Camera:
    """A pinhole camera: ``gluLookAt(eye, target, up)`` and ``gluPerspective(fov_y, aspect, near, far)``."""

    eye: tuple[float, float, float] = (0.0, -1.2, 3.4)
    target: tuple[float, float, float] = (0.0, 0.0, 0.0)
    up: tuple[float, float, float] = (0.0, 0.0, 1.0)
    fov_y: float = 45.0
    near: float = 0.1
    far: float = 20.0


@dataclass
class Light:
    """A light source.

    ``ambient`` lights add ``color * intensity`` everywhere; ``directional``
    lights travel along ``direction`` (from the light into the scene); ``point``
    lights sit at ``position`` and are attenuated by
    ``1 / (c + l * d + q * d**2)`` with ``attenuation = (c, l, q)``, by default
    ``(1, 0, 0)``: no attenuation.
    """

    kind: str = "directional"
    color: tuple[float, float, float] = (1.0, 1.0, 1.0)
    intensity: float = 1.0
    direction: tuple[float, float, float] = (-0.3, -0.5, -0.8)
    position: tuple[float, float, float] = (0.0, 0.0, 5.0)
    attenuation: tuple[float, float, float] = (1.0, 0.0, 0.0)


@dataclass
class TextureSpec:
    """An image an object's shader samples, and how (see ``softrender.shading.texture``).

    ``path`` is relative to the scene file; None takes the image from the
    mesh file's material (OBJ ``map_Kd``, glTF ``baseColorTexture`` and
    ``normalTexture``).
    """

    path: str | None = None
    filter: str = "linear_mipmap_linear"  # one of TEXTURE_FILTERS
    wrap: str = "repeat"                  # one of TEXTURE_WRAPS


@dataclass
class Object:
    """One drawable: a built-in shape or a part of a mesh file, a shader and its parameters.

    Exactly one of ``shape`` and ``mesh`` is set. ``mesh`` is a path relative
    to the scene file; ``part`` picks one mesh of a file holding several (None:
    all of them).
    """

    shape: str | None = "cube"
    mesh: str | None = None
    part: int | None = None
    shape_params: dict[str, Any] = field(default_factory=dict)
    name: str = ""
    shader: str = "lambert_phong"
    color: tuple[float, float, float] = (0.8, 0.8, 0.8)
    alpha: float = 1.0
    alpha_mode: str = "constant"     # "constant" | "view_angle" (more opaque at grazing angles)
    translate: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rotate: tuple[float, float, float] = (0.0, 0.0, 0.0)
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0)
    params: dict[str, float] = field(default_factory=dict)  # a declared choice holds its string
    textures: dict[str, TextureSpec] = field(default_factory=dict)  # texture slot -> image and sampling
    visible: bool = True
    blend: BlendState | None = None  # overrides the scene's blend state
    render_order: int = 0            # bsp: objects are drawn by render_order, then far to near


@dataclass
class Tolerance:
    """How far the software image may be from OpenGL's (dEQP-style threshold comparison).

    ``None`` fields take the defaults of the scene's kind (see
    :func:`softrender.compare.default_tolerance`): flat unlit scenes must match
    coverage except for 0.01 % of the pixels and colours within 1/255; lit
    scenes within 2/255 on 99.9 % of the pixels and no more than 0.01 % beyond
    8/255; line scenes compare with dEQP's one-pixel line tolerance.
    """

    color: int | None = None              # per-channel threshold, in 1/255
    within: float | None = None           # fraction of pixels that must be within `color`
    outlier: int | None = None            # per-channel threshold of an outlier, in 1/255
    outlier_fraction: float | None = None  # most pixels allowed beyond `outlier`
    coverage_fraction: float | None = None  # most pixels allowed whose coverage differs


@dataclass
class RenderState:
    """Frame-wide render state."""

    size: tuple[int, int] = (800, 600)
    clear_color: tuple[float, float, float, float] = (0.95, 0.95, 0.95, 1.0)
    cull: str = "none"
    mode: str = "fill"
    transparency: str = "ordered"
    depth_test: bool = True
    depth_write: bool = True  # for blended fragments
    peel_layers: int = 0      # depth peeling passes; 0: until no fragment is peeled
    blend: BlendState = field(default_factory=BlendState)
    variants: dict[str, str] = field(default_factory=dict)  # variation point -> algorithm; unset: the default


def default_lights() -> list[Light]:
    """The lights a scene without a ``lights`` key gets: ambient 0.15 and one directional light 0.85."""
    return [
        Light(kind="ambient", color=(0.15, 0.15, 0.15)),
        Light(kind="directional", direction=(-0.3, -0.5, -0.8), color=(0.85, 0.85, 0.85)),
    ]


@dataclass
class Scene:
    """Everything both back ends need to draw one frame.

    ``path`` is the file the scene came from (mesh paths are relative to its
    folder); None for scenes built in code, whose mesh paths are then relative
    to the working directory.
    """

    render: RenderState = field(default_factory=RenderState)
    camera: Camera = field(default_factory=Camera)
    lights: list[Light] = field(default_factory=default_lights)
    objects: list[Object] = field(default_factory=list)
    tolerance: Tolerance = field(default_factory=Tolerance)
    path: str | None = None

    @property
    def base_dir(self) -> Path:
        return Path(self.path).parent if self.path else Path.cwd()

    def with_size(self, width: int, height: int) -> "Scene":
        """A copy of the scene rendered at another size."""
        return replace(self, render=replace(self.render, size=(int(width), int(height))))


# ---------------------------------------------------------------------------
# Strict reading


class _Table:
    """One TOML table being read: every key must be taken, the rest is an error."""

    def __init__(self, data: Any, file: str | None, key: str):
        if not isinstance(data, dict):
            raise SceneError(f"must be a table, got {_kind(data)}", file, key or None)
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

    def table(self, name: str) -> "_Table":
        return _Table(self.data.pop(name, {}), self.file, self._k(name))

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
            raise SceneError(f"must be {what}, got {_show(v)}", self.file, key)
        return tuple(_check_number(x, self.file, key, lo, hi, integer=integer) for x in v)

    def choice(self, name, default, allowed):
        if name not in self.data:
            return default
        v = self.data.pop(name)
        if not isinstance(v, str) or v not in allowed:
            raise SceneError(f"must be one of {', '.join(map(repr, allowed))}, got {_show(v)}", self.file, self._k(name))
        return v

    def string(self, name, default):
        if name not in self.data:
            return default
        v = self.data.pop(name)
        if not isinstance(v, str):
            raise SceneError(f"must be a string, got {_show(v)}", self.file, self._k(name))
        return v

    def boolean(self, name, default):
        if name not in self.data:
            return default
        v = self.data.pop(name)
        if not isinstance(v, bool):
            raise SceneError(f"must be true or false, got {_show(v)}", self.file, self._k(name))
        return v

    def finish(self, allowed: list[str] | tuple[str, ...] = ()):
        """Reject whatever keys were not taken."""
        if self.data:
            name = sorted(self.data)[0]
            hint = f" (allowed here: {', '.join(allowed)})" if allowed else ""
            raise SceneError(f"unknown key{hint}", self.file, self._k(name))


def _kind(v) -> str:
    return {dict: "a table", list: "a list", str: "a string", bool: "a boolean"}.get(type(v), type(v).__name__)


def _show(v) -> str:
    s = repr(v)
    return s if len(s) <= 60 else s[:57] + "..."


def _check_number(v, file, key, lo=-math.inf, hi=math.inf, lo_open=False, hi_open=False, integer=False):
    ok_type = isinstance(v, int) if integer else isinstance(v, (int, float))
    if isinstance(v, bool) or not ok_type:
        raise SceneError(f"must be {'an integer' if integer else 'a number'}, got {_show(v)}", file, key)
    # TOML integers are unbounded in tomllib; math.isfinite(10**400) would overflow
    if isinstance(v, float) and not math.isfinite(v):
        raise SceneError(f"must be finite, got {v!r}", file, key)
    bad = (v <= lo if lo_open else v < lo) or (v >= hi if hi_open else v > hi)
    if bad:
        raise SceneError(f"must be {_range(lo, hi, lo_open, hi_open)}, got {_show(v)}", file, key)
    if integer:
        return int(v)
    try:
        return float(v)
    except OverflowError:
        raise SceneError(f"must be a finite number, got an integer too large for a float ({_show(v)})",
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


RENDER_KEYS = ("size", "clear_color", "cull", "mode", "transparency", "depth_test", "depth_write", "peel_layers",
               "blend", "variants")
BLEND_KEYS = ("src", "dst", "src_alpha", "dst_alpha", "equation", "equation_alpha", "color")
CAMERA_KEYS = ("eye", "target", "up", "fov_y", "near", "far")
# The camera's number ranges, (lo, hi, lo_open, hi_open): read by the reader below and by the viewer's widgets.
CAMERA_RANGES = {"fov_y": (0.0, 180.0, True, True), "near": (0.0, math.inf, True, False)}
LIGHT_KEYS = ("kind", "color", "intensity", "direction", "position", "attenuation")
OBJECT_KEYS = ("name", "shape", "mesh", "part", "shape_params", "shader", "color", "alpha", "alpha_mode", "blend",
               "render_order",
               "translate", "rotate", "scale", "params", "textures", "visible")
TEXTURE_KEYS = ("path", "filter", "wrap")
TOLERANCE_KEYS = ("color", "within", "outlier", "outlier_fraction", "coverage_fraction")
TOP_KEYS = ("render", "camera", "lights", "objects", "tolerance")


def _read_blend(t: _Table, base: BlendState) -> BlendState:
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


def _read_variants(t: _Table) -> dict[str, str]:
    from softrender.algorithms import variants

    chosen = {p: t.choice(p, None, tuple(variants.names(p))) for p in variants.POINTS}
    t.finish(variants.POINTS)
    return {p: v for p, v in chosen.items() if v is not None}


def _read_render(t: _Table) -> RenderState:
    from softrender.transparency.methods import METHODS

    d = RenderState()
    r = RenderState(
        size=t.vector("size", d.size, 2, lo=1, hi=16384, integer=True),
        clear_color=t.vector("clear_color", d.clear_color, 4, lo=0.0, hi=1.0),
        cull=t.choice("cull", d.cull, CULL_MODES),
        mode=t.choice("mode", d.mode, RENDER_MODES),
        transparency=t.choice("transparency", d.transparency, tuple(METHODS)),
        depth_test=t.boolean("depth_test", d.depth_test),
        depth_write=t.boolean("depth_write", d.depth_write),
        peel_layers=t.number("peel_layers", d.peel_layers, 0, 1024, integer=True),
        blend=_read_blend(t.table("blend"), d.blend),
        variants=_read_variants(t.table("variants")),
    )
    t.finish(RENDER_KEYS)
    return r


def _read_camera(t: _Table) -> Camera:
    d = Camera()
    c = Camera(
        eye=t.vector("eye", d.eye, 3),
        target=t.vector("target", d.target, 3),
        up=t.vector("up", d.up, 3),
        fov_y=t.number("fov_y", d.fov_y, *CAMERA_RANGES["fov_y"]),
        near=t.number("near", d.near, *CAMERA_RANGES["near"]),
        far=t.number("far", d.far),
    )
    if c.far <= c.near:
        raise t.error("far", f"must be greater than near ({c.near:g}), got {c.far:g}")
    view = [e - g for e, g in zip(c.eye, c.target)]
    if math.hypot(*view) == 0.0:
        raise t.error("target", "must differ from eye")
    cross = (view[1] * c.up[2] - view[2] * c.up[1], view[2] * c.up[0] - view[0] * c.up[2],
             view[0] * c.up[1] - view[1] * c.up[0])
    if math.hypot(*cross) <= 1e-12 * math.hypot(*view) * max(math.hypot(*c.up), 1e-300):
        raise t.error("up", "must not be zero or parallel to the view direction (eye - target)")
    t.finish(CAMERA_KEYS)
    return c


def _read_light(t: _Table) -> Light:
    kind = t.choice("kind", None, LIGHT_KINDS)
    if kind is None:
        raise t.error("kind", f"is required: one of {', '.join(map(repr, LIGHT_KINDS))}")
    d = Light()
    light = Light(kind=kind, color=t.vector("color", d.color, 3, lo=0.0),
                  intensity=t.number("intensity", 1.0, lo=0.0))
    if kind == "directional":
        light.direction = t.vector("direction", d.direction, 3)
        length = math.hypot(*light.direction)
        if not (length > 0.0 and all(math.isfinite(c / length) for c in light.direction)):
            raise t.error("direction", "must not be the zero vector")
    if kind == "point":
        light.position = t.vector("position", d.position, 3)
        light.attenuation = t.vector("attenuation", d.attenuation, 3, lo=0.0)
        if light.attenuation[0] == 0.0 and light.attenuation[1] == 0.0 and light.attenuation[2] == 0.0:
            raise t.error("attenuation", "must not be all zero (it divides the light)")
    allowed = {"ambient": ("kind", "color", "intensity"),
               "directional": ("kind", "color", "intensity", "direction"),
               "point": ("kind", "color", "intensity", "position", "attenuation")}[kind]
    t.finish(allowed)
    return light


def _read_object(t: _Table) -> Object:
    from softrender.shading.shaders import get_shader  # the shader registry validates names and params

    shape = t.string("shape", None)
    mesh = t.string("mesh", None)
    if (shape is None) == (mesh is None):
        raise t.error("shape", "exactly one of 'shape' (a built-in shape) and 'mesh' (a file) must be given")
    part = t.number("part", None, lo=0, integer=True)
    if part is not None and mesh is None:
        raise t.error("part", "only applies to 'mesh' objects")
    shape_params = t.raw("shape_params", {})
    if not isinstance(shape_params, dict):
        raise t.error("shape_params", f"must be a table, got {_kind(shape_params)}")
    if shape_params and shape is None:
        raise t.error("shape_params", "only applies to 'shape' objects")
    if shape is not None:
        from softrender.scene.shapes import SHAPES, make_shape

        if shape not in SHAPES:
            raise t.error("shape", f"unknown shape {shape!r} (valid shapes: {', '.join(sorted(SHAPES))})")
        make_shape(shape, shape_params, file=t.file, key=t._k("shape_params"))  # cached: built once
    d = Object()
    shader_name = t.string("shader", d.shader)
    try:
        shader = get_shader(shader_name)
    except KeyError as e:
        raise t.error("shader", e.args[0]) from None
    params_t = t.table("params")
    params = {}
    declared = {p.name: p for p in shader.params}
    choices = {c.name: c for c in getattr(shader, "choices", ())}
    for name in list(params_t.data):  # in the file's order, so that dumping again gives the same text
        if name in declared:
            p = declared[name]
            params[name] = params_t.number(name, p.default, p.min, p.max)
        elif name in choices:
            params[name] = params_t.choice(name, choices[name].default, choices[name].options)
    params_t.finish([*declared, *choices] or ["(this shader has no parameters)"])
    textures = _read_textures(t.table("textures"), shader) if t.has("textures") else {}
    obj = Object(
        shape=shape, mesh=mesh, part=part, shape_params=dict(shape_params),
        name=t.string("name", ""), shader=shader_name,
        color=t.vector("color", d.color, 3, lo=0.0, hi=1.0),
        alpha=t.number("alpha", 1.0, 0.0, 1.0),
        alpha_mode=t.choice("alpha_mode", "constant", shader.alpha_modes),
        translate=t.vector("translate", d.translate, 3),
        rotate=t.vector("rotate", d.rotate, 3),
        scale=t.vector("scale", d.scale, 3, allow_scalar=True),
        params=params, textures=textures, visible=t.boolean("visible", True),
        # a whole blend state of its own: keys it leaves out take the defaults, as in [render.blend]
        blend=_read_blend(t.table("blend"), BlendState()) if t.has("blend") else None,
        render_order=t.number("render_order", 0, integer=True),
    )
    if any(s == 0.0 for s in obj.scale):
        raise t.error("scale", f"must not be zero, got {list(obj.scale)}")
    t.finish(OBJECT_KEYS)
    return obj


def _read_textures(t: _Table, shader) -> dict[str, TextureSpec]:
    """``[objects.textures]``: per slot the shader declares, a path string or a table of TEXTURE_KEYS."""
    slots = tuple(getattr(shader, "texture_slots", ()))
    out = {}
    for slot in list(t.data):
        if slot not in slots:
            continue
        v = t.data[slot]
        if isinstance(v, str):
            out[slot] = TextureSpec(path=t.string(slot, None))
            if not out[slot].path:
                raise t.error(slot, "must not be empty: a path to an image file, relative to this scene file")
            continue
        if not isinstance(v, dict):
            raise t.error(slot, f"must be a path (a string) or a table with {', '.join(TEXTURE_KEYS)}, got {_show(v)}")
        s = t.table(slot)
        d = TextureSpec()
        out[slot] = TextureSpec(path=s.string("path", None), filter=s.choice("filter", d.filter, TEXTURE_FILTERS),
                                wrap=s.choice("wrap", d.wrap, TEXTURE_WRAPS))
        if out[slot].path == "":
            raise s.error("path", "must not be empty: a path to an image file, relative to this scene file")
        s.finish(TEXTURE_KEYS)
    t.finish(slots or [f"(the {shader.name} shader samples no textures)"])
    return out


def _read_tolerance(t: _Table) -> Tolerance:
    tol = Tolerance(
        color=t.number("color", None, 0, 255, integer=True),
        within=t.number("within", None, 0.0, 1.0),
        outlier=t.number("outlier", None, 0, 255, integer=True),
        outlier_fraction=t.number("outlier_fraction", None, 0.0, 1.0),
        coverage_fraction=t.number("coverage_fraction", None, 0.0, 1.0),
    )
    t.finish(TOLERANCE_KEYS)
    return tol


def parse_scene(data: dict, file: str | None = None, expand_parts: bool = True) -> Scene:
    """Build a :class:`Scene` from parsed TOML, checking every key.

    Parameters
    ----------
    data : dict
        The TOML document.
    file : str or None
        Where it came from: named in errors, and mesh paths are relative to it.
    expand_parts : bool
        Replace an object whose mesh file holds several meshes by one object
        per mesh (``part = i``), so each can be selected and edited.
    """
    top = _Table(data, file, "")
    scene = Scene(path=None if file is None else str(file))
    scene.render = _read_render(top.table("render"))
    scene.camera = _read_camera(top.table("camera"))
    if top.has("lights"):
        lights = top.raw("lights")
        if not isinstance(lights, list):
            raise SceneError("must be an array of tables ([[lights]])", file, "lights")
        scene.lights = [_read_light(_Table(x, file, f"lights[{i}]")) for i, x in enumerate(lights)]
        from softrender.shading.shaders import MAX_LIGHTS  # the GLSL twins size their light arrays with it

        n = sum(light.kind != "ambient" for light in scene.lights)
        if n > MAX_LIGHTS:
            raise SceneError(f"at most {MAX_LIGHTS} directional and point lights are allowed (ambient lights do "
                             f"not count), got {n}", file, "lights")
    objects = top.raw("objects", [])
    if not isinstance(objects, list):
        raise SceneError("must be an array of tables ([[objects]])", file, "objects")
    scene.objects = [_read_object(_Table(x, file, f"objects[{i}]")) for i, x in enumerate(objects)]
    scene.tolerance = _read_tolerance(top.table("tolerance"))
    top.finish(TOP_KEYS)

    # Resolve the geometry now, so that a bad shape or mesh file is reported at load time.
    from softrender.scene.geometry import object_meshes

    expanded = []
    from softrender.shading.materials import check_object_inputs

    for i, obj in enumerate(scene.objects):
        meshes = object_meshes(scene, obj, key=f"objects[{i}]")
        check_object_inputs(scene, obj, meshes, key=f"objects[{i}]")  # UVs, images: reported at load time
        if expand_parts and obj.mesh is not None and obj.part is None and len(meshes) > 1:
            expanded += [replace(obj, part=j, name=obj.name or m.name, params=dict(obj.params),
                                 shape_params=dict(obj.shape_params),
                                 textures={k: replace(v) for k, v in obj.textures.items()})
                         for j, m in enumerate(meshes)]
        else:
            expanded.append(obj)
    scene.objects = expanded
    return scene


def load_scene(path: str | os.PathLike) -> Scene:
    """Read a scene file (TOML, see ``scenes/README.md``)."""
    path = str(path)
    try:
        with open(path, "rb") as f:
            data = tomllib.load(f)
    except FileNotFoundError:
        raise SceneError("no such scene file", path) from None
    except IsADirectoryError:
        raise SceneError("is a directory, not a scene file", path) from None
    except PermissionError:
        raise SceneError("cannot be read (permission denied)", path) from None
    except OSError as e:
        raise SceneError(f"cannot be read ({e.strerror or e})", path) from None
    except UnicodeDecodeError as e:
        raise SceneError(f"is not UTF-8 text: {e.reason}", path) from None
    except tomllib.TOMLDecodeError as e:
        raise SceneError(f"malformed TOML: {e}", path) from None
    return parse_scene(data, path)


def loads_scene(text: str, file: str | None = None) -> Scene:
    """Read a scene from TOML text."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise SceneError(f"malformed TOML: {e}", file) from None
    return parse_scene(data, file)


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


def save_scene(scene: Scene, path: str | os.PathLike) -> None:
    """Write the scene to a TOML file (atomically: a temporary file renamed into place).

    Mesh paths are written as they are, relative to the scene's original folder;
    save next to the original file to keep them valid. The text is made before
    anything is written, so a scene that cannot be dumped leaves no file behind.

    Raises
    ------
    SceneError
        When the file cannot be written (the target is left as it was).
    ValueError or TypeError
        From :func:`dumps_scene`, for a value no scene file can hold.
    """
    from softrender.image_io import atomic_write_bytes

    data = dumps_scene(scene).encode()
    try:
        atomic_write_bytes(path, data)
    except OSError as e:
        raise SceneError(f"cannot be written ({e.strerror or e})", str(path)) from None
