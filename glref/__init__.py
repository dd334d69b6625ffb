"""glref: the OpenGL reference renderer (moderngl on a headless EGL or OSMesa context, see ``context``).

>>> import softrender, glref
>>> ref = glref.render(softrender.load_scene("scenes/torus.toml"))   # (H, W, 4) uint8, row 0 at the top
"""

from .context import get_context
from .renderer import GLRenderer, render

__all__ = ["GLRenderer", "get_context", "render"]
