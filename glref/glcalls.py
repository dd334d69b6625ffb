"""The few OpenGL calls moderngl does not wrap, loaded with eglGetProcAddress (the contexts here are EGL).

``glBlendColor`` is one: moderngl sets blend functions and equations but not
the constant colour that ``constant_color`` and ``constant_alpha`` read.
"""

from __future__ import annotations

import ctypes
import functools


@functools.lru_cache(maxsize=None)
def _proc(name: str, *argtypes):
    egl = ctypes.CDLL("libEGL.so.1")
    egl.eglGetProcAddress.restype = ctypes.c_void_p
    egl.eglGetProcAddress.argtypes = [ctypes.c_char_p]
    address = egl.eglGetProcAddress(name.encode())
    if not address:
        raise RuntimeError(f"OpenGL function {name} is not available")
    return ctypes.CFUNCTYPE(None, *argtypes)(address)


def blend_color(r: float, g: float, b: float, a: float) -> None:
    """``glBlendColor`` on the current context."""
    f = ctypes.c_float
    _proc("glBlendColor", f, f, f, f)(r, g, b, a)
