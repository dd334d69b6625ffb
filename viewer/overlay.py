"""What the viewer draws over the images: the selected object's outline, the axis gizmo, the lights.

The overlay is Dear ImGui lines drawn after the compositor has put the two
renders in the window, so it is never part of the images that are compared
(or cut out of a screenshot as ``OUT-soft.png`` / ``OUT-gl.png``): only the
window shows it, in every image pane (not on the difference image).

Everything is projected with the camera both renderers use
(``softrender.transform.look_at`` and ``perspective``): a world point ``p``
goes to clip space ``c = P V p``, to image pixels ``x = (c_x / c_w + 1) W / 2``,
``y = (1 - c_y / c_w) H / 2`` (row 0 at the top), then to the window through
the placement (``rect`` origin plus ``scale`` window pixels per image pixel).
Segments with an end behind the near plane are left out.

Outline
-------
The selected object's silhouette: the edges between a triangle that faces the
eye and one that faces away, and the edges of one triangle only (an open
mesh's border). Vertices at the same position (to a millionth of the mesh's
extent) are welded first (meshes repeat them along UV seams and flat-shaded
edges), so the edges of neighbouring triangles match. Drawn on top of everything (a selection mark, not a render).

Gizmo and lights
----------------
The world axes x (red), y (green), z (blue) at the selected object's origin
(the world origin when there is none), each a tenth of the eye's distance to
that point long; a point light is a circle at its position, a directional
light an arrow along its direction, pointing at the camera's target.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from softrender.scene.geometry import object_meshes
from softrender.transform import look_at, model_matrix, perspective

AXES = (((1.0, 0.0, 0.0), (0.95, 0.25, 0.2, 1.0), "x"), ((0.0, 1.0, 0.0), (0.3, 0.85, 0.3, 1.0), "y"),
        ((0.0, 0.0, 1.0), (0.3, 0.5, 1.0, 1.0), "z"))
OUTLINE_COLOR = (1.0, 0.6, 0.05, 1.0)
LIGHT_COLOR = (1.0, 0.9, 0.2, 1.0)
GIZMO_FRACTION = 0.1     # axis length, as a fraction of the eye's distance to the gizmo's origin
MAX_SEGMENTS = 50000     # the most outline segments drawn (a huge mesh: the first ones)
_EDGE_CACHE_SIZE = 16


@dataclass
class OverlayState:
    """The overlay's switch and what it computed for the last scene (``key``: generation, selection, size)."""

    show: bool = True
    key: tuple | None = None
    outline: np.ndarray = field(default_factory=lambda: np.zeros((0, 2, 2)))
    gizmo: list = field(default_factory=list)
    lights: list = field(default_factory=list)


# -- projection ------------------------------------------------------------------------------


_last_view_projection: list = [None, None]   # [key, matrix] of the last camera and size asked for


def view_projection(scene) -> np.ndarray:
    """``P V``: world to clip space, as both renderers build it (the last one kept: the outline, the axes and
    the lights of a frame ask for the same one six times)."""
    c = scene.camera
    w, h = scene.render.size
    key = (tuple(c.eye), tuple(c.target), tuple(c.up), c.fov_y, c.near, c.far, w, h)
    if _last_view_projection[0] != key:
        _last_view_projection[:] = [key, perspective(c.fov_y, w / h, c.near, c.far) @ look_at(c.eye, c.target, c.up)]
    return _last_view_projection[1]


def project(scene, points) -> tuple[np.ndarray, np.ndarray]:
    """Image pixel coordinates ``(n, 2)`` (x right, y down, continuous) of world ``points`` ``(n, 3)``, and
    whether each is in front of the near plane."""
    pts = np.asarray(points, np.float64).reshape(-1, 3)
    clip = np.c_[pts, np.ones(len(pts))] @ view_projection(scene).T
    w = clip[:, 3]
    front = w > scene.camera.near * (1.0 - 1e-9)
    safe = np.where(front, w, 1.0)
    W, H = scene.render.size
    xy = np.stack([(clip[:, 0] / safe + 1.0) * W / 2.0, (1.0 - clip[:, 1] / safe) * H / 2.0], axis=1)
    return xy, front


