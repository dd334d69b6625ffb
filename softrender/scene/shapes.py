"""Built-in shapes: parametric triangle meshes made in code, no files needed.

Conventions (the same for every shape)
--------------------------------------
* Positions float32, indices int32, right-handed model space, z is "up" for the
  shapes with an axis (cylinder, torus, helix).
* Triangles are counter-clockwise seen from outside, i.e. front faces, and the
  vertex normals are unit vectors pointing outward.
* UVs have their origin at the bottom left of the image (OpenGL): ``u`` grows
  to the right, ``v`` grows upward.

How the curved shapes are made
------------------------------
Every curved shape is a regular grid of vertices over two surface parameters
``(a, b)`` chosen so that ``dP/da x dP/db`` points outward; each grid cell
``(i, j), (i+1, j), (i+1, j+1), (i, j+1)`` becomes the two triangles
``(p00, p10, p11)`` and ``(p00, p11, p01)``, which are then counter-clockwise seen
from outside (:func:`_grid_triangles`).

* sphere: ``a`` = longitude, ``b`` = latitude from the south pole up.  The
  longitude seam has duplicated vertices (u = 0 and u = 1); each pole is one
  vertex per longitude step (same position and normal, its own u), so the pole
  bands are fans of single, non-degenerate triangles.
* torus: ``a`` = angle around z, ``b`` = angle around the tube.  Both seams
  share their vertices, so the mesh is watertight.  The price is that the UVs
  wrap: the last strip of cells interpolates u (or v) from ``(n-1)/n`` back to 0.
* cylinder: side ``a`` = angle, ``b`` = z, seam duplicated for the UVs; the caps
  are fans with their own vertices and flat normals +z / -z.
* helix: the tube's cross-section circle is carried along the path by the
  Frenet frame of the helix (normal towards the axis, binormal = tangent x
  normal).  For a helix that frame is defined everywhere, so the tube neither
  flips nor twists; ``a`` = angle around the tube, ``b`` = path parameter.

All shapes are reached through :func:`make_shape`, which validates the
parameters against :data:`SHAPES` and caches the result: meshes are immutable
(their arrays are made read-only), so the same object can be shared.
"""

from __future__ import annotations

import numbers
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from softrender.errors import SceneError
from softrender.scene.mesh import Mesh, make_mesh

TAU = 2.0 * np.pi


# --------------------------------------------------------------------------- registry


@dataclass(frozen=True)
class Param:
    """One parameter of a shape.

    Attributes
    ----------
    name : str
        The key in the scene file.
    default : int, float or bool
        Used when the scene does not give the parameter.
    type : type
        ``int``, ``float`` or ``bool``.  An int parameter takes integers only
        (``3.0`` is refused); a float parameter takes integers or floats; a bool
        parameter takes ``true``/``false`` only.  A bool is never a number.
    min, max : float or None
        Inclusive bounds for numbers; None for bool.
    doc : str
        What the parameter does.
    """

    name: str
    default: int | float | bool
    type: type
    min: float | None = None
    max: float | None = None
    doc: str = ""

    def allowed(self) -> str:
        """Return the allowed values in words, e.g. ``an integer from 3 to 1024``."""
        if self.type is bool:
            return "true or false"
        kind = "an integer" if self.type is int else "a number"
        return f"{kind} from {self.min:g} to {self.max:g}"

    def coerce(self, value):
        """Return ``value`` as this parameter's type, or raise ValueError saying why."""
        if self.type is bool:
            if isinstance(value, (bool, np.bool_)):
                return bool(value)
        elif not isinstance(value, (bool, np.bool_)):
            ok = isinstance(value, numbers.Integral if self.type is int else numbers.Real)
            if ok:
                number = self.type(value)
                # "not (a <= x <= b)" is also true for NaN
                if not (self.min <= number <= self.max):
                    raise ValueError(f"{value!r} is out of range (allowed: {self.allowed()})")
                return number
        raise ValueError(f"expected {self.allowed()}, got {type(value).__name__} {value!r}")


