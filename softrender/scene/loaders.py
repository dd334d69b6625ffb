"""Mesh files (OBJ, PLY, STL, glTF/GLB, COLLADA) read through trimesh into :class:`Mesh` parts.

What a file becomes
-------------------
The file is loaded as a trimesh scene without processing (``process=False``:
no vertex merging or reordering, so what the file says is what we get).  Every
geometry *instance* in the scene graph becomes one :class:`Mesh`, in world space:

* positions are transformed by the node's 4x4 world matrix ``M``
  (``p' = M @ [p, 1]``), normals by the inverse transpose of its 3x3 part and
  renormalised; when ``det(M) < 0`` (a mirror) the triangle winding is reversed
  so that front faces stay front faces.
* triangles with zero area or repeated indices are dropped silently; parts left
  with no triangle are dropped; a file left with no triangle is an error.
  Points and lines (point clouds, paths) are not triangles and are ignored.
* normals come from the file when it has them (OBJ ``vn``, PLY ``nx ny nz``,
  glTF ``NORMAL``, COLLADA ``NORMAL``).  Otherwise they are smooth,
  area-weighted vertex normals, summed over all corners *at the same position*:
  so UV seams, STL and COLLADA triangle soups (one vertex per corner) shade
  smoothly too.
* colour: the part's base colour (glTF ``baseColorFactor``, COLLADA diffuse,
  OBJ ``Kd`` of a named ``.mtl`` material) times its vertex colours (in
  COLLADA, which leaves this open, vertex colours replace the diffuse colour),
  or times its face colours (then every triangle gets its own three vertices).  A part without
  colour, or whose colour is plain white everywhere, gets ``colors=None``.
  trimesh stores colours as 8-bit values, so they come back to within 1/255.
* UVs are kept when the file has them (origin bottom left, as in OpenGL).
* tangents: a glTF primitive's ``TANGENT`` attribute (which trimesh does not
  read: it is taken from the file's accessors, matched to the geometry by its
  positions) becomes ``Mesh.tangents``, transformed by ``M`` and renormalised,
  its handedness flipped under a mirror. Other meshes derive theirs from the
  UVs when a shader needs them (``materials.tangents_of``).
* textures: the material's images become ``Mesh.textures`` (slot ``"base"``:
  OBJ ``map_Kd``, glTF ``baseColorTexture``; ``"normal"``: glTF
  ``normalTexture``), decoded by ``softrender.scene.images`` (8-bit RGBA, linear);
  an image of an unsupported pixel format makes the file an error.

Results are cached on (absolute path, modification time, size); the meshes
are shared, so their arrays are read-only.

Quirks of trimesh this module works around
------------------------------------------
* Normals are computed lazily: whether the file had any is only visible as
  ``"vertex_normals"`` being in the geometry's cache right after loading.  We
  read that cache entry directly and never call the computing property.
* A material-less textured OBJ still gets a default material with trimesh's
  grey (102, 102, 102); it has no name, unlike materials from ``newmtl``.
* Vertex colours land in ``visual.vertex_colors`` (no material), in
  ``visual.vertex_attributes["color"]`` (glTF with a material) or in
  ``mesh.vertex_attributes["color"]`` (COLLADA with a material), as uint8 or float.
* ``process=False`` does not reach the meshes of a COLLADA file (they get
  merged, losing the file's normals), so COLLADA is parsed to keyword arguments
  with ``trimesh.exchange.dae.load_collada`` and ``process=False`` set on each.
* COLLADA is XML, which pycollada parses with ``huge_tree`` on and entities expanded: the file is first
  parsed safely (``softrender.scene.collada_xml``), and one that declares an entity is refused.
* Broken files raise anything (IndexError, KeyError, ValueError, even
  ModuleNotFoundError for binary junk in an OBJ); empty or broken STL files
  load as an empty scene instead of failing.
"""

from __future__ import annotations

import base64
import io
import json
import os
import struct
import urllib.parse
from functools import lru_cache
from pathlib import Path

