"""Shaders: declared once, run over whole arrays of vertices and fragments, with GLSL twins.

A shader is a small class (tinyrenderer's two methods): ``vertex`` maps every
vertex of a mesh to clip space and to its varyings, ``fragment`` maps every
fragment's interpolated varyings to RGBA. Both work on arrays, the way a GPU
runs one program over many vertices or fragments at once.

A shader declares its parameters (:class:`Param`: name, default, range) once:
the software shader reads them from the uniforms, ``glref`` hands them to the
GLSL twin ``shaders_glsl/<name>.glsl`` as uniforms of the same name, and the
viewer builds its sliders from them.

Lighting (world space, ``n`` unit normal, ``p`` the surface point)::

    lambert:  color * (ambient + sum_l light_l * max(0, n.L_l))
    blinn:    lambert + specular * sum_l light_l * max(0, n.h_l)^shininess   (only where n.L_l > 0)

with ``L = normalize(-direction)`` for directional lights,
``L = normalize(position - p)`` for point lights (whose ``light_l`` is divided
by ``c + l*d + q*d^2``), ``h = normalize(L + V)``, ``V = normalize(eye - p)``,
``light_l = color_l * intensity_l``, and ``color`` the object's base colour
times the mesh's vertex colour. The result is clamped to [0, 1]. ``*_gouraud``
shaders light each vertex and interpolate the colour, ``*_phong`` shaders
interpolate the normal and light each fragment.

The lighting runs as a compiled loop over all points (``lighting.light_points``);
the numpy functions ``lambert`` and ``blinn`` below are its slow, obvious
reference, and the tests hold the two together.
"""

from __future__ import annotations

import importlib.util
import struct
import threading
import weakref
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

import numba as nb
import numpy as np

from softrender.errors import SceneError
from softrender.pipeline.fragment import frozen
from softrender.shading.lighting import (
    BLINN,
    FRAGMENT_LIT,
    FRAGMENT_UNLIT,
    LAMBERT,
    LIGHT_DIRECTIONAL,
    LIGHT_POINT,
    light_points,
    light_table,
    with_alpha,
)
from softrender.transform import look_at, model_matrix, normal_matrix, perspective

MAX_LIGHTS = 16  # the GLSL twins size their light arrays with this
ALPHA_MODES = ("constant", "view_angle")  # the uniform alpha_mode is the index


def surface_alpha(u: dict, rgba: np.ndarray, normal: np.ndarray, world: np.ndarray) -> np.ndarray:
    """Apply the object's alpha mode to shaded RGBA (P, 4) in place and return it.

    ``constant``: the alpha as shaded. ``view_angle``: more opaque at grazing
    angles, ``1 - (1 - alpha) |n.V|`` with ``V`` the unit direction towards
    the eye (the twin of ``surface_alpha`` in ``shaders_glsl/common.glsl``).
    """
    if int(u.get("alpha_mode", 0)) == 1:
        n = _normalize(np.asarray(normal, np.float32))
        view = _normalize(u["eye"][None, :] - np.asarray(world, np.float32))
        facing = np.abs(np.einsum("ij,ij->i", n, view))
        rgba[:, 3] = np.clip(1.0 - (1.0 - rgba[:, 3]) * facing, 0.0, 1.0)
    return rgba


@dataclass(frozen=True)
class Param:
    """A declared shader parameter: a float uniform with a default and an allowed range."""

    name: str
    default: float
    min: float
    max: float
    doc: str = ""

    def clamp(self, value: float) -> float:
        return float(min(max(value, self.min), self.max))


@dataclass(frozen=True)
class Choice:
    """A declared shader choice: one of a few named options (a scene gives the name, the twin an int uniform).

    The uniform of the same name is the option's index in ``options``.
    """

    name: str
    options: tuple[str, ...]
    default: str
    doc: str = ""

    def index(self, value) -> int:
        return self.options.index(value) if value in self.options else self.options.index(self.default)


