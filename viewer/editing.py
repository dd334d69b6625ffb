"""Scene edits on objects: add (a built-in shape or a mesh file), remove, duplicate, pick, move with the mouse.

No GL, no window: the Objects panel, the mouse (:mod:`viewer.controllers.objects`)
and the scripts call these. Every change goes through
:meth:`viewer.state.Session.edit`, so the strict scene reader checks it and it
is one undo step (a mouse drag merges into one).

Picking
-------
The object under image pixel ``(col, row)`` is the one whose placed triangles
the ray from the eye through the pixel's centre meets first, within the
camera's near and far planes. The ray comes from the same ``gluLookAt`` /
``gluPerspective`` camera both renderers use: the pixel centre's normalised
device coordinates ``x = 2 (col + 0.5) / W - 1``, ``y = 1 - 2 (row + 0.5) / H``
(row 0 at the top) give the direction ``f + x tan(fov_y / 2) aspect r + y
tan(fov_y / 2) u``. Each triangle is tested with the Moller-Trumbore
algorithm, vectorised over all triangles of an object (numpy): with edges
``e1 = b - a``, ``e2 = c - a``, ``p = d x e2``, ``det = e1 . p``, the
barycentrics ``u = (o - a) . p / det`` and ``v = d . ((o - a) x e1) / det``
and the distance ``t = e2 . ((o - a) x e1) / det``; a hit has ``u, v >= 0``,
``u + v <= 1`` and ``t > 0``. Both faces count (culling is a render state; a
click means the thing seen). :func:`pick_reference` is the same test written
as a loop over the triangles, for the tests.

Mouse moves
-----------
A drag translates the object in the plane through its origin parallel to the
image: one window pixel is ``2 z tan(fov_y / 2) / h`` world units at the
origin's depth ``z`` along the view direction (``h``: the image's height in
window pixels), so the object follows the cursor. Rotation turns it about its
origin, about the camera's up axis (horizontal motion) and right axis
(vertical motion), :data:`DEGREES_PER_PIXEL`; the wheel scales it by
:data:`SCALE_STEP` per step, about its origin.
"""

from __future__ import annotations

import copy
import math
import os
from dataclasses import replace
from pathlib import Path

import numpy as np

from softrender import Object
from softrender.errors import SceneError
from softrender.scene.geometry import object_meshes
from softrender.scene.loaders import MESH_EXTENSIONS
from softrender.scene.model_scene import mesh_bounds
from softrender.scene.shapes import SHAPES
from softrender.transform import model_matrix

from . import camera as cam
from . import motion

DEGREES_PER_PIXEL = 0.5
SCALE_STEP = 1.1            # the wheel scales by this per step
MIN_SCALE, MAX_SCALE = 1e-4, 1e4
FIT_FRACTION = 0.5          # an added mesh is scaled to this fraction of the camera's distance (its diagonal)
# colours for new objects, in turn (they tell objects apart in both images)
PALETTE = ((0.85, 0.55, 0.3), (0.3, 0.6, 0.85), (0.45, 0.75, 0.35), (0.8, 0.35, 0.5), (0.75, 0.7, 0.3),
           (0.55, 0.45, 0.8))


# -- adding, removing, duplicating -----------------------------------------------


def shape_defaults(shape: str) -> dict:
    """The declared parameters of built-in ``shape`` at their defaults (``softrender.scene.shapes.SHAPES``)."""
    return SHAPES[shape].defaults


def _unique_name(scene, base: str) -> str:
    names = {o.name for o in scene.objects}
    if base not in names:
        return base
    k = 2
    while f"{base} {k}" in names:
        k += 1
    return f"{base} {k}"


def _new_color(scene) -> tuple:
    return PALETTE[len(scene.objects) % len(PALETTE)]


def add_shape(session, shape: str, params: dict | None = None) -> bool:
    """Add built-in ``shape`` with ``params`` (checked against its declaration, as the reader checks), at the
    camera's target; select it."""
    if shape not in SHAPES:
        session.report("error", f"add object: unknown shape {shape!r} (valid shapes: {', '.join(sorted(SHAPES))})")
        return False
    # only the values that differ from the defaults go into the scene (the file stays short)
    defaults = shape_defaults(shape)
    given = {k: v for k, v in (params or {}).items() if k not in defaults or v != defaults[k]}
    sc = session.scene

    def change(s):
        s.objects.append(Object(shape=shape, shape_params=dict(given), name=_unique_name(s, shape),
                                color=_new_color(s), translate=tuple(float(x) for x in sc.camera.target)))
    return _added(session, session.edit(change, f"add {shape}"))


