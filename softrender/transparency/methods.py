"""Transparency methods: in which order objects are drawn, and how their fragments reach the framebuffer.

One registry, read by the scene parser, the software pipeline, glref and the viewer.

``none``
    No blending: every fragment replaces the stored one (depth test as set).
``ordered``
    OpenGL blending in submission order, depth test and depth writes as set.
``sorted``
    Opaque objects first, then transparent objects back to front by the
    distance from the eye to their centre, blended in that order.
``abuffer``
    The original framework's order-independent transparency: opaque objects
    first; then per-pixel lists of the transparent fragments (colour, alpha,
    depth), each sorted back to front, those behind the opaque depth dropped,
    the rest blended over the opaque colour with the selected blend state.
    Lists are resolved in parallel, one pixel per task. The A-buffer holds at
    most ``ABUFFER_CAP`` fragments; a scene that needs more is an error saying
    how many it needs.
``depth_peeling``
    Everitt's depth peeling run from the back: one pass per layer keeps, at
    each pixel, the farthest transparent fragment in front of the previous
    layer's depth (the opaque depth at first) and blends it into the colour
    with its object's blend state, so the layers arrive back to front and
    every blend state gives the sorted result; ``peel_layers`` passes (the
    farthest layers), or (0) until a pass peels nothing.
``weighted``
    McGuire and Bavoil's weighted blended OIT (2013, equation 7 weights):
    approximate; reports its error against an exact method instead of a pass.
``dual_depth_peeling``, ``linked_list``
    OpenGL-only algorithms with exact results (Bavoil and Myers' dual depth
    peeling; per-pixel linked lists in shader storage); the software path
    draws them with the A-buffer, whose result they must equal.
``bsp``
    Transparent meshes split and drawn back to front through a BSP tree per
    mesh (see ``bsp``), objects by ``render_order`` then far to near, blended
    in that order: exact within a mesh, wrong where transparent objects
    interpenetrate.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from softrender.errors import SceneError
from softrender.pipeline.rasterize import DEPTH_MAX, TooManyFragments

ABUFFER_CAP = 20_000_000  # fragments: about 1 GB of lists and shaded colours


@dataclass(frozen=True)
class Method:
    """A transparency method.

    Attributes
    ----------
    name : str
    order : ``(scene, draws) -> list[int]``, the drawing order of the draws
    draw : ``(scene, draws, order, fb)``, draws the transparent draws ``order`` over the opaque framebuffer
    exact : bool, whether it gives the same image as the A-buffer on any scene (up to rounding)
    blend_states : str, ``"any"`` or ``"over"`` (composites with the over operator only)
    """

    name: str
    order: Callable
    draw: Callable | None
    exact: bool = True
    blend_states: str = "any"


METHODS: dict[str, Method] = {}


def register_method(method: Method) -> Method:
    if method.name in METHODS:
        raise ValueError(f"a transparency method named {method.name!r} is already registered")
    METHODS[method.name] = method
    return method


def get_method(name: str) -> Method:
    try:
        return METHODS[name]
    except KeyError:
        raise KeyError(f"unknown transparency method {name!r}; valid: {', '.join(METHODS)}") from None


# ---------------------------------------------------------------------------
# What both back ends draw, and in which order


@dataclass(frozen=True)
class DrawItem:
    """One mesh of one object, as the orders see it (the software ``pipeline.Draw`` has the same fields).

    Attributes
    ----------
    object_index : int
    mesh : Mesh
    model : (4, 4) float32, the object's model matrix
    opaque : bool, every fragment has alpha 1 and simply replaces what is stored
    blend : BlendState
    """

    object_index: int
    mesh: object
    model: np.ndarray
    opaque: bool
    blend: object


def object_blend(scene, obj):
    """The blend state an object draws with: its own, else the scene's."""
    return obj.blend if obj.blend is not None else scene.render.blend


def is_opaque(scene, obj, shader, uniforms) -> bool:
    """Whether an object's fragments may skip blending: no blending at all, or alpha 1 under a replacing state."""
    if scene.render.transparency == "none":
        return True
    return shader.opaque(uniforms) and object_blend(scene, obj).replaces_when_opaque()


def mesh_to_draw(scene, mesh, opaque: bool, model):
    """The mesh as the method draws it: under ``bsp`` a transparent mesh is split and ordered back to front."""
    if scene.render.transparency == "bsp" and not opaque:
        from softrender.transparency.bsp import ordered_mesh

        return ordered_mesh(mesh, model, scene.camera.eye)
    return mesh


