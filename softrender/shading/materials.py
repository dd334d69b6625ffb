"""Materials: the textured shader, tangent frames, and reflectance models beyond Blinn-Phong.

Shaders registered here (each with its GLSL twin in ``shaders_glsl/``):

``texture``
    Base colour ``color * vertex colour * texture(base, uv)`` (RGB; the
    texel's alpha multiplies ``alpha``), lit by the model the object picks
    with the declared choice ``lighting``: ``"unlit"``, ``"lambert"`` or
    ``"blinn"`` (the formulas of ``shading``). ``uv = mesh uv * uv_scale +
    uv_offset`` per vertex, interpolated perspective-correctly like every
    varying; sampling follows ``softrender.shading.texture`` (OpenGL's rules,
    llvmpipe's level of detail from the 2 x 2 quad). With a ``normal``
    texture, the normal is mapped in tangent space::

        n = normalize(N);  t = normalize(T - n (n.T));  b = sign(w) cross(n, t)
        m = 2 texel(normal).rgb - 1;  m.xy *= normal_scale
        n' = normalize(m.x t + m.y b + m.z n)

    with ``T, w`` the interpolated world tangent and handedness (tangents from
    the file when the mesh has them, else from the UVs: :func:`vertex_tangents`).
``oren_nayar``
    Oren and Nayar's rough diffuse model (1994), the "qualitative" simplified
    form in vector form (``lighting.oren_nayar_factor``)::

        color * (ambient + sum_l light_l (n.L) (A + B max(0, L.V - (n.L)(n.V)) / max(n.L, n.V)))
        A = 1 - 0.5 s^2 / (s^2 + 0.33),   B = 0.45 s^2 / (s^2 + 0.09),   s = sigma

    At ``sigma = 0`` it is Lambert exactly (bit for bit in software).
``cook_torrance``
    ``color * (ambient + (1 - ks) sum_l light_l (n.L)) + ks sum_l light_l (n.L) pi D F G / (4 (n.L)(n.V))``
    with Beckmann's ``D = exp(-tan^2 a / m^2) / (pi m^2 cos^4 a)`` (``cos a =
    n.h``, ``m = roughness``), Schlick's ``F = f0 + (1 - f0)(1 - v.h)^5`` and
    Cook and Torrance's ``G = min(1, 2 (n.h)(n.v) / (v.h), 2 (n.h)(n.l) / (v.h))``,
    ``ks = specular``; the specular part only where n.L > 0 and n.V > 0.

The numpy functions at the end are the slow references (and the full
Oren-Nayar model the simplified one is measured against).
"""

from __future__ import annotations

import weakref
from pathlib import Path

import numpy as np

from softrender.errors import SceneError
from softrender.scene.geometry import object_meshes
from softrender.shading.lighting import BLINN, COOK_TORRANCE, LAMBERT, OREN_NAYAR, brdf_points, light_table, with_alpha
from softrender.shading.shaders import (
    ALPHA_MODES,
    BLINN_PARAMS,
    Choice,
    Param,
    Shader,
    _light_dirs,
    _normalize,
    _Phong,
    _vertex_common,
    get_shader,
    light,
    register_shader,
    surface_alpha,
)
from softrender.shading.texture import BoundTexture, Sampler, load_texture, sample

TEXTURE_UNIT0 = 4  # GL texture unit of the first slot (units 0-3 are left to other passes, e.g. depth peeling)
UNLIT, LIT_LAMBERT, LIT_BLINN = 0, 1, 2


# ---------------------------------------------------------------------------
# Tangent frames


