"""Lighting models as compiled loops over points: the fast path of ``shading``.

``light_points`` evaluates, for every point (a vertex for Gouraud shading, a
fragment for Phong shading), the same formulas as the reference functions
``shading.lambert`` and ``shading.blinn`` and as the GLSL twins in
``shaders_glsl/common.glsl``; it is tested against the reference.

Lights arrive as one table (see :func:`light_table`): a row per directional or
point light, ``[type, vector (3), colour (3), attenuation (3)]``.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

LAMBERT, BLINN = 0, 1
# The compiled fragment functions a shader can declare for the fused path (``pipeline.fused``):
# the interpolated colour, unlit; light_one of the interpolated world, normal and colour.
FRAGMENT_UNLIT, FRAGMENT_LIT = 0, 1
LIGHT_DIRECTIONAL, LIGHT_POINT = 0, 1


def light_table(u: dict) -> np.ndarray:
    """The lights of a uniforms dict as a (count, 10) float64 table."""
    n = int(u["light_count"])
    t = np.empty((n, 10))
    t[:, 0] = u["light_type"][:n]
    t[:, 1:4] = u["light_vector"][:n]
    t[:, 4:7] = u["light_color"][:n]
    t[:, 7:10] = u["light_attenuation"][:n]
    return t


@nb.njit(cache=True, nogil=True, inline="always")
def _normalize3(x, y, z):
    r = 1.0 / max(math.sqrt(x * x + y * y + z * z), 1e-30)  # one division, three products
    return x * r, y * r, z * r


@nb.njit(cache=True, nogil=True, inline="always")
def _light_at(lights, i, px, py, pz):
    """Unit direction from the point towards light i, and the light arriving there."""
    if lights[i, 0] == LIGHT_DIRECTIONAL:
        return lights[i, 1], lights[i, 2], lights[i, 3], lights[i, 4], lights[i, 5], lights[i, 6]
    dx, dy, dz = lights[i, 1] - px, lights[i, 2] - py, lights[i, 3] - pz
    dist = math.sqrt(dx * dx + dy * dy + dz * dz)
    att = 1.0 / (lights[i, 7] + lights[i, 8] * dist + lights[i, 9] * dist * dist)
    inv = 1.0 / max(dist, 1e-30)
    return dx * inv, dy * inv, dz * inv, lights[i, 4] * att, lights[i, 5] * att, lights[i, 6] * att


@nb.njit(cache=True, nogil=True, inline="always")
def light_one(model, px, py, pz, nx, ny, nz, ar, ag, ab, ambient, lights, first, last, eye, shininess, specular):
    """Lit, clamped colour (r, g, b) float64 of one point: ``p`` the world position, ``n`` the normal (need not
    be unit length), ``a`` the unlit colour (albedo), ``ambient`` and ``eye`` (3-tuples), the lights
    ``lights[first:last]``; the rest as in :func:`light_points`, which runs this per point.

    Scalars and tuples only (no array views): a kernel calls it per pixel without reference counting.
    """
    ### BEGIN SOLUTION
    nx, ny, nz = _normalize3(nx, ny, nz)
    dr, dg, db = ambient[0], ambient[1], ambient[2]
    sr, sg, sb = 0.0, 0.0, 0.0
    vx = vy = vz = 0.0
    if model == BLINN:  # the view direction matters only to the highlight
        vx, vy, vz = _normalize3(eye[0] - px, eye[1] - py, eye[2] - pz)
    for i in range(first, last):
        lx, ly, lz, cr, cg, cb = _light_at(lights, i, px, py, pz)
        ndl = nx * lx + ny * ly + nz * lz
        k = max(ndl, 0.0)
        dr += cr * k
        dg += cg * k
        db += cb * k
        if model == BLINN and ndl > 0.0:
            hx, hy, hz = _normalize3(lx + vx, ly + vy, lz + vz)
            s = specular * max(nx * hx + ny * hy + nz * hz, 0.0) ** shininess
            sr += cr * s
            sg += cg * s
            sb += cb * s
    return (min(max(ar * dr + sr, 0.0), 1.0), min(max(ag * dg + sg, 0.0), 1.0), min(max(ab * db + sb, 0.0), 1.0))
    ### END SOLUTION


@nb.njit(cache=True, nogil=True, inline="always")
def lambert_directional(nx, ny, nz, ar, ag, ab, ambient, light):
    """:func:`light_one` for the Lambert model and one directional light ``light`` (a 6-tuple: the unit vector
    towards the light, its colour), the same operations in the same order: the same colour bit for bit.

    All scalars (no light table to read per point): in a loop over points it is straight-line code that the
    compiler vectorizes, which a loop over a table of lights of any kind is not (the fused kernel's common case).
    """
    ### BEGIN SOLUTION
    nx, ny, nz = _normalize3(nx, ny, nz)
    lx, ly, lz, cr, cg, cb = light
    k = max(nx * lx + ny * ly + nz * lz, 0.0)
    dr, dg, db = ambient[0] + cr * k, ambient[1] + cg * k, ambient[2] + cb * k
    # + 0.0: light_one's (zero) highlight, which turns a -0.0 into 0.0
    return (min(max(ar * dr + 0.0, 0.0), 1.0), min(max(ag * dg + 0.0, 0.0), 1.0), min(max(ab * db + 0.0, 0.0), 1.0))
    ### END SOLUTION


# One explicit signature, any layout of the points' arrays: callers pass columns of the interpolated varyings
# (strided), vertex arrays (contiguous) and broadcast colours, which would otherwise each compile a variant.
_POINTS = nb.float32[:, :]  # layout 'A'


@nb.njit((nb.int64, _POINTS, _POINTS, _POINTS, nb.float64[::1], nb.float64[:, ::1], nb.float64[::1], nb.float64,
          nb.float64, nb.float64), parallel=True, cache=True, nogil=True)
def light_points(model, world, normal, color, ambient, lights, eye, shininess, specular, alpha):
    """Lit, clamped colour (P, 4) float32 of P points, with ``alpha`` in the last channel.

    ``model`` is ``LAMBERT`` or ``BLINN``; ``normal`` need not be unit length
    (it is normalised here, as the GLSL twins do).
    """
    ### BEGIN SOLUTION
    P = world.shape[0]
    out = np.empty((P, 4), np.float32)
    amb, e = (ambient[0], ambient[1], ambient[2]), (eye[0], eye[1], eye[2])
    for p in nb.prange(P):
        r, g, b = light_one(model, world[p, 0], world[p, 1], world[p, 2], normal[p, 0], normal[p, 1], normal[p, 2],
                            color[p, 0], color[p, 1], color[p, 2], amb, lights, 0, lights.shape[0], e, shininess,
                            specular)
        out[p, 0] = r
        out[p, 1] = g
        out[p, 2] = b
        out[p, 3] = alpha
    return out
    ### END SOLUTION


@nb.njit(parallel=True, cache=True, nogil=True)
def with_alpha(rgb, alpha):
    """RGBA (P, 4) float32 from RGB (P, 3) and one alpha."""
    out = np.empty((rgb.shape[0], 4), np.float32)
    for p in nb.prange(rgb.shape[0]):
        out[p, 0] = rgb[p, 0]
        out[p, 1] = rgb[p, 1]
        out[p, 2] = rgb[p, 2]
        out[p, 3] = alpha
    return out


# ---------------------------------------------------------------------------
# Reflectance models beyond Blinn-Phong (softrender.shading.materials documents them)

OREN_NAYAR, COOK_TORRANCE = 2, 3


@nb.njit(cache=True, nogil=True, inline="always")
def oren_nayar_factor(a, b, ndl, ndv, ldv):
    """The simplified Oren-Nayar factor ``A + B max(0, L.V - (n.L)(n.V)) / max(n.L, n.V)``, for n.L > 0.

    ``max(0, cos(phi_r - phi_i)) sin(alpha) tan(beta)`` in vector form: with
    alpha, beta the larger and smaller of the two polar angles,
    ``sin(theta_i) sin(theta_r) cos(phi_r - phi_i) = L.V - (n.L)(n.V)`` and
    ``cos(beta) = max(n.L, n.V)``.
    """
    return a + b * (max(0.0, ldv - ndl * ndv) / max(ndl, ndv))


@nb.njit(cache=True, nogil=True)
def beckmann(ndh, m):
    """Beckmann's microfacet distribution ``exp(-tan^2(a) / m^2) / (pi m^2 cos^4(a))``, ``cos(a) = n.h``."""
    if not (ndh > 0.0):
        return 0.0
    c2 = ndh * ndh
    x = (c2 - 1.0) / (c2 * m * m)
    if x < -80.0:  # exp underflows long before cos^4 does (and keeps float32 twins away from 0 / 0)
        return 0.0
    return math.exp(x) / (math.pi * m * m * c2 * c2)


@nb.njit(cache=True, nogil=True)
def cook_torrance_brdf(ndl, ndv, ndh, vdh, m, f0):
    """The Cook-Torrance specular BRDF ``D F G / (4 (n.l)(n.v))``: Beckmann D, Schlick F, Cook-Torrance G.

    Zero unless n.l > 0 and n.v > 0. ``F = f0 + (1 - f0)(1 - v.h)^5``;
    ``G = min(1, 2 (n.h)(n.v) / (v.h), 2 (n.h)(n.l) / (v.h))``. Symmetric in
    l and v (h, and v.h = l.h, are).
    """
    if not (ndl > 0.0 and ndv > 0.0):
        return 0.0
    vdh = max(vdh, 1e-30)
    x = 1.0 - vdh
    x2 = x * x
    fresnel = f0 + (1.0 - f0) * (x2 * x2 * x)
    g = min(1.0, min(2.0 * ndh * ndv / vdh, 2.0 * ndh * ndl / vdh))
    return beckmann(ndh, m) * fresnel * g / (4.0 * ndl * ndv)


@nb.njit(parallel=True, cache=True, nogil=True)
def brdf_points(model, world, normal, color, ambient, lights, eye, p0, p1, p2, alpha):
    """Lit, clamped colour (P, 4) float32 under ``OREN_NAYAR`` or ``COOK_TORRANCE`` (or ``LAMBERT``).

    ``OREN_NAYAR``: ``p0, p1 = A, B``; each light adds ``light * (n.L) * factor``
    to the diffuse sum (:func:`oren_nayar_factor`; where n.L > 0). At
    sigma = 0, A = 1 and B = 0 exactly, and this is ``light_points``'s
    Lambert, bit for bit.

    ``COOK_TORRANCE``: ``p0, p1, p2 = m, f0, ks``; the colour is
    ``color * (ambient + (1 - ks) sum_l light_l (n.L)) + ks sum_l light_l (n.L) pi f_s``
    with ``f_s`` :func:`cook_torrance_brdf` (pi: the lights are irradiance / pi,
    the convention under which Lambert's ``color * light * n.L`` is ``(rho / pi) E cos``).
    """
    P = world.shape[0]
    out = np.empty((P, 4), np.float32)
    for p in nb.prange(P):
        px, py, pz = world[p, 0], world[p, 1], world[p, 2]
        nx, ny, nz = _normalize3(normal[p, 0], normal[p, 1], normal[p, 2])
        vx, vy, vz = _normalize3(eye[0] - px, eye[1] - py, eye[2] - pz)
        ndv = nx * vx + ny * vy + nz * vz
        # the diffuse sum starts at the ambient light, in light_points' order (bit-equal Lambert);
        # Cook-Torrance weights the lights' part by (1 - ks), so it starts at zero
        if model == COOK_TORRANCE:
            dr, dg, db = 0.0, 0.0, 0.0
        else:
            dr, dg, db = ambient[0], ambient[1], ambient[2]
        sr, sg, sb = 0.0, 0.0, 0.0
        for i in range(lights.shape[0]):
            lx, ly, lz, cr, cg, cb = _light_at(lights, i, px, py, pz)
            ndl = nx * lx + ny * ly + nz * lz
            k = max(ndl, 0.0)
            if model == OREN_NAYAR and ndl > 0.0:
                k = k * oren_nayar_factor(p0, p1, ndl, ndv, lx * vx + ly * vy + lz * vz)
            dr += cr * k
            dg += cg * k
            db += cb * k
            if model == COOK_TORRANCE and ndl > 0.0 and ndv > 0.0:
                hx, hy, hz = _normalize3(lx + vx, ly + vy, lz + vz)
                ndh = nx * hx + ny * hy + nz * hz
                vdh = vx * hx + vy * hy + vz * hz
                s = k * math.pi * cook_torrance_brdf(ndl, ndv, ndh, vdh, p0, p1)
                sr += cr * s
                sg += cg * s
                sb += cb * s
        if model == COOK_TORRANCE:
            kd = 1.0 - p2
            dr, dg, db = ambient[0] + kd * dr, ambient[1] + kd * dg, ambient[2] + kd * db
            sr, sg, sb = p2 * sr, p2 * sg, p2 * sb
        out[p, 0] = min(max(color[p, 0] * dr + sr, 0.0), 1.0)
        out[p, 1] = min(max(color[p, 1] * dg + sg, 0.0), 1.0)
        out[p, 2] = min(max(color[p, 2] * db + sb, 0.0), 1.0)
        out[p, 3] = alpha
    return out