class Shader:
    """Base class of the shaders.

    Class attributes
    ----------------
    name : str
        The name scene files use, and the GLSL twin's file name.
    params : tuple of Param
        The declared parameters.
    varyings : tuple of (str, int)
        Names and widths of what ``vertex`` hands to ``fragment``, in order;
        every varying is interpolated perspective-correctly.
    """

    name: ClassVar[str] = ""
    params: ClassVar[tuple[Param, ...]] = ()
    varyings: ClassVar[tuple[tuple[str, int], ...]] = ()
    doc: ClassVar[str] = ""
    alpha_modes: ClassVar[tuple[str, ...]] = ("constant",)  # see ALPHA_MODES; "view_angle" needs a fragment normal
    choices: ClassVar[tuple[Choice, ...]] = ()   # declared choices, set by name under [objects.params]
    texture_slots: ClassVar[tuple[str, ...]] = ()  # texture slots, set under [objects.textures]
    needs_uvs: ClassVar[bool] = False            # its meshes need UVs (when it has a texture bound)
    quad: ClassVar[bool] = False                 # fragment() also gets v["quad"] (see pipeline.shade)
    # The compiled fragment function that computes what fragment() does, for the fused path (pipeline.fused):
    # lighting.FRAGMENT_UNLIT or FRAGMENT_LIT; None: fragment() on arrays only.
    fused: ClassVar[int | None] = None

    def extra_uniforms(self, scene, obj) -> dict:
        """Uniforms beyond the common ones and the declared params and choices (textures, ...); by GLSL name."""
        return {}

    def vertex(self, u: dict, mesh) -> tuple[np.ndarray, np.ndarray]:
        """Shade all vertices.

        Returns
        -------
        clip : (n, 4) float32, clip space
        varyings : (n, k) float32, the declared varyings side by side
        """
        raise NotImplementedError

    def fragment(self, u: dict, v: dict[str, np.ndarray]) -> np.ndarray:
        """Shade fragments: ``v`` maps each varying name to its (P, width) array; returns (P, 4) float32 RGBA."""
        raise NotImplementedError

    def opaque(self, u: dict) -> bool:
        """Whether every fragment this shader makes with uniforms ``u`` has alpha exactly 1."""
        return float(u["alpha"]) >= 1.0

    @property
    def varying_width(self) -> int:
        return sum(w for _, w in self.varyings)

    def split(self, packed: np.ndarray) -> dict[str, np.ndarray]:
        """The (P, k) interpolated varyings as a dict of named column blocks."""
        out, c = {}, 0
        for name, w in self.varyings:
            out[name] = packed[:, c:c + w]
            c += w
        return out


# ---------------------------------------------------------------------------
# Uniforms: what both back ends feed a shader for one object


def _bits(*groups) -> bytes:
    """The exact float64 bits of numbers and sequences of numbers, each group with its length: a cache key
    under which values are equal only when every function of them is (-0.0 and 0.0 differ, as do NaNs)."""
    flat = []
    for g in groups:
        g = (g,) if isinstance(g, (int, float, np.number)) else tuple(g)
        flat.append(len(g))
        flat.extend(g)
    return struct.pack(f"{len(flat)}d", *flat)


def _read_only(*arrays):
    for a in arrays:
        a.flags.writeable = False
    return arrays


_MEMO_LOCK = threading.Lock()  # the viewer's render worker and its interface (glref) both make uniforms


def _memo(table: dict, key, make, size: int = 64):
    """``table[key]``, made by ``make()`` on a miss; the oldest entry goes when the table holds ``size``."""
    value = table.get(key)
    if value is None:
        value = make()
        with _MEMO_LOCK:
            if len(table) >= size:
                table.pop(next(iter(table)))
            table[key] = value
    return value


# Uniforms that depend on a few numbers of the scene, made once per exact value of those numbers (``_bits``),
# kept read-only and handed out as copies (a caller may change its own): the camera's matrices, the model
# matrices of each placement, the packed lights.
_CAMERAS: dict = {}
_VIEW_PROJ: dict = {}
_PLACEMENTS: dict = {}
_LIGHTS: dict = {}


