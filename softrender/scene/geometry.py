"""Where an object's triangles come from: built-in shapes or mesh files, resolved and cached."""

from __future__ import annotations

from pathlib import Path

from softrender.errors import SceneError
from softrender.scene.loaders import load_mesh_file
from softrender.scene.mesh import Mesh
from softrender.scene.shapes import make_shape


def mesh_path(scene, obj) -> Path:
    """The mesh file of ``obj``, resolved against the scene file's folder."""
    p = Path(obj.mesh).expanduser()
    return p if p.is_absolute() else scene.base_dir / p


def object_meshes(scene, obj, key: str | None = None) -> list[Mesh]:
    """The meshes ``obj`` draws, in order: one for a shape, one per part (or the chosen part) of a file.

    Raises
    ------
    SceneError
        For an unknown shape or bad shape parameters, or a mesh file that is
        missing, unreadable or holds no usable triangles; ``key`` names the
        object in the message.
    """
    if obj.shape is not None:
        return [make_shape(obj.shape, obj.shape_params, file=scene.path,
                           key=f"{key}.shape" if key else "shape")]
    parts = load_mesh_file(mesh_path(scene, obj), file=scene.path, key=f"{key}.mesh" if key else "mesh")
    if obj.part is None:
        return list(parts)
    if obj.part >= len(parts):
        raise SceneError(f"the file holds {len(parts)} mesh(es), so part must be in [0, {len(parts) - 1}], "
                         f"got {obj.part}", scene.path, f"{key}.part" if key else "part")
    return [parts[obj.part]]
