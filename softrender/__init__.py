"""softrender: a software rasterization pipeline that renders the same scenes as OpenGL.

>>> import softrender
>>> scene = softrender.load_scene("scenes/torus.toml")
>>> img = softrender.render(scene)      # (H, W, 4) uint8, row 0 at the top

The scene model (``softrender.errors``, ``softrender.scene``) is imported with
the package; the renderer and its registries (``render``, ``load_scene``,
which checks shader and method names, the shader registry) load on first
use (PEP 562 ``__getattr__``), so that reading or writing a scene file, or
importing ``softrender.scene.model``, does not load the pipeline and its
compiled kernels: the layers below the pipeline stay importable on their own.
"""

import os
import sys
from importlib import import_module
from pathlib import Path


def kernel_cache_dir() -> str:
    """Where numba keeps the compiled kernels: ``NUMBA_CACHE_DIR`` if set, else a user cache folder.

    ``$XDG_CACHE_HOME/softrender/numba/<sources>`` (``~/.cache/softrender/numba/...``):
    a folder a non-editable install can write, unlike the package's own
    (numba's default is a ``__pycache__`` beside each source file, and its
    fallback when that is read-only is per user too, but not shared between
    the install step and a user's run when the install's tree is writable).
    numba names each source folder's entries by that folder's path, so
    several checkouts share the folder without mixing their kernels.

    ``<sources>`` names the state of the package's sources (:func:`sources_key`):
    numba checks only the stamp of the file that defines a kernel, so a kernel
    that inlines a helper from another module would otherwise keep the old
    helper's machine code after an update.
    """
    if os.environ.get("NUMBA_CACHE_DIR"):
        return os.environ["NUMBA_CACHE_DIR"]
    return str(kernel_cache_root() / sources_key())


def kernel_cache_root() -> Path:
    """The folder that holds one kernel cache per state of the sources (:func:`kernel_cache_dir`)."""
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "softrender" / "numba"


def sources_key(root: Path | None = None) -> str:
    """A short name for the state of the package's Python files (those under ``root``, the package's folder by
    default): their paths, sizes and modification times (what numba's own stamp of a file is), so any edited,
    added or removed module gives a new name."""
    import hashlib

    root = Path(__file__).parent if root is None else Path(root)
    h = hashlib.blake2b(digest_size=8)
    for p in sorted(root.rglob("*.py")):
        st = p.stat()
        h.update(f"{p.relative_to(root)}:{st.st_size}:{st.st_mtime_ns};".encode())
    return h.hexdigest()


# Before anything imports numba (it reads NUMBA_CACHE_DIR once, at import); if numba is already loaded, tell it.
os.environ["NUMBA_CACHE_DIR"] = kernel_cache_dir()
if "numba.core.config" in sys.modules:
    sys.modules["numba.core.config"].CACHE_DIR = os.environ["NUMBA_CACHE_DIR"]

# The kernels' threads wait for work by sleeping, not spinning (libgomp reads this when numba first loads its
# OpenMP layer). With spinning (libgomp's default), a thread that finished its share burns the core that the
# other thread, the viewer's interface or llvmpipe needs: on this 2-core machine with any other work running, a
# parallel loop over 24 points took 12 ms (median of 200) instead of 0.013 ms, and a frame of
# scenes/default.toml 100-108 ms instead of 70-80 ms. A user's own setting wins.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

from softrender.errors import SceneError  # noqa: E402
from softrender.scene.model import Camera, Light, Object, RenderState, Scene, Tolerance  # noqa: E402
from softrender.scene.toml_io import dumps_scene, save_scene  # noqa: E402

# name -> the module it comes from, imported when the name is first asked for
_LAZY = {
    "draw_frame": "softrender.pipeline.draw",
    "render": "softrender.pipeline.draw",
    "load_scene": "softrender.resolve",
    "loads_scene": "softrender.resolve",
    "SHADERS": "softrender.shading.shaders",
    "Param": "softrender.shading.shaders",
    "Shader": "softrender.shading.shaders",
    "get_shader": "softrender.shading.shaders",
    "register_shader": "softrender.shading.shaders",
}

__all__ = [
    "Camera", "Light", "Object", "Param", "RenderState", "Scene", "SceneError", "Shader", "SHADERS", "Tolerance",
    "draw_frame", "dumps_scene", "get_shader", "load_scene", "loads_scene", "register_shader", "render", "save_scene",
]


def __getattr__(name: str):
    if name not in _LAZY:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(import_module(_LAZY[name]), name)
    globals()[name] = value  # once: later lookups find it without this hook
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_LAZY})