def draw_items(scene) -> list[DrawItem]:
    """Every visible object's meshes, in submission order, with what the orders need."""
    from softrender.scene.geometry import object_meshes
    from softrender.shading.shaders import get_shader, object_uniforms

    items = []
    for i, obj in enumerate(scene.objects):
        if not obj.visible:
            continue
        shader = get_shader(obj.shader)
        u = object_uniforms(scene, obj)
        opaque, blend = is_opaque(scene, obj, shader, u), object_blend(scene, obj)
        for mesh in object_meshes(scene, obj, key=f"objects[{i}]"):
            items.append(DrawItem(i, mesh_to_draw(scene, mesh, opaque, u["model"]), u["model"], opaque, blend))
    return items


def drawing_order(scene, items) -> list[int]:
    """The order in which the scene's transparency method draws ``items`` (indices)."""
    return get_method(scene.render.transparency).order(scene, items)


# ---------------------------------------------------------------------------
# Orders


def submission_order(scene, draws) -> list[int]:
    return list(range(len(draws)))


def opaque_first(scene, draws) -> list[int]:
    """Opaque draws first, then the transparent ones, each in submission order."""
    return [i for i, d in enumerate(draws) if d.opaque] + [i for i, d in enumerate(draws) if not d.opaque]


def eye_distance(scene, draw) -> float:
    """Distance from the eye to the centre of a draw's mesh bounding box, in world space."""
    lo, hi = draw.mesh.positions.min(axis=0), draw.mesh.positions.max(axis=0)
    centre = draw.model.astype(np.float64) @ np.append((lo + hi) / 2.0, 1.0)
    return float(np.linalg.norm(centre[:3] - np.asarray(scene.camera.eye, np.float64)))


def by_render_order(scene, draws) -> list[int]:
    """Opaque draws first; then transparent ones by ``render_order``, then from the farthest to the nearest."""
    opaque = [i for i, d in enumerate(draws) if d.opaque]
    rest = [i for i, d in enumerate(draws) if not d.opaque]
    return opaque + sorted(rest, key=lambda i: (scene.objects[draws[i].object_index].render_order,
                                               -eye_distance(scene, draws[i])))


def back_to_front(scene, draws) -> list[int]:
    """Opaque draws in submission order, then transparent ones from the farthest to the nearest (stable)."""
    ### BEGIN SOLUTION
    opaque = [i for i, d in enumerate(draws) if d.opaque]
    rest = [i for i, d in enumerate(draws) if not d.opaque]
    return opaque + sorted(rest, key=lambda i: -eye_distance(scene, draws[i]))
    ### END SOLUTION


# ---------------------------------------------------------------------------
# Shared pieces


def transparent_fragments(scene, draws, order, fb, bound=None, cap=None):
    """Rasterize and shade the draws ``order``: the batch, the fragment stream and its float RGBA.

    More than ``cap`` fragments (default :data:`ABUFFER_CAP`) is a :class:`SceneError` saying how many.
    """
    from softrender.pipeline.fragment import scatter_rows
    from softrender.pipeline.draw import batch, rasterize_stream, shade

    b = batch(draws, order)
    cap = ABUFFER_CAP if cap is None else cap
    if bound is None:
        bound = fb.depth
    try:
        frags = rasterize_stream(scene, b, bound, cap)
    except TooManyFragments as e:
        raise SceneError(f"{scene.render.transparency}: the scene makes {e.count} transparent fragments, more than "
                         f"the A-buffer's cap of {cap}", scene.path, "render.transparency") from None
    rgba = None
    for rows, colors in shade(draws, b, None, frags.tri, frags.b1, frags.b2, frags.pixel, fb.depth.shape[1],
                              coverage=frags.coverage):
        if len(rows) == len(frags):  # one draw has them all, in order
            rgba = np.ascontiguousarray(colors, np.float32)
        else:
            if rgba is None:
                rgba = np.empty((len(frags), 4), np.float32)
            scatter_rows(rgba, rows, colors)
    if rgba is None:
        rgba = np.empty((0, 4), np.float32)
    return b, frags, rgba