import numpy as np

from softrender.errors import SceneError
from softrender.scene.collada_xml import parse_collada
from softrender.scene.files import file_problem, read_bytes
from softrender.scene.images import texture_from_image
from softrender.scene.mesh import Mesh, make_mesh
from softrender.scene.toml_io import COORD_LIMIT

#: File extensions :func:`load_mesh_file` reads (lower case).
MESH_EXTENSIONS = (".obj", ".ply", ".stl", ".gltf", ".glb", ".dae")


class _FileProblem(Exception):
    """What is wrong with a mesh file, without the file's name (added by the caller)."""


def load_mesh_file(path, file=None, key=None) -> list[Mesh]:
    """Load every triangle mesh instance of a mesh file, transforms baked in.

    Parameters
    ----------
    path : str or os.PathLike
        The mesh file; its extension picks the format (see :data:`MESH_EXTENSIONS`).
    file : str or None
        The scene file that names the mesh, for error messages.
    key : str or None
        The key in that scene file, e.g. ``objects[0].mesh``.

    Returns
    -------
    list of Mesh
        One per geometry instance, in world space of the file; shared read-only
        meshes (the result is cached on path, modification time and size).

    Raises
    ------
    SceneError
        Unknown extension, missing or unreadable file, no triangles, NaN or
        infinite coordinates.  The message names ``path``.
    """
    path = Path(path)
    ext = path.suffix.lower()
    if ext not in MESH_EXTENSIONS:
        allowed = ", ".join(MESH_EXTENSIONS)
        raise SceneError(f"mesh file {str(path)!r}: unknown extension {ext or '(none)'!r} (allowed: {allowed})",
                         file, key)
    problem, stat = file_problem(path)  # a regular file of a bounded size, symlinks resolved
    if problem:
        raise SceneError(f"mesh file {str(path)!r} {problem}", file, key)
    import softrender.budget as budget

    budget.check(stat.st_size * budget.MESH_BYTES_PER_FILE_BYTE,
                 f"mesh file {str(path)!r} ({budget.size_text(stat.st_size)})", file, key)
    try:
        return list(_load_cached(str(path.resolve()), stat.st_mtime_ns, stat.st_size))
    except _FileProblem as exc:
        raise SceneError(f"mesh file {str(path)!r} {exc}", file, key) from None


@lru_cache(maxsize=32)
def _load_cached(abspath: str, mtime_ns: int, size: int) -> tuple[Mesh, ...]:
    # mtime and size only make the cache key: a changed file is a new entry
    return tuple(_load(abspath))


def _load(abspath: str) -> list[Mesh]:
    import trimesh

    try:
        scene = _trimesh_scene(abspath)
    except _FileProblem:
        raise
    except ModuleNotFoundError:  # trimesh guesses the text encoding of junk with an optional package
        raise _FileProblem("cannot be read: it is not a mesh file of its kind (binary junk, or not text)") from None
    except Exception as exc:  # trimesh and its parsers raise all kinds of things
        raise _FileProblem(f"cannot be read: {type(exc).__name__}: {exc}") from None

    stem = os.path.basename(abspath)
    file_order = {name: i for i, name in enumerate(scene.geometry)}
    instances = []
    for node in scene.graph.nodes_geometry:
        transform, geom_name = scene.graph[node]
        geometry = scene.geometry.get(geom_name)
        if isinstance(geometry, trimesh.Trimesh) and len(geometry.faces) > 0:
            instances.append((file_order[geom_name], str(node), transform, geometry))
    if not instances:
        raise _FileProblem("holds no triangles")
    instances.sort(key=lambda item: item[:2])  # file order of the geometry, then node name

    tangents = _gltf_tangents(abspath) if abspath.lower().endswith((".gltf", ".glb")) else []
    parts = []
    for _, node, transform, geometry in instances:
        name = stem if len(instances) == 1 else f"{stem}:{node}"
        mesh = _to_mesh(geometry, np.asarray(transform, dtype=np.float64), name,
                        multiply_colours=not abspath.lower().endswith(".dae"),
                        file_tangents=_matching_tangents(geometry, tangents))
        if mesh is not None:
            parts.append(mesh)
    if not parts:
        raise _FileProblem("holds no triangles (all its triangles have zero area)")
    return parts