@dataclass(frozen=True)
class ShapeSpec:
    """A built-in shape: its parameters and the function that builds it.

    Attributes
    ----------
    name : str
        The shape's name in scene files.
    params : tuple of Param
        Its parameters, in the order of the builder's arguments.
    build : callable
        ``build(**values) -> Mesh``, called with every parameter given.
    doc : str
        One line describing the shape at its defaults.
    check : callable or None
        ``check(values) -> str or None``: a rule between parameters; returns what
        is wrong, or None when the values are fine.
    """

    name: str
    params: tuple[Param, ...]
    build: Callable[..., Mesh]
    doc: str
    check: Callable[[dict], str | None] | None = None

    def param(self, name: str) -> Param | None:
        """Return the parameter called ``name``, or None."""
        return next((p for p in self.params if p.name == name), None)

    @property
    def defaults(self) -> dict:
        """All parameters at their default values."""
        return {p.name: p.default for p in self.params}


def make_shape(name: str, params: Mapping | None = None, file=None, key=None) -> Mesh:
    """Build (or fetch from the cache) the built-in shape ``name``.

    Parameters
    ----------
    name : str
        A key of :data:`SHAPES`.
    params : mapping or None
        Parameter values by name; missing ones take their defaults.
    file : str or None
        The scene file, for error messages.
    key : str or None
        The scene key of the shape (its parameter table); a bad parameter is
        reported as ``f"{key}.{param}"``.

    Returns
    -------
    Mesh
        Shared, read-only mesh: equal parameters give the same object.

    Raises
    ------
    SceneError
        Unknown shape, unknown parameter, wrong type or out of range value,
        or parameters that contradict each other.
    """
    spec = SHAPES.get(name) if isinstance(name, str) else None
    if spec is None:
        raise SceneError(f"unknown shape {name!r} (valid shapes: {', '.join(sorted(SHAPES))})", file, key)
    params = {} if params is None else params
    if not isinstance(params, Mapping):
        raise SceneError(f"parameters of shape {name!r} must be a table, got {type(params).__name__}", file, key)
    values = spec.defaults
    for pname, value in params.items():
        pkey = f"{key}.{pname}" if key else str(pname)
        param = spec.param(pname)
        if param is None:
            valid = ", ".join(p.name for p in spec.params) or "none"
            raise SceneError(f"unknown parameter {pname!r} of shape {name!r} (valid parameters: {valid})", file, pkey)
        try:
            values[pname] = param.coerce(value)
        except ValueError as exc:
            raise SceneError(f"shape {name!r}: {exc}", file, pkey) from None
    problem = spec.check(values) if spec.check else None
    if problem:
        raise SceneError(f"shape {name!r}: {problem}", file, key)
    return _build(spec.name, tuple(values[p.name] for p in spec.params))


@lru_cache(maxsize=128)
def _build(name: str, values: tuple) -> Mesh:
    spec = SHAPES[name]
    return spec.build(**dict(zip((p.name for p in spec.params), values)))


# --------------------------------------------------------------------------- helpers


def _finish(name, positions, normals, indices, colors=None, uvs=None) -> Mesh:
    """Make a Mesh with unit normals and read-only arrays (it may be shared)."""
    normals = np.asarray(normals, dtype=np.float64)
    normals = normals / np.linalg.norm(normals, axis=1, keepdims=True)
    mesh = make_mesh(positions, normals, indices, colors=colors, uvs=uvs, name=name)
    for array in (mesh.positions, mesh.normals, mesh.indices, mesh.colors, mesh.uvs):
        if array is not None:
            array.flags.writeable = False
    return mesh