def vertex_tangents(positions, normals, uvs, indices) -> np.ndarray:
    """Per-vertex tangent frames from the UVs: (n, 4) float32, unit tangent and handedness +-1.

    Per triangle (Lengyel): with edges ``e1, e2`` and UV differences
    ``(du1, dv1), (du2, dv2)``, ``r = du1 dv2 - du2 dv1``, the directions of
    increasing u and v are ``T = (e1 dv2 - e2 dv1) / r`` and
    ``B = (e2 du1 - e1 du2) / r``. Each vertex sums its triangles' unit ``T``
    and ``B`` weighted by the triangle's area (triangles with ``r = 0`` are
    skipped), then ``T`` is made orthogonal to the normal (Gram-Schmidt) and
    ``w = sign((n x T) . B)``. A vertex left without a tangent gets any unit
    vector perpendicular to its normal, ``w = 1``.
    """
    p = np.asarray(positions, np.float64)
    n = np.asarray(normals, np.float64)
    uv = np.asarray(uvs, np.float64)
    f = np.asarray(indices, np.int64)
    e1, e2 = p[f[:, 1]] - p[f[:, 0]], p[f[:, 2]] - p[f[:, 0]]
    d1, d2 = uv[f[:, 1]] - uv[f[:, 0]], uv[f[:, 2]] - uv[f[:, 0]]
    r = d1[:, 0] * d2[:, 1] - d2[:, 0] * d1[:, 1]
    area = 0.5 * np.linalg.norm(np.cross(e1, e2), axis=1)
    ok = np.abs(r) > 1e-20
    rs = np.where(ok, 1.0 / np.where(ok, r, 1.0), 0.0)[:, None]
    T = (e1 * d2[:, 1:2] - e2 * d1[:, 1:2]) * rs
    B = (e2 * d1[:, 0:1] - e1 * d2[:, 0:1]) * rs
    unit = lambda a: a / np.maximum(np.linalg.norm(a, axis=1, keepdims=True), 1e-300)
    T, B = unit(T) * area[:, None], unit(B) * area[:, None]
    t_sum, b_sum = np.zeros_like(p), np.zeros_like(p)
    for k in range(3):
        np.add.at(t_sum, f[:, k], T)
        np.add.at(b_sum, f[:, k], B)
    t = t_sum - n * np.einsum("ij,ij->i", n, t_sum)[:, None]
    length = np.linalg.norm(t, axis=1)
    bad = length <= 1e-12 * np.maximum(np.linalg.norm(t_sum, axis=1), 1e-300)
    bad |= length == 0
    if bad.any():  # any perpendicular: n x (the axis least aligned with n)
        axis = np.eye(3)[np.argmin(np.abs(n[bad]), axis=1)]
        t[bad] = np.cross(n[bad], axis)
        length[bad] = np.linalg.norm(t[bad], axis=1)
    t = t / np.maximum(length, 1e-300)[:, None]
    w = np.where(np.einsum("ij,ij->i", np.cross(n, t), b_sum) < 0.0, -1.0, 1.0)
    return np.hstack([t, w[:, None]]).astype(np.float32)


_TANGENTS: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


def tangents_of(mesh) -> np.ndarray:
    """The mesh's tangent frames (n, 4) float32: its own (from the file), else :func:`vertex_tangents` (cached)."""
    if mesh.tangents is not None:
        return mesh.tangents
    t = _TANGENTS.get(mesh)
    if t is None:
        if mesh.uvs is None:
            raise SceneError(f"mesh {mesh.name!r} has no texture coordinates (UVs), so it has no tangent frames")
        t = vertex_tangents(mesh.positions, mesh.normals, mesh.uvs, mesh.indices)
        t.flags.writeable = False
        _TANGENTS[mesh] = t
    return t


# ---------------------------------------------------------------------------
# Which images an object's shader samples


def _object_key(scene, obj) -> str:
    for i, o in enumerate(scene.objects):
        if o is obj:
            return f"objects[{i}]"
    return "object"


def object_textures(scene, obj, meshes=None, key=None) -> dict[str, BoundTexture]:
    """The textures ``obj``'s shader samples, by slot (slots without an image are absent).

    A slot's image is the scene's ``[objects.textures]`` path (relative to the
    scene file), else the first of the object's meshes whose material has one.

    Raises
    ------
    SceneError
        A missing, unreadable or unsupported image, or a slot given only
        sampling settings when the mesh has no image of its own.
    """
    shader = get_shader(obj.shader)
    if not shader.texture_slots:
        return {}
    key = key or _object_key(scene, obj)
    if meshes is None:
        meshes = object_meshes(scene, obj, key=key)
    out = {}
    for slot in shader.texture_slots:
        spec = obj.textures.get(slot)
        sampler = Sampler(spec.filter, spec.wrap) if spec is not None else Sampler()
        where = f"{key}.textures.{slot}"
        if spec is not None and spec.path:
            p = Path(spec.path).expanduser()
            tex = load_texture(p if p.is_absolute() else scene.base_dir / p, scene.path, where)
        else:
            tex = next((m.textures[slot] for m in meshes if m.textures and slot in m.textures), None)
            if tex is None and spec is not None:
                raise SceneError(f"no path given, and the mesh has no {slot} texture of its own in its material",
                                 scene.path, where)
        if tex is not None:
            out[slot] = BoundTexture(tex, sampler)
    return out


