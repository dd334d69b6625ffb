"""``softrender export``: a scene's geometry, with transforms and base colours, to Collada or glTF."""

from __future__ import annotations

from softrender.scene.export import export_meshes
from softrender.scene.geometry import object_meshes
from softrender.transform import model_matrix


def export_scene(scene, path) -> int:
    """Write every visible object's meshes to ``path`` (``.dae``, ``.gltf`` or ``.glb``); returns the mesh count."""
    parts = []
    for i, obj in enumerate(scene.objects):
        if not obj.visible:
            continue
        model = model_matrix(obj.translate, obj.rotate, obj.scale)
        for j, mesh in enumerate(object_meshes(scene, obj, key=f"objects[{i}]")):
            name = obj.name or obj.shape or mesh.name
            parts.append((mesh, model, (*obj.color, obj.alpha), f"{name}_{i}_{j}"))
    export_meshes(parts, path)
    return len(parts)
