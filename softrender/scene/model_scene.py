"""A default scene around a model file: the mesh, a camera framing its bounds, ambient plus directional light.

``softrender view teapot.obj``, ``render teapot.obj`` and ``compare
teapot.obj`` all go through :func:`scene_for_mesh` (reached from
``softrender.resolve.load_scene`` by the file's extension), so the three show
the same scene.

Framing
-------
The camera is :func:`softrender.scene.framing.frame_bounds`' (the one Collada
files without a camera get): it looks at the centre of the model's bounds
from in front and above, far enough for the bounds' sphere to fit the view.

Up axis
-------
OBJ, PLY, glTF (by its specification) and COLLADA (its default ``Y_UP``)
models stand with +y up; STL files usually come from CAD tools with +z up.
The camera's up vector follows the format; the model is not rotated, so
saving the scene keeps the file's own coordinates.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from softrender.scene.framing import frame_bounds
from softrender.scene.loaders import MESH_EXTENSIONS, load_mesh_file
from softrender.scene.model import Light, Object, RenderState, Scene

# the files ``load_scene`` builds a scene around (a .dae is a Collada scene of its own: softrender.scene.collada_scene)
MODEL_EXTENSIONS = tuple(e for e in MESH_EXTENSIONS if e != ".dae")
Y_UP_EXTENSIONS = (".obj", ".ply", ".gltf", ".glb", ".dae")
Y_UP_VIEW_FROM = (0.0, 0.5, 1.0)   # a y-up model: from in front (+z) and above (+y)
MODEL_SIZE = (800, 600)


def is_model_file(path) -> bool:
    """``path`` names a model file by its extension (:data:`MODEL_EXTENSIONS`)."""
    return Path(str(path)).suffix.lower() in MODEL_EXTENSIONS


def _unit(v) -> np.ndarray:
    v = np.asarray(v, np.float64)
    return v / np.linalg.norm(v)


def mesh_bounds(meshes) -> tuple[np.ndarray, np.ndarray]:
    """The axis-aligned bounds ``(min, max)`` of the meshes' positions."""
    lo = np.min([m.positions.min(axis=0) for m in meshes], axis=0)
    hi = np.max([m.positions.max(axis=0) for m in meshes], axis=0)
    return lo.astype(np.float64), hi.astype(np.float64)


def _has_image(mesh) -> bool:
    """The mesh has UVs and a base-colour image of more than one colour (the file's own material)."""
    tex = (mesh.textures or {}).get("base")
    if mesh.uvs is None or tex is None or tex.image is None:
        return False
    texels = np.asarray(tex.image).reshape(-1, np.asarray(tex.image).shape[-1])
    return bool(np.any(texels != texels[0]))


def scene_for_mesh(path, size=MODEL_SIZE) -> Scene:
    """The default scene around the model file ``path``: not yet resolved (``softrender.resolve`` does that).

    One object (the whole file, every part), the ``texture`` shader when
    every part has UVs and a base-colour image that is not one flat colour
    (trimesh gives a material-less OBJ a grey 2 x 2 one),
    else ``lambert_phong``; ambient 0.15 and one directional light 0.85 from
    over the camera's shoulder; the camera from :func:`frame_bounds`.
    ``scene.path`` stays None (the scene has no file of its own; saving it
    asks for one), so the mesh is named by its absolute path.

    Raises
    ------
    SceneError
        The file is missing, unreadable or holds no triangles (the loader's message).
    """
    p = Path(path).expanduser()
    meshes = load_mesh_file(p)
    lo, hi = mesh_bounds(meshes)
    up = (0.0, 1.0, 0.0) if p.suffix.lower() in Y_UP_EXTENSIONS else (0.0, 0.0, 1.0)
    if up[1]:
        camera = frame_bounds(lo, hi, size[0] / size[1], 45.0, up=up, view_from=Y_UP_VIEW_FROM)
    else:
        camera = frame_bounds(lo, hi, size[0] / size[1], 45.0)
    textured = all(_has_image(m) for m in meshes)
    obj = Object(shape=None, mesh=str(p.resolve()), name=p.stem, shader="texture" if textured else "lambert_phong",
                 color=(1.0, 1.0, 1.0) if textured else (0.8, 0.8, 0.8))
    # the light travels from behind and above the eye into the scene, a little from the left
    f = _unit(np.asarray(camera.target) - np.asarray(camera.eye))
    right = _unit(np.cross(f, up))
    true_up = np.cross(right, f)
    direction = tuple(float(x) for x in _unit(f - 0.6 * true_up + 0.3 * right))
    lights = [Light(kind="ambient", color=(0.15, 0.15, 0.15)),
              Light(kind="directional", direction=direction, color=(0.85, 0.85, 0.85))]
    return Scene(render=RenderState(size=tuple(size)), camera=camera, lights=lights, objects=[obj], path=None)