def check_object_inputs(scene, obj, meshes, key: str) -> None:
    """What the object's shader needs from its meshes and images, checked when the scene loads.

    Raises
    ------
    SceneError
        A bad image (key ``KEY.textures.SLOT``), or a mesh without UVs when
        the shader ``needs_uvs`` and has a texture to sample (key ``KEY.mesh``
        or ``KEY.shape``).
    """
    shader = get_shader(obj.shader)
    textures = object_textures(scene, obj, meshes, key)
    if shader.needs_uvs and textures:
        for mesh in meshes:
            if mesh.uvs is None:
                what = (f"mesh file {obj.mesh!r}" + (f" (part {mesh.name!r})" if len(meshes) > 1 else "")
                        if obj.mesh is not None else f"shape {obj.shape!r}")
                raise SceneError(f"{what} has no texture coordinates (UVs), which the {shader.name!r} shader needs "
                                 f"to sample its {' and '.join(textures)} texture", scene.path,
                                 f"{key}.mesh" if obj.mesh is not None else f"{key}.shape")


# ---------------------------------------------------------------------------
# The shaders


def perturb_normal(normal, tangent, texel_rgb, scale) -> np.ndarray:
    """Tangent-space normal mapping (see the module docstring): unit normals (P, 3) float32."""
    n = _normalize(np.asarray(normal, np.float32))
    t = np.asarray(tangent[:, :3], np.float32)
    t = _normalize(t - n * np.einsum("ij,ij->i", n, t)[:, None])
    b = np.cross(n, t) * np.where(tangent[:, 3:4] < 0.0, np.float32(-1.0), np.float32(1.0))
    m = texel_rgb * np.float32(2.0) - np.float32(1.0)
    mx, my = m[:, 0:1] * np.float32(scale), m[:, 1:2] * np.float32(scale)
    return _normalize(t * mx + b * my + n * m[:, 2:3]).astype(np.float32)


def _quad(v, name):
    q = v.get("quad")
    return None if q is None else tuple(x[name] for x in q)


class TextureShader(Shader):
    name = "texture"
    doc = ("Base colour from the `base` image, lit by the `lighting` choice (unlit, Lambert or Blinn-Phong), "
           "optional tangent-space `normal` map.")
    params = BLINN_PARAMS + (
        Param("uv_scale", 1.0, -64.0, 64.0, "multiplies the mesh's UVs (per vertex)"),
        Param("uv_offset", 0.0, -64.0, 64.0, "added to both UV coordinates after uv_scale"),
        Param("normal_scale", 1.0, 0.0, 4.0, "scales the normal map's tangent-plane components"),
    )
    choices = (Choice("lighting", ("unlit", "lambert", "blinn"), "blinn",
                      "lighting model: unlit, Lambert diffuse, or Lambert plus Blinn specular (shininess, specular)"),)
    texture_slots = ("base", "normal")
    needs_uvs = True  # when it has a texture to sample
    alpha_modes = ALPHA_MODES
    quad = True
    varyings = (("world", 3), ("normal", 3), ("color", 3), ("uv", 2), ("tangent", 4))

    def extra_uniforms(self, scene, obj) -> dict:
        bound = object_textures(scene, obj)
        u = {"textures": bound,
             "tangent_sign": np.float32(1.0 if np.prod(np.asarray(obj.scale, np.float64)) > 0 else -1.0)}
        for i, slot in enumerate(self.texture_slots):
            u[f"{slot}_map"] = np.int32(TEXTURE_UNIT0 + i)
            u[f"has_{slot}_map"] = np.int32(slot in bound)
        return u

    def opaque(self, u) -> bool:
        base = u.get("textures", {}).get("base")
        return float(u["alpha"]) >= 1.0 and (base is None or base.texture.opaque)

    def vertex(self, u, mesh):
        if mesh.uvs is None and u["textures"]:
            raise SceneError(f"mesh {mesh.name!r} has no texture coordinates (UVs), which the {self.name!r} "
                             f"shader needs to sample its {' and '.join(u['textures'])} texture")
        world, n, color, clip = _vertex_common(u, mesh)
        uvs = mesh.uvs if mesh.uvs is not None else np.zeros((len(world), 2), np.float32)  # unused: no texture
        uv = uvs * np.float32(u["uv_scale"]) + np.float32(u["uv_offset"])
        if int(u.get("has_normal_map", 0)):
            tan = tangents_of(mesh)
            t = _normalize((tan[:, :3] @ u["model"][:3, :3].T).astype(np.float32))
            w = tan[:, 3:4] * np.float32(u["tangent_sign"])
        else:  # unused without a normal map: skip computing the frames
            t, w = np.zeros((len(world), 3), np.float32), np.ones((len(world), 1), np.float32)
        return clip, np.ascontiguousarray(np.hstack([world, n, color, uv, t, w]), dtype=np.float32)

    def fragment(self, u, v):
        textures = u["textures"]
        color, texel_alpha = v["color"], None
        if "base" in textures:
            texel = sample(textures["base"], v["uv"], _quad(v, "uv"))
            color = color * texel[:, :3]
            texel_alpha = texel[:, 3]
        normal = v["normal"]
        if "normal" in textures:
            texel = sample(textures["normal"], v["uv"], _quad(v, "uv"))
            normal = perturb_normal(normal, v["tangent"], texel[:, :3], u["normal_scale"])
        lighting = int(u["lighting"])
        if lighting == UNLIT:
            out = with_alpha(np.clip(color, 0.0, 1.0).astype(np.float32), np.float32(u["alpha"]))
        else:
            out = light(BLINN if lighting == LIT_BLINN else LAMBERT, u, v["world"], normal,
                        np.ascontiguousarray(color, np.float32))
        if texel_alpha is not None:
            out[:, 3] = np.clip(np.float32(u["alpha"]) * texel_alpha, 0.0, 1.0)
        return surface_alpha(u, out, normal, v["world"])