def _trimesh_scene(abspath: str):
    """Load ``abspath`` as an unprocessed ``trimesh.Scene``."""
    import trimesh

    load_scene = getattr(trimesh, "load_scene", None)
    if load_scene is None:  # older trimesh 4.x
        def load_scene(source, **kwargs):
            return trimesh.load(source, force="scene", **kwargs)

    if abspath.lower().endswith(".dae"):
        # trimesh does not pass process=False on to the meshes of a COLLADA
        # scene (it would merge vertices and drop the file's normals), so parse
        # the file into keyword arguments first and set it on every mesh
        from trimesh.exchange.dae import load_collada

        data = read_bytes(abspath)
        try:  # safely first: pycollada's own parser allows huge trees and expands entities
            parse_collada(data)
        except SceneError as e:
            raise _FileProblem(f"cannot be read: {e.message}") from None
        kwargs = load_collada(io.BytesIO(data), resolver=_regular_files_resolver(abspath))
        for mesh_kwargs in kwargs["geometry"].values():
            mesh_kwargs["process"] = False
        return load_scene(kwargs)
    if abspath.lower().endswith(".gltf"):
        # a .gltf that is not JSON would make trimesh look for a file it invents ("model.gltf") and report that
        try:
            json.loads(read_bytes(abspath))
        except (UnicodeDecodeError, ValueError) as exc:
            raise _FileProblem(f"cannot be read: it is not a glTF file (not JSON text: {exc})") from None
    return load_scene(abspath, process=False, resolver=_regular_files_resolver(abspath))


def _regular_files_resolver(abspath: str):
    """trimesh's resolver of the files a mesh file names (glTF buffers and images, OBJ materials and their
    images), reading only regular files of a bounded size: a FIFO or a device there is an error, not a hang."""
    from trimesh.resolvers import FilePathResolver

    class RegularFiles(FilePathResolver):
        def get(self, name: str):
            for candidate in (name.strip(), name.strip().lstrip("/"), os.path.split(name)[-1]):
                try:
                    path = self.absolute(candidate)
                except ValueError:
                    continue
                if os.path.lexists(path):
                    problem, _ = file_problem(path)
                    if problem:
                        raise _FileProblem(f"names {name!r}, which {problem}")
                    return read_bytes(path)
            return super().get(name)

        def namespaced(self, namespace: str):
            return RegularFiles(os.path.join(self.parent, namespace), allow_anywhere=self.allow_anywhere)

    return RegularFiles(abspath)


