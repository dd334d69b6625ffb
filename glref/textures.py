"""Textures on the OpenGL side: the same images and mip chains the software path samples.

A ``softrender.shading.texture.Texture`` becomes one ``GL_TEXTURE_2D`` per context,
``GL_RGBA8`` (linear, no sRGB decoding), every level of its numpy-built mip
chain uploaded explicitly with ``glTexImage2D`` (no ``glGenerateMipmap``, so
both paths filter the same texels). The sampler state (filter, wrap) belongs
to the object that samples it, so it is set each time the texture is bound.
"""

from __future__ import annotations

import ctypes
import weakref

from .glcalls import _proc

GL_TEXTURE_2D = 0x0DE1
GL_TEXTURE_MAG_FILTER, GL_TEXTURE_MIN_FILTER = 0x2800, 0x2801
GL_TEXTURE_WRAP_S, GL_TEXTURE_WRAP_T = 0x2802, 0x2803
GL_TEXTURE_BASE_LEVEL, GL_TEXTURE_MAX_LEVEL = 0x813C, 0x813D
GL_NEAREST, GL_LINEAR, GL_LINEAR_MIPMAP_LINEAR = 0x2600, 0x2601, 0x2703
GL_REPEAT, GL_MIRRORED_REPEAT, GL_CLAMP_TO_EDGE = 0x2901, 0x8370, 0x812F
GL_RGBA8, GL_RGBA, GL_UNSIGNED_BYTE = 0x8058, 0x1908, 0x1401
GL_UNPACK_ALIGNMENT, GL_PIXEL_UNPACK_BUFFER = 0x0CF5, 0x88EC

#: scene filter -> (GL_TEXTURE_MIN_FILTER, GL_TEXTURE_MAG_FILTER)
GL_FILTERS = {"nearest": (GL_NEAREST, GL_NEAREST), "linear": (GL_LINEAR, GL_LINEAR),
              "linear_mipmap_linear": (GL_LINEAR_MIPMAP_LINEAR, GL_LINEAR)}
GL_WRAPS = {"repeat": GL_REPEAT, "mirrored_repeat": GL_MIRRORED_REPEAT, "clamp_to_edge": GL_CLAMP_TO_EDGE}

_u, _i = ctypes.c_uint, ctypes.c_int
_TEXTURES: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()  # Texture -> {id(ctx): moderngl.Texture}


def _tex_parameter(name: int, value: int) -> None:
    _proc("glTexParameteri", _u, _u, _i)(GL_TEXTURE_2D, name, value)


def gl_texture(ctx, texture, unit: int):
    """The context's ``GL_TEXTURE_2D`` of ``texture`` (uploaded on first use, through ``unit``)."""
    per_ctx = _TEXTURES.setdefault(texture, {})
    tex = per_ctx.get(id(ctx))
    if tex is None:
        levels = texture.levels
        tex = ctx.texture((texture.width, texture.height), 4, levels[0].tobytes(), alignment=1)
        tex.use(location=unit)
        _proc("glBindBuffer", _u, _u)(GL_PIXEL_UNPACK_BUFFER, 0)
        _proc("glPixelStorei", _u, _i)(GL_UNPACK_ALIGNMENT, 1)
        image = _proc("glTexImage2D", _u, _i, _i, _i, _i, _i, _u, _u, ctypes.c_void_p)
        for i, level in enumerate(levels[1:], start=1):
            h, w = level.shape[:2]
            image(GL_TEXTURE_2D, i, GL_RGBA8, w, h, 0, GL_RGBA, GL_UNSIGNED_BYTE,
                  level.ctypes.data_as(ctypes.c_void_p))
        _tex_parameter(GL_TEXTURE_BASE_LEVEL, 0)
        _tex_parameter(GL_TEXTURE_MAX_LEVEL, len(levels) - 1)
        per_ctx[id(ctx)] = tex
    return tex


def bind(ctx, bound, unit: int) -> None:
    """Bind a ``softrender.shading.texture.BoundTexture`` to texture ``unit`` with its sampler state."""
    tex = gl_texture(ctx, bound.texture, unit)
    tex.use(location=unit)
    smp = bound.sampler
    min_filter, mag_filter = GL_FILTERS[smp.filter]
    _tex_parameter(GL_TEXTURE_MIN_FILTER, min_filter)
    _tex_parameter(GL_TEXTURE_MAG_FILTER, mag_filter)
    _tex_parameter(GL_TEXTURE_WRAP_S, GL_WRAPS[smp.wrap])
    _tex_parameter(GL_TEXTURE_WRAP_T, GL_WRAPS[smp.wrap])


def bind_textures(ctx, uniforms: dict) -> None:
    """Bind every texture of a uniforms dict (``uniforms["textures"]``, slot -> BoundTexture) to its
    unit, the value of the sampler uniform ``<slot>_map``."""
    for slot, bound in uniforms.get("textures", {}).items():
        bind(ctx, bound, int(uniforms[f"{slot}_map"]))