def _added(session, ok: bool) -> bool:
    if ok:
        session.selected_object = len(session.scene.objects) - 1
        session.report("info", f"added object {session.selected_object}: {session.scene.objects[-1].name}")
    return ok


def mesh_reference(scene, path) -> str:
    """How an object of ``scene`` names the mesh file ``path`` (given relative to the working folder):
    relative to the scene file's folder when the scene has a file, else absolute."""
    p = Path(path).expanduser().resolve()
    if scene.path:
        return os.path.relpath(p, Path(scene.path).resolve().parent)
    return str(p)


def add_mesh(session, path: str) -> bool:
    """Add the mesh file ``path`` (relative to the working folder) as one object, scaled so that its bounds'
    diagonal is :data:`FIT_FRACTION` of the camera's distance and centred at the camera's target; select it."""
    path = str(path).strip()
    if not path:
        session.report("error", "add mesh: no file given")
        return False
    if Path(path).suffix.lower() not in MESH_EXTENSIONS:
        session.report("error", f"add mesh: {path}: not a mesh file (allowed: {', '.join(MESH_EXTENSIONS)})")
        return False
    sc = session.scene
    probe = Object(shape=None, mesh=str(Path(path).expanduser().resolve()))
    try:
        meshes = object_meshes(sc, probe, key="add mesh")
    except SceneError as e:
        session.report("error", f"add mesh: {e.message}")
        return False
    lo, hi = mesh_bounds(meshes)
    diag = float(np.linalg.norm(hi - lo)) or 1.0
    k = min(max(FIT_FRACTION * cam.distance(sc.camera) / diag, MIN_SCALE), MAX_SCALE)
    centre = (lo + hi) / 2.0
    translate = tuple(float(x) for x in np.asarray(sc.camera.target, float) - k * centre)  # M = T S: centre -> target
    name = Path(path).stem

    def change(s):
        s.objects.append(Object(shape=None, mesh=mesh_reference(s, path), name=_unique_name(s, name),
                                color=_new_color(s), translate=translate, scale=(k, k, k)))
    ok = _added(session, session.edit(change, f"add {name}"))
    if ok and k != 1.0:
        session.report("info", f"added {name}, scaled by {k:.4g} to fit the view")
    return ok


def remove_object(session, index: int) -> bool:
    """Remove object ``index``."""
    if not 0 <= index < len(session.scene.objects):
        session.report("error", f"remove object: no object {index} (the scene has {len(session.scene.objects)})")
        return False
    name = session.scene.objects[index].name
    ok = session.edit(lambda s: s.objects.pop(index), "remove object")
    if ok:
        session.report("info", f"removed object {index}: {name}")
    return ok


def duplicate_object(session, index: int) -> bool:
    """Add a copy of object ``index``, moved right on screen by a tenth of the camera's distance; select it."""
    sc = session.scene
    if not 0 <= index < len(sc.objects):
        session.report("error", f"duplicate object: no object {index} (the scene has {len(sc.objects)})")
        return False
    shift = 0.1 * cam.distance(sc.camera)

    def change(s):
        o = copy.deepcopy(s.objects[index])
        o = motion.translate_object(o, s.camera, right=shift)
        s.objects.append(replace(o, name=_unique_name(s, f"{o.name or o.shape or Path(o.mesh).stem} copy")))
    return _added(session, session.edit(change, "duplicate object"))


def set_shape_param(session, index: int, name: str, value) -> bool:
    """Set parameter ``name`` of object ``index``'s built-in shape (the reader checks type and range)."""
    o = session.scene.objects[index]
    if o.shape is None or SHAPES[o.shape].param(name) is None:
        session.report("error", f"object {index} has no shape parameter {name!r}")
        return False

    def change(s):
        s.objects[index].shape_params[name] = value
    return session.edit(change, f"objects[{index}].shape_params.{name}")


# -- picking ----------------------------------------------------------------------------


def pixel_ray(camera, size, col: float, row: float) -> tuple[np.ndarray, np.ndarray]:
    """``(origin, direction)`` of the ray from the eye through the centre of image pixel ``(col, row)``; the
    direction has unit length along the view direction (``t`` along it is the depth)."""
    w, h = size
    f, r, u = cam.basis(camera)
    x = 2.0 * (col + 0.5) / w - 1.0
    y = 1.0 - 2.0 * (row + 0.5) / h
    t = math.tan(math.radians(camera.fov_y) / 2.0)
    return np.asarray(camera.eye, float), f + x * t * (w / h) * r + y * t * u


