"""The "Add / remove objects" panel: a built-in shape with its parameters, a mesh file by path, duplicate, remove.

The shape parameters' widgets come from the shapes' own declarations
(``softrender.scene.shapes.SHAPES``: name, type, default, range), the ones the
scene reader checks a file against, so every value a widget makes is one a
scene file may hold. The edits themselves are :mod:`viewer.editing`'s (undoable).
"""

from __future__ import annotations

from imgui_bundle import imgui

from softrender.scene.loaders import MESH_EXTENSIONS
from softrender.scene.shapes import SHAPES

from . import editing

SHAPE_NAMES = tuple(SHAPES)


def param_widget(p, value, label: str):
    """A widget for shape parameter ``p`` (a ``softrender.scene.shapes.Param``); ``(changed, value)``."""
    if p.type is bool:
        return imgui.checkbox(label, bool(value))
    log = imgui.SliderFlags_.logarithmic if p.max > 100 * max(p.min, 1e-9) else 0
    flags = imgui.SliderFlags_.always_clamp | log
    if p.type is int:
        changed, v = imgui.slider_int(label, int(value), int(p.min), int(p.max), "%d", flags)
        return changed, int(v)
    changed, v = imgui.slider_float(label, float(value), float(p.min), float(p.max), "%.4g", flags)
    return changed, float(min(max(v, p.min), p.max))


def _wrapped(text: str, disabled: bool = False) -> None:
    """A line wrapped at the panel's edge (never cut off), greyed when ``disabled``."""
    if disabled:
        imgui.push_style_color(imgui.Col_.text, imgui.get_color_u32(imgui.Col_.text_disabled))
    imgui.text_wrapped(text)
    if disabled:
        imgui.pop_style_color()


def _tip(p) -> None:
    if imgui.is_item_hovered():
        imgui.set_tooltip(f"{p.doc} (default {p.default}, {p.allowed()})")


def panel(session, view) -> None:
    """Add a shape or a mesh; duplicate or remove the selected object; the selected shape's parameters."""
    s, e = session, view.edit
    style = imgui.get_style()
    imgui.push_id("edit-objects")
    k = SHAPE_NAMES.index(e.shape) if e.shape in SHAPE_NAMES else 0
    imgui.set_next_item_width(imgui.calc_text_size("cylinder").x + imgui.get_frame_height() + 4 * style.frame_padding.x)
    changed, k = imgui.combo("##newshape", k, list(SHAPE_NAMES))
    if changed and SHAPE_NAMES[k] != e.shape:
        e.shape, e.shape_params = SHAPE_NAMES[k], {}
    if imgui.is_item_hovered():
        imgui.set_tooltip(SHAPES[e.shape].doc)
    imgui.same_line()
    if imgui.button("add shape"):
        editing.add_shape(s, e.shape, dict(e.shape_params))
    for p in SHAPES[e.shape].params:
        changed, v = param_widget(p, e.shape_params.get(p.name, p.default), f"{p.name}##new")
        _tip(p)
        if changed:
            e.shape_params[p.name] = v
    # the field leaves room for the button beside it (at any interface scale)
    imgui.set_next_item_width(-(imgui.calc_text_size("add mesh").x + 2 * style.frame_padding.x
                                + style.item_spacing.x))
    _, e.mesh_path = imgui.input_text_with_hint("##meshpath", "path/to/model" + MESH_EXTENSIONS[0], e.mesh_path)
    if imgui.is_item_hovered():
        imgui.set_tooltip(f"a mesh file ({', '.join(MESH_EXTENSIONS)}), relative to the folder the viewer was "
                          "started in; it is scaled to fit the view")
    imgui.same_line()
    if imgui.button("add mesh") and e.mesh_path.strip():
        editing.add_mesh(s, e.mesh_path.strip())
    objs = s.scene.objects
    if objs:
        i = min(s.selected_object, len(objs) - 1)
        o = objs[i]
        _wrapped(f"selected: {i}: {o.name or o.shape or o.mesh}")
        if imgui.small_button("duplicate"):
            editing.duplicate_object(s, i)
        imgui.same_line()
        if imgui.small_button("remove"):
            editing.remove_object(s, i)
        elif o.shape is not None and SHAPES[o.shape].params:
            _wrapped(f"{o.shape} parameters", disabled=True)
            for p in SHAPES[o.shape].params:
                changed, v = param_widget(p, o.shape_params.get(p.name, p.default), f"{p.name}##sel{i}")
                _tip(p)
                if changed:
                    editing.set_shape_param(s, i, p.name, v)
    else:
        _wrapped("no objects: add a shape or a mesh", disabled=True)
    ov = e.overlay
    _, ov.show = imgui.checkbox("overlay (G)", ov.show)
    if imgui.is_item_hovered():
        imgui.set_tooltip("the selected object's outline, the axes and the lights, drawn by the viewer over both "
                          "images; never part of the compared images")
    _wrapped("click an image to select; Ctrl + drag moves, Ctrl + right drag turns, Shift + wheel scales",
             disabled=True)
    imgui.pop_id()
