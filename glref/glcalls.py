"""The few OpenGL calls moderngl does not wrap, loaded through the process's context: ``eglGetProcAddress``
for EGL, ``OSMesaGetProcAddress`` for OSMesa (an EGL address is a no-op without a current EGL context).

``glBlendColor`` is one: moderngl sets blend functions and equations but not
the constant colour that ``constant_color`` and ``constant_alpha`` read. The
per-draw-buffer blend state of GL 4.0 (``glBlendFuncSeparatei``,
``glBlendEquationSeparatei``), which dual depth peeling needs, is another.
"""

from __future__ import annotations

import ctypes
import functools


@functools.lru_cache(maxsize=None)
def _proc(name: str, *argtypes):
    from .context import proc_address

    address = proc_address(name)
    if not address:
        raise RuntimeError(f"OpenGL function {name} is not available")
    return ctypes.CFUNCTYPE(None, *argtypes)(address)


def blend_color(r: float, g: float, b: float, a: float) -> None:
    """``glBlendColor`` on the current context."""
    f = ctypes.c_float
    _proc("glBlendColor", f, f, f, f)(r, g, b, a)


def blend_func_i(buf: int, src_rgb: int, dst_rgb: int, src_alpha: int, dst_alpha: int) -> None:
    """``glBlendFuncSeparatei`` (GL 4.0): the blend factors of one draw buffer only."""
    u = ctypes.c_uint
    _proc("glBlendFuncSeparatei", u, u, u, u, u)(buf, src_rgb, dst_rgb, src_alpha, dst_alpha)


def blend_equation_i(buf: int, mode_rgb: int, mode_alpha: int) -> None:
    """``glBlendEquationSeparatei`` (GL 4.0): the blend equations of one draw buffer only."""
    u = ctypes.c_uint
    _proc("glBlendEquationSeparatei", u, u, u)(buf, mode_rgb, mode_alpha)
