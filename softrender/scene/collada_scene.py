"""Collada (.dae) scenes: a whole softrender scene in one Collada file, and other tools' Collada files as scenes.

Writing (:func:`write_scene`)
----------------------------
Everything that has a Collada element is written as one, for other tools: ``<asset>`` with ``Z_UP`` (the
scenes' convention) and metres; the camera (``<perspective>`` with ``yfov``, the render size's
``aspect_ratio``, ``znear``, ``zfar``) on a node whose ``<matrix>`` is the inverse of ``gluLookAt``; each
light (``<ambient>``, ``<directional>``, ``<point>`` with its attenuation; Collada has no intensity, so the
colour written is ``color * intensity``) on a node whose matrix turns its -z onto the direction or moves it
to the position; each object's node with its model matrix ``T Rz Ry Rx S``, one ``<instance_geometry>`` per
mesh (embedded: positions, normals, UVs and vertex colours in model space, so other tools show the scene)
bound to the object's material, whose effect is ``<constant>`` (shader ``color``), ``<blinn>`` (the
``blinn_*`` shaders) or ``<lambert>`` (the others) with the diffuse colour and ``A_ONE`` transparency
``alpha``. Invisible objects get a node and a material but no geometry.

What has no Collada element, and the values a Collada element can only approximate, go into ``<extra>
<technique profile="softrender">`` blocks holding the scene's own TOML tables (the keys of
``scenes/README.md``, every value written out by ``dumps_scene``):

- the root's: ``format`` (:data:`FORMAT`), ``[render]`` (size, clear colour, cull, mode, transparency
  method, depth state, peel layers, ``[render.blend]``, ``[render.variants]``) and ``[tolerance]``;
- the camera node's: the ``[camera]`` table (``eye``, ``target``, ``up``: a matrix cannot give back all three);
- each light node's: its ``[[lights]]`` table;
- each object node's: where the geometry comes from (``shape`` with ``shape_params``, or ``mesh`` and
  ``part``), ``name``, ``translate``, ``rotate``, ``scale``, ``visible``, ``blend``, ``render_order``, and
  ``material``, the id of its material;
- each material's effect: ``shader``, ``color``, ``alpha``, ``alpha_mode``, ``params`` and ``textures``.

Values are typed ``<param>`` elements (``bool``, ``int``, ``float`` written with ``repr``, ``string``,
``float_array``, ``int_array``), tables are ``<table name=...>``, other lists ``<list name=...>``, so a
scene reads back exactly. Mesh and texture paths are rewritten relative to the .dae's folder.

Reading (:func:`read_scene`)
---------------------------
A file with the root's softrender technique is a softrender scene: its tables are put together again and
read by the strict TOML reader (``toml_io.read_scene``: the same checks and messages as a .toml file), so
the geometry comes from the shapes and mesh files the objects name (the embedded meshes are for other tools
and are not read). It reads back equal to the scene written.

Any other Collada file (Blender's, trimesh's, ...) is mapped onto the scene model:

- ``<up_axis>``: ``Z_UP`` is the scenes' own; ``Y_UP`` (Collada's default) and ``X_UP`` are turned to z-up
  by the rotation :data:`UP_ROTATIONS` gives: applied to the camera and lights, and as every object's
  ``rotate``. ``<unit>`` is ignored: geometry, camera and lights are all in the file's units.
- the camera: the first ``<instance_camera>`` of a ``<perspective>`` camera in the visual scene (depth
  first): the eye at its node's origin looking down -z with +y up (world transforms of ``<matrix>``,
  ``<translate>``, ``<rotate>``, ``<scale>``, ``<lookat>``); ``fov_y`` from ``yfov``, else from ``xfov``
  and ``aspect_ratio`` (or the render size's aspect); ``znear``, ``zfar``; an ``aspect_ratio`` sets the
  render size (800 pixels on the longer side). The target is on the view axis, as far as the geometry's
  centre lies along it (1 unit ahead, at least twice ``znear``, when it lies behind). Orthographic cameras are
  ignored. No camera: :func:`~softrender.scene.framing.frame_bounds` frames the geometry.
- lights, every ``<instance_light>`` in order: ``<ambient>``; ``<directional>`` along its node's -z;
  ``<point>`` at its node's origin with its constant, linear and quadratic attenuation; ``<spot>`` becomes
  a point light (its cone, ``falloff_angle`` and ``falloff_exponent`` are ignored). The colour is the
  light's colour, intensity 1. No light: the default ambient and directional lights.
- objects: one per triangle mesh the mesh loader finds in the file (``softrender.scene.loaders``, which
  bakes each node's world transform into the mesh and gives its diffuse colour as vertex colours): ``mesh``
  is the .dae itself with ``part`` its index, colour white (the diffuse colour is already in the mesh),
  named after its node, the shader from its effect (``<constant>``: ``color``; ``<lambert>``:
  ``lambert_phong``; ``<phong>`` and ``<blinn>``: ``blinn_phong``, with that shader's default shininess and
  specular strength), ``alpha`` from ``<transparent>`` and ``<transparency>`` in the effect's opaque mode.
  Ignored: textures, emission, reflection, ``<instance_node>``, ``<skew>``, controllers, animations and
  ``<extra>`` blocks of other profiles.
"""

