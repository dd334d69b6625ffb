"""The frame's draw list: every visible object's meshes, in submission order, each with what drawing it takes.

Both back ends and the pixel inspector start a frame from :func:`draw_list`:
the software render loop shades, clips and culls its items
(``draw.vertex_stage``), glref hands them to OpenGL, and
:func:`drawing_order` (the scene's transparency method's) says in which
order both draw them. An item is *opaque* when its fragments may skip
blending: the method blends nothing, or the shader gives alpha 1 under a
blend state where an opaque fragment simply replaces the stored colour.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from softrender.scene.blend import BlendState
from softrender.scene.geometry import object_meshes
from softrender.scene.mesh import Mesh
from softrender.shading.shaders import Shader, camera_matrices, get_shader, light_uniforms, object_uniforms
from softrender.transparency.registry import get_method


@dataclass(frozen=True)
class DrawItem:
    """One mesh of one object, as the frame draws it.

    Attributes
    ----------
    object_index : int, the object's position in ``scene.objects``
    shader : Shader
    uniforms : dict, the shader's uniforms by GLSL name (``shading.shaders.object_uniforms``)
    mesh : Mesh, as the method draws it (``bsp``: a transparent mesh split and ordered back to front)
    blend : BlendState, the object's own, else the scene's
    opaque : bool, every fragment has alpha 1 and simply replaces what is stored
    """

    object_index: int
    shader: Shader
    uniforms: dict
    mesh: Mesh
    blend: BlendState
    opaque: bool

    @property
    def model(self) -> np.ndarray:
        """(4, 4) float32, the object's model matrix."""
        return self.uniforms["model"]


def object_blend(scene, obj) -> BlendState:
    """The blend state an object draws with: its own, else the scene's."""
    return obj.blend if obj.blend is not None else scene.render.blend


def is_opaque(scene, obj, shader, uniforms) -> bool:
    """Whether an object's fragments may skip blending: no blending at all, or alpha 1 under a replacing state."""
    if not get_method(scene.render.transparency).blends:
        return True
    return shader.opaque(uniforms) and object_blend(scene, obj).replaces_when_opaque()


def draw_list(scene, view=None, proj=None, lights=None) -> list[DrawItem]:
    """Every visible object's meshes, in submission order (``view``, ``proj``, ``lights``: computed if None)."""
    if view is None:
        view, proj = camera_matrices(scene)
    if lights is None:
        lights = light_uniforms(scene)
    method = get_method(scene.render.transparency)
    items = []
    for i, obj in enumerate(scene.objects):
        if not obj.visible:
            continue
        shader = get_shader(obj.shader)
        u = object_uniforms(scene, obj, view, proj, lights)
        blend, opaque = object_blend(scene, obj), is_opaque(scene, obj, shader, u)
        for mesh in object_meshes(scene, obj, key=f"objects[{i}]"):
            if not opaque and method.transparent_mesh is not None:
                mesh = method.transparent_mesh(scene, mesh, u["model"])
            items.append(DrawItem(i, shader, u, mesh, blend, opaque))
    return items


def drawing_order(scene, draws) -> list[int]:
    """The order in which the scene's transparency method draws ``draws`` (indices)."""
    return get_method(scene.render.transparency).order(scene, draws)
