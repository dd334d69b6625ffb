"""softrender: a software rasterization pipeline that renders the same scenes as OpenGL.

>>> import softrender
>>> scene = softrender.load_scene("scenes/torus.toml")
>>> img = softrender.render(scene)      # (H, W, 4) uint8, row 0 at the top
"""

from softrender.errors import SceneError
from softrender.pipeline.draw import draw_frame, render
from softrender.scene.model import Camera, Light, Object, RenderState, Scene, Tolerance, dumps_scene, load_scene, loads_scene, save_scene
from softrender.shading.shaders import SHADERS, Param, Shader, get_shader, register_shader

__all__ = [
    "Camera", "Light", "Object", "Param", "RenderState", "Scene", "SceneError", "Shader", "SHADERS", "Tolerance",
    "draw_frame", "dumps_scene", "get_shader", "load_scene", "loads_scene", "register_shader", "render", "save_scene",
]