def oren_nayar_ab(sigma: float) -> tuple[float, float]:
    """The simplified model's ``A = 1 - 0.5 s^2 / (s^2 + 0.33)`` and ``B = 0.45 s^2 / (s^2 + 0.09)``."""
    s2 = float(sigma) ** 2
    return 1.0 - 0.5 * s2 / (s2 + 0.33), 0.45 * s2 / (s2 + 0.09)


def _brdf_args(model: int, u: dict) -> tuple[float, float, float]:
    if model == OREN_NAYAR:
        return (*oren_nayar_ab(u["sigma"]), 0.0)
    return float(u["roughness"]), float(u["f0"]), float(u["specular"])


def brdf_light(model: int, u: dict, world, normal, color) -> np.ndarray:
    """Lit, clamped RGBA (P, 4) float32 under ``OREN_NAYAR`` or ``COOK_TORRANCE`` (the compiled loop)."""
    return brdf_points(model, world, normal, color, u["ambient"].astype(np.float64), light_table(u),
                       u["eye"].astype(np.float64), *_brdf_args(model, u), float(u["alpha"]))


class OrenNayar(_Phong):
    name = "oren_nayar"
    doc = "Oren-Nayar rough diffuse (simplified vector form), lit per fragment; Lambert at sigma = 0."
    params = (Param("sigma", 0.3, 0.0, 1.0, "roughness: standard deviation of the facet slope angle (radians)"),)

    def fragment(self, u, v):
        return surface_alpha(u, brdf_light(OREN_NAYAR, u, v["world"], v["normal"], v["color"]), v["normal"],
                             v["world"])


class CookTorrance(_Phong):
    name = "cook_torrance"
    doc = "Cook-Torrance: Beckmann distribution, Schlick Fresnel, Cook-Torrance shadowing, mixed with Lambert."
    params = (
        Param("roughness", 0.3, 0.02, 1.0, "Beckmann roughness m: RMS slope of the microfacets"),
        Param("f0", 0.04, 0.0, 1.0, "Fresnel reflectance at normal incidence (Schlick)"),
        Param("specular", 0.5, 0.0, 1.0, "mix: (1 - specular) Lambert diffuse plus specular Cook-Torrance"),
    )

    def fragment(self, u, v):
        return surface_alpha(u, brdf_light(COOK_TORRANCE, u, v["world"], v["normal"], v["color"]), v["normal"],
                             v["world"])


# ---------------------------------------------------------------------------
# Slow references (numpy, float64)


def oren_nayar_simplified(sigma, theta_i, theta_r, dphi):
    """The simplified factor ``A + B max(0, cos dphi) sin(alpha) tan(beta)`` (radiance / (rho/pi E0 cos theta_i))."""
    a, b = oren_nayar_ab(sigma)
    alpha, beta = np.maximum(theta_i, theta_r), np.minimum(theta_i, theta_r)
    return a + b * np.maximum(0.0, np.cos(dphi)) * np.sin(alpha) * np.tan(beta)


