"""Render a :class:`softrender.Scene` with OpenGL: the reference the software path is compared with.

The same scene model, the same uniforms (``softrender.shading.shaders.object_uniforms``
computes them for both back ends), the GLSL twins of the shaders, into an
RGBA8 + 24-bit depth framebuffer object. The result keeps the one contract:
``(H, W, 4) uint8`` with row 0 at the top.
"""

from __future__ import annotations

import weakref

import numpy as np

from .context import get_context
from .programs import build_program, build_variant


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

    def program(self, shader, variant: str | None = None):
        """The twin of ``shader``; with ``variant``, its fragment shader ending in ``shaders_glsl/oit_<variant>.glsl``."""
        key = shader.name if variant is None else (shader.name, variant)
        prog = self._programs.get(key)
        if prog is None:
            prog = self._programs[key] = (build_program(self.ctx, shader) if variant is None
                                          else build_variant(self.ctx, shader, variant))
        return prog

    def vertex_array(self, shader, mesh, variant: str | None = None):
        entry = self._meshes.get(mesh)
        if entry is None:
            colors = mesh.colors if mesh.colors is not None else np.ones_like(mesh.positions)
            entry = {"buffers": (self.ctx.buffer(mesh.positions.tobytes()), self.ctx.buffer(mesh.normals.tobytes()),
                                 self.ctx.buffer(colors.astype(np.float32).tobytes()),
                                 self.ctx.buffer(mesh.indices.tobytes()))}
            self._meshes[mesh] = entry
        key = shader.name if variant is None else (shader.name, variant)
        vao = entry.get(key)
        if vao is None:
            prog = self.program(shader, variant)
            pos, nrm, col, ibo = entry["buffers"]
            content = [(b, "3f", name) for b, name in ((pos, "in_position"), (nrm, "in_normal"), (col, "in_color"))
                       if name in prog]
            content += [(self._extra_buffer(entry, mesh, name), fmt, name)
                        for name, fmt in (("in_uv", "2f"), ("in_tangent", "4f")) if name in prog]
            vao = entry[key] = self.ctx.vertex_array(prog, content, ibo, index_element_size=4)
        return vao

    def _extra_buffer(self, entry, mesh, name):
        """The mesh's UVs (``in_uv``) or tangent frames (``in_tangent``, ``softrender.shading.materials.tangents_of``)."""
        buf = entry.get(name)
        if buf is None:
            n = len(mesh.positions)
            if name == "in_uv":
                data = mesh.uvs if mesh.uvs is not None else np.zeros((n, 2), np.float32)
            elif mesh.uvs is not None or mesh.tangents is not None:
                from softrender.shading.materials import tangents_of

                data = tangents_of(mesh)
            else:
                data = np.tile(np.float32([1.0, 0.0, 0.0, 1.0]), (n, 1))
            buf = entry[name] = self.ctx.buffer(np.ascontiguousarray(data, np.float32).tobytes())
        return buf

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
        """Draw ``scene`` into ``fbo`` (default: an RGBA8 + depth24 framebuffer of the scene's size); returns it.

        The draw list and its order are the software path's
        (``softrender.pipeline.drawlist``). A method whose OpenGL pass is
        ``IN_ORDER`` (``none``, ``ordered``, ``sorted``, ``bsp``) is plain
        OpenGL blending in that order; the order-independent ones draw the
        opaque items here and hand the transparent ones to their pass in
        ``glref.oit.PASSES``.
        """
        from softrender.pipeline.drawlist import draw_list, drawing_order
        from softrender.transparency.registry import IN_ORDER, get_method, gl_of

        ctx = self.ctx
        width, height = scene.render.size
        fbo = fbo or self.framebuffer(width, height)
        fbo.use()
        ctx.viewport = (0, 0, width, height)
        fbo.clear(*scene.render.clear_color, depth=1.0)
        self.set_raster_state(scene)

        items = draw_list(scene)
        order = drawing_order(scene, items)
        if gl_of(get_method(scene.render.transparency)) == IN_ORDER:
            self.draw_items(scene, items, order, fbo)
        else:
            from .oit import draw_transparent

            self.draw_items(scene, items, [i for i in order if items[i].opaque], fbo)
            draw_transparent(self, scene, items, [i for i in order if not items[i].opaque], fbo)
        ctx.wireframe = False
        fbo.depth_mask = True
        err = ctx.error
        if err != "GL_NO_ERROR":
            raise RuntimeError(f"OpenGL error while drawing: {err}")
        return fbo

    def set_raster_state(self, scene) -> None:
        """Depth test, culling, polygon mode: the state every pass of a frame shares."""
        import moderngl

        ctx = self.ctx
        ctx.disable(moderngl.BLEND)
        if scene.render.depth_test:
            ctx.enable(moderngl.DEPTH_TEST)
            ctx.depth_func = "<"
        else:
            ctx.disable(moderngl.DEPTH_TEST)
        ctx.front_face = "ccw"
        if scene.render.cull == "none":
            ctx.disable(moderngl.CULL_FACE)
        else:
            ctx.enable(moderngl.CULL_FACE)
            ctx.cull_face = scene.render.cull
        ctx.wireframe = scene.render.mode == "line"

    def set_blend_state(self, blend, fbo, enabled: bool, depth_write: bool) -> None:
        """glBlendFuncSeparate, glBlendEquationSeparate, glBlendColor and the depth mask for one draw."""
        import moderngl

        from softrender.scene.blend import GL_EQUATIONS, GL_FACTORS

        from .glcalls import blend_color

        if not enabled:
            self.ctx.disable(moderngl.BLEND)
            fbo.depth_mask = True
            return
        s, d, sa, da, e, ea = blend.resolved()
        self.ctx.enable(moderngl.BLEND)
        self.ctx.blend_func = (GL_FACTORS[s], GL_FACTORS[d], GL_FACTORS[sa], GL_FACTORS[da])
        self.ctx.blend_equation = (GL_EQUATIONS[e], GL_EQUATIONS[ea])
        blend_color(*blend.color)
        fbo.depth_mask = depth_write

    def draw_item(self, scene, item, variant=None, extra_uniforms=None):
        """Draw one item of the draw list with its shader and uniforms (the blend state is the caller's).

        ``variant`` draws with a variant of the twin (``program``), ``extra_uniforms`` are its own.
        """
        import moderngl

        prog = self.program(item.shader, variant)
        set_uniforms(prog, {**item.uniforms, **(extra_uniforms or {})})
        self.vertex_array(item.shader, item.mesh, variant).render(moderngl.TRIANGLES)

    def draw_items(self, scene, items, order, fbo) -> None:
        """Draw ``items[i] for i in order`` with OpenGL blending (opaque items replace, the others blend)."""
        from softrender.transparency.registry import get_method

        blending = get_method(scene.render.transparency).blends
        for i in order:
            item = items[i]
            self.set_blend_state(item.blend, fbo, blending and not item.opaque, scene.render.depth_write)
            self.draw_item(scene, item)
        self.set_blend_state(None, fbo, False, True)

    def render(self, scene) -> np.ndarray:
        """``(H, W, 4) uint8``, row 0 at the top."""
        width, height = scene.render.size
        fbo = self.draw(scene)
        data = fbo.read(components=4, alignment=1)
        return np.frombuffer(data, np.uint8).reshape(height, width, 4)[::-1].copy()

    def read_depth(self, scene, fbo=None) -> np.ndarray:
        """The depth buffer of the last frame drawn into ``fbo`` (default: the renderer's own), float in [0, 1],
        row 0 at the top."""
        width, height = scene.render.size
        fbo = fbo or self.framebuffer(width, height)
        data = fbo.read(components=1, attachment=-1, dtype="f4", alignment=1)
        return np.frombuffer(data, np.float32).reshape(height, width)[::-1].astype(np.float64)

    def read_depth24(self, scene, fbo=None) -> np.ndarray:
        """The depth buffer of the last frame drawn into ``fbo`` (default: the renderer's own) as the stored 24-bit
        unorm integers, (H, W) uint32, row 0 at the top.

        Read as ``GL_UNSIGNED_INT``, which carries the 24 bits in its top bits (reading it as float would round
        the values to float32 on the way, ``read_depth``, and lose the last bit near 1).
        """
        width, height = scene.render.size
        fbo = fbo or self.framebuffer(width, height)
        data = fbo.read(components=1, attachment=-1, dtype="u4", alignment=1)
        return (np.frombuffer(data, np.uint32).reshape(height, width)[::-1] >> 8).astype(np.uint32)


def set_uniforms(prog, uniforms: dict) -> None:
    """Write every uniform the program uses; matrices go column-major, as GLSL reads them.

    ``uniforms["textures"]`` (slot -> ``softrender.shading.texture.BoundTexture``) is no
    uniform: those textures are bound to the units their sampler uniforms name.
    """
    if uniforms.get("textures"):
        from .textures import bind_textures

        bind_textures(prog.ctx, uniforms)
    for name, value in uniforms.items():
        if name not in prog or name == "textures":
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