from __future__ import annotations

import io
import math
import os
import re
import tomllib
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from softrender.errors import SceneError
from softrender.image_io import atomic_write_bytes
from softrender.scene import toml_io
from softrender.scene.collada_xml import NAMESPACES, local, parse_collada
from softrender.scene.files import MAX_FILE_BYTES, file_problem, read_scene_bytes
from softrender.scene.framing import frame_bounds
from softrender.scene.geometry import mesh_path, object_meshes
from softrender.scene.loaders import load_mesh_file
from softrender.scene.model import RenderState, Scene
from softrender.transform import look_at, model_matrix

#: The technique profile of softrender's ``<extra>`` blocks.
PROFILE = "softrender"

#: The version of what those blocks hold; a file of a later format is refused.
FORMAT = 1

#: ``<up_axis>`` -> the object ``rotate`` (degrees about x, y, z) that turns the file's axes to z-up.
UP_ROTATIONS = {"Z_UP": (0.0, 0.0, 0.0), "Y_UP": (90.0, 0.0, 0.0), "X_UP": (90.0, -90.0, 0.0)}

# The keys of an object's table that belong to its material (the effect's technique); the rest go on its node.
_MATERIAL_KEYS = ("shader", "color", "alpha", "alpha_mode", "params", "textures")

_NS = NAMESPACES[0]

# ---------------------------------------------------------------------------------------------------------------
# Writing


def write_scene(scene: Scene, path) -> int:
    """Write ``scene`` (resolved) to the Collada file ``path``, atomically; the number of meshes embedded.

    Raises
    ------
    SceneError
        A mesh that cannot be read, a string XML cannot hold, a target the scene's meshes are read from (a
        .dae of another tool, opened as a scene), or a file that cannot be written. The target is then left
        as it was.
    """
    path = Path(path)
    for i, obj in enumerate(scene.objects):
        # another tool's .dae read as a scene draws its meshes from itself: writing over it would lose them
        if obj.mesh is not None and _same_file(mesh_path(scene, obj), path):
            raise SceneError(f"the scene's meshes come from this file (objects[{i}].mesh); write the scene to "
                             f"another file", str(path))
    try:
        data, n_meshes = _collada_bytes(scene, Path(os.path.abspath(path)).parent)
    except SceneError as e:  # a value that cannot be written: name the file it was for
        raise SceneError(e.message, e.file or str(path), e.key) from None
    try:
        atomic_write_bytes(path, data)
    except OSError as e:
        raise SceneError(f"cannot be written ({e.strerror or e})", str(path)) from None
    return n_meshes


def _same_file(a: Path, b: Path) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:  # one of them does not exist (yet)
        return os.path.abspath(a) == os.path.abspath(b)


