"""A custom shader written outside the package: cel shading with a rim light.

How a user writes one:

1. Subclass :class:`softrender.Shader`; give it a ``name`` (what scene files
   write as ``shader = "cel_shading"``), its ``params`` (name, default, range:
   the scene's ``[objects.params]`` are checked against them and the viewer
   builds sliders from them), and its ``varyings`` (what the vertex stage
   hands to the fragment stage, each interpolated perspective-correctly).
2. ``vertex(u, mesh)`` shades every vertex at once; ``fragment(u, v)`` every
   fragment at once (numpy arrays; ``u`` holds the uniforms by their GLSL
   names, declared params included).
3. Write the GLSL twin (``cel_shading.glsl`` next to this file): the same
   name, the same uniform names, the same formulas.
4. Register both: ``softrender.register_shader(CelShading, glsl_path=...)``.

Load it with ``softrender render SCENE --shader-module examples/cel_shading.py``
(``compare`` and ``view`` take the option too) or, in Python, by importing
this file or calling ``softrender.shading.shaders.load_shader_module(path)``. A scene
file only names a shader; it never makes code run.

The model, per fragment (``n`` unit normal, ``V`` towards the eye)::

    d    = sum_l light_l * floor(max(0, n.L_l) * bands) / bands      (bands of flat light)
    rim  = rim_strength  if  1 - max(0, n.V) > 1 - rim_width  else 0  (a bright outline)
    rgb  = clamp(color * (ambient + d) + rim, 0, 1)
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import softrender
from softrender.shading.shaders import common_vertex, light_directions, normalize


class CelShading(softrender.Shader):
    name = "cel_shading"
    doc = "Cel shading: diffuse light in flat bands, and a rim light on the silhouette."
    params = (
        softrender.Param("bands", 3.0, 1.0, 8.0, "number of flat light levels (whole numbers)"),
        softrender.Param("rim_width", 0.3, 0.0, 1.0, "how far in from the silhouette the rim reaches (1 - n.V)"),
        softrender.Param("rim_strength", 0.35, 0.0, 1.0, "brightness the rim adds"),
    )
    varyings = (("world", 3), ("normal", 3), ("color", 3))

    def vertex(self, u, mesh):
        world, normal, color, clip = common_vertex(u, mesh)
        return clip, np.hstack([world, normal, color])

    def fragment(self, u, v):
        n = normalize(v["normal"])
        p = v["world"]
        bands = np.floor(u["bands"])
        diffuse = np.broadcast_to(u["ambient"], n.shape).astype(np.float32)
        for L, light in light_directions(u, p):
            ndl = np.maximum(np.einsum("ij,ij->i", n, L), np.float32(0.0)).astype(np.float32)
            diffuse = diffuse + light * (np.floor(ndl * bands) / bands)[:, None]
        view = normalize(u["eye"][None, :] - p)
        ndv = np.maximum(np.einsum("ij,ij->i", n, view), np.float32(0.0))
        rim = np.where(np.float32(1.0) - ndv > np.float32(1.0) - u["rim_width"], u["rim_strength"], np.float32(0.0))
        rgb = np.clip(v["color"] * diffuse + rim[:, None], 0.0, 1.0)
        return np.hstack([rgb, np.full((len(rgb), 1), u["alpha"], np.float32)]).astype(np.float32)


softrender.register_shader(CelShading, glsl_path=Path(__file__).with_suffix(".glsl"))