def camera_matrices(scene) -> tuple[np.ndarray, np.ndarray]:
    """(view, projection) as float64 (4, 4) (computed once per camera and size; the caller's own copies)."""
    cam = scene.camera
    w, h = scene.render.size
    view, proj = _memo(_CAMERAS, _bits(cam.eye, cam.target, cam.up, cam.fov_y, cam.near, cam.far, w, h),
                       lambda: _read_only(look_at(cam.eye, cam.target, cam.up),
                                          perspective(cam.fov_y, w / h, cam.near, cam.far)))
    return view.copy(), proj.copy()


def light_uniforms(scene) -> dict:
    """The scene's lights packed the way the GLSL twins declare them.

    ``ambient`` is the sum of all ambient lights; the others fill
    ``light_type`` (0 directional, 1 point), ``light_vector`` (the unit
    direction towards a directional light, or a point light's position),
    ``light_color`` (colour times intensity) and ``light_attenuation``.
    Computed once per set of lights; each call gets arrays of its own.
    """
    key = (tuple(light.kind for light in scene.lights),
           _bits(*(v for light in scene.lights for v in (light.color, light.intensity, light.direction,
                                                        light.position, light.attenuation))))
    packed = _memo(_LIGHTS, key, lambda: _pack_lights(scene))
    return {k: v.copy() if isinstance(v, np.ndarray) else v for k, v in packed.items()}


def _pack_lights(scene) -> dict:
    ambient = np.zeros(3, np.float32)
    types, vectors, colors, atten = [], [], [], []
    for light in scene.lights:
        c = np.asarray(light.color, np.float64) * light.intensity
        if light.kind == "ambient":
            ambient += c.astype(np.float32)
            continue
        if light.kind == "directional":
            d = -np.asarray(light.direction, np.float64)
            types.append(LIGHT_DIRECTIONAL)
            length = np.linalg.norm(d)
            if not 1e-150 < length < 1e150:  # |d|^2 would underflow or overflow: scale by the largest first
                d = d / np.abs(d).max()
                length = np.linalg.norm(d)
            vectors.append(d / length)
            atten.append((1.0, 0.0, 0.0))
        else:
            types.append(LIGHT_POINT)
            vectors.append(light.position)
            atten.append(light.attenuation)
        colors.append(c)
    n = len(types)
    if n > MAX_LIGHTS:
        raise SceneError(f"at most {MAX_LIGHTS} directional and point lights are supported, got {n}",
                         scene.path, "lights")
    pad = lambda rows: np.array(list(rows) + [(0.0, 0.0, 0.0)] * (MAX_LIGHTS - n), np.float32).reshape(MAX_LIGHTS, 3)
    return {
        "ambient": _read_only(ambient)[0],
        "light_count": n,
        "light_type": _read_only(np.array(types + [0] * (MAX_LIGHTS - n), np.int32))[0],
        "light_vector": _read_only(pad(vectors))[0],
        "light_color": _read_only(pad(colors))[0],
        "light_attenuation": _read_only(pad(atten))[0],
    }


def object_uniforms(scene, obj, view=None, proj=None, lights=None) -> dict:
    """Every uniform of ``obj``'s shader, by the GLSL name, as float32 / int32 numpy values.

    The matrices are computed in float64 and rounded to float32 once; both back
    ends use exactly these numbers.
    """
    shader = get_shader(obj.shader)
    if view is None:
        view, proj = camera_matrices(scene)
    model, normals = _memo(_PLACEMENTS, _bits(obj.translate, obj.rotate, obj.scale),
                           lambda: _model_matrices(obj.translate, obj.rotate, obj.scale), size=256)
    u = {
        "model": model.copy(),
        "view_proj": _memo(_VIEW_PROJ, (view.dtype.str, view.shape, view.tobytes(), proj.dtype.str, proj.shape,
                                        proj.tobytes()),
                           lambda: _read_only((proj @ view).astype(np.float32))[0]).copy(),
        "normal_matrix": normals.copy(),
        "eye": np.asarray(scene.camera.eye, np.float32),
        "base_color": np.asarray(obj.color, np.float32),
        "alpha": np.float32(obj.alpha),
        "alpha_mode": np.int32(ALPHA_MODES.index(obj.alpha_mode)),
    }
    u.update(lights if lights is not None else light_uniforms(scene))
    for p in shader.params:
        u[p.name] = np.float32(p.clamp(obj.params.get(p.name, p.default)))
    for c in shader.choices:
        u[c.name] = np.int32(c.index(obj.params.get(c.name, c.default)))
    u.update(shader.extra_uniforms(scene, obj))
    return u