def _collada_bytes(scene: Scene, folder: Path) -> tuple[bytes, int]:
    """The Collada document of ``scene``, to be written in ``folder`` (see the module docstring), and the
    number of meshes it embeds."""
    from lxml import etree

    doc = tomllib.loads(toml_io.dumps_scene(scene))  # the scene's tables, every value written out
    _rebase_paths(doc.get("objects", []), scene.base_dir, folder)

    root = etree.Element(f"{{{_NS}}}COLLADA", nsmap={None: _NS}, version="1.4.1")
    asset = _sub(root, "asset")
    _sub(_sub(asset, "contributor"), "authoring_tool", "softrender")
    now = datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")
    _sub(asset, "created", now)
    _sub(asset, "modified", now)
    _sub(asset, "unit", name="meter", meter="1")
    _sub(asset, "up_axis", "Z_UP")
    cameras, lights, effects, materials, geometries, visual = (
        _sub(root, tag) for tag in ("library_cameras", "library_lights", "library_effects", "library_materials",
                                    "library_geometries", "library_visual_scenes"))
    scene_node = _sub(visual, "visual_scene", id="scene", name="scene")

    camera = doc["camera"]
    width, height = doc["render"]["size"]
    optics = _sub(_sub(_sub(cameras, "camera", id="camera", name="camera"), "optics"), "technique_common")
    perspective = _sub(optics, "perspective")
    for tag, value in (("yfov", camera["fov_y"]), ("aspect_ratio", width / height), ("znear", camera["near"]),
                       ("zfar", camera["far"])):
        _sub(perspective, tag, repr(float(value)))
    node = _sub(scene_node, "node", id="camera-node", name="camera")
    _matrix(node, np.linalg.inv(look_at(camera["eye"], camera["target"], camera["up"])))
    _sub(node, "instance_camera", url="#camera")
    _technique(node, camera)

    for i, light in enumerate(doc.get("lights", [])):
        _write_light(lights, scene_node, i, light)

    n_meshes = 0
    for i, (obj, table) in enumerate(zip(scene.objects, doc.get("objects", []))):
        material_table = {k: table.pop(k) for k in _MATERIAL_KEYS if k in table}
        name = _ncname(obj.name or obj.shape or Path(obj.mesh).name)
        effect = _sub(effects, "effect", id=f"effect-{i}", name=name)
        _write_effect(effect, obj)
        _technique(effect, material_table)
        material = _sub(materials, "material", id=f"material-{i}", name=name)
        _sub(material, "instance_effect", url=f"#effect-{i}")

        node = _sub(scene_node, "node", id=f"object-{i}", name=name)
        _matrix(node, model_matrix(obj.translate, obj.rotate, obj.scale))
        if obj.visible:
            for j, mesh in enumerate(object_meshes(scene, obj, key=f"objects[{i}]")):
                gid = f"geometry-{i}-{j}"
                _write_geometry(geometries, gid, mesh)
                instance = _sub(node, "instance_geometry", url=f"#{gid}")
                bound = _sub(_sub(instance, "bind_material"), "technique_common")
                _sub(bound, "instance_material", symbol="material", target=f"#material-{i}")
                n_meshes += 1
        _technique(node, {**table, "material": f"material-{i}"})

    _sub(_sub(root, "scene"), "instance_visual_scene", url="#scene")
    top = {"format": FORMAT, "render": doc["render"]}
    if "tolerance" in doc:
        top["tolerance"] = doc["tolerance"]
    _technique(root, top)
    for library in (lights, effects, materials, geometries):
        if len(library) == 0:  # Collada wants at least one entry in a library
            root.remove(library)
    return etree.tostring(root, xml_declaration=True, encoding="utf-8", pretty_print=True), n_meshes


def _sub(parent, tag: str, text: str | None = None, **attrs):
    from lxml import etree

    element = etree.SubElement(parent, f"{{{_NS}}}{tag}", {k: _xml_text(str(v)) for k, v in attrs.items()})
    if text is not None:
        element.text = _xml_text(text)
    return element


def _ncname(name: str) -> str:
    """``name`` as Collada 1.4.1's ``name`` attributes must be (an XML NCName): other characters become ``_``.
    Only other tools read these names; the scene's own are in the softrender techniques."""
    cleaned = re.sub(r"[^\w.\-]", "_", name, flags=re.ASCII)
    return cleaned if re.match(r"[A-Za-z_]", cleaned) else f"_{cleaned}"


