"""The geometry record every stage reads: an indexed triangle mesh in model space."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class Mesh:
    """An indexed triangle mesh.

    Attributes
    ----------
    positions : (n, 3) float32, model space
    normals : (n, 3) float32, model space, unit length
    indices : (m, 3) int32, counter-clockwise triangles are front faces
    colors : (n, 3) float32 in [0, 1] or None
        Vertex colours; the shaders multiply the object's base colour by them.
    uvs : (n, 2) float32 or None
        Texture coordinates, origin at the bottom left of the image (OpenGL).
    name : str
        What the mesh is called in messages.
    tangents : (n, 4) float32 or None
        Tangent-space frames from the file: unit tangent (model space) and the
        handedness w = +-1 of the bitangent ``w * cross(normal, tangent)``.
        None: ``materials.tangents_of`` derives them from the UVs.
    textures : dict or None
        The material's images, ``slot -> softrender.scene.images.Texture`` (``"base"``:
        OBJ ``map_Kd``, glTF ``baseColorTexture``; ``"normal"``: glTF ``normalTexture``).
    """

    positions: np.ndarray
    normals: np.ndarray
    indices: np.ndarray
    colors: np.ndarray | None = None
    uvs: np.ndarray | None = None
    name: str = "mesh"
    tangents: np.ndarray | None = None
    textures: dict | None = None

    def __post_init__(self):
        n = len(self.positions)
        assert self.positions.shape == (n, 3) and self.positions.dtype == np.float32
        assert self.normals.shape == (n, 3) and self.normals.dtype == np.float32
        assert self.indices.ndim == 2 and self.indices.shape[1] == 3 and self.indices.dtype == np.int32
        assert self.colors is None or (self.colors.shape == (n, 3) and self.colors.dtype == np.float32)
        assert self.uvs is None or (self.uvs.shape == (n, 2) and self.uvs.dtype == np.float32)
        assert self.tangents is None or (self.tangents.shape == (n, 4) and self.tangents.dtype == np.float32)

    @property
    def triangle_count(self) -> int:
        return len(self.indices)


def make_mesh(positions, normals, indices, colors=None, uvs=None, name="mesh", tangents=None, textures=None) -> Mesh:
    """Build a :class:`Mesh`, converting arrays to the documented dtypes."""
    as32 = lambda a: None if a is None else np.ascontiguousarray(a, dtype=np.float32)
    return Mesh(
        positions=as32(positions),
        normals=as32(normals),
        indices=np.ascontiguousarray(indices, dtype=np.int32).reshape(-1, 3),
        colors=as32(colors),
        uvs=as32(uvs),
        name=name,
        tangents=as32(tangents),
        textures=dict(textures) if textures else None,
    )