def _grid_triangles(na: int, nb: int, wrap_a: bool = False, wrap_b: bool = False) -> np.ndarray:
    """Triangles of a grid of ``na x nb`` vertices, vertex ``(i, j)`` at index ``j * na + i``.

    Cell ``(i, j)`` gives ``(p00, p10, p11)`` and ``(p00, p11, p01)``: counter-clockwise
    about ``dP/da x dP/db``.  With ``wrap_a`` the last column joins the first one
    (shared seam), likewise ``wrap_b`` for rows.
    """
    i = np.arange(na if wrap_a else na - 1)
    j = np.arange(nb if wrap_b else nb - 1)
    i, j = np.meshgrid(i, j, indexing="xy")
    i1, j1 = (i + 1) % na, (j + 1) % nb
    p00, p10, p11, p01 = j * na + i, j * na + i1, j1 * na + i1, j1 * na + i
    first = np.stack([p00, p10, p11], axis=-1).reshape(-1, 3)
    second = np.stack([p00, p11, p01], axis=-1).reshape(-1, 3)
    return np.stack([first, second], axis=1).reshape(-1, 3)


# --------------------------------------------------------------------------- shapes


def _cube(size: float) -> Mesh:
    # (normal, u axis, v axis) per face with u x v = normal, so the corner order
    # (-u -v), (+u -v), (+u +v), (-u +v) is counter-clockwise seen from outside.
    faces = [
        ((1, 0, 0), (0, 1, 0), (0, 0, 1)),
        ((-1, 0, 0), (0, -1, 0), (0, 0, 1)),
        ((0, 1, 0), (-1, 0, 0), (0, 0, 1)),
        ((0, -1, 0), (1, 0, 0), (0, 0, 1)),
        ((0, 0, 1), (1, 0, 0), (0, 1, 0)),
        ((0, 0, -1), (1, 0, 0), (0, -1, 0)),
    ]
    corners = np.array([(0, 0), (1, 0), (1, 1), (0, 1)], dtype=np.float64)
    positions, normals, uvs, indices = [], [], [], []
    for k, (n, u, v) in enumerate(faces):
        n, u, v = (np.array(a, dtype=np.float64) for a in (n, u, v))
        for cu, cv in corners:
            positions.append(0.5 * size * (n + (2 * cu - 1) * u + (2 * cv - 1) * v))
            normals.append(n)
            uvs.append((cu, cv))
        indices += [(4 * k, 4 * k + 1, 4 * k + 2), (4 * k, 4 * k + 2, 4 * k + 3)]
    return _finish("cube", positions, normals, indices, uvs=uvs)


def _sphere(segments: int, rings: int) -> Mesh:
    n_cols = segments + 1  # longitude seam duplicated for the UVs
    u = np.arange(n_cols) / segments
    v = np.arange(1, rings) / rings  # the rings - 1 latitude circles between the poles
    lon, lat = np.meshgrid(TAU * u, np.pi * (v - 0.5), indexing="xy")
    ring_pos = np.stack([np.cos(lat) * np.cos(lon), np.cos(lat) * np.sin(lon), np.sin(lat)], axis=-1)
    ring_uv = np.stack(np.meshgrid(u, v, indexing="xy"), axis=-1)
    ring_pos, ring_uv = ring_pos.reshape(-1, 3), ring_uv.reshape(-1, 2)
    indices = [_grid_triangles(n_cols, rings - 1)]

    # poles: one vertex per longitude step, each the tip of one fan triangle
    cols = np.arange(segments)
    pole_u = (cols + 0.5) / segments
    south = len(ring_pos)
    north = south + segments
    top = (rings - 2) * n_cols  # first vertex of the northernmost ring
    indices.append(np.stack([south + cols, cols + 1, cols], axis=-1))
    indices.append(np.stack([top + cols, top + cols + 1, north + cols], axis=-1))
    pole_pos = np.repeat([[0.0, 0.0, -1.0], [0.0, 0.0, 1.0]], segments, axis=0)
    pole_uv = np.concatenate([np.stack([pole_u, np.zeros(segments)], -1), np.stack([pole_u, np.ones(segments)], -1)])

    positions = np.concatenate([ring_pos, pole_pos])
    uvs = np.concatenate([ring_uv, pole_uv])
    return _finish("sphere", positions, positions, np.concatenate(indices), uvs=uvs)