# XML 1.0 cannot hold these characters at all, and a parser reads a carriage return back as a newline
_NOT_XML = re.compile("[\x00-\x08\x0b-\x1f\x7f\ufffe\uffff]")


def _xml_text(s: str) -> str:
    if _NOT_XML.search(s):
        raise SceneError(f"cannot be written to Collada: the string {s!r} holds a control character that XML "
                         f"cannot keep")
    return s


def _technique(parent, values: dict) -> None:
    """``<extra><technique profile="softrender">`` holding ``values`` (a TOML table) as typed elements."""
    technique = _sub(_sub(parent, "extra"), "technique", profile=PROFILE)
    for key, value in values.items():
        _encode(technique, key, value)


def _encode(parent, name: str | None, value) -> None:
    attrs = {} if name is None else {"name": name}
    if isinstance(value, dict):
        table = _sub(parent, "table", **attrs)
        for k, v in value.items():
            _encode(table, k, v)
    elif isinstance(value, list) and value and all(type(v) is float for v in value):
        _sub(parent, "param", " ".join(map(repr, value)), **attrs, type="float_array")
    elif isinstance(value, list) and value and all(type(v) is int for v in value):
        _sub(parent, "param", " ".join(map(str, value)), **attrs, type="int_array")
    elif isinstance(value, list):
        items = _sub(parent, "list", **attrs)
        for v in value:
            _encode(items, None, v)
    elif isinstance(value, bool):
        _sub(parent, "param", "true" if value else "false", **attrs, type="bool")
    elif isinstance(value, int):
        _sub(parent, "param", str(value), **attrs, type="int")
    elif isinstance(value, float):
        _sub(parent, "param", repr(value), **attrs, type="float")
    elif isinstance(value, str):
        _sub(parent, "param", value, **attrs, type="string")
    else:  # a TOML document holds nothing else (dates are no scene value)
        raise SceneError(f"cannot be written to Collada: {name!r} is a {type(value).__name__}")


def _matrix(node, m) -> None:
    """A ``<matrix>``: the column-vector matrix's 16 numbers row by row, as Collada specifies."""
    _sub(node, "matrix", " ".join(repr(float(v)) for v in np.asarray(m, dtype=np.float64).reshape(-1)))


def _rgb(values) -> str:
    return " ".join(repr(float(v)) for v in values)


def _write_light(library, scene_node, i: int, light: dict) -> None:
    kind = light["kind"]
    element = _sub(library, "light", id=f"light-{i}", name=f"{kind}-{i}")
    common = _sub(_sub(element, "technique_common"), kind)
    # Collada has no intensity: its light colours are the radiance, what Blender writes as colour * energy
    _sub(common, "color", _rgb(c * light.get("intensity", 1.0) for c in light["color"]))
    node = _sub(scene_node, "node", id=f"light-{i}-node", name=f"{kind}-{i}")
    if kind == "point":
        for tag, value in zip(("constant_attenuation", "linear_attenuation", "quadratic_attenuation"),
                              light["attenuation"]):
            _sub(common, tag, repr(float(value)))
        m = np.eye(4)
        m[:3, 3] = light["position"]
        _matrix(node, m)
    elif kind == "directional":
        _matrix(node, _frame_along(light["direction"]))
    _sub(node, "instance_light", url=f"#light-{i}")
    _technique(node, light)


