"""A default scene around a model file: the mesh, a camera framing its bounds, ambient plus directional light.

``softrender view teapot.obj``, ``render teapot.obj`` and ``compare
teapot.obj`` all go through :func:`scene_for_mesh` (reached from
``softrender.resolve.load_scene`` by the file's extension), so the three show
the same scene.

Framing
-------
The eye looks at the centre ``c`` of the model's axis-aligned bounds from
``direction`` (from the target towards the eye), at the distance ``d`` at
which all eight corners of the box project inside the image. With the
camera's unit axes ``f`` (forward = -direction), ``r`` and ``u`` and a corner
at ``c + q``, the corner's depth is ``d + q.f`` and it is inside when
``|q.r| <= (d + q.f) tan(fov_x / 2)`` and ``|q.u| <= (d + q.f) tan(fov_y / 2)``,
``tan(fov_x / 2) = aspect tan(fov_y / 2)``; so ``d`` is the largest of
``|q.r| / tan(fov_x / 2) - q.f`` and ``|q.u| / tan(fov_y / 2) - q.f`` over the
corners, times a small margin. ``near`` and ``far`` bracket the box's
bounding sphere (radius ``r``: ``d - r`` to ``d + r``) with room to orbit and zoom.

Up axis
-------
OBJ, PLY, glTF (by its specification) and COLLADA (its default ``Y_UP``)
models stand with +y up; STL files usually come from CAD tools with +z up.
The camera's up vector follows the format; the model is not rotated, so
saving the scene keeps the file's own coordinates.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from softrender.scene.loaders import MESH_EXTENSIONS, load_mesh_file
from softrender.scene.model import Camera, Light, Object, RenderState, Scene

Y_UP_EXTENSIONS = (".obj", ".ply", ".gltf", ".glb", ".dae")
FRAME_MARGIN = 1.08     # the framing distance is padded by this much: a small border around the model
MODEL_SIZE = (800, 600)


def is_mesh_file(path) -> bool:
    """``path`` names a mesh file by its extension (:data:`softrender.scene.loaders.MESH_EXTENSIONS`)."""
    return Path(str(path)).suffix.lower() in MESH_EXTENSIONS


def _unit(v) -> np.ndarray:
    v = np.asarray(v, np.float64)
    return v / np.linalg.norm(v)


def default_direction(up) -> np.ndarray:
    """From the target towards the eye: in front, a little to the right and above, for either up axis.

    With +z up "in front" is -y (the scenes' own cameras look from -y);
    with +y up it is +z (the usual front of a y-up model).
    """
    up = _unit(up)
    front = np.array([0.0, -1.0, 0.0]) if abs(up[2]) > 0.5 else np.array([0.0, 0.0, 1.0])
    right = np.cross(-front, up)  # the camera looks along -front
    return _unit(front + 0.35 * right + 0.45 * up)


def frame_bounds(bounds_min, bounds_max, aspect: float, fov_y: float = 45.0, up=(0.0, 0.0, 1.0),
                 direction=None) -> Camera:
    """A camera that shows the whole box ``[bounds_min, bounds_max]`` (see the module docstring).

    Parameters
    ----------
    bounds_min, bounds_max : (3,) float, world space
    aspect : float, width / height of the image
    fov_y : float, degrees, the vertical field of view
    up : (3,) float, the camera's up vector
    direction : (3,) float or None, from the target towards the eye (None: :func:`default_direction`)

    Returns
    -------
    Camera looking at the box's centre, ``near`` and ``far`` around the box.
    """
    lo, hi = np.asarray(bounds_min, np.float64), np.asarray(bounds_max, np.float64)
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(hi >= lo)):
        raise ValueError(f"not a box: min {tuple(lo)}, max {tuple(hi)}")
    if not (aspect > 0 and 0 < fov_y < 180):
        raise ValueError(f"aspect must be > 0 and fov_y in (0, 180), got {aspect}, {fov_y}")
    centre = (lo + hi) / 2.0
    # a point or a flat box still needs a size to stand back from
    r = max(float(np.linalg.norm(hi - lo)) / 2.0, 1e-3 * max(float(np.abs(centre).max()), 1.0), 1e-6)
    direction = default_direction(up) if direction is None else _unit(direction)
    if abs(float(np.dot(direction, _unit(up)))) > 0.999:
        raise ValueError("direction must not be along up")
    f = -direction
    right = _unit(np.cross(f, up))
    true_up = np.cross(right, f)
    tan_y = math.tan(math.radians(fov_y) / 2.0)
    tan_x = aspect * tan_y
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]) - centre
    qf, qr, qu = corners @ f, corners @ right, corners @ true_up
    d = float(np.max(np.maximum(np.abs(qr) / tan_x, np.abs(qu) / tan_y) - qf))
    d = FRAME_MARGIN * max(d, r)  # at least the sphere's radius away: the eye outside the box
    eye = centre + d * direction
    # near and far: the sphere lies within [d - r, d + r]; room to orbit and zoom out by about 2x
    near = max((d - r) / 4.0, d * 1e-3)
    far = 3.0 * (d + r)
    t = lambda v: tuple(float(x) for x in v)
    return Camera(eye=t(eye), target=t(centre), up=t(_unit(up)), fov_y=float(fov_y), near=float(near),
                  far=float(far))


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
    camera = frame_bounds(lo, hi, size[0] / size[1], 45.0, up)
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