def _to_mesh(geometry, transform: np.ndarray, name: str, multiply_colours: bool = True,
             file_tangents: np.ndarray | None = None) -> Mesh | None:
    """Turn one trimesh geometry instance into a world-space Mesh, or None if no triangle is left."""
    file_normals = _file_normals(geometry)
    positions = np.asarray(geometry.vertices, dtype=np.float64)
    faces = np.asarray(geometry.faces, dtype=np.int64).reshape(-1, 3)
    where = f"(part {name!r})"
    if not np.isfinite(positions).all():
        raise _FileProblem(f"has NaN or infinite vertex coordinates {where}")
    if faces.size and (faces.min() < 0 or faces.max() >= len(positions)):
        raise _FileProblem(f"has triangle indices outside its {len(positions)} vertices {where}")
    if not np.isfinite(transform).all():
        raise _FileProblem(f"has a NaN or infinite node transform {where}")

    vertex_rgb, face_rgb = _colours(geometry, multiply_colours)
    uvs = getattr(geometry.visual, "uv", None)
    if uvs is not None:
        uvs = np.asarray(uvs, dtype=np.float64)
        if uvs.shape != (len(positions), 2):
            uvs = None
        elif not np.isfinite(uvs).all():
            raise _FileProblem(f"has NaN or infinite texture coordinates {where}")

    tangents = None
    if file_tangents is not None and file_tangents.shape == (len(positions), 4) and np.isfinite(file_tangents).all():
        # a direction in the surface: transformed by M itself; the bitangent's side flips under a mirror
        t = np.asarray(file_tangents[:, :3], np.float64) @ transform[:3, :3].T
        length = np.linalg.norm(t, axis=1, keepdims=True)
        if (length > 0).all():
            flip = -1.0 if np.linalg.det(transform[:3, :3]) < 0 else 1.0
            w = np.where(np.asarray(file_tangents[:, 3]) < 0, -1.0, 1.0) * flip
            tangents = np.hstack([t / length, w[:, None]])

    positions = positions @ transform[:3, :3].T + transform[:3, 3]
    if len(positions) and not np.abs(positions).max() <= COORD_LIMIT:  # NaN too: the transform may overflow
        raise _FileProblem(f"has vertex coordinates beyond [-{COORD_LIMIT:g}, {COORD_LIMIT:g}] (float32 range) "
                           f"{where}")
    if np.linalg.det(transform[:3, :3]) < 0:  # a mirror: keep the front faces in front
        faces = faces[:, [0, 2, 1]]

    keep = _proper_triangles(positions, faces)
    faces = faces[keep]
    if face_rgb is not None:
        face_rgb = face_rgb[keep]
    if len(faces) == 0:
        return None

    normals = None
    linear = transform[:3, :3]
    if file_normals is not None and np.shape(file_normals) == positions.shape and np.linalg.matrix_rank(linear) == 3:
        # n' = inverse transpose of M times n, as rows: n @ inv(M)
        normals = np.asarray(file_normals, dtype=np.float64) @ np.linalg.inv(linear)
        length = np.linalg.norm(normals, axis=1, keepdims=True)
        if np.isfinite(length).all() and (length > 0).all():
            normals = normals / length
        else:
            normals = None  # unusable normals in the file: compute our own
    if normals is None:
        normals = smooth_normals(positions, faces)

    if face_rgb is not None:
        # flat colour per triangle: give every triangle its own three vertices
        corners = faces.reshape(-1)
        positions, normals = positions[corners], normals[corners]
        uvs = None if uvs is None else uvs[corners]
        tangents = None if tangents is None else tangents[corners]
        colours = np.repeat(face_rgb, 3, axis=0)
        if vertex_rgb is not None:  # the material's colour, one row per vertex
            colours = colours * vertex_rgb[corners]
        faces = np.arange(len(corners)).reshape(-1, 3)
    else:
        colours = vertex_rgb
    if colours is not None and np.allclose(colours, 1.0, atol=0.5 / 255):
        colours = None

    textures = _material_textures(geometry, name) if uvs is not None else None
    mesh = make_mesh(positions, normals, faces, colors=colours, uvs=uvs, name=name, textures=textures,
                     tangents=tangents if uvs is not None else None)
    for array in (mesh.positions, mesh.normals, mesh.indices, mesh.colors, mesh.uvs, mesh.tangents):
        if array is not None:
            array.flags.writeable = False
    return mesh


