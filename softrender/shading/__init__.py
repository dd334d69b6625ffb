"""Shading: the shader registry and its built-in shaders, lighting models, materials and texture sampling.

``shaders`` holds the registry (``register_shader``, ``get_shader``) and the basic shaders; ``materials`` the
texture and reflectance shaders. Both register their shaders when imported, and this package imports both, so
that importing anything of ``softrender.shading`` gives the full registry (like ``softrender.algorithms``).
"""

from . import shaders  # noqa: F401  (the registry, and the colour, Lambert and Blinn shaders)
from . import materials  # noqa: F401  (textured, Oren-Nayar, Cook-Torrance)
