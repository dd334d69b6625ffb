"""Render a :class:`softrender.Scene` with OpenGL: the reference the software path is compared with.

The same scene model, the same uniforms (``softrender.shading.object_uniforms``
computes them for both back ends), the GLSL twins of the shaders, into an
RGBA8 + 24-bit depth framebuffer object. The result keeps the one contract:
``(H, W, 4) uint8`` with row 0 at the top.
"""

from __future__ import annotations

import weakref

import numpy as np

from softrender.geometry import object_meshes
from softrender.shading import camera_matrices, get_shader, light_uniforms, object_uniforms

from .context import get_context
from .programs import build_program


class GLRenderer:
    """Renders scenes on one moderngl context, keeping programs, buffers and framebuffers between frames.

    Parameters
    ----------
    ctx : moderngl.Context or None
        The context to draw with: None for the process's headless one; the
        viewer passes its window's context.
    """

    def __init__(self, ctx=None):
        self.ctx = ctx if ctx is not None else get_context()
        self._programs: dict[str, object] = {}
        self._meshes = weakref.WeakKeyDictionary()  # Mesh -> {"buffers": (...), shader name: vao}
        self._fbo = None
        self._fbo_size = None

    # -- resources ---------------------------------------------------------

    def program(self, shader):
        prog = self._programs.get(shader.name)
        if prog is None:
            prog = self._programs[shader.name] = build_program(self.ctx, shader)
        return prog

    def vertex_array(self, shader, mesh):
        entry = self._meshes.get(mesh)
        if entry is None:
            colors = mesh.colors if mesh.colors is not None else np.ones_like(mesh.positions)
            entry = {"buffers": (self.ctx.buffer(mesh.positions.tobytes()), self.ctx.buffer(mesh.normals.tobytes()),
                                 self.ctx.buffer(colors.astype(np.float32).tobytes()),
                                 self.ctx.buffer(mesh.indices.tobytes()))}
            self._meshes[mesh] = entry
        vao = entry.get(shader.name)
        if vao is None:
            prog = self.program(shader)
            pos, nrm, col, ibo = entry["buffers"]
            content = [(b, "3f", name) for b, name in ((pos, "in_position"), (nrm, "in_normal"), (col, "in_color"))
                       if name in prog]
            vao = entry[shader.name] = self.ctx.vertex_array(prog, content, ibo, index_element_size=4)
        return vao

    def framebuffer(self, width: int, height: int):
        if self._fbo_size != (width, height):
            old = self._fbo
            # Create the new one first: moderngl rebinds the previously bound framebuffer after
            # creating one, which is an error if that one was already released.
            self._fbo = self.ctx.framebuffer(
                color_attachments=[self.ctx.renderbuffer((width, height), components=4)],
                depth_attachment=self.ctx.depth_renderbuffer((width, height)))
            self._fbo_size = (width, height)
            if old is not None:
                for attachment in (*old.color_attachments, old.depth_attachment):
                    attachment.release()
                old.release()
        return self._fbo

    # -- drawing -----------------------------------------------------------

    def draw(self, scene, fbo=None):
        """Draw ``scene`` into ``fbo`` (default: an RGBA8 + depth24 framebuffer of the scene's size); returns it."""
        import moderngl

        ctx = self.ctx
        width, height = scene.render.size
        fbo = fbo or self.framebuffer(width, height)
        fbo.use()
        ctx.viewport = (0, 0, width, height)
        fbo.clear(*scene.render.clear_color, depth=1.0)
        ctx.disable(moderngl.BLEND)
        ctx.enable(moderngl.DEPTH_TEST)
        ctx.depth_func = "<"
        ctx.front_face = "ccw"
        if scene.render.cull == "none":
            ctx.disable(moderngl.CULL_FACE)
        else:
            ctx.enable(moderngl.CULL_FACE)
            ctx.cull_face = scene.render.cull
        ctx.wireframe = scene.render.mode == "line"

        view, proj = camera_matrices(scene)
        lights = light_uniforms(scene)
        for i, obj in enumerate(scene.objects):
            if not obj.visible:
                continue
            shader = get_shader(obj.shader)
            prog = self.program(shader)
            set_uniforms(prog, object_uniforms(scene, obj, view, proj, lights))
            for mesh in object_meshes(scene, obj, key=f"objects[{i}]"):
                self.vertex_array(shader, mesh).render(moderngl.TRIANGLES)
        ctx.wireframe = False
        err = ctx.error
        if err != "GL_NO_ERROR":
            raise RuntimeError(f"OpenGL error while drawing: {err}")
        return fbo

    def render(self, scene) -> np.ndarray:
        """``(H, W, 4) uint8``, row 0 at the top."""
        width, height = scene.render.size
        fbo = self.draw(scene)
        data = fbo.read(components=4, alignment=1)
        return np.frombuffer(data, np.uint8).reshape(height, width, 4)[::-1].copy()

    def read_depth(self, scene) -> np.ndarray:
        """The depth buffer of the last frame drawn at the scene's size, float in [0, 1], row 0 at the top."""
        width, height = scene.render.size
        data = self.framebuffer(width, height).read(attachment=-1, dtype="f4", alignment=1)
        return np.frombuffer(data, np.float32).reshape(height, width)[::-1].astype(np.float64)


def set_uniforms(prog, uniforms: dict) -> None:
    """Write every uniform the program uses; matrices go column-major, as GLSL reads them."""
    for name, value in uniforms.items():
        if name not in prog:
            continue  # unused uniforms are optimised away by the GLSL compiler
        value = np.asarray(value)
        if value.ndim == 2 and value.shape[0] == value.shape[1]:
            prog[name].write(np.ascontiguousarray(value.T, np.float32).tobytes())
        elif value.ndim == 0:
            prog[name].value = value.item()
        else:
            dtype = np.int32 if np.issubdtype(value.dtype, np.integer) else np.float32
            prog[name].write(np.ascontiguousarray(value, dtype).tobytes())


_default: GLRenderer | None = None


def render(scene) -> np.ndarray:
    """Render ``scene`` with OpenGL on the process's headless context: ``(H, W, 4) uint8``, row 0 at the top."""
    global _default
    if _default is None:
        _default = GLRenderer()
    return _default.render(scene)