def placed_triangles(scene, obj) -> np.ndarray:
    """The object's triangles in world space: ``(m, 3, 3)`` float64 (every part of its meshes)."""
    m = model_matrix(obj.translate, obj.rotate, obj.scale)
    tris = []
    for mesh in object_meshes(scene, obj):
        p = mesh.positions.astype(np.float64) @ m[:3, :3].T + m[:3, 3]
        tris.append(p[mesh.indices])
    return np.concatenate(tris) if tris else np.zeros((0, 3, 3))


def ray_hits(origin, direction, tris) -> np.ndarray:
    """The ray parameter ``t`` of each triangle the ray meets (Moller-Trumbore), ``inf`` where it misses."""
    a, b, c = tris[:, 0], tris[:, 1], tris[:, 2]
    e1, e2 = b - a, c - a
    p = np.cross(direction, e2)
    det = np.einsum("ij,ij->i", e1, p)
    ok = det != 0.0  # a ray in the triangle's plane (or a degenerate triangle) meets no face
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    s = origin - a
    u = np.einsum("ij,ij->i", s, p) * inv
    q = np.cross(s, e1)
    v = (q @ direction) * inv
    t = np.einsum("ij,ij->i", e2, q) * inv
    hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0)
    return np.where(hit, t, np.inf)


def pick(scene, col: float, row: float) -> int | None:
    """The index of the visible object nearest the eye at image pixel ``(col, row)``, None for the background."""
    origin, d = pixel_ray(scene.camera, scene.render.size, col, row)
    near, far = scene.camera.near, scene.camera.far
    best, best_t = None, np.inf
    for i, obj in enumerate(scene.objects):
        if not obj.visible:
            continue
        t = ray_hits(origin, d, placed_triangles(scene, obj))
        t = t[(t >= near) & (t <= far)]  # t is the depth: |d . f| = 1
        if t.size and t.min() < best_t:
            best, best_t = i, float(t.min())
    return best


def pick_reference(scene, col: float, row: float) -> int | None:
    """:func:`pick`, one triangle at a time in plain Python (the slow, obvious reference for the tests)."""
    origin, d = pixel_ray(scene.camera, scene.render.size, col, row)
    best, best_t = None, math.inf
    for i, obj in enumerate(scene.objects):
        if not obj.visible:
            continue
        for a, b, c in placed_triangles(scene, obj):
            e1, e2 = b - a, c - a
            pv = np.cross(d, e2)
            det = float(e1 @ pv)
            if det == 0.0:
                continue
            s = origin - a
            u = float(s @ pv) / det
            q = np.cross(s, e1)
            v = float(d @ q) / det
            t = float(e2 @ q) / det
            if u >= 0 and v >= 0 and u + v <= 1 and scene.camera.near <= t <= scene.camera.far and t < best_t:
                best, best_t = i, t
    return best


# -- moving with the mouse ---------------------------------------------------------------


def drag_translate(obj, camera, dx_px: float, dy_px: float, image_h_px: float):
    """``obj`` moved in the plane through its origin parallel to the image, following a drag of
    ``(dx_px, dy_px)`` window pixels over an image ``image_h_px`` window pixels high."""
    f, r, u = cam.basis(camera)
    depth = float(np.dot(np.asarray(obj.translate, float) - np.asarray(camera.eye, float), f))
    depth = max(depth, camera.near)
    per_px = 2.0 * depth * math.tan(math.radians(camera.fov_y) / 2.0) / max(float(image_h_px), 1.0)
    return motion.translate_object(obj, camera, right=dx_px * per_px, up=-dy_px * per_px)


def drag_rotate(obj, camera, dx_px: float, dy_px: float):
    """``obj`` turned about its origin: horizontal motion about the camera's up axis, vertical about its right."""
    return motion.rotate_object(obj, camera, yaw=dx_px * DEGREES_PER_PIXEL, pitch=dy_px * DEGREES_PER_PIXEL)


def wheel_scale(obj, steps: float):
    """``obj`` scaled about its origin by :data:`SCALE_STEP` per wheel step (each axis, within the bounds)."""
    k = SCALE_STEP ** float(steps)
    return replace(obj, scale=tuple(float(min(max(s * k, MIN_SCALE), MAX_SCALE)) if s > 0 else
                                    float(max(min(s * k, -MIN_SCALE), -MAX_SCALE)) for s in obj.scale))
