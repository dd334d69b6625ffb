"""Resolving a scene that was read: names against the registries, meshes and images against their files.

``softrender.scene.toml_io`` reads a scene file into the plain dataclasses of
``softrender.scene.model``, checking what the file alone can tell.
:func:`resolve_scene` is the second step, the one that needs the renderers'
registries; it checks, with messages of the same form (file, dotted key,
what is allowed) and in the order of the file:

- ``render.transparency`` against the transparency methods,
- ``[render.variants]`` against the variation points and their algorithms,
- the number of directional and point lights against ``MAX_LIGHTS``,
- per object: the shape and its parameters, the shader name, the shader's
  ``params`` (names, ranges, choices), ``textures`` (the slots the shader
  samples) and ``alpha_mode``,
- then every object's geometry (shape or mesh file) and the inputs its shader
  needs (UVs, images), so that a bad file is reported at load time.

:func:`load_scene`, :func:`loads_scene` and :func:`parse_scene` are reading
and resolving together: what ``softrender.load_scene`` is.
"""

from __future__ import annotations

import os
from dataclasses import replace

from softrender import budget
from softrender.algorithms import variants
from softrender.errors import SceneError
from softrender.scene.collada_scene import read_scene as read_collada_scene
from softrender.scene.geometry import object_meshes
from softrender.scene.model import TEXTURE_FILTERS, TEXTURE_KEYS, TEXTURE_WRAPS, Object, Scene, TextureSpec
from softrender.scene.shapes import SHAPES, make_shape
from softrender.scene.toml_io import Table, check_choice, read_scene, show, toml_of_file, toml_of_text
from softrender.shading.materials import check_object_inputs
from softrender.shading.shaders import MAX_LIGHTS, get_shader
from softrender.transparency.methods import METHODS


def resolve_scene(scene: Scene, expand_parts: bool = True) -> Scene:
    """Check ``scene`` (as ``read_scene`` gave it) against the registries and files; the scene, ready to render.

    Parameters
    ----------
    scene : Scene
        Read, not yet resolved; changed in place (its shader parameters and
        textures become typed values) and returned. Resolving a resolved scene
        again changes nothing.
    expand_parts : bool
        Replace an object whose mesh file holds several meshes by one object
        per mesh (``part = i``), so each can be selected and edited.

    Raises
    ------
    SceneError
        The first problem, naming ``scene.path``, the dotted key and what is allowed.
    """
    file = scene.path
    render = scene.render
    render.transparency = check_choice(render.transparency, tuple(METHODS), file, "render.transparency")
    render.variants = _resolve_variants(Table(render.variants, file, "render.variants"))
    n = sum(light.kind != "ambient" for light in scene.lights)
    if n > MAX_LIGHTS:  # the GLSL twins size their light arrays with it
        raise SceneError(f"at most {MAX_LIGHTS} directional and point lights are allowed (ambient lights do "
                         f"not count), got {n}", file, "lights")
    for i, obj in enumerate(scene.objects):
        _resolve_object(obj, file, f"objects[{i}]")
    budget.check_textures(scene)  # the images together, from their headers, before any is decoded

    # The geometry now, so that a bad shape or mesh file is reported at load time.
    expanded = []
    for i, obj in enumerate(scene.objects):
        meshes = object_meshes(scene, obj, key=f"objects[{i}]")
        check_object_inputs(scene, obj, meshes, key=f"objects[{i}]")  # UVs, images: reported at load time
        if expand_parts and obj.mesh is not None and obj.part is None and len(meshes) > 1:
            expanded += [replace(obj, part=j, name=obj.name or m.name, params=dict(obj.params),
                                 shape_params=dict(obj.shape_params),
                                 textures={k: replace(v) for k, v in obj.textures.items()})
                         for j, m in enumerate(meshes)]
        else:
            expanded.append(obj)
    scene.objects = expanded
    return scene


def _resolve_variants(t: Table) -> dict[str, str]:
    chosen = {p: t.choice(p, None, tuple(variants.names(p))) for p in variants.POINTS}
    t.finish(variants.POINTS)
    return {p: v for p, v in chosen.items() if v is not None}


