"""One headless OpenGL context per process (GL 3.3 core or newer), created on first use.

Two ways to get one, both Mesa's software rasterizer on a machine without a GPU:

- **EGL** (``libEGL``, surfaceless): moderngl's own standalone backend.
- **OSMesa** (``libOSMesa.so.8``, Debian's ``libosmesa6``): a core-profile context made through ctypes
  (``OSMesaCreateContextAttribs``), made current on a small client-memory buffer, and handed to
  ``moderngl.init_context`` with a loader that resolves GL entry points through ``OSMesaGetProcAddress``.
  glref draws into its own framebuffer objects, so the OSMesa buffer is never read.

``SOFTRENDER_GL_CONTEXT`` (``egl`` or ``osmesa``) or :func:`choose` picks one; left unset, EGL is tried
first and OSMesa when EGL cannot make a context.
"""

from __future__ import annotations

import ctypes
import os

_ctx = None
_kind: str | None = None      # "egl" or "osmesa", once the context exists
_choice: str | None = None    # set by choose(); wins over the environment
_osmesa = None                # keeps the OSMesa context, its buffer and the library alive

KINDS = ("egl", "osmesa")
ENV = "SOFTRENDER_GL_CONTEXT"


class GLUnavailable(RuntimeError):
    """No OpenGL context could be created (no moderngl, no EGL, no driver)."""


def choose(kind: str | None) -> None:
    """Ask for ``"egl"`` or ``"osmesa"`` (``None``: the environment, else EGL then OSMesa) before first use.

    Raises
    ------
    ValueError
        For another name.
    GLUnavailable
        When a context of another kind already exists in this process.
    """
    global _choice
    if kind is not None and kind not in KINDS:
        raise ValueError(f"unknown GL context {kind!r} (allowed: {', '.join(KINDS)})")
    if _ctx is not None and kind is not None and kind != _kind:
        raise GLUnavailable(f"this process already has a {_kind} OpenGL context; {kind} needs a new process")
    _choice = kind


def _requested() -> str | None:
    if _choice is not None:
        return _choice
    value = os.environ.get(ENV, "").strip().lower()
    if not value:
        return None
    if value not in KINDS:
        raise GLUnavailable(f"{ENV}={value!r}: allowed values are {', '.join(KINDS)}")
    return value


class _OSMesaLoader:
    """moderngl's loader protocol: ``load_opengl_function(name) -> address`` plus a no-op context manager
    (the one OSMesa context stays current on this thread) and ``release``."""

    # OSMesa attribute names and values (GL/osmesa.h)
    _FORMAT, _RGBA, _DEPTH_BITS, _STENCIL_BITS = 0x22, 0x1908, 0x30, 0x31
    _PROFILE, _CORE_PROFILE, _MAJOR, _MINOR = 0x33, 0x34, 0x36, 0x37
    _GL_UNSIGNED_BYTE = 0x1401
    _SIZE = 16  # the buffer made current; glref renders into FBOs of any size

    def __init__(self, library: str = "libOSMesa.so.8"):
        try:
            lib = ctypes.CDLL(library)
        except OSError as e:
            raise GLUnavailable(f"cannot load {library} ({e}); on Debian: apt-get install libosmesa6") from None
        lib.OSMesaCreateContextAttribs.restype = ctypes.c_void_p
        lib.OSMesaCreateContextAttribs.argtypes = [ctypes.POINTER(ctypes.c_int), ctypes.c_void_p]
        lib.OSMesaMakeCurrent.restype = ctypes.c_ubyte
        lib.OSMesaMakeCurrent.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_uint,
                                          ctypes.c_int, ctypes.c_int]
        lib.OSMesaGetProcAddress.restype = ctypes.c_void_p
        lib.OSMesaGetProcAddress.argtypes = [ctypes.c_char_p]
        lib.OSMesaDestroyContext.restype = None
        lib.OSMesaDestroyContext.argtypes = [ctypes.c_void_p]
        self.lib = lib
        self.handle = None
        # newest core profile first: llvmpipe offers 4.5; 3.3 is glref's floor
        for major, minor in ((4, 5), (4, 3), (3, 3)):
            attribs = (ctypes.c_int * 13)(self._FORMAT, self._RGBA, self._DEPTH_BITS, 24, self._STENCIL_BITS, 8,
                                          self._PROFILE, self._CORE_PROFILE, self._MAJOR, major,
                                          self._MINOR, minor, 0)
            self.handle = lib.OSMesaCreateContextAttribs(attribs, None)
            if self.handle:
                break
        if not self.handle:
            raise GLUnavailable("OSMesaCreateContextAttribs could not make a GL 3.3+ core context")
        self.buffer = (ctypes.c_ubyte * (self._SIZE * self._SIZE * 4))()
        if not lib.OSMesaMakeCurrent(self.handle, self.buffer, self._GL_UNSIGNED_BYTE, self._SIZE, self._SIZE):
            lib.OSMesaDestroyContext(self.handle)
            raise GLUnavailable("OSMesaMakeCurrent failed")

    def load_opengl_function(self, name: str) -> int:
        return self.lib.OSMesaGetProcAddress(name.encode()) or 0

    def __enter__(self):
        return self

    def __exit__(self, *args):
        return None

    def release(self):
        if self.handle:
            self.lib.OSMesaDestroyContext(self.handle)
            self.handle = None


