"""The software render loop, stage by stage.

::

    per object:  uniforms -> vertex shading -> primitive assembly + clipping
    per frame:   perspective divide + viewport + snapping -> culling
                 -> rasterization with the depth test (visibility buffer)
                 -> fragment shading of the surviving fragments -> framebuffer

All draws of a frame go through the rasterizer together, in submission order,
so that the image is the one OpenGL's ordering rules give.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .clip import ClippedTriangles, clip_triangles
from .cull import cull
from .fragment import group_by_draw, interpolate
from .framebuffer import Framebuffer
from .geometry import object_meshes
from .mesh import Mesh
from .rasterize import VisibilityBuffer, rasterize_fill, rasterize_lines
from .scene import Scene
from .shading import Shader, camera_matrices, get_shader, light_uniforms, object_uniforms
from .viewport import to_window


@dataclass(frozen=True)
class Draw:
    """One mesh of one object after vertex shading and clipping.

    Attributes
    ----------
    shader : Shader
    uniforms : dict, the shader's uniforms by GLSL name
    mesh : Mesh
    varyings : (n, c) float32, the vertex shader's outputs per vertex
    triangles : ClippedTriangles
    """

    shader: Shader
    uniforms: dict
    mesh: Mesh
    varyings: np.ndarray
    triangles: ClippedTriangles


def vertex_stage(scene: Scene) -> list[Draw]:
    """Shade the vertices of every visible object and clip its triangles."""
    view, proj = camera_matrices(scene)
    lights = light_uniforms(scene)
    draws = []
    for i, obj in enumerate(scene.objects):
        if not obj.visible:
            continue
        shader = get_shader(obj.shader)
        u = object_uniforms(scene, obj, view, proj, lights)
        for mesh in object_meshes(scene, obj, key=f"objects[{i}]"):
            clip, varyings = shader.vertex(u, mesh)
            draws.append(Draw(shader, u, mesh, varyings, clip_triangles(clip, mesh.indices)))
    return draws


def draw_frame(scene: Scene) -> Framebuffer:
    """Render ``scene`` into a new :class:`Framebuffer`."""
    width, height = scene.render.size
    draws = vertex_stage(scene)

    # One stream of triangles for the frame, remembering which draw each came from.
    clip = np.concatenate([d.triangles.clip for d in draws]) if draws else np.zeros((0, 3, 4))
    draw_of = np.concatenate([np.full(len(d.triangles.source), i, np.int64) for i, d in enumerate(draws)]) \
        if draws else np.zeros(0, np.int64)
    screen = cull(to_window(clip, width, height), scene.render.cull)

    vis = VisibilityBuffer.empty(width, height)
    if scene.render.mode == "line":
        edges = np.concatenate([d.triangles.edges for d in draws])[screen.prim] if draws else np.zeros((0, 3), bool)
        rasterize_lines(screen, edges, vis)
    else:
        rasterize_fill(screen, vis)

    fb = Framebuffer.cleared(width, height, scene.render.clear_color, depth=vis.depth)
    shade(draws, screen, draw_of, vis, fb)
    return fb


def shade(draws, screen, draw_of, vis: VisibilityBuffer, fb: Framebuffer) -> None:
    """Run each draw's fragment shader over its visible fragments and write the colours."""
    if not draws or len(screen) == 0:
        return
    tri_flat = vis.tri.ravel()
    # Per screen triangle: the clip weights and the source triangle in its own draw's mesh.
    weights = np.concatenate([d.triangles.weights for d in draws])[screen.prim]
    source = np.concatenate([d.triangles.source for d in draws])[screen.prim]
    b1, b2 = vis.b1.ravel(), vis.b2.ravel()
    for d, pixels in zip(draws, group_by_draw(tri_flat, draw_of[screen.prim], len(draws))):
        if len(pixels) == 0:
            continue
        v = interpolate(pixels, tri_flat, b1, b2, screen.inv_w, weights, source, d.mesh.indices, d.varyings)
        fb.write(pixels, d.shader.fragment(d.uniforms, d.shader.split(v)))


def render(scene: Scene) -> np.ndarray:
    """Render ``scene`` in software: ``(H, W, 4) uint8``, row 0 at the top."""
    return draw_frame(scene).image()
