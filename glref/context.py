"""One headless OpenGL context per process (EGL, GL 3.3 core or newer), created on first use."""

from __future__ import annotations

_ctx = None


class GLUnavailable(RuntimeError):
    """No OpenGL context could be created (no moderngl, no EGL, no driver)."""


def get_context():
    """The process's shared standalone context (moderngl, EGL backend)."""
    global _ctx
    if _ctx is None:
        try:
            import moderngl
        except ImportError as e:
            raise GLUnavailable(f"moderngl is not installed ({e}); pip install -e '.[gl]'") from None
        try:
            _ctx = moderngl.create_standalone_context(backend="egl", require=330)
            _ctx.gc_mode = "auto"  # release GL objects with their Python objects (per-frame BSP meshes)
        except Exception as e:  # moderngl raises plain Exception when EGL is missing
            raise GLUnavailable(f"cannot create a headless EGL OpenGL context: {e} "
                                "(on Debian: apt-get install libegl1 libgl1)") from None
    return _ctx


def renderer_info() -> str:
    """What GL is running, e.g. ``llvmpipe (LLVM 15.0.6, 256 bits) 4.5 (Core Profile) Mesa 22.3.6``."""
    ctx = get_context()
    return f"{ctx.info['GL_RENDERER']} {ctx.info['GL_VERSION']}"