def _create_egl(moderngl):
    try:
        return moderngl.create_standalone_context(backend="egl", require=330)
    except Exception as e:  # moderngl raises plain Exception when EGL is missing
        raise GLUnavailable(f"cannot create a headless EGL OpenGL context: {e} "
                            "(on Debian: apt-get install libegl1 libgl1)") from None


def _create_osmesa(moderngl):
    global _osmesa
    loader = _OSMesaLoader()
    try:
        moderngl.init_context(loader)  # sets moderngl's default context, returns nothing
        ctx = moderngl.get_context()
    except Exception as e:  # noqa: BLE001 - one line for the user
        loader.release()
        raise GLUnavailable(f"moderngl cannot use the OSMesa context: {e}") from None
    if ctx.version_code < 330:
        loader.release()
        raise GLUnavailable(f"OSMesa gave OpenGL {ctx.version_code}, glref needs 330 or newer")
    _osmesa = loader
    return ctx


def get_context():
    """The process's shared headless context (moderngl), made on first use as :func:`choose` or
    ``SOFTRENDER_GL_CONTEXT`` asks; unset, EGL and then OSMesa."""
    global _ctx, _kind
    if _ctx is None:
        try:
            import moderngl
        except ImportError as e:
            raise GLUnavailable(f"moderngl is not installed ({e}); pip install -e '.[gl]'") from None
        kind = _requested()
        if kind == "egl":
            _ctx = _create_egl(moderngl)
        elif kind == "osmesa":
            _ctx = _create_osmesa(moderngl)
        else:
            try:
                _ctx, kind = _create_egl(moderngl), "egl"
            except GLUnavailable as egl_error:
                try:
                    _ctx, kind = _create_osmesa(moderngl), "osmesa"
                except GLUnavailable as osmesa_error:
                    raise GLUnavailable(f"{egl_error}; OSMesa neither: {osmesa_error}") from None
        _kind = kind
        _ctx.gc_mode = "auto"  # release GL objects with their Python objects (per-frame BSP meshes)
    return _ctx


def proc_address(name: str) -> int:
    """The address of the GL function ``name`` for the current context (0 when there is none).

    It never makes a context: creating glref's headless one would make it
    current under a caller that draws into its own, such as the viewer's
    window (created through EGL), whose draws would then go to the headless
    context (GL_INVALID_FRAMEBUFFER_OPERATION, a stale window). OSMesa's
    loader when glref made an OSMesa context, else EGL's.
    """
    if _kind == "osmesa":
        return _osmesa.load_opengl_function(name)
    egl = ctypes.CDLL("libEGL.so.1")
    egl.eglGetProcAddress.restype = ctypes.c_void_p
    egl.eglGetProcAddress.argtypes = [ctypes.c_char_p]
    return egl.eglGetProcAddress(name.encode()) or 0


def context_kind() -> str:
    """``"egl"`` or ``"osmesa"``: how this process's context was made (creating it if needed)."""
    get_context()
    return _kind


def renderer_info() -> str:
    """What GL is running, e.g. ``llvmpipe (LLVM 15.0.6, 256 bits) 4.5 (Core Profile) Mesa 22.3.6``."""
    ctx = get_context()
    return f"{ctx.info['GL_RENDERER']} {ctx.info['GL_VERSION']}"