def _frame_along(direction) -> np.ndarray:
    """A rotation whose -z axis is ``direction`` (a Collada light shines down its node's -z)."""
    z = -np.asarray(direction, dtype=np.float64)
    z /= np.linalg.norm(z)
    helper = np.array([0.0, 0.0, 1.0]) if abs(z[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2] = x, np.cross(z, x), z
    return m


def _write_effect(effect, obj) -> None:
    """The profile_COMMON shading of an object for other tools: diffuse colour, alpha (A_ONE), Blinn's highlight."""
    technique = _sub(_sub(effect, "profile_COMMON"), "technique", sid="common")
    rgba = _rgb((*obj.color, obj.alpha))
    if obj.shader == "color":
        shading = _sub(technique, "constant")
        _sub(_sub(shading, "emission"), "color", rgba)
    elif obj.shader.startswith("blinn"):
        shading = _sub(technique, "blinn")
        _sub(_sub(shading, "diffuse"), "color", rgba)
        strength = float(obj.params.get("specular", 0.5))
        _sub(_sub(shading, "specular"), "color", _rgb((strength, strength, strength, 1.0)))
        _sub(_sub(shading, "shininess"), "float", repr(float(obj.params.get("shininess", 32.0))))
    else:
        shading = _sub(technique, "lambert")
        _sub(_sub(shading, "diffuse"), "color", rgba)
    _sub(_sub(shading, "transparent", opaque="A_ONE"), "color", _rgb((1.0, 1.0, 1.0, obj.alpha)))
    _sub(_sub(shading, "transparency"), "float", "1.0")


def _float_text(values: np.ndarray) -> str:
    # 9 significant digits give every float32 back exactly
    return " ".join(f"{v:.9g}" for v in values.reshape(-1).tolist())


def _write_geometry(library, gid: str, mesh) -> None:
    """One ``<geometry>``: a ``<triangles>`` whose inputs all share one index (offset 0)."""
    element = _sub(library, "geometry", id=gid, name=_ncname(mesh.name))
    m = _sub(element, "mesh")
    arrays = [("positions", mesh.positions, "XYZ"), ("normals", mesh.normals, "XYZ")]
    if mesh.uvs is not None:
        arrays.append(("uvs", mesh.uvs, "ST"))
    if mesh.colors is not None:
        arrays.append(("colors", mesh.colors, "RGB"))
    for name, values, axes in arrays:
        source = _sub(m, "source", id=f"{gid}-{name}")
        _sub(source, "float_array", _float_text(values), id=f"{gid}-{name}-array", count=values.size)
        accessor = _sub(_sub(source, "technique_common"), "accessor", source=f"#{gid}-{name}-array",
                        count=len(values), stride=len(axes))
        for axis in axes:
            _sub(accessor, "param", name=axis, type="float")
    _sub(_sub(m, "vertices", id=f"{gid}-vertices"), "input", semantic="POSITION", source=f"#{gid}-positions")
    triangles = _sub(m, "triangles", material="material", count=len(mesh.indices))
    semantics = {"positions": ("VERTEX", f"#{gid}-vertices"), "normals": ("NORMAL", f"#{gid}-normals"),
                 "uvs": ("TEXCOORD", f"#{gid}-uvs"), "colors": ("COLOR", f"#{gid}-colors")}
    for name, _, _ in arrays:
        semantic, source = semantics[name]
        _sub(triangles, "input", semantic=semantic, source=source, offset=0, **({"set": 0} if name == "uvs" else {}))
    _sub(triangles, "p", " ".join(map(str, mesh.indices.reshape(-1).tolist())))


def _rebase_paths(objects: list[dict], src: Path, dst: Path) -> None:
    """Mesh and texture paths of the objects' tables, relative to ``src``, made relative to ``dst`` instead."""
    def moved(p: str) -> str:
        q = Path(p).expanduser()
        if q.is_absolute():
            return p
        target = os.path.abspath(src / q)
        try:
            return Path(os.path.relpath(target, dst)).as_posix()
        except ValueError:  # another drive (Windows): keep it absolute
            return target

    for table in objects:
        if "mesh" in table:
            table["mesh"] = moved(table["mesh"])
        for spec in table.get("textures", {}).values():
            if isinstance(spec, dict) and "path" in spec:
                spec["path"] = moved(spec["path"])


# ---------------------------------------------------------------------------------------------------------------
# Reading


def read_scene(path) -> Scene:
    """Read the Collada file ``path`` as a scene, not yet resolved (``softrender.load_scene`` resolves it).

    A softrender file reads back exactly; another tool's is mapped as the module docstring says.

    Raises
    ------
    SceneError
        One line naming ``path``: not a readable file, not safe, well-formed Collada, a value the scene
        model does not allow (with its dotted key), a mesh the loader cannot read.
    """
    file = str(path)
    problem, _ = file_problem(path)
    if problem:
        raise SceneError(problem if problem != "does not exist" else "no such scene file", file)
    data = read_scene_bytes(file, MAX_FILE_BYTES)  # a .dae holds its meshes: the input file limit, not a scene's
    try:
        root = parse_collada(data)
    except SceneError as e:
        raise SceneError(f"cannot be read as a Collada scene: {e.message}", file) from None
    top = _own_technique(root)
    doc = _softrender_doc(root, top, file) if top is not None else _foreign_doc(root, data, file)
    return toml_io.read_scene(doc, file)


def _children(element, name: str) -> list:
    return [c for c in element if local(c.tag) == name]


def _own_technique(element):
    """The ``<technique profile="softrender">`` of ``element``'s own ``<extra>``, or None."""
    for extra in _children(element, "extra"):
        for technique in _children(extra, "technique"):
            if technique.get("profile") == PROFILE:
                return technique
    return None


def _decode_table(element, file: str, depth: int = 0) -> dict:
    """The table a ``<technique>`` or ``<table>`` holds: ``{name: value}`` of its named children."""
    out = {}
    for child in element:
        if not local(child.tag):
            continue
        name = child.get("name")
        where = f"softrender technique: <{local(child.tag)}> (line {child.sourceline})"
        if name is None:
            raise SceneError(f"{where}: has no name", file)
        if name in out:
            raise SceneError(f"{where}: the name {name!r} is given twice in its table", file)
        out[name] = _decode(child, file, depth)
    return out


def _decode(element, file: str, depth: int = 0):
    tag, kind, text = local(element.tag), element.get("type"), (element.text or "").strip()
    where = f"softrender technique: <{tag}{' name=' + repr(element.get('name')) if element.get('name') else ''}>"
    if tag in ("table", "list") and depth >= toml_io.MAX_NESTING:  # as in a TOML file: a scene needs three
        raise SceneError(f"{where} (line {element.sourceline}): tables and lists nest more than "
                         f"{toml_io.MAX_NESTING} deep", file)
    if tag == "table":
        return _decode_table(element, file, depth + 1)
    if tag == "list":
        return [_decode(c, file, depth + 1) for c in element if local(c.tag)]
    if tag != "param":
        raise SceneError(f"{where} (line {element.sourceline}): unknown element (allowed: param, table, list)", file)
    readers = {"string": lambda t: element.text or "", "bool": _bool, "int": int, "float": float,
               "int_array": lambda t: [int(v) for v in t.split()], "float_array": lambda t: [float(v) for v in t.split()]}
    if kind not in readers:
        raise SceneError(f"{where} (line {element.sourceline}): unknown type {kind!r} (allowed: "
                         f"{', '.join(readers)})", file)
    try:
        return readers[kind](text)
    except ValueError:
        raise SceneError(f"{where} (line {element.sourceline}): {text[:40]!r} is not of type {kind!r}",
                         file) from None


def _bool(text: str) -> bool:
    if text not in ("true", "false"):
        raise ValueError(text)
    return text == "true"


def _softrender_doc(root, top, file: str) -> dict:
    """The scene's TOML document, put together from the softrender techniques of a file :func:`write_scene` wrote."""
    doc = _decode_table(top, file)
    version = doc.pop("format", None)
    if version != FORMAT:
        raise SceneError(f"softrender technique: format {version!r}: this softrender reads format {FORMAT}", file)
    effects = {e.get("id"): e for e in root.iter() if local(e.tag) == "effect"}
    materials = {}
    for material in (m for m in root.iter() if local(m.tag) == "material"):
        for instance in _children(material, "instance_effect"):
            materials[material.get("id")] = effects.get((instance.get("url") or "").lstrip("#"))
    lights, objects = [], []
    for node in (n for n in root.iter() if local(n.tag) == "node"):
        technique = _own_technique(node)
        if technique is None:
            continue
        table = _decode_table(technique, file)
        if _children(node, "instance_camera"):
            doc.setdefault("camera", table)
        elif _children(node, "instance_light"):
            lights.append(table)
        else:
            where = f"node {node.get('id')!r}"
            effect = materials.get(table.pop("material", None))
            material = None if effect is None else _own_technique(effect)
            if material is None:
                raise SceneError(f"{where}: its material has no softrender technique (shader, colour, ...)", file)
            objects.append({**table, **_decode_table(material, file)})
    doc["lights"], doc["objects"] = lights, objects
    return doc


def _foreign_doc(root, data: bytes, file: str) -> dict:
    """The TOML document of another tool's Collada file (see the module docstring for what is mapped)."""
    import collada

    up_axis = "Y_UP"  # Collada's default
    for asset in _children(root, "asset"):
        for element in _children(asset, "up_axis"):
            up_axis = (element.text or "").strip()
    if up_axis not in UP_ROTATIONS:
        raise SceneError(f"must be one of {', '.join(UP_ROTATIONS)}, got {up_axis!r}", file, "asset.up_axis")
    rotate = UP_ROTATIONS[up_axis]
    up = model_matrix((0.0, 0.0, 0.0), rotate, (1.0, 1.0, 1.0))

    ignore = [collada.common.DaeError]  # what trimesh's reader ignores too: broken references, unsupported parts
    try:
        dae = collada.Collada(io.BytesIO(data), ignore=ignore)
    except Exception as e:  # noqa: BLE001 - pycollada raises all kinds of things on a broken file
        raise SceneError(f"cannot be read as Collada: {type(e).__name__}: {e}", file) from None

    parts = []
    if any(local(e.tag) == "instance_geometry" for e in root.iter()):
        parts = load_mesh_file(file)
    doc = {}
    objects = []
    stem, found = os.path.basename(file), _part_effects(dae)
    for j, mesh in enumerate(parts):
        key = mesh.name[len(stem) + 1:] if mesh.name.startswith(f"{stem}:") else next(iter(found), "")
        effect, node_name = found.get(key, (None, key))
        objects.append({"name": node_name or key or stem, "mesh": stem, "part": j, "shader": _shader_of(effect),
                        "color": [1.0, 1.0, 1.0], "alpha": _alpha_of(effect), "rotate": list(rotate)})
    doc["objects"] = objects

    centre = None
    if parts:
        points = np.concatenate([m.positions for m in parts]).astype(np.float64) @ up[:3, :3].T
        lo, hi = points.min(axis=0), points.max(axis=0)
        centre = (lo + hi) / 2.0

    bound = [c for c in (dae.scene.objects("camera") if dae.scene is not None else ())
             if isinstance(c, collada.camera.BoundPerspectiveCamera)]
    size = RenderState().size
    if bound:
        camera, size = _camera_of(bound[0], up, centre, size, file)
        doc["camera"] = camera
    elif parts:
        doc["camera"] = _camera_table(frame_bounds(lo, hi, size[0] / size[1]))
    doc["render"] = {"size": list(size)}

    bound_lights = dae.scene.objects("light") if dae.scene is not None else ()
    lights = [light for light in (_light_of(b, up) for b in bound_lights) if light is not None]
    if lights:
        doc["lights"] = lights
    return doc


def _camera_table(camera) -> dict:
    return {"eye": list(camera.eye), "target": list(camera.target), "up": list(camera.up), "fov_y": camera.fov_y,
            "near": camera.near, "far": camera.far}


def _unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=np.float64)
    n = np.linalg.norm(v)
    return v / n if n > 0 and np.isfinite(n) else v