def _segments(scene, ends) -> np.ndarray:
    """World segments ``(k, 2, 3)`` -> image segments ``(j, 2, 2)``, both ends in front of the near plane."""
    if len(ends) == 0:
        return np.zeros((0, 2, 2))
    xy, front = project(scene, ends.reshape(-1, 3))
    xy, front = xy.reshape(-1, 2, 2), front.reshape(-1, 2)
    return xy[front.all(axis=1)]


# -- the outline -------------------------------------------------------------------------------

_edges: dict = {}


def mesh_edges(mesh) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(welded positions (v, 3), triangles as welded ids (m, 3), edges (e, 2), the edge of each triangle
    side (3 m,))`` of ``mesh``, cached (meshes are shared and read-only)."""
    hit = _edges.get(id(mesh))
    if hit is not None and hit[0] is mesh:
        return hit[1]
    # weld on positions rounded to a millionth of the mesh's extent (a seam's two copies of a vertex may
    # differ in the last bits: cos(2 pi) is not quite cos(0))
    pos = mesh.positions.astype(np.float64)
    quantum = 1e-6 * max(float(np.ptp(pos, axis=0).max()), 1e-30)
    _, first, ids = np.unique(np.round(pos / quantum).astype(np.int64), axis=0, return_index=True,
                              return_inverse=True)
    welded = pos[first]
    tri = ids.reshape(-1)[mesh.indices]
    sides = np.sort(np.stack([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]], axis=1).reshape(-1, 2), axis=1)
    codes, side_edge = np.unique(sides[:, 0].astype(np.int64) * len(welded) + sides[:, 1], return_inverse=True)
    edges = np.stack([codes // len(welded), codes % len(welded)], axis=1)  # one integer per edge: a fast unique
    out = (welded, tri, edges, side_edge.reshape(-1))
    if len(_edges) >= _EDGE_CACHE_SIZE:
        _edges.pop(next(iter(_edges)))
    _edges[id(mesh)] = (mesh, out)
    return out


def silhouette(scene, obj) -> np.ndarray:
    """The object's silhouette and border edges in world space, ``(k, 2, 3)`` (see the module docstring)."""
    m = model_matrix(obj.translate, obj.rotate, obj.scale)
    eye = np.asarray(scene.camera.eye, np.float64)
    out = []
    for mesh in object_meshes(scene, obj):
        pos, tri, edges, side_edge = mesh_edges(mesh)
        world = pos @ m[:3, :3].T + m[:3, 3]
        a, b, c = world[tri[:, 0]], world[tri[:, 1]], world[tri[:, 2]]
        facing = np.einsum("ij,ij->i", np.cross(b - a, c - a), eye - a) > 0.0       # (m,)
        n_faces = np.bincount(side_edge, minlength=len(edges))
        n_facing = np.bincount(side_edge, weights=np.repeat(facing, 3).astype(np.float64), minlength=len(edges))
        keep = (n_faces == 1) | ((n_facing > 0) & (n_facing < n_faces))
        out.append(world[edges[keep]])
    return np.concatenate(out) if out else np.zeros((0, 2, 3))


def outline(scene, index: int) -> np.ndarray:
    """Image segments ``(k, 2, 2)`` of object ``index``'s outline (nothing for a hidden object)."""
    if not 0 <= index < len(scene.objects) or not scene.objects[index].visible:
        return np.zeros((0, 2, 2))
    return _segments(scene, silhouette(scene, scene.objects[index]))[:MAX_SEGMENTS]


# -- gizmo and lights ----------------------------------------------------------------------------


def gizmo(scene, origin) -> list:
    """``[(image segment (2, 2), colour, label)]`` for the axes at world point ``origin``."""
    o = np.asarray(origin, np.float64)
    length = GIZMO_FRACTION * max(float(np.linalg.norm(np.asarray(scene.camera.eye) - o)), 1e-6)
    out = []
    for axis, color, label in AXES:
        seg = _segments(scene, np.array([[o, o + length * np.asarray(axis)]]))
        if len(seg):
            out.append((seg[0], color, label))
    return out


