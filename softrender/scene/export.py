"""Write placed meshes to a COLLADA (.dae) or glTF (.gltf, .glb) file.

Each part ``(mesh, model, rgba, name)`` becomes one node of the file's scene:
the mesh in its own model space, the node's matrix ``model`` (column-vector
convention, ``p_world = model @ [p, 1]``, the same in both formats) and a
material whose base colour is ``rgba``.  Vertex normals, UVs (when the mesh
has them) and vertex colours (when it has them) are written too.

* glTF/GLB goes through trimesh's exporter; ``.gltf`` is a single JSON file
  with its buffers embedded as data URIs.  glTF stores vertex colours and
  trimesh stores base colours as 8-bit values, so they come back to within
  1/255.  An ``rgba`` with alpha below 1 sets ``alphaMode = BLEND``.
* COLLADA is written with pycollada directly, because trimesh's COLLADA
  exporter drops node transforms: one ``<geometry>`` with one ``<triangles>``
  per part, a Phong effect whose diffuse colour is ``rgba``, and a
  ``<node>`` with a ``<matrix>`` (row-major text of the column-vector matrix,
  as COLLADA specifies).  COLLADA leaves open how vertex colours and the
  diffuse colour combine, so the COLOR written is their product (what a
  glTF reader would show), which readers take as the vertex's colour.

The file is written to a temporary file in the target directory and renamed
over the target at the end, so a failure never leaves a half-written file.
"""

from __future__ import annotations

import io
import os
import re
import tempfile
from pathlib import Path

import numpy as np

from softrender.errors import SceneError
from softrender.scene.mesh import Mesh

#: File extensions :func:`export_meshes` writes (lower case).
EXPORT_EXTENSIONS = (".dae", ".gltf", ".glb")


def export_meshes(parts, path) -> None:
    """Write placed, coloured meshes to one scene file.

    Parameters
    ----------
    parts : sequence of (Mesh, (4, 4) array_like, (4,) floats, str)
        ``(mesh, model, rgba, name)``: the mesh in model space, its model matrix
        (``p_world = model @ [p, 1]``), its base colour RGBA in [0, 1] and the
        node's name (made unique with ``_1``, ``_2``... where names repeat).
    path : str or os.PathLike
        The file to write; ``.dae``, ``.gltf`` or ``.glb``.

    Raises
    ------
    SceneError
        Unknown extension, a bad part (not a Mesh, matrix not a finite 4x4,
        colour not four numbers in [0, 1]), no parts, or the file cannot be
        written.  The target is then left as it was.
    """
    path = Path(path)
    ext = path.suffix.lower()
    if ext not in EXPORT_EXTENSIONS:
        raise SceneError(f"export file {str(path)!r}: unknown extension {ext or '(none)'!r} "
                         f"(allowed: {', '.join(EXPORT_EXTENSIONS)})")
    checked = _check_parts(parts, path)
    data = _to_collada(checked) if ext == ".dae" else _to_gltf(checked, ext)
    _write_atomically(path, data)


def _check_parts(parts, path: Path) -> list[tuple[Mesh, np.ndarray, np.ndarray, str]]:
    """Validate the parts and give them unique names."""
    parts = list(parts)
    if not parts:
        raise SceneError(f"export file {str(path)!r}: nothing to export (no parts)")
    checked, used = [], {}
    for i, part in enumerate(parts):
        where = f"export file {str(path)!r}: part {i}"
        try:
            mesh, model, rgba, name = part
        except (TypeError, ValueError):
            raise SceneError(f"{where} must be (mesh, model, rgba, name)") from None
        if not isinstance(mesh, Mesh):
            raise SceneError(f"{where}: expected a Mesh, got {type(mesh).__name__}")
        model = np.asarray(model, dtype=np.float64)
        if model.shape != (4, 4) or not np.isfinite(model).all():
            raise SceneError(f"{where}: model must be a finite 4x4 matrix")
        rgba = np.asarray(rgba, dtype=np.float64).reshape(-1)
        if rgba.shape != (4,) or not ((rgba >= 0) & (rgba <= 1)).all():
            raise SceneError(f"{where}: rgba must be four numbers from 0 to 1, got {rgba.tolist()}")
        name = str(name) or "part"
        unique, k = name, 0
        while unique in used:
            k += 1
            unique = f"{name}_{k}"
        used[unique] = True
        checked.append((mesh, model, rgba, unique))
    return checked


def _write_atomically(path: Path, data: bytes) -> None:
    """Write ``data`` to a temporary file beside ``path``, then rename it to ``path``."""
    directory = path.parent if str(path.parent) else Path(".")
    try:
        fd, tmp = tempfile.mkstemp(dir=directory, prefix=f".{path.name}.", suffix=".tmp")
    except OSError as exc:
        raise SceneError(f"export file {str(path)!r} cannot be written: {exc.strerror}") from None
    try:
        with os.fdopen(fd, "wb") as out:
            out.write(data)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes it private; give it normal permissions
        os.replace(tmp, path)
    except BaseException as exc:
        os.unlink(tmp)
        if isinstance(exc, OSError):
            # the reason only: the OSError's own text names the temporary file, which is not the user's
            raise SceneError(f"export file {str(path)!r} cannot be written: {exc.strerror or exc}") from None
        raise


