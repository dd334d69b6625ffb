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

from importlib import import_module

from softrender.errors import SceneError
from softrender.scene.model import Camera, Light, Object, RenderState, Scene, Tolerance
from softrender.scene.toml_io import dumps_scene, save_scene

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