def _resolve_object(obj: Object, file: str | None, key: str) -> None:
    """The shape, shader, ``params``, ``textures`` and ``alpha_mode`` of ``objects[i]`` (``key``), in place."""
    if obj.shape is not None:
        if obj.shape not in SHAPES:
            raise SceneError(f"unknown shape {obj.shape!r} (valid shapes: {', '.join(sorted(SHAPES))})", file,
                             f"{key}.shape")
        make_shape(obj.shape, obj.shape_params, file=file, key=f"{key}.shape_params")  # cached: built once
    try:
        shader = get_shader(obj.shader)
    except KeyError as e:
        raise SceneError(e.args[0], file, f"{key}.shader") from None
    params_t = Table(obj.params, file, f"{key}.params")
    params = {}
    declared = {p.name: p for p in shader.params}
    choices = {c.name: c for c in getattr(shader, "choices", ())}
    for name in list(params_t.data):  # in the file's order, so that dumping again gives the same text
        if name in declared:
            p = declared[name]
            params[name] = params_t.number(name, p.default, p.min, p.max)
        elif name in choices:
            params[name] = params_t.choice(name, choices[name].default, choices[name].options)
    params_t.finish([*declared, *choices] or ["(this shader has no parameters)"])
    obj.params = params
    obj.textures = _resolve_textures(Table(obj.textures, file, f"{key}.textures"), shader)
    obj.alpha_mode = check_choice(obj.alpha_mode, shader.alpha_modes, file, f"{key}.alpha_mode")


def _resolve_textures(t: Table, shader) -> dict[str, TextureSpec]:
    """``[objects.textures]``: per slot the shader declares, a path string or a table of TEXTURE_KEYS."""
    slots = tuple(getattr(shader, "texture_slots", ()))
    out = {}
    for slot in list(t.data):
        if slot not in slots:
            continue
        v = t.data[slot]
        if isinstance(v, TextureSpec):  # resolved before
            out[slot] = t.data.pop(slot)
            continue
        if isinstance(v, str):
            out[slot] = TextureSpec(path=t.string(slot, None))
            if not out[slot].path:
                raise t.error(slot, "must not be empty: a path to an image file, relative to this scene file")
            continue
        if not isinstance(v, dict):
            raise t.error(slot, f"must be a path (a string) or a table with {', '.join(TEXTURE_KEYS)}, got {show(v)}")
        s = t.table(slot)
        d = TextureSpec()
        out[slot] = TextureSpec(path=s.string("path", None), filter=s.choice("filter", d.filter, TEXTURE_FILTERS),
                                wrap=s.choice("wrap", d.wrap, TEXTURE_WRAPS))
        if out[slot].path == "":
            raise s.error("path", "must not be empty: a path to an image file, relative to this scene file")
        s.finish(TEXTURE_KEYS)
    t.finish(slots or [f"(the {shader.name} shader samples no textures)"])
    return out


def parse_scene(data: dict, file: str | None = None, expand_parts: bool = True) -> Scene:
    """Build a :class:`Scene` from parsed TOML, checking every key: ``read_scene`` then :func:`resolve_scene`."""
    return resolve_scene(read_scene(data, file), expand_parts)


def load_scene(path: str | os.PathLike) -> Scene:
    """Read a scene file and resolve it: the scene, ready to render.

    A path ending in ``.dae`` is a Collada scene (``softrender.scene.collada_scene.read_scene``: one that
    ``softrender export`` wrote, or another tool's, its cameras and lights mapped). A model file (``.obj``,
    ``.ply``, ``.stl``, ``.gltf``, ``.glb``: by its extension) becomes the default scene around it
    (:func:`softrender.scene.model_scene.scene_for_mesh`). Anything else is TOML (see ``scenes/README.md``)
    whatever its extension; one that is not TOML text and not named ``.toml`` is reported as neither a
    scene nor a mesh file.
    """
    from softrender.scene.model_scene import MODEL_EXTENSIONS, is_model_file, scene_for_mesh

    if is_collada(path):
        return resolve_scene(read_collada_scene(path))
    if is_model_file(path):
        return resolve_scene(scene_for_mesh(path))
    try:
        data = toml_of_file(path)
    except SceneError as e:
        if os.path.splitext(str(path))[1].lower() != ".toml" and e.message.startswith(("malformed TOML",
                                                                                       "is not UTF-8")):
            raise SceneError(f"is neither a scene file (TOML, or Collada .dae) nor a mesh file "
                             f"({', '.join(MODEL_EXTENSIONS)})", str(path)) from None
        raise
    return parse_scene(data, str(path))


def is_collada(path: str | os.PathLike) -> bool:
    """Whether ``path`` names a Collada scene (its extension is ``.dae``, in any case)."""
    return str(path).lower().endswith(".dae")


def loads_scene(text: str, file: str | None = None) -> Scene:
    """Read a scene from TOML text and resolve it."""
    return parse_scene(toml_of_text(text, file), file)