def oren_nayar_full(sigma, theta_i, theta_r, dphi, rho=None):
    """Oren and Nayar's full model (1994, the direct term L1 and, given ``rho``, the interreflection term L2),
    as a factor of ``rho / pi E0 cos(theta_i)``::

        L1: C1 + cos(dphi) C2 tan(beta) + (1 - |cos(dphi)|) C3 tan((alpha + beta) / 2)
        C1 = 1 - 0.5 s^2 / (s^2 + 0.33)
        C2 = 0.45 s^2 / (s^2 + 0.09) sin(alpha)                     if cos(dphi) >= 0
             0.45 s^2 / (s^2 + 0.09) (sin(alpha) - (2 beta / pi)^3)  otherwise
        C3 = 0.125 s^2 / (s^2 + 0.09) (4 alpha beta / pi^2)^2
        L2: 0.17 rho s^2 / (s^2 + 0.13) (1 - cos(dphi) (2 beta / pi)^2)
    """
    s2 = float(sigma) ** 2
    alpha, beta = np.maximum(theta_i, theta_r), np.minimum(theta_i, theta_r)
    c = np.cos(dphi)
    c1 = 1.0 - 0.5 * s2 / (s2 + 0.33)
    k = 0.45 * s2 / (s2 + 0.09)
    c2 = np.where(c >= 0.0, k * np.sin(alpha), k * (np.sin(alpha) - (2.0 * beta / np.pi) ** 3))
    c3 = 0.125 * s2 / (s2 + 0.09) * (4.0 * alpha * beta / np.pi ** 2) ** 2
    out = c1 + c * c2 * np.tan(beta) + (1.0 - np.abs(c)) * c3 * np.tan((alpha + beta) / 2.0)
    if rho is not None:
        out = out + 0.17 * rho * s2 / (s2 + 0.13) * (1.0 - c * (2.0 * beta / np.pi) ** 2)
    return out


def beckmann_reference(cos_a, m):
    """Beckmann's distribution in numpy (float64)."""
    cos_a = np.asarray(cos_a, np.float64)
    c2 = cos_a * cos_a
    with np.errstate(divide="ignore", invalid="ignore"):
        d = np.exp((c2 - 1.0) / (c2 * m * m)) / (np.pi * m * m * c2 * c2)
    return np.where(cos_a > 0.0, d, 0.0)


def cook_torrance_reference(n, l, v, m, f0):
    """The Cook-Torrance specular BRDF for unit vectors (P, 3) each, float64 (zero where n.l or n.v <= 0)."""
    n, l, v = (np.asarray(x, np.float64) for x in (n, l, v))
    h = l + v
    h = h / np.linalg.norm(h, axis=1, keepdims=True)
    dot = lambda a, b: np.einsum("ij,ij->i", a, b)
    ndl, ndv, ndh, vdh = dot(n, l), dot(n, v), dot(n, h), dot(v, h)
    f = f0 + (1.0 - f0) * (1.0 - vdh) ** 5
    g = np.minimum(1.0, np.minimum(2 * ndh * ndv / vdh, 2 * ndh * ndl / vdh))
    ok = (ndl > 0) & (ndv > 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        out = beckmann_reference(ndh, m) * f * g / (4 * ndl * ndv)
    return np.where(ok, out, 0.0)


def reference_brdf_light(model: int, u: dict, world, normal, color) -> np.ndarray:
    """:func:`brdf_light` written with numpy over arrays (the slow reference of ``lighting.brdf_points``)."""
    world = np.asarray(world, np.float64)
    n = np.asarray(normal, np.float64)
    n = n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-30)
    V = np.asarray(u["eye"], np.float64)[None] - world
    V = V / np.maximum(np.linalg.norm(V, axis=1, keepdims=True), 1e-30)
    ndv = np.einsum("ij,ij->i", n, V)
    p0, p1, p2 = _brdf_args(model, u)
    diffuse, spec = np.zeros_like(n), np.zeros_like(n)
    for L, c in _light_dirs({**u, "light_vector": u["light_vector"].astype(np.float64)}, world):
        L = np.asarray(L, np.float64)
        c = np.asarray(c, np.float64)
        ndl = np.einsum("ij,ij->i", n, L)
        k = np.maximum(ndl, 0.0)
        if model == OREN_NAYAR:
            ldv = np.einsum("ij,ij->i", L, V)
            with np.errstate(divide="ignore", invalid="ignore"):
                factor = p0 + p1 * np.maximum(0.0, ldv - ndl * ndv) / np.maximum(ndl, ndv)
            k = np.where(ndl > 0, k * factor, k)
        diffuse += c * k[:, None]
        if model == COOK_TORRANCE:
            spec += c * (k * np.pi * cook_torrance_reference(n, L, V, p0, p1))[:, None]
    amb = np.asarray(u["ambient"], np.float64)[None]
    if model == COOK_TORRANCE:
        rgb = color * (amb + (1 - p2) * diffuse) + p2 * spec
    else:
        rgb = color * (amb + diffuse)
    return np.hstack([np.clip(rgb, 0, 1), np.full((len(rgb), 1), float(u["alpha"]))]).astype(np.float32)


def _register():
    for cls in (TextureShader, OrenNayar, CookTorrance):
        register_shader(cls)


_register()