def _torus(major: float, minor: float, segments: int, sides: int) -> Mesh:
    u = np.arange(segments) / segments
    v = np.arange(sides) / sides
    phi, theta = np.meshgrid(TAU * u, TAU * v, indexing="xy")  # shape (sides, segments)
    normals = np.stack([np.cos(theta) * np.cos(phi), np.cos(theta) * np.sin(phi), np.sin(theta)], axis=-1)
    centre = np.stack([major * np.cos(phi), major * np.sin(phi), np.zeros_like(phi)], axis=-1)
    positions = centre + minor * normals
    uvs = np.stack(np.meshgrid(u, v, indexing="xy"), axis=-1)
    indices = _grid_triangles(segments, sides, wrap_a=True, wrap_b=True)
    return _finish("torus", positions.reshape(-1, 3), normals.reshape(-1, 3), indices, uvs=uvs.reshape(-1, 2))


def _helix_curvature_radius(radius: float, turns: float, height: float) -> float:
    """Radius of curvature of the helix: ``(R^2 + c^2) / R`` with ``c = dz / dphi``."""
    c = height / (TAU * turns)
    return (radius**2 + c**2) / radius


def _helix(radius: float, tube_radius: float, turns: float, height: float, segments: int, sides: int) -> Mesh:
    t = np.arange(segments + 1) / segments  # path parameter 0..1
    s = np.arange(sides + 1) / sides  # around the tube, seam duplicated for the UVs
    phi = TAU * turns * t
    path = np.stack([radius * np.cos(phi), radius * np.sin(phi), height * (t - 0.5)], axis=-1)
    speed = radius * TAU * turns  # horizontal speed along the path per unit t
    tangent = np.stack([-speed * np.sin(phi), speed * np.cos(phi), np.full_like(t, height)], axis=-1)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    normal = np.stack([-np.cos(phi), -np.sin(phi), np.zeros_like(phi)], axis=-1)  # towards the axis
    binormal = np.cross(tangent, normal)
    theta = TAU * s
    # grid: a = angle around the tube (fast index), b = path parameter
    normals = np.cos(theta)[None, :, None] * normal[:, None, :] + np.sin(theta)[None, :, None] * binormal[:, None, :]
    positions = path[:, None, :] + tube_radius * normals
    uvs = np.stack(np.meshgrid(s, t, indexing="xy")[::-1], axis=-1)  # u along the path, v around
    indices = _grid_triangles(sides + 1, segments + 1)
    return _finish("helix", positions.reshape(-1, 3), normals.reshape(-1, 3), indices, uvs=uvs.reshape(-1, 2))


def _plane(size: float, divisions: int) -> Mesh:
    u = np.arange(divisions + 1) / divisions
    uu, vv = np.meshgrid(u, u, indexing="xy")
    positions = np.stack([size * (uu - 0.5), size * (vv - 0.5), np.zeros_like(uu)], axis=-1).reshape(-1, 3)
    normals = np.tile([0.0, 0.0, 1.0], (len(positions), 1))
    uvs = np.stack([uu, vv], axis=-1).reshape(-1, 2)
    indices = _grid_triangles(divisions + 1, divisions + 1)
    return _finish("plane", positions, normals, indices, uvs=uvs)


def _cylinder(segments: int, caps: bool) -> Mesh:
    # side: a grid over (angle, z) with the seam duplicated for the UVs
    u = np.arange(segments + 1) / segments
    uu, vv = np.meshgrid(u, [0.0, 1.0], indexing="xy")
    radial = np.stack([np.cos(TAU * uu), np.sin(TAU * uu), np.zeros_like(uu)], axis=-1).reshape(-1, 3)
    positions = [radial + np.outer(2 * vv.reshape(-1) - 1, [0.0, 0.0, 1.0])]
    normals = [radial]
    uvs = [np.stack([uu, vv], axis=-1).reshape(-1, 2)]
    indices = [_grid_triangles(segments + 1, 2)]
    if caps:
        k = np.arange(segments)
        rim_xy = np.stack([np.cos(TAU * k / segments), np.sin(TAU * k / segments)], axis=-1)
        for z in (-1.0, 1.0):
            centre = sum(len(p) for p in positions)
            rim, nxt = centre + 1 + k, centre + 1 + (k + 1) % segments
            xy = np.concatenate([[[0.0, 0.0]], rim_xy])
            positions.append(np.column_stack([xy, np.full(len(xy), z)]))
            normals.append(np.tile([0.0, 0.0, z], (len(xy), 1)))
            # u follows x seen from outside: mirrored on the bottom cap
            uvs.append(np.column_stack([0.5 + 0.5 * z * xy[:, 0], 0.5 + 0.5 * xy[:, 1]]))
            # counter-clockwise about +z on top, about -z below
            fan = (rim, nxt) if z > 0 else (nxt, rim)
            indices.append(np.stack([np.full(segments, centre), *fan], axis=-1))
    return _finish("cylinder", np.concatenate(positions), np.concatenate(normals), np.concatenate(indices),
                   uvs=np.concatenate(uvs))


