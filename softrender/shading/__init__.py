"""Shading: the shader registry and its built-in shaders, lighting models, materials and texture sampling."""