def lights(scene, selected: int | None = None) -> list:
    """``[(kind, image points, label, selected)]``: a point light's position ``(1, 2)``; a directional
    light's arrow ``(2, 2)``, from a fifth of the target's distance up-light of the target towards it."""
    c = scene.camera
    target = np.asarray(c.target, np.float64)
    reach = 0.2 * float(np.linalg.norm(np.asarray(c.eye) - target))
    out = []
    for i, light in enumerate(scene.lights):
        label = f"L{i}"
        if light.kind == "point":
            xy, front = project(scene, [light.position])
            if front[0]:
                out.append(("point", xy, label, i == selected))
        elif light.kind == "directional":
            d = np.asarray(light.direction, np.float64)
            n = float(np.linalg.norm(d))
            if n == 0.0:
                continue
            # from up-light of the target towards it, stopping short (the gizmo is often at the target)
            seg = _segments(scene, np.array([[target - reach * d / n, target - 0.35 * reach * d / n]]))
            if len(seg):
                out.append(("directional", seg[0], label, i == selected))
    return out


def compute(state: OverlayState, session, view=None) -> None:
    """Fill ``state`` for the session's scene and selection (once per scene generation and image size)."""
    sc = session.scene if view is None else shown_scene(session, view)
    key = (session.generation, session.selected_object, session.selected_light, sc.render.size)
    if state.key == key:
        return
    state.key = key
    i = session.selected_object if sc.objects else None
    state.outline = outline(sc, i) if i is not None else np.zeros((0, 2, 2))
    origin = sc.objects[i].translate if i is not None else (0.0, 0.0, 0.0)
    state.gizmo = gizmo(sc, origin)
    state.lights = lights(sc, session.selected_light)


# -- drawing ---------------------------------------------------------------------------------------


def image_origin(p) -> tuple[float, float]:
    """The window point of placement ``p``'s image's top left corner (the images zoom and pan in their panes)."""
    return tuple(p.origin)


def shown_scene(session, view):
    """The session's scene at the size its images are rendered at (``view.rendered``: the pane's size while the
    render size follows the window), the size image pixels and projections are counted in."""
    return view.rendered(session.scene)


def image_to_window(p, xy: np.ndarray) -> np.ndarray:
    """Image pixel coordinates -> window pixels of placement ``p``."""
    return np.asarray(xy, np.float64) * p.scale + np.array(image_origin(p), np.float64)


def draw(state: OverlayState, session, view, ratio: float) -> None:
    """Draw the overlay over every image pane (imgui's background list: under the panels, over the images)."""
    if not state.show or not view.placements:
        return
    from imgui_bundle import imgui

    compute(state, session, view)
    dl = imgui.get_background_draw_list()
    col = lambda c: imgui.color_convert_float4_to_u32(imgui.ImVec4(*c))
    vec = lambda q: imgui.ImVec2(float(q[0]) / ratio, float(q[1]) / ratio)
    for p in view.placements:
        if p.source == "diff":
            continue
        r = p.rect
        dl.push_clip_rect(vec((r.x, r.y)), vec((r.x + r.w, r.y + r.h)), True)
        # the outline's segments (hundreds) converted at once: one call each is what is left of the per-line work
        outline_color, add_line, v2 = col(OUTLINE_COLOR), dl.add_line, imgui.ImVec2
        for ax, ay, bx, by in (image_to_window(p, state.outline.reshape(-1, 2)) / ratio).reshape(-1, 4).tolist():
            add_line(v2(ax, ay), v2(bx, by), outline_color, 2.0)
        for seg, color, label in state.gizmo:
            a, b = image_to_window(p, seg)
            dl.add_line(vec(a), vec(b), col(color), 2.5)
            dl.add_text(vec(b + 3.0), col(color), label)
        for kind, pts, label, chosen in state.lights:
            w = image_to_window(p, pts)
            thick = 2.5 if chosen else 1.5
            if kind == "point":
                dl.add_circle(vec(w[0]), 7.0, col(LIGHT_COLOR), 16, thick)
                dl.add_text(vec(w[0] + 8.0), col(LIGHT_COLOR), label)
            else:
                a, b = w
                dl.add_line(vec(a), vec(b), col(LIGHT_COLOR), thick)
                d = b - a
                n = float(np.hypot(*d))
                if n > 1e-6:  # the arrow head: two strokes back from the tip
                    d /= n
                    side = np.array([-d[1], d[0]])
                    for s in (1.0, -1.0):
                        dl.add_line(vec(b), vec(b - 10.0 * d + s * 5.0 * side), col(LIGHT_COLOR), thick)
                dl.add_text(vec(a + 3.0), col(LIGHT_COLOR), label)
        dl.pop_clip_rect()