def _gltf_tangents(abspath: str) -> list[tuple[np.ndarray, np.ndarray]]:
    """``(POSITION, TANGENT)`` float32 arrays of every glTF primitive that has tangents.

    Reads the JSON (``.gltf``, or a ``.glb``'s JSON chunk) and the float
    accessors it needs from the buffers (the GLB's BIN chunk, data URIs or
    files beside it). Anything unusual (sparse or non-float accessors, a
    buffer that cannot be read) just yields no tangents: trimesh has already
    read the file, and tangents then come from the UVs.
    """
    try:
        data = read_bytes(abspath)
        binary = None
        if data[:4] == b"glTF":
            doc, offset = None, 12
            while offset + 8 <= len(data):
                length, kind = struct.unpack_from("<II", data, offset)
                chunk = data[offset + 8:offset + 8 + length]
                if kind == 0x4E4F534A:  # JSON
                    doc = json.loads(chunk)
                elif kind == 0x004E4942:  # BIN
                    binary = chunk
                offset += 8 + length
        else:
            doc = json.loads(data)
        if not isinstance(doc, dict):
            return []
        prims = [p for m in doc.get("meshes", []) for p in m.get("primitives", [])
                 if "TANGENT" in p.get("attributes", {}) and "POSITION" in p.get("attributes", {})]
        if not prims:
            return []
        buffers = []
        for b in doc.get("buffers", []):
            uri = b.get("uri")
            if uri is None:
                buffers.append(binary)
            elif uri.startswith("data:"):
                buffers.append(base64.b64decode(uri.split(",", 1)[1]))
            else:  # regular files only (trimesh has read them already, through the same check)
                buffers.append(read_bytes(os.path.join(os.path.dirname(abspath), urllib.parse.unquote(uri))))

        def accessor(i: int, width: int):
            a = doc["accessors"][i]
            if a.get("componentType") != 5126 or "bufferView" not in a or "sparse" in a:
                return None
            view = doc["bufferViews"][a["bufferView"]]
            start = view.get("byteOffset", 0) + a.get("byteOffset", 0)
            stride = view.get("byteStride", 4 * width)
            arr = np.ndarray((a["count"], width), dtype="<f4", buffer=buffers[view["buffer"]], offset=start,
                             strides=(stride, 4))
            return np.array(arr, dtype=np.float32)

        out = []
        for p in prims:
            pos, tan = accessor(p["attributes"]["POSITION"], 3), accessor(p["attributes"]["TANGENT"], 4)
            if pos is not None and tan is not None and len(pos) == len(tan):
                out.append((pos, tan))
        return out
    except Exception:  # noqa: BLE001 - optional data: see the docstring
        return []


def _matching_tangents(geometry, tangents) -> np.ndarray | None:
    """The file tangents of the primitive whose positions are exactly this geometry's (unprocessed) vertices."""
    if not tangents:
        return None
    v = np.asarray(geometry.vertices, dtype=np.float32)
    for pos, tan in tangents:
        if pos.shape == v.shape and np.array_equal(pos, v):
            return tan
    return None


def _material_textures(geometry, name: str) -> dict | None:
    """The images of a trimesh geometry's material by slot (``"base"``, ``"normal"``), or None."""
    from trimesh.visual.material import PBRMaterial, SimpleMaterial

    material = getattr(geometry.visual, "material", None)
    images = {}
    if isinstance(material, PBRMaterial):
        images = {"base": material.baseColorTexture, "normal": material.normalTexture}
    elif isinstance(material, SimpleMaterial):
        images = {"base": getattr(material, "image", None)}
    out = {}
    for slot, image in images.items():
        if image is None or not hasattr(image, "mode"):
            continue
        shown = image.info.get("file_path") if hasattr(image, "info") else None
        try:
            out[slot] = texture_from_image(image, shown or f"{name} {slot} texture")
        except SceneError as e:
            raise _FileProblem(f"has a {slot} texture that cannot be used: {e.message}") from None
    return out or None


def _file_normals(geometry) -> np.ndarray | None:
    """The vertex normals the file gave, or None.

    trimesh computes normals lazily and keeps loaded ones in the geometry's
    cache, so only a ``"vertex_normals"`` entry there, read directly (asking
    ``geometry.vertex_normals`` would compute them), tells that the file had some.
    """
    cache = getattr(getattr(geometry, "_cache", None), "cache", None)
    return cache.get("vertex_normals") if isinstance(cache, dict) else None