def _model_matrices(translate, rotate, scale):
    """The model and normal matrices rounded to float32, read-only."""
    model = model_matrix(translate, rotate, scale)
    return _read_only(model.astype(np.float32), normal_matrix(model).astype(np.float32))


# ---------------------------------------------------------------------------
# Lighting models: free functions over arrays (the reference for lighting.light_points)


def _normalize(v: np.ndarray) -> np.ndarray:
    n = np.sqrt(np.einsum("ij,ij->i", v, v))[:, None]
    return v / np.maximum(n, np.float32(1e-30))


def _light_dirs(u: dict, p: np.ndarray):
    """Yield ``(L, light)`` per non-ambient light: unit directions (P, 3) towards it and its colour (P or 1, 3)."""
    for i in range(int(u["light_count"])):
        color = u["light_color"][i]
        if u["light_type"][i] == LIGHT_DIRECTIONAL:
            yield np.broadcast_to(u["light_vector"][i], p.shape), color[None, :]
        else:
            d = u["light_vector"][i][None, :] - p
            dist = np.sqrt(np.einsum("ij,ij->i", d, d))
            c, l, q = (np.float32(x) for x in u["light_attenuation"][i])
            att = np.float32(1.0) / (c + l * dist + q * dist * dist)
            yield d / np.maximum(dist, np.float32(1e-30))[:, None], color[None, :] * att[:, None]