def _gizmo(length: float, width: float) -> Mesh:
    """Axes as thin closed square prisms (long, line-like triangles), one per axis in its colour.

    Each axis runs from ``width / 2`` to ``length`` with a ``width x width``
    cross-section, so that it shows from every direction with any cull mode
    and no two faces are coplanar (no z-fighting, at the origin or between a
    front and a back copy)."""
    axes = np.eye(3)
    positions, normals, colors, indices = [], [], [], []
    lo, hi, half = 0.5 * width, length, 0.5 * width
    for a in range(3):
        u, v = axes[(a + 1) % 3], axes[(a + 2) % 3]  # (a, u, v) is right-handed
        along = axes[a]
        for n, corners in (
            (u, [(lo, half, -half), (hi, half, -half), (hi, half, half), (lo, half, half)]),
            (-u, [(lo, -half, half), (hi, -half, half), (hi, -half, -half), (lo, -half, -half)]),
            (v, [(lo, half, half), (hi, half, half), (hi, -half, half), (lo, -half, half)]),
            (-v, [(lo, -half, -half), (hi, -half, -half), (hi, half, -half), (lo, half, -half)]),
            (along, [(hi, -half, -half), (hi, -half, half), (hi, half, half), (hi, half, -half)]),
            (-along, [(lo, -half, -half), (lo, half, -half), (lo, half, half), (lo, -half, half)]),
        ):
            base = len(positions)
            quad = [t * along + s_ * u + r * v for t, s_, r in corners]
            # wind counter-clockwise about the outward normal
            if np.dot(np.cross(quad[1] - quad[0], quad[2] - quad[0]), n) < 0:
                quad = quad[::-1]
            positions += quad
            normals += [n] * 4
            colors += [axes[a]] * 4
            indices += [(base, base + 1, base + 2), (base, base + 2, base + 3)]
    return _finish("gizmo", positions, normals, indices, colors=colors)


def _check_torus(values: dict) -> str | None:
    if values["minor"] >= values["major"]:
        return f"minor ({values['minor']:g}) must be smaller than major ({values['major']:g})"
    return None


def _check_helix(values: dict) -> str | None:
    limit = _helix_curvature_radius(values["radius"], values["turns"], values["height"])
    if values["tube_radius"] >= limit:
        return (f"tube_radius ({values['tube_radius']:g}) must be smaller than the helix's radius of "
                f"curvature ({limit:.4g} for these radius, turns and height) or the tube folds inside out")
    return None


def _check_gizmo(values: dict) -> str | None:
    if values["width"] >= values["length"]:
        return f"width ({values['width']:g}) must be smaller than length ({values['length']:g})"
    return None