def _camera_of(bound, up: np.ndarray, centre, size, file: str) -> tuple[dict, tuple[int, int]]:
    """The ``[camera]`` table and render size of a bound perspective camera (see the module docstring)."""
    m = up @ np.asarray(bound.matrix, dtype=np.float64)
    eye, direction, camera_up = m[:3, 3], _unit(-m[:3, 2]), _unit(m[:3, 1])
    optics = bound.original
    aspect = optics.aspect_ratio
    if aspect is not None and math.isfinite(aspect) and aspect > 0:
        w, h = (800, round(800 / aspect)) if aspect >= 1 else (round(800 * aspect), 800)
        size = (min(max(w, 1), 16384), min(max(h, 1), 16384))
    else:
        aspect = size[0] / size[1]
    if optics.yfov is not None:
        fov_y = float(optics.yfov)
    elif optics.xfov is not None:
        fov_y = math.degrees(2.0 * math.atan(math.tan(math.radians(float(optics.xfov)) / 2.0) / aspect))
    else:
        raise SceneError("the camera has neither yfov nor xfov", file, f"camera {optics.id!r}")
    near = float(optics.znear) if optics.znear is not None else 0.1
    far = float(optics.zfar) if optics.zfar is not None else 20.0
    distance = float(np.dot(centre - eye, direction)) if centre is not None else 0.0
    if not distance > near:
        distance = max(1.0, 2.0 * near)  # the geometry is behind or around the eye: 1 unit ahead
    target = eye + distance * direction
    return ({"eye": eye.tolist(), "target": target.tolist(), "up": camera_up.tolist(), "fov_y": fov_y,
             "near": near, "far": far}, size)