def _proper_triangles(positions: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Boolean mask of the triangles with three distinct indices and non-zero area.

    "Zero area" is relative: twice the area at most ``1e-12`` times the square of
    the longest edge (the corners are collinear to about float64 precision).
    """
    distinct = (faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 0] != faces[:, 2])
    p = positions[faces]
    doubled_area = np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)
    edges = np.linalg.norm(p - p[:, [1, 2, 0]], axis=2).max(axis=1)
    return distinct & (doubled_area > 1e-12 * edges**2)


def smooth_normals(positions: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Area-weighted vertex normals, shared by all vertices at the same position.

    Parameters
    ----------
    positions : (n, 3) float
    faces : (m, 3) int, counter-clockwise front faces

    Returns
    -------
    (n, 3) float64 unit normals.  Each is the sum of the (area-long) cross
    products of the triangles that touch its position; where that sum vanishes
    (an unused vertex, or faces that cancel out) it falls back to the unit
    normal of a touching triangle, or +z.
    """
    positions = np.asarray(positions, dtype=np.float64)
    _, group = np.unique(positions, axis=0, return_inverse=True)
    group = group.reshape(-1)  # numpy 2.0 returned it with an extra axis
    p = positions[faces]
    cross = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])  # length = twice the area
    summed = np.zeros((group.max() + 1, 3))
    for k in range(3):
        np.add.at(summed, group[faces[:, k]], cross)
    normals = summed[group]
    fallback = np.tile([0.0, 0.0, 1.0], (len(positions), 1))
    for k in range(3):
        fallback[faces[:, k]] = cross / np.linalg.norm(cross, axis=1, keepdims=True)
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    tiny = length[:, 0] <= 1e-300
    normals[tiny], length[tiny] = fallback[tiny], 1.0
    return normals / length


def _unit_rgb(values) -> np.ndarray | None:
    """Colours as (n, 3) float64 in [0, 1] from uint8/uint16 or float RGB(A), or None."""
    if values is None:
        return None
    values = np.asarray(values)
    if values.ndim != 2 or values.shape[1] < 3:
        return None
    if np.issubdtype(values.dtype, np.integer):
        rgb = values[:, :3] / float(np.iinfo(values.dtype).max)
    else:
        rgb = np.clip(np.nan_to_num(values[:, :3].astype(np.float64), nan=1.0), 0.0, 1.0)
    return rgb


def _colours(geometry, multiply: bool = True) -> tuple[np.ndarray | None, np.ndarray | None]:
    """Return ``(per-vertex RGB or None, per-face RGB or None)`` of a trimesh geometry.

    The per-vertex colour already includes the material's base colour: times
    the vertex colours when ``multiply`` (glTF's rule), else vertex colours
    replace it (COLLADA, which does not define how the two combine).  The
    per-face one is only the face colours (to be multiplied in by the caller).
    """
    from trimesh.visual.color import ColorVisuals
    from trimesh.visual.material import PBRMaterial, SimpleMaterial

    n = len(geometry.vertices)
    visual = geometry.visual
    base = None
    material = getattr(visual, "material", None)
    if isinstance(material, PBRMaterial) and material.baseColorFactor is not None:
        base = np.asarray(material.baseColorFactor, dtype=np.float64)[:3] / 255.0
    elif isinstance(material, SimpleMaterial) and "_name" in vars(material):
        # only a named material came from the file; trimesh's default one is grey
        base = np.asarray(material.diffuse, dtype=np.float64)[:3] / 255.0

    vertex, face = None, None
    if isinstance(visual, ColorVisuals):
        if visual.kind == "vertex":
            vertex = _unit_rgb(visual.vertex_colors)
        elif visual.kind == "face":
            face = _unit_rgb(visual.face_colors)
    else:
        for store in (getattr(visual, "vertex_attributes", {}), getattr(geometry, "vertex_attributes", {})):
            if "color" in store:
                vertex = _unit_rgb(store["color"])
                break
    if vertex is not None and len(vertex) != n:
        vertex = None
    if face is not None and len(face) != len(geometry.faces):
        face = None

    if base is not None and (vertex is None or multiply):
        vertex = np.tile(base, (n, 1)) if vertex is None else vertex * base
    return vertex, face
