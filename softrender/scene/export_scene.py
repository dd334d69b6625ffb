"""``softrender export``: a scene to Collada (the whole scene) or glTF (geometry, transforms and base colours)."""

from __future__ import annotations

from pathlib import Path

from softrender.scene.collada_scene import write_scene
from softrender.scene.export import export_meshes
from softrender.scene.geometry import object_meshes
from softrender.transform import model_matrix


def export_scene(scene, path) -> int:
    """Write ``scene`` to ``path``; returns the number of meshes written.

    ``.dae``: the whole scene, camera, lights, materials and render state included, which ``load_scene``
    reads back to an equal scene (``softrender.scene.collada_scene``). ``.gltf`` and ``.glb``: every visible
    object's meshes with their transforms and base colours.
    """
    if Path(path).suffix.lower() == ".dae":
        return write_scene(scene, path)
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