def _light_of(bound, up: np.ndarray) -> dict | None:
    import collada

    color = [float(c) for c in bound.color[:3]]
    if isinstance(bound, collada.light.BoundAmbientLight):
        return {"kind": "ambient", "color": color}
    if isinstance(bound, collada.light.BoundDirectionalLight):
        return {"kind": "directional", "color": color,
                "direction": _unit(up[:3, :3] @ np.asarray(bound.direction, np.float64)).tolist()}
    if isinstance(bound, (collada.light.BoundPointLight, collada.light.BoundSpotLight)):
        position = up[:3, :3] @ np.asarray(bound.position, np.float64)
        return {"kind": "point", "color": color, "position": position.tolist(),
                "attenuation": [float(bound.constant_att), float(bound.linear_att), float(bound.quad_att)]}
    return None


def _part_effects(dae) -> dict:
    """``{geometry name: (effect, node name)}`` under the names trimesh gives the file's triangle primitives,
    which ``loaders.py`` puts after ``FILE:`` in its part names: the same walk as ``trimesh.exchange.dae``."""
    import collada
    from trimesh.util import unique_name

    found, counts = {}, {}

    def visit(node, node_name):
        if isinstance(node, collada.scene.GeometryNode):
            symbols = {m.symbol: m.target for m in node.materials}
            for primitive in node.geometry.primitives:
                if isinstance(primitive, collada.polylist.Polylist):
                    primitive = primitive.triangleset()
                if isinstance(primitive, collada.triangleset.TriangleSet) and primitive.vertex is not None:
                    name = unique_name(node.geometry.id, contains=found, counts=counts)
                    found[name] = (getattr(symbols.get(primitive.material), "effect", None), node_name)
        elif isinstance(node, collada.scene.Node):
            for child in node.children or ():
                visit(child, node.name or node.id)

    for node in dae.scene.nodes if dae.scene is not None else ():
        visit(node, None)
    return found


def _shader_of(effect) -> str:
    kind = getattr(effect, "shadingtype", None)
    return {"constant": "color", "phong": "blinn_phong", "blinn": "blinn_phong"}.get(kind, "lambert_phong")


def _alpha_of(effect) -> float:
    """The effect's opacity: ``<transparent>`` times ``<transparency>`` in its opaque mode (Collada 1.4.1, 7-9)."""
    import collada

    colour = getattr(effect, "transparent", None)
    if not isinstance(colour, tuple) or len(colour) < 4:
        return 1.0
    factor = effect.transparency if isinstance(effect.transparency, (int, float)) else 1.0
    luminance = 0.212671 * colour[0] + 0.715160 * colour[1] + 0.072169 * colour[2]
    mode = effect.opaque_mode
    alpha = {collada.material.OPAQUE_MODE.A_ONE: colour[3] * factor,
             collada.material.OPAQUE_MODE.RGB_ZERO: 1.0 - luminance * factor}.get(mode)
    if alpha is None:  # A_ZERO and RGB_ONE (Collada 1.5)
        alpha = 1.0 - colour[3] * factor if str(mode) == "A_ZERO" else luminance * factor
    return float(min(max(alpha, 0.0), 1.0)) if math.isfinite(alpha) else 1.0