def lambert(u: dict, n: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Diffuse irradiance factor ``ambient + sum_l light_l * max(0, n.L)``, (P, 3) float32."""
    ### BEGIN SOLUTION
    total = np.broadcast_to(u["ambient"], n.shape).copy()
    for L, light in _light_dirs(u, p):
        total += light * np.maximum(np.einsum("ij,ij->i", n, L), 0.0)[:, None]
    return total
    ### END SOLUTION


def blinn(u: dict, n: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Blinn-Phong: (diffuse factor, specular term), each (P, 3) float32."""
    ### BEGIN SOLUTION
    diffuse = np.broadcast_to(u["ambient"], n.shape).copy()
    specular = np.zeros_like(n)
    V = _normalize(u["eye"][None, :] - p)
    shininess, ks = u["shininess"], u["specular"]
    for L, light in _light_dirs(u, p):
        ndl = np.einsum("ij,ij->i", n, L)
        diffuse += light * np.maximum(ndl, 0.0)[:, None]
        ndh = np.maximum(np.einsum("ij,ij->i", n, _normalize(L + V)), 0.0)
        spec = np.where(ndl > 0.0, np.power(ndh, shininess), np.float32(0.0))
        specular += (ks * light) * spec[:, None]
    return diffuse, specular
    ### END SOLUTION


# ---------------------------------------------------------------------------
# The shaders


def common_vertex(u: dict, mesh):
    """What most vertex shaders start from: ``(world, normal, color, clip)`` per vertex, all float32.

    World positions (n, 3), unit world normals (n, 3), the unlit colour (base
    colour times vertex colour, (n, 3)) and clip positions (n, 4), computed as
    the built-in shaders (and ``common.glsl``) compute them; arrays of the
    caller's own, which it may change.
    """
    return tuple(np.array(a) for a in _vertex_common(u, mesh))


def light_directions(u: dict, p: np.ndarray):
    """Yield ``(L, light)`` per directional or point light at points ``p`` (P, 3): unit directions towards
    the light (P, 3) and the light arriving (P or 1, 3), attenuation included (numpy, for custom shaders)."""
    yield from _light_dirs(u, p)


def normalize(v: np.ndarray) -> np.ndarray:
    """Rows of ``v`` (P, 3) scaled to unit length (zero rows stay zero)."""
    return _normalize(v)


def transform_points(m: np.ndarray, xyz: np.ndarray, w) -> np.ndarray:
    """``m @ (x, y, z, w)`` for points ``xyz`` (n, 3), (n, 4) float32, as the GLSL twins compute it on llvmpipe.

    GLSL's ``mat4 * vec4`` is the sum of the columns weighted by the components,
    ``((m0 x + m1 y) + m2 z) + m3 w``, each product and sum rounded to float32
    (no fused multiply-add: checked against OpenGL's ``gl_Position`` through
    transform feedback). Doing the same here makes the clip coordinates, and
    everything set up from them, equal to OpenGL's bit for bit. ``w`` is a
    scalar 1 (``vec4(p, 1.0)``, whose last product the compiler drops) or (n,).
    :func:`transform_points_compiled` is the same in one compiled pass.
    """
    m = np.asarray(m, np.float32)
    x, y, z = xyz[:, 0:1], xyz[:, 1:2], xyz[:, 2:3]
    out = m[:, 0] * x + m[:, 1] * y
    out += m[:, 2] * z
    if np.ndim(w) == 0 and w == 1.0:
        out += m[:, 3]
    else:
        out += m[:, 3] * np.asarray(w, np.float32)[:, None]
    return out


def transform_points_compiled(m: np.ndarray, xyz: np.ndarray, w: np.ndarray) -> np.ndarray:
    """:func:`transform_points` with ``w`` (n,) float32, compiled: the same operations in the same order, each
    rounded to float32 (numba, like numpy, fuses no multiply-add), without the (n, 4) temporaries."""
    out = np.empty((len(xyz), 4), np.float32)
    _transform_points(np.ascontiguousarray(m, np.float32), frozen(np.asarray(xyz, np.float32)),
                      frozen(np.asarray(w, np.float32)), out)
    return out


@nb.njit(cache=True, nogil=True)
def _transform_points(m, xyz, w, out):
    for v in range(xyz.shape[0]):
        x, y, z, ww = xyz[v, 0], xyz[v, 1], xyz[v, 2], w[v]
        for r in range(4):
            out[v, r] = ((m[r, 0] * x + m[r, 1] * y) + m[r, 2] * z) + m[r, 3] * ww


# What the built-in vertex shaders compute from an object alone, not from the camera, per mesh: the world
# positions, normals and unlit colours stay the same while only the camera moves (an orbit in the viewer), the
# way an OpenGL program keeps its vertex buffers. Only meshes whose arrays are read-only (shapes and mesh files:
# immutable, shared) are kept, weakly (an entry goes with its mesh), under the exact bytes of the uniforms the
# values come from, a few per mesh (an object being moved makes a new entry each frame). The arrays handed
# out are read-only, so that nothing can change what the next frame reads.
_OBJECT_SPACE: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
_PER_MESH = 4


@dataclass(frozen=True)
class _ObjectSpace:
    """A mesh under one model matrix and base colour: ``world`` (n, 3), ``w`` (n,) (world's w, 1 for an affine
    model), unit ``normals`` (n, 3), ``color`` (n, 3), all float32 and read-only."""

    world: np.ndarray
    w: np.ndarray
    normals: np.ndarray
    color: np.ndarray
    extra: dict  # other arrays derived from these alone (the Phong shaders' varyings), made on first use


def _immutable(mesh) -> bool:
    return all(a is None or not a.flags.writeable for a in (mesh.positions, mesh.normals, mesh.colors))


def _object_space(u: dict, mesh) -> _ObjectSpace:
    """The world positions, unit world normals and unlit colour of ``mesh`` (cached, see ``_OBJECT_SPACE``)."""
    key = (u["model"].tobytes(), u["normal_matrix"].tobytes(), np.asarray(u["base_color"], np.float32).tobytes())
    cached = _OBJECT_SPACE.get(mesh) if _immutable(mesh) else None
    if cached is not None and key in cached:
        return cached[key]
    pos = np.asarray(mesh.positions, np.float32)
    world4 = transform_points(u["model"], pos, np.float32(1.0))
    normals = _normalize((mesh.normals @ u["normal_matrix"].T).astype(np.float32))
    color = np.broadcast_to(u["base_color"], (len(pos), 3))
    if mesh.colors is not None:
        color = color * mesh.colors
    out = _ObjectSpace(*(frozen(np.ascontiguousarray(a, np.float32))
                         for a in (world4[:, :3], world4[:, 3], normals, color)), {})
    if _immutable(mesh):
        with _MEMO_LOCK:
            cached = _OBJECT_SPACE.setdefault(mesh, {})
            if len(cached) >= _PER_MESH:
                cached.pop(next(iter(cached)))  # the oldest
            cached[key] = out
    return out


def _vertex_common(u: dict, mesh):
    """World positions, unit world normals, unlit colour (base times vertex colour), clip positions.

    The first three come from :func:`_object_space` (read-only arrays); the clip positions, which depend on the
    camera, are computed each time.
    """
    obj = _object_space(u, mesh)
    return obj.world, obj.normals, obj.color, transform_points_compiled(u["view_proj"], obj.world, obj.w)


class ColorShader(Shader):
    name = "color"
    doc = "Unlit: the base colour times the vertex colour."
    varyings = (("color", 3),)
    fused = FRAGMENT_UNLIT

    def vertex(self, u, mesh):
        _, _, color, clip = _vertex_common(u, mesh)
        return clip, color

    def fragment(self, u, v):
        return with_alpha(v["color"], np.float32(u["alpha"]))


def light(model: int, u: dict, world, normal, color) -> np.ndarray:
    """Lit, clamped colour with the shader's alpha, (P, 4) float32; ``model`` is ``LAMBERT`` or ``BLINN``."""
    blinn_ = model == BLINN
    # light_points takes writable arrays (its one signature): the cached vertex arrays are copied
    world, normal, color = (a if a.flags.writeable else np.array(a) for a in (world, normal, color))
    return light_points(model, world, normal, color, u["ambient"].astype(np.float64), light_table(u),
                        u["eye"].astype(np.float64), float(u["shininess"]) if blinn_ else 1.0,
                        float(u["specular"]) if blinn_ else 0.0, float(u["alpha"]))


def reference_light(model: int, u: dict, world, normal, color) -> np.ndarray:
    """The same as :func:`light`, with the numpy reference models."""
    n = _normalize(np.asarray(normal, np.float32))
    if model == BLINN:
        diffuse, specular = blinn(u, n, world)
        rgb = color * diffuse + specular
    else:
        rgb = color * lambert(u, n, world)
    return np.hstack([np.clip(rgb, 0.0, 1.0), np.full((len(rgb), 1), u["alpha"], np.float32)])


class _Gouraud(Shader):
    """Lit per vertex; the fragment shader passes the interpolated colour on."""

    varyings = (("color", 3),)
    model: ClassVar[int] = LAMBERT
    fused = FRAGMENT_UNLIT

    def vertex(self, u, mesh):
        world, n, color, clip = _vertex_common(u, mesh)
        return clip, np.ascontiguousarray(light(self.model, u, world, n, color)[:, :3])

    def fragment(self, u, v):
        return with_alpha(v["color"], np.float32(u["alpha"]))


class _Phong(Shader):
    """Normal interpolated, lit per fragment."""

    varyings = (("world", 3), ("normal", 3), ("color", 3))
    model: ClassVar[int] = LAMBERT
    fused = FRAGMENT_LIT  # light() is light_points, which runs lighting.light_one per fragment

    def vertex(self, u, mesh):
        world, n, color, clip = _vertex_common(u, mesh)
        extra = _object_space(u, mesh).extra
        if "phong" not in extra:  # the varyings depend on the object alone: made once per cached entry
            extra["phong"] = frozen(np.hstack([world, n, color]))
        return clip, extra["phong"]

    alpha_modes = ALPHA_MODES

    def fragment(self, u, v):
        return surface_alpha(u, light(self.model, u, v["world"], v["normal"], v["color"]), v["normal"], v["world"])


BLINN_PARAMS = (
    Param("shininess", 32.0, 1.0, 256.0, "Blinn-Phong exponent of n.h"),
    Param("specular", 0.5, 0.0, 1.0, "strength of the white specular highlight"),
)


class LambertGouraud(_Gouraud):
    name = "lambert_gouraud"
    doc = "Lambert diffuse, lit per vertex, colour interpolated."


class LambertPhong(_Phong):
    name = "lambert_phong"
    doc = "Lambert diffuse, normal interpolated, lit per fragment."


class BlinnGouraud(_Gouraud):
    name = "blinn_gouraud"
    doc = "Lambert diffuse plus Blinn specular, lit per vertex."
    params = BLINN_PARAMS
    model = BLINN


class BlinnPhong(_Phong):
    name = "blinn_phong"
    doc = "Lambert diffuse plus Blinn specular, lit per fragment."
    params = BLINN_PARAMS
    model = BLINN


# ---------------------------------------------------------------------------
# Registry

SHADERS: dict[str, Shader] = {}


def register_shader(shader: Shader | type, glsl_path=None) -> Shader:
    """Add a shader to the registry (an instance or a class); duplicate names are rejected.

    ``glsl_path`` points at its GLSL twin when it lives outside ``shaders_glsl/``.
    """
    if isinstance(shader, type):
        shader = shader()
    if not shader.name or not shader.name.isidentifier():
        raise ValueError(f"a shader needs an identifier for a name, got {shader.name!r}")
    if shader.name in SHADERS:
        raise ValueError(f"a shader named {shader.name!r} is already registered")
    if glsl_path is not None:
        shader.glsl_path = str(glsl_path)
    SHADERS[shader.name] = shader
    return shader


def get_shader(name: str) -> Shader:
    try:
        return SHADERS[name]
    except KeyError:
        raise KeyError(f"unknown shader {name!r}; valid shaders: {', '.join(SHADERS)}") from None


def unregister_shader(name: str) -> None:
    """Remove a shader from the registry (tests that register one clean up with it)."""
    SHADERS.pop(name, None)
    for path, names in list(_SHADER_MODULES.items()):
        if name in names:
            del _SHADER_MODULES[path]


_SHADER_MODULES: dict[str, tuple[str, ...]] = {}  # resolved path -> names of the shaders it registered


def load_shader_module(path) -> tuple[str, ...]:
    """Run a user's Python file that registers shaders (``softrender --shader-module FILE.py``).

    The file is imported by its path, once: loading it again returns the
    names it registered the first time. This is the only way code outside the
    package becomes a shader; a scene file only names shaders.

    Returns
    -------
    tuple of str, the names of the shaders the file registered.

    Raises
    ------
    SceneError
        When the file is missing, not a ``.py`` file, fails to import, or
        registers no shader (key ``--shader-module``).
    """
    shown = str(path)
    p = Path(path).expanduser()
    if p.suffix != ".py":
        raise SceneError("must be a Python file (FILE.py)", shown, "--shader-module")
    if not p.is_file():
        raise SceneError("no such file" if not p.exists() else "is not a file", shown, "--shader-module")
    key = str(p.resolve())
    if key in _SHADER_MODULES:
        return _SHADER_MODULES[key]
    before = set(SHADERS)
    spec = importlib.util.spec_from_file_location(f"softrender_shader_module_{len(_SHADER_MODULES)}_{p.stem}", key)
    module = importlib.util.module_from_spec(spec)
    try:
        spec.loader.exec_module(module)
    except SceneError:
        raise
    except (Exception, SystemExit) as e:  # noqa: BLE001 - a user's file: any failure is one clear line
        raise SceneError(f"cannot be loaded: {type(e).__name__}: {e}", shown, "--shader-module") from None
    names = tuple(n for n in SHADERS if n not in before)
    if not names:
        raise SceneError("registers no shader (it should call softrender.register_shader(...))", shown,
                         "--shader-module")
    _SHADER_MODULES[key] = names
    return names


for _cls in (ColorShader, LambertGouraud, BlinnGouraud, LambertPhong, BlinnPhong):
    register_shader(_cls)