def _rgba8(colors: np.ndarray) -> np.ndarray:
    """(n, 3) float RGB in [0, 1] to (n, 4) uint8 RGBA, opaque."""
    rgb = np.round(np.clip(colors, 0.0, 1.0) * 255.0).astype(np.uint8)
    return np.column_stack([rgb, np.full(len(rgb), 255, dtype=np.uint8)])


def _to_gltf(parts, ext: str) -> bytes:
    import trimesh
    from trimesh.visual.material import PBRMaterial
    from trimesh.visual.texture import TextureVisuals

    scene = trimesh.Scene()
    for mesh, model, rgba, name in parts:
        geometry = trimesh.Trimesh(vertices=mesh.positions, faces=mesh.indices,
                                   vertex_normals=mesh.normals, process=False)
        material = PBRMaterial(name=name, baseColorFactor=rgba, metallicFactor=0.0, roughnessFactor=1.0,
                               alphaMode="BLEND" if rgba[3] < 1.0 else "OPAQUE")
        geometry.visual = TextureVisuals(uv=mesh.uvs, material=material)
        if mesh.colors is not None:
            geometry.visual.vertex_attributes["color"] = _rgba8(mesh.colors)
        scene.add_geometry(geometry, node_name=name, geom_name=name, transform=model)
    if ext == ".glb":
        return scene.export(file_type="glb", include_normals=True)
    files = scene.export(file_type="gltf", include_normals=True, embed_buffers=True)
    # trimesh returns {file name: bytes}; with embedded buffers that is the .gltf alone
    (data,) = (value for key, value in files.items() if key.endswith(".gltf"))
    return data


def _xml_id(name: str, index: int) -> str:
    """The COLLADA id of part ``index``: ``name`` itself when it is a plain XML id
    (letters, digits, ``_`` and ``.``), else a cleaned name with ``-index`` added.
    Ids made here never collide with each other or with their ``-suffix`` ids."""
    cleaned = re.sub(r"[^A-Za-z0-9_.]", "_", name)
    if not re.match(r"[A-Za-z_]", cleaned):
        cleaned = f"_{cleaned}"
    return name if cleaned == name else f"{cleaned}-{index}"


def _to_collada(parts) -> bytes:
    import collada
    from collada import geometry as cgeometry
    from collada import material as cmaterial
    from collada import scene as cscene
    from collada import source as csource

    doc = collada.Collada()
    nodes = []
    for i, (mesh, model, rgba, name) in enumerate(parts):
        gid = _xml_id(name, i)
        effect = cmaterial.Effect(f"{gid}-effect", [], "phong", diffuse=tuple(rgba),
                                  transparent=(1.0, 1.0, 1.0, float(rgba[3])), opaque_mode="A_ONE")
        material = cmaterial.Material(f"{gid}-material", name, effect)
        doc.effects.append(effect)
        doc.materials.append(material)

        sources = [csource.FloatSource(f"{gid}-positions", mesh.positions.reshape(-1), ("X", "Y", "Z")),
                   csource.FloatSource(f"{gid}-normals", mesh.normals.reshape(-1), ("X", "Y", "Z"))]
        inputs = csource.InputList()
        inputs.addInput(0, "VERTEX", f"#{gid}-positions")
        inputs.addInput(1, "NORMAL", f"#{gid}-normals")
        if mesh.uvs is not None:
            sources.append(csource.FloatSource(f"{gid}-uvs", mesh.uvs.reshape(-1), ("S", "T")))
            inputs.addInput(len(sources) - 1, "TEXCOORD", f"#{gid}-uvs", set="0")
        if mesh.colors is not None:
            # COLLADA does not say how vertex colours and the diffuse colour
            # combine, so write the product (readers mostly take COLOR as is)
            colors = (mesh.colors * rgba[:3]).astype(np.float32)
            sources.append(csource.FloatSource(f"{gid}-colors", colors.reshape(-1), ("R", "G", "B")))
            inputs.addInput(len(sources) - 1, "COLOR", f"#{gid}-colors")
        geometry = cgeometry.Geometry(doc, gid, name, sources)
        # every input has its own offset, all of them using the mesh's one index
        indices = np.repeat(mesh.indices.reshape(-1), len(sources))
        geometry.primitives.append(geometry.createTriangleSet(indices, inputs, "material"))
        doc.geometries.append(geometry)

        bound = cscene.MaterialNode("material", material, inputs=[])
        transform = cscene.MatrixTransform(np.asarray(model, dtype=np.float32).reshape(-1))
        nodes.append(cscene.Node(f"{gid}-node", children=[cscene.GeometryNode(geometry, [bound])],
                                 transforms=[transform], name=name))
    doc.scenes.append(cscene.Scene("scene", nodes))
    doc.scene = doc.scenes[0]
    out = io.BytesIO()
    doc.write(out)
    return out.getvalue()