SHAPES: dict[str, ShapeSpec] = {
    spec.name: spec
    for spec in (
        ShapeSpec("cube", (Param("size", 1.0, float, 1e-3, 1e3, "edge length"),), _cube,
                  "axis-aligned cube centred at the origin, 12 triangles, flat normals, UVs 0..1 per face"),
        ShapeSpec("sphere", (Param("segments", 64, int, 3, 1024, "steps around z (longitude)"),
                             Param("rings", 32, int, 2, 512, "steps from pole to pole (latitude)")), _sphere,
                  "UV sphere of radius 1 at the origin, smooth normals, fan triangles at the poles"),
        ShapeSpec("torus", (Param("major", 1.0, float, 1e-3, 1e3, "distance from the z axis to the tube centre"),
                            Param("minor", 0.4, float, 1e-4, 1e3, "tube radius"),
                            Param("segments", 64, int, 3, 1024, "steps around z"),
                            Param("sides", 32, int, 3, 512, "steps around the tube")), _torus,
                  "watertight torus around z in the XY plane, smooth normals", _check_torus),
        ShapeSpec("helix", (Param("radius", 1.0, float, 1e-3, 1e3, "helix radius"),
                            Param("tube_radius", 0.2, float, 1e-4, 1e3, "radius of the tube"),
                            Param("turns", 3.5, float, 1e-2, 1e3, "turns around z"),
                            Param("height", 2.0, float, 0.0, 1e3, "extent along z, centred at the origin"),
                            Param("segments", 256, int, 2, 16384, "steps along the path"),
                            Param("sides", 16, int, 3, 256, "steps around the tube")), _helix,
                  "open tube swept along a helix around z, no caps, smooth normals", _check_helix),
        ShapeSpec("plane", (Param("size", 2.0, float, 1e-3, 1e4, "edge length"),
                            Param("divisions", 1, int, 1, 1024, "quads per side")), _plane,
                  "square in the XY plane centred at the origin, normal +z, UVs 0..1"),
        ShapeSpec("cylinder", (Param("segments", 64, int, 3, 1024, "steps around z"),
                               Param("caps", True, bool, doc="close the ends with flat discs")), _cylinder,
                  "cylinder of radius 1 along z from -1 to 1, smooth side, flat caps"),
        ShapeSpec("gizmo", (Param("length", 1.0, float, 1e-3, 1e3, "axis length"),
                            Param("width", 0.02, float, 1e-5, 1e2, "axis width")), _gizmo,
                  "x/y/z axes as red/green/blue crossed double-sided thin quads", _check_gizmo),
    )
}


# --------------------------------------------------------------------------- public builders
# The same shapes as plain functions (validated and cached through make_shape).


def cube(size: float = 1.0) -> Mesh:
    """Cube of edge ``size`` centred at the origin: 24 vertices, 12 triangles, flat normals."""
    return make_shape("cube", {"size": size})


def sphere(segments: int = 64, rings: int = 32) -> Mesh:
    """UV sphere of radius 1: ``segments`` steps of longitude, ``rings`` of latitude."""
    return make_shape("sphere", {"segments": segments, "rings": rings})


def torus(major: float = 1.0, minor: float = 0.4, segments: int = 64, sides: int = 32) -> Mesh:
    """Watertight torus around z: ``segments * sides`` vertices, twice as many triangles."""
    return make_shape("torus", {"major": major, "minor": minor, "segments": segments, "sides": sides})


def helix(radius: float = 1.0, tube_radius: float = 0.2, turns: float = 3.5, height: float = 2.0,
          segments: int = 256, sides: int = 16) -> Mesh:
    """Open tube along a helix around z, from ``z = -height/2`` to ``height/2``."""
    return make_shape("helix", {"radius": radius, "tube_radius": tube_radius, "turns": turns,
                                "height": height, "segments": segments, "sides": sides})


def plane(size: float = 2.0, divisions: int = 1) -> Mesh:
    """Square of edge ``size`` in the XY plane, normal +z, ``divisions`` quads per side."""
    return make_shape("plane", {"size": size, "divisions": divisions})


def cylinder(segments: int = 64, caps: bool = True) -> Mesh:
    """Cylinder of radius 1 along z from -1 to 1, with flat caps unless ``caps`` is False."""
    return make_shape("cylinder", {"segments": segments, "caps": caps})


def gizmo(length: float = 1.0, width: float = 0.02) -> Mesh:
    """Coordinate axes +x, +y, +z as red, green, blue thin quads of ``length`` and ``width``."""
    return make_shape("gizmo", {"length": length, "width": width})