def draw_states(scene, draws):
    """codes (D, 6), constant (D, 4) and flags (D,) for every draw of the frame."""
    from softrender.pipeline.merge import BLEND, WRITE_DEPTH

    n = len(draws)
    codes = np.zeros((n, 6), np.int64)
    constant = np.zeros((n, 4), np.float32)
    flags = np.zeros(n, np.int64)
    blending = scene.render.transparency != "none"
    depth_test, depth_write = scene.render.depth_test, scene.render.depth_write
    for i, d in enumerate(draws):
        c, k = d.blend.codes()
        codes[i], constant[i] = c, k
        blended = blending and not d.opaque
        flags[i] = (BLEND if blended else 0) | (WRITE_DEPTH if depth_test and (depth_write or not blended) else 0)
    return codes, constant, flags


# ---------------------------------------------------------------------------
# Methods


def draw_ordered(scene, draws, order, fb) -> None:
    """OpenGL's per-fragment operations on the fragments of ``order``, in order."""
    from softrender.pipeline.merge import merge_ordered

    depth_test = scene.render.depth_test
    bound = fb.depth if depth_test else np.full(fb.depth.shape, np.iinfo(np.uint32).max, np.uint32)
    b, frags, rgba = transparent_fragments(scene, draws, order, fb, bound=bound, cap=np.iinfo(np.int64).max)
    codes, constant, flags = draw_states(scene, draws)
    merge_ordered(frags.band_start, frags.pixel, frags.depth, b.draw[frags.tri], rgba, codes, constant, flags,
                  depth_test, fb.color.reshape(-1, 4), fb.depth.reshape(-1))


def draw_abuffer(scene, draws, order, fb) -> None:
    """Per-pixel lists, sorted back to front, blended over the opaque colour (band by band, see
    ``merge.resolve_abuffer``)."""
    from softrender.pipeline.merge import resolve_abuffer, unorm8_colors

    b, frags, rgba = transparent_fragments(scene, draws, order, fb)
    codes, constant, _ = draw_states(scene, draws)
    resolve_abuffer(frags.band_start, frags.pixel, frags.depth, frags.tri, b.draw, unorm8_colors(rgba), codes,
                    constant, fb.depth.reshape(-1), fb.color.reshape(-1, 4))


def draw_depth_peeling(scene, draws, order, fb) -> None:
    """Depth peeling from the back (reverse depth peeling), exact for every blend state.

    Each pass keeps, per pixel, the farthest transparent fragment strictly in
    front of the previous layer's depth (the opaque depth for the first
    pass) and blends it into the colour at once with its own draw's blend
    state (``merge.blend_layer``): the layers reach the framebuffer back to
    front, as sorted drawing would bring them, so any blend function,
    equation and blend colour, per object, gives the A-buffer's image.
    Fragments of equal depth at a pixel form one layer: the first in stream
    order is kept. ``peel_layers`` passes (the farthest layers), or (0)
    until a pass peels nothing.
    """
    from softrender.pipeline.merge import blend_layer, peel_back_layer, unorm8_colors

    b, frags, rgba = transparent_fragments(scene, draws, order, fb)
    codes, constant, _ = draw_states(scene, draws)
    src = unorm8_colors(rgba)
    bound = fb.depth.reshape(-1).copy()             # the previous layer's depth; first the opaque one
    chosen = np.empty(fb.depth.size, np.int64)
    color = fb.color.reshape(-1, 4)
    limit = scene.render.peel_layers or np.iinfo(np.int64).max
    layers = 0
    while layers < limit:
        if peel_back_layer(frags.band_start, frags.pixel, frags.depth, bound, chosen) == 0:
            break  # the occlusion query found nothing left
        blend_layer(chosen, src, frags.tri, b.draw, codes, constant, frags.depth, bound, color)
        layers += 1


def draw_weighted(scene, draws, order, fb) -> None:
    """Weighted blended order-independent transparency (McGuire and Bavoil 2013), approximate."""
    from softrender.pipeline.merge import weighted_resolve

    b, frags, rgba = transparent_fragments(scene, draws, order, fb)
    cam = scene.camera
    weighted_resolve(frags.band_start, frags.pixel, frags.depth, rgba, cam.near, cam.far, fb.color.reshape(-1, 4))


for _m in (
    Method("none", submission_order, None),
    Method("ordered", submission_order, draw_ordered),
    Method("sorted", back_to_front, draw_ordered, exact=False),
    Method("abuffer", opaque_first, draw_abuffer),
    Method("bsp", by_render_order, draw_ordered, exact=False),
    Method("depth_peeling", opaque_first, draw_depth_peeling),
    Method("dual_depth_peeling", opaque_first, draw_abuffer),
    Method("linked_list", opaque_first, draw_abuffer),
    Method("weighted", opaque_first, draw_weighted, exact=False, blend_states="over"),
):
    register_method(_m)
