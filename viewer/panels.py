"""The Dear ImGui panels: scene, view, camera, objects, lights, render state, blend, blend grid, timing, comparison,
inspector, messages, keys; the blend grid's own window.

Immediate mode: each frame every widget shows the session's current value, and
a changed widget becomes an edit through :meth:`viewer.state.Session.edit`
(checked by the strict scene reader; a rejected edit snaps back and says why
in the messages). Shader parameters are sliders built from each shader's
declared :class:`softrender.Param` (name, range, default), clamped to the
range; the render-state panel is generic over ``RenderState``'s fields (see
:mod:`viewer.fields`). The blend panel lays the blend state out by hand (the
scene's and the selected object's override, each equation written out per
channel); its widgets call :mod:`viewer.blending`, as the scripts do.

Every panel is a function of ``(session, view)``: the scene under edit
(:class:`viewer.state.Session`, edited through its methods) and the view
state (:class:`viewer.view.ViewState`: the panels set the view's own choices,
such as the layout or a checkbox, and read what the controllers put there,
such as frame times or the inspected pixel). What needs more than that (open
a file, press a key, start the blend grid) is recorded as an intent, a script
action (:mod:`viewer.controllers.script`) that the application runs after the
panels. Nothing is kept at module level: text typed and lists cached live in
``view.panel``.
"""

from __future__ import annotations

import time
from pathlib import Path

from imgui_bundle import imgui

import softrender
from softrender.scene.model import LIGHT_KINDS

from . import blending, edit_panel
from . import grid as bgrid
from .compositor import LAYOUT_LABELS, LAYOUTS
from .fields import probe_choices, set_path, specs, widget_range
from .inspector import fmt_color, fmt_rgba8, object_label
from .keys import HELP, TARGETS
from .state import declarations, scene_files
from .view import SIDEBAR_W, STATUS_H, UNSAVED_MARK  # noqa: F401  (re-exported: where the tests find the layout)

FLOAT_DECIMALS = 4                  # the generic float widgets show (and step by) 1e-4
FLT_MAX, FLT_LOWEST = 3.4028234e38, -3.4028234e38   # imgui's float range: "no bound"
LEVEL_COLORS = {"info": (0.75, 0.85, 0.75, 1.0), "warning": (1.0, 0.8, 0.3, 1.0), "error": (1.0, 0.4, 0.35, 1.0)}


LABEL_ROOM = 130                    # imgui units at the default font size: the room for a widget's label
SIDEBAR_MIN_W = 240                 # framebuffer pixels (times the interface scale): the narrowest side panel
SIDEBAR_MAX_FRACTION = 0.7          # of the window's width: the widest


def draw(session, view) -> None:
    """Build every panel for this frame."""
    ratio = view.pixel_ratio
    io = imgui.get_io()
    w, h = io.display_size.x, io.display_size.y
    status_h = view.status_height / ratio
    view.text_report = []
    view.panel_backgrounds = []
    if view.show_sidebar:
        # Resizable by its right edge; the width lives in the view state (framebuffer pixels), so the
        # images' area follows it. Its height and place are fixed.
        side_w = view.sidebar_width / ratio
        lo = min(SIDEBAR_MIN_W * view.ui_scale / ratio, w * SIDEBAR_MAX_FRACTION)
        imgui.set_next_window_pos(imgui.ImVec2(0, 0))
        imgui.set_next_window_size_constraints(imgui.ImVec2(lo, h - status_h),
                                               imgui.ImVec2(max(w * SIDEBAR_MAX_FRACTION, lo), h - status_h))
        imgui.set_next_window_size(imgui.ImVec2(min(max(side_w, lo), max(w * SIDEBAR_MAX_FRACTION, lo)),
                                                h - status_h))
        flags = imgui.WindowFlags_.no_move | imgui.WindowFlags_.no_collapse | imgui.WindowFlags_.no_saved_settings
        bg = begin_without_background()
        imgui.begin("softrender viewer", None, flags)
        panel_background(view, bg)
        sidebar(session, view)
        if view.sidebar_scroll is not None:
            imgui.set_scroll_y(imgui.get_scroll_max_y() if view.sidebar_scroll < 0 else view.sidebar_scroll)
            view.sidebar_scroll = None
        now_w = imgui.get_window_width() * ratio
        if abs(now_w - view.sidebar_width) >= 1.0:  # dragged by its edge (or clamped to the window)
            view.sidebar_w = float(round(now_w))
        imgui.end()
    status_bar(session, view, w, h, status_h)
    captions(session, view, ratio)
    view.grid.window_rect = None
    if view.grid.show:
        grid_window(session, view, ratio)
    if view.show_help:
        help_window(session, view)
    unsaved_dialog(session, view)


def begin_without_background() -> int:
    """Before ``imgui.begin`` of a window whose background the compositor fills: the background's colour
    (``IM_COL32``, the style's alpha applied), and the window's colour made fully transparent for its begin,
    which then draws no background (and still its border: ``WindowFlags_.no_background`` drops both).
    :func:`panel_background`, right after the begin, records the rectangle and restores the colour."""
    c = imgui.get_color_u32(imgui.Col_.window_bg)
    col = imgui.get_style_color_vec4(imgui.Col_.window_bg)
    imgui.push_style_color(imgui.Col_.window_bg, imgui.ImVec4(col.x, col.y, col.z, 0.0))
    return c


def panel_background(view, c: int) -> None:
    """The current window's background, colour ``c`` (:func:`begin_without_background`), for the compositor.

    imgui fills a window's background with its font atlas' white texel, sampled bilinearly and blended:
    on llvmpipe the side panel's and the status bar's backgrounds were most of imgui's pixel work (5 to 6 ms
    of llvmpipe's CPU a frame, measured per thread during a drag). The compositor fills the same rectangle
    with the same colour, blended the same way, with no texture: the same pixels, for less work.
    """
    from .compositor import Rect

    imgui.pop_style_color()
    ratio = view.pixel_ratio
    pos, size = imgui.get_window_pos(), imgui.get_window_size()
    x0, y0 = round(pos.x * ratio), round(pos.y * ratio)
    x1, y1 = round((pos.x + size.x) * ratio), round((pos.y + size.y) * ratio)
    view.panel_backgrounds.append((Rect(x0, y0, x1 - x0, y1 - y0),
                                   (c & 0xFF, (c >> 8) & 0xFF, (c >> 16) & 0xFF, (c >> 24) & 0xFF)))


# -- text that fits -------------------------------------------------------------------
#
# No text may be cut off: the panels wrap their long lines (text_wrapped), and what cannot wrap (the status
# lines, the captions drawn over the images) is shortened with an ellipsis to its room. With
# ``view.check_text`` every such text and every window's widest item are recorded in ``view.text_report``
# as (where, text, width, room) in imgui units: a test checks width <= room for each.

ELLIPSIS = "..."


def _record(view, where: str, text: str, width: float, room: float) -> None:
    if view.check_text:
        view.text_report.append((where, text, float(width), float(room)))


def elide(text: str, room: float) -> str:
    """``text``, shortened at the end with an ellipsis until it fits ``room`` (imgui units)."""
    if imgui.calc_text_size(text).x <= room:
        return text
    lo, hi = 0, len(text)  # the longest prefix that fits with the ellipsis (binary search: width grows with length)
    while lo < hi:
        mid = (lo + hi + 1) // 2
        if imgui.calc_text_size(text[:mid] + ELLIPSIS).x <= room:
            lo = mid
        else:
            hi = mid - 1
    return text[:lo] + ELLIPSIS if lo else ""


def _fitted(view, where: str, text: str, room: float) -> str:
    shown = elide(text, room)
    _record(view, where, shown, imgui.calc_text_size(shown).x, room)
    return shown


def _section_start(view):
    """Before a section: how far the window's items reached so far (restored after it, see :func:`_check_window`);
    the section's own reach starts from nothing."""
    if not view.check_text:
        return None
    dc = imgui.internal.get_current_window().dc
    reach = (dc.cursor_max_pos.x, dc.cursor_max_pos.y)
    dc.cursor_max_pos = imgui.ImVec2(dc.cursor_pos.x, reach[1])
    return reach


def _check_window(view, where: str, reach=None) -> None:
    """Record how far the current window's items reach against its room (its work rectangle); ``reach``:
    what :func:`_section_start` kept, put back."""
    if not view.check_text:
        return
    win = imgui.internal.get_current_window()
    x0 = win.pos.x
    _record(view, where, "", win.dc.cursor_max_pos.x - x0, win.work_rect.max.x - x0)
    if reach is not None:
        dc = win.dc
        dc.cursor_max_pos = imgui.ImVec2(max(dc.cursor_max_pos.x, reach[0]), max(dc.cursor_max_pos.y, reach[1]))


def _px(v: float) -> float:
    """``v`` imgui units at the default font size, at the font size in use (the interface scale, HiDPI)."""
    return v * imgui.get_font_size() / 13.0


def _values(text: str) -> None:
    """A line of values in both units (``... rgba8 R G B A  float r g b a``): one line where it fits, else the
    float part on a line of its own under the 8-bit one (wrapping would split the numbers anywhere)."""
    head, sep, tail = text.partition("  float ")
    if not sep or imgui.calc_text_size(text).x <= imgui.get_content_region_avail().x:
        imgui.text_wrapped(text)
        return
    imgui.text_wrapped(head)
    indent = len(head) - len(head.lstrip()) + (head.lstrip().find("rgba8") if "rgba8" in head else 0)
    imgui.text_wrapped(" " * max(indent, 0) + "float " + tail)


def _text_disabled(text: str) -> None:
    """Greyed text, wrapped at the panel's edge (never cut off)."""
    imgui.push_style_color(imgui.Col_.text, imgui.get_color_u32(imgui.Col_.text_disabled))
    imgui.text_wrapped(text)
    imgui.pop_style_color()


def _remember(view, key: str) -> None:
    """Where the last widget was drawn (the --bench drives sliders with the mouse)."""
    lo, hi = imgui.get_item_rect_min(), imgui.get_item_rect_max()
    view.panel.rects[key] = (lo.x, lo.y, hi.x, hi.y)


def _text_colored(level: str, text: str) -> None:
    imgui.push_style_color(imgui.Col_.text, imgui.color_convert_float4_to_u32(imgui.ImVec4(*LEVEL_COLORS[level])))
    imgui.text_wrapped(text)
    imgui.pop_style_color()


def sidebar(session, view) -> None:
    s = session
    err = s.last_message if s.last_message is not None and s.last_message.level == "error" else None
    if err is not None and err is not view.panel.dismissed:
        _text_colored("error", err.text)
        if imgui.small_button("dismiss"):
            view.panel.dismissed = err
        imgui.separator()
    sections = (("Scene", scene_panel, True), ("View", view_panel, True),
                ("Add / remove objects", edit_panel.panel, True), ("Objects", objects_panel, True),
                ("Lights", lights_panel, False), ("Camera", camera_panel, False),
                ("Render state", render_state_panel, True), ("Blend", blend_panel, True),
                ("Blend grid", grid_panel, False), ("Frame times", timing_panel, True),
                ("Comparison", comparison_panel, True), ("Pixel inspector", inspector_panel, True),
                ("Messages", messages_panel, False), ("Keys and mouse (F1)", lambda session, view: keys_table(view), False))
    # Widgets end LABEL_ROOM short of the panel's right edge, however deep in a tree: their labels go there.
    imgui.push_item_width(_px(-LABEL_ROOM))
    for title, panel, default_open in sections:
        if view.expand_panels:  # every section open, every frame (the tests run every panel's code)
            imgui.set_next_item_open(True, imgui.Cond_.always)
        reach = _section_start(view)
        if imgui.collapsing_header(title, imgui.TreeNodeFlags_.default_open if default_open else 0):
            panel(session, view)
        _check_window(view, f"side panel: {title}", reach)
    imgui.pop_item_width()


def messages_panel(session, view) -> None:
    for m in reversed(session.messages[-12:]):
        _text_colored(m.level, m.text)


# -- scene -------------------------------------------------------------------

def _scene_list(ps):
    """``scenes/*.toml`` (resolved), listed again every 2 seconds rather than every frame (``ps``: PanelState)."""
    now = time.monotonic()
    if now - ps.scene_files_t > 2.0:
        ps.scene_files = [f.resolve() for f in scene_files()]
        ps.scene_files_t = now
    return ps.scene_files


def _resolved(ps, path):
    if path is None:
        return None
    r = ps.resolved.get(path)
    if r is None:
        r = ps.resolved[path] = Path(path).resolve()
    return r



def scene_panel(session, view) -> None:
    """The file, the scene list (a click chooses, a double click or "Open" opens), the path field, Save / Reload.

    Opening, reloading and quitting with unsaved edits ask first (:func:`unsaved_dialog`).
    """
    s, ps = session, view.panel
    if s.path or not s.origin:
        imgui.text_wrapped(f"file: {s.path or '(built-in, not saved)'}")
    else:  # a scene built around a model file: it has no file of its own yet
        imgui.text_wrapped(f"model: {s.origin} (Save as writes the scene)")
    if s.dirty:
        _text_colored("warning", f"{UNSAVED_MARK} unsaved edits (Ctrl+S saves, Ctrl+Z undoes)")
    elif s.path:
        imgui.text_disabled("reloads by itself when the file changes")
    files = _scene_list(ps)
    current = _resolved(ps, s.path)
    if files and imgui.begin_list_box("##scenes", imgui.ImVec2(-1, _px(110))):
        for f in files:
            chosen = str(f) == ps.open_path or (not ps.open_path and current == f)
            clicked, _ = imgui.selectable(f"{f.name}##scene", chosen, imgui.SelectableFlags_.allow_double_click)
            if clicked:  # a click only chooses (into the path field): opening is a double click or "Open"
                ps.open_path = str(f)
                if imgui.is_mouse_double_clicked(0) and current != f:
                    view.intend("open", str(f))
        imgui.end_list_box()
    imgui.set_next_item_width(_px(-70))
    if ps.focus == "open":
        imgui.set_keyboard_focus_here()
        ps.focus = None
    enter, ps.open_path = imgui.input_text_with_hint("##open", "path/to/scene.toml", ps.open_path,
                                                     imgui.InputTextFlags_.enter_returns_true)
    _remember(view, "open_path")
    imgui.same_line()
    if (imgui.button("Open") or enter) and ps.open_path.strip():
        view.intend("open", ps.open_path.strip())
    if imgui.button("Save") and s.path:
        s.save()
    imgui.same_line()
    if imgui.button("Reload"):
        view.intend("reload")
    imgui.same_line()
    imgui.begin_disabled(not s.undo_depth)
    if imgui.button("Undo"):
        view.intend("undo")
    imgui.end_disabled()
    imgui.same_line()
    imgui.begin_disabled(not s.redo_depth)
    if imgui.button("Redo"):
        view.intend("redo")
    imgui.end_disabled()
    imgui.set_next_item_width(_px(-70))
    if ps.focus == "saveas":
        imgui.set_keyboard_focus_here()
        ps.focus = None
    enter, ps.save_path = imgui.input_text_with_hint("##saveas", "save as .toml", ps.save_path,
                                                     imgui.InputTextFlags_.enter_returns_true)
    imgui.same_line()
    if (imgui.button("Save as") or enter) and ps.save_path.strip():
        s.save(ps.save_path.strip())


CONFIRM_POPUP = "Unsaved edits##confirm"


def unsaved_dialog(session, view) -> None:
    """The modal dialog that asks before unsaved edits would be lost: Save / Discard / Cancel."""
    action = view.confirm
    if action is not None and not imgui.is_popup_open(CONFIRM_POPUP):
        imgui.open_popup(CONFIRM_POPUP)
    if not imgui.is_popup_open(CONFIRM_POPUP):
        return
    shown, _ = imgui.begin_popup_modal(CONFIRM_POPUP, None, imgui.WindowFlags_.always_auto_resize)
    if not shown:
        return
    if action is None:  # answered elsewhere (a script, Esc)
        imgui.close_current_popup()
        imgui.end_popup()
        return
    name = Path(session.path or session.origin).name if (session.path or session.origin) else "the built-in scene"
    what = (f"opening {Path(action[1]).name}" if action[0] == "open"
            else {"reload": "reloading the file", "quit": "quitting"}.get(action[0], action[0]))
    imgui.text(f"{name} has unsaved edits.")
    imgui.text(f"Save them before {what}?")
    if not session.path:
        imgui.text_disabled("(no file yet: use Save as, or Discard)")
    for label, choice in (("Save", "save"), ("Discard", "discard"), ("Cancel", "cancel")):
        if imgui.button(label, imgui.ImVec2(_px(90), 0)):
            view.intend("confirm", choice)
            imgui.close_current_popup()
        imgui.same_line()
    imgui.new_line()
    imgui.end_popup()


# -- view ----------------------------------------------------------------------


def view_panel(session, view) -> None:
    for i, name in enumerate(LAYOUTS):
        if i % 2:
            imgui.same_line()
        if imgui.radio_button(f"{LAYOUT_LABELS[name]} ({i + 1})", view.layout == name):
            view.layout = name
    if view.layout == "wipe":
        _, view.split = imgui.slider_float("wipe line", view.split, 0.0, 1.0)
    if view.layout == "flip":
        _, view.flip_auto = imgui.checkbox("flip automatically", view.flip_auto)
        imgui.same_line()
        imgui.set_next_item_width(_px(100))
        _, view.flip_every = imgui.slider_int("frames", view.flip_every, 1, 240)
        if imgui.button("flip now (Space)"):
            view.intend("key", "SPACE")
        imgui.same_line()
        imgui.text("showing " + ("OpenGL" if view.flip_shows_gl else "software"))
    imgui.text_wrapped(f"images: {_view_text(view)}")
    for k, (label, key) in enumerate((("fit (F)", "F"), ("1:1 (0)", "0"), ("zoom + (+)", "EQUAL"),
                                      ("zoom - (-)", "MINUS"))):
        if k:
            imgui.same_line()
        if imgui.small_button(label):
            view.intend("key", key)
    changed, on = imgui.checkbox("render at the pane's size", view.follow_window)
    if changed:
        view.follow_window = on
    if imgui.is_item_hovered():
        imgui.set_tooltip("both images are rendered at the pixel size of their pane (it follows the window); "
                          "off: at the scene's render.size")
    imgui.text("keys move:")
    for t in TARGETS:
        imgui.same_line()
        if imgui.radio_button(t, view.target == t):
            view.target = t
    imgui.set_next_item_width(_px(150))
    _, view.move_fraction = imgui.slider_float("step (x distance)", view.move_fraction, 0.005, 0.5, "%.3f",
                                              imgui.SliderFlags_.logarithmic)
    imgui.set_next_item_width(_px(150))
    _, view.angle_step = imgui.slider_float("angle step", view.angle_step, 0.5, 45.0, "%.1f deg")


# -- camera --------------------------------------------------------------------


def camera_panel(session, view) -> None:
    """The camera's fields, generically: the ranges are the scene model's (``CAMERA_RANGES``), as the reader's."""
    dataclass_widgets(session, view, session.scene.camera, "camera")
    if imgui.button("reset camera (R)"):
        view.intend("key", "R")


# -- objects -------------------------------------------------------------------


def _pick(box: str, item: str, labels: list[str], selected: int) -> int:
    """A list box of numbered ``labels`` (ImGui ids ``##box`` and ``##item<i>``); returns the index now selected."""
    if imgui.begin_list_box(f"##{box}", imgui.ImVec2(-1, _px(min(24 * len(labels), 110) + 6))):
        for i, label in enumerate(labels):
            clicked, _ = imgui.selectable(f"{i}: {label}##{item}{i}", i == selected)
            if clicked:
                selected = i
        imgui.end_list_box()
    return selected


def objects_panel(session, view) -> None:
    s = session
    objs = s.scene.objects
    if not objs:
        imgui.text_disabled("no objects in this scene")
        return
    labels = [f"{o.name or (o.shape or Path(o.mesh).name)}  [{o.shader}]" for o in objs]
    s.selected_object = _pick("objects", "obj", labels, s.selected_object)
    i = min(s.selected_object, len(objs) - 1)
    o = objs[i]
    imgui.push_id(f"object{i}")
    changed, v = imgui.checkbox("visible", o.visible)
    if changed:
        s.edit(lambda sc: setattr(sc.objects[i], "visible", v), "visible")
    names = list(softrender.SHADERS)
    cur = names.index(o.shader) if o.shader in names else 0
    changed, k = imgui.combo("shader", cur, names)
    if changed:
        s.set_shader(i, names[k])
    decls = declarations(o.shader)
    style = imgui.get_style()
    for p in decls:  # built from the declarations: a slider per Param, a combo per choice
        # the widget ends where its label and the "default" button beside it still fit the panel
        imgui.set_next_item_width(-(imgui.calc_text_size(p.name).x + imgui.calc_text_size("default").x
                                    + 2 * style.frame_padding.x + 3 * style.item_spacing.x))
        if hasattr(p, "options"):
            options = list(p.options)
            cur = o.params.get(p.name, p.default)
            changed, k = imgui.combo(p.name, options.index(cur) if cur in options else 0, options)
            if changed:
                s.set_param(i, p.name, options[k])
            tip = f"{p.doc} (default {p.default})"
        else:
            value = float(o.params.get(p.name, p.default))
            changed, v = imgui.slider_float(p.name, value, p.min, p.max, "%.3f", imgui.SliderFlags_.always_clamp)
            _remember(view, f"objects[{i}].params.{p.name}")
            if changed:
                s.set_param(i, p.name, v)
            tip = f"{p.doc} (default {p.default:g}, range [{p.min:g}, {p.max:g}])"
        if imgui.is_item_hovered():
            imgui.set_tooltip(tip)
        imgui.same_line()
        if imgui.small_button(f"default##{p.name}"):
            s.set_param(i, p.name, p.default)
    if not decls:
        imgui.text_disabled(f"{o.shader} declares no parameters")
    changed, v = imgui.color_edit3("color", list(o.color))
    if changed:
        s.edit(lambda sc: setattr(sc.objects[i], "color", tuple(min(max(float(x), 0.0), 1.0) for x in v)), "color")
    changed, v = imgui.slider_float("alpha", o.alpha, 0.0, 1.0, "%.3f", imgui.SliderFlags_.always_clamp)
    if changed:
        s.edit(lambda sc: setattr(sc.objects[i], "alpha", float(v)), "alpha")
    for name, speed in (("translate", 0.01), ("rotate", 0.5), ("scale", 0.01)):
        changed, v = imgui.drag_float3(name, list(getattr(o, name)), speed)
        if changed:
            s.edit(lambda sc, n=name, v=v: setattr(sc.objects[i], n, tuple(float(x) for x in v)), name)
    # Whatever else an object has (fields later issues add), generically.
    dataclass_widgets(session, view, o, f"objects[{i}]", skip=OBJECT_FIELDS_BY_HAND)
    imgui.pop_id()


# -- lights ----------------------------------------------------------------------


def lights_panel(session, view) -> None:
    s = session
    lights = s.scene.lights
    imgui.set_next_item_width(_px(130))
    _, view.panel.new_light = imgui.combo("##newkind", view.panel.new_light, list(LIGHT_KINDS))
    imgui.same_line()
    if imgui.button("add light"):
        s.add_light(LIGHT_KINDS[view.panel.new_light])
    if lights:
        imgui.same_line()
        if imgui.button("remove"):
            s.remove_light(min(s.selected_light, len(lights) - 1))
            return
    if not lights:
        imgui.text_disabled("no lights: lit shaders show black")
        return
    s.selected_light = _pick("lights", "light", [light.kind for light in lights], s.selected_light)
    i = min(s.selected_light, len(lights) - 1)
    light = lights[i]
    imgui.push_id(f"light{i}")
    kinds = list(LIGHT_KINDS)
    changed, k = imgui.combo("kind", kinds.index(light.kind), kinds)
    if changed:
        s.set_light_kind(i, kinds[k])
    changed, v = imgui.color_edit3("color", list(light.color))
    if changed:
        s.edit(lambda sc: setattr(sc.lights[i], "color", tuple(max(float(x), 0.0) for x in v)), "light color")
    changed, v = imgui.drag_float("intensity", light.intensity, 0.01, 0.0, 100.0, "%.3f",
                                  imgui.SliderFlags_.always_clamp)
    if changed:
        s.edit(lambda sc: setattr(sc.lights[i], "intensity", float(v)), "intensity")
    fields = {"directional": (("direction", 0.01),), "point": (("position", 0.02), ("attenuation", 0.01))}
    for name, speed in fields.get(light.kind, ()):
        changed, v = imgui.drag_float3(name, list(getattr(light, name)), speed)
        if changed:
            s.edit(lambda sc, n=name, v=v: setattr(sc.lights[i], n, tuple(float(x) for x in v)), f"light {name}")
    imgui.pop_id()


# -- render state (generic) --------------------------------------------------


def render_state_panel(session, view) -> None:
    """One widget per field of ``RenderState``, chosen by :func:`viewer.fields.specs`."""
    dataclass_widgets(session, view, session.scene.render, "render")


UNSET = "(unset)"
OBJECT_FIELDS_BY_HAND = ("shape", "mesh", "part", "shape_params", "name", "shader", "color", "alpha", "translate",
                         "rotate", "scale", "params", "visible")


def dataclass_widgets(session, view, obj, path: str, skip=()) -> None:
    """Widgets for the fields of the dataclass ``obj`` found at ``path`` in the scene; edits go through the session."""
    s = session
    for spec in specs(obj, s.scene, path, skip):
        value = getattr(obj, spec.name)
        full = f"{path}.{spec.name}"
        label = f"{spec.name}##{full}"
        changed, new = False, value
        if spec.widget in ("group", "dict", "groups") and view.expand_panels:
            imgui.set_next_item_open(True, imgui.Cond_.always)
        if spec.widget == "group":
            if imgui.tree_node(f"{spec.name}##{full}"):
                if spec.factory is not None and imgui.small_button(f"remove {spec.name}##{full}"):
                    s.edit(lambda sc, f=full: set_path(sc, f, None), full)
                dataclass_widgets(session, view, value, full)
                imgui.tree_pop()
            continue
        if spec.widget == "choice":
            items = list(spec.choices)
            changed, k = imgui.combo(label, items.index(value) if value in items else 0, items)
            new = items[k]
        elif spec.widget == "optional" and spec.factory is not None:
            changed, on = imgui.checkbox(f"{spec.name} (override)##{full}", False)
            new = spec.factory() if on else None
        elif spec.widget == "optional" and spec.choices:
            items = [UNSET] + list(spec.choices)
            changed, k = imgui.combo(label, 0, items)
            new = None if k == 0 else items[k]
        elif spec.widget == "groups":
            if imgui.tree_node(f"{spec.name}##{full}"):
                for key in spec.keys:
                    if view.expand_panels:
                        imgui.set_next_item_open(True, imgui.Cond_.always)
                    if imgui.tree_node(f"{key}##{full}.{key}"):
                        dataclass_widgets(session, view, value[key], f"{full}.{key}")
                        imgui.tree_pop()
                imgui.tree_pop()
            continue
        elif spec.widget == "dict":
            if imgui.tree_node(f"{spec.name}##{full}"):
                for key in spec.keys:
                    allowed = probe_choices(s.scene, f"{full}.{key}") or ()
                    items = [f"{UNSET} (default)"] + list(allowed)
                    cur = value.get(key)
                    c, k = imgui.combo(f"{key}##{full}.{key}", items.index(cur) if cur in items else 0, items)
                    if c:
                        s.edit(lambda sc, f=f"{full}.{key}", v=(None if k == 0 else items[k]): set_path(sc, f, v),
                               f"{full}.{key}")
                imgui.tree_pop()
            continue
        elif spec.widget == "choices" and spec.choices:
            items = list(spec.choices)
            new = list(value)
            for j, v in enumerate(value):
                c, k = imgui.combo(f"{spec.name}[{j}]##{full}{j}", items.index(v) if v in items else 0, items)
                if c:
                    changed, new[j] = True, items[k]
            new = tuple(new)
        elif spec.widget == "bool":
            changed, new = imgui.checkbox(label, value)
        elif spec.widget == "int":
            changed, new = imgui.input_int(label, value, 1, 10, imgui.InputTextFlags_.enter_returns_true)
        elif spec.widget == "float":
            # Open bounds move in by the shown resolution: every value the widget makes is one the reader takes.
            lo, hi = widget_range(spec, 10.0 ** -FLOAT_DECIMALS)
            fmt = f"%.{FLOAT_DECIMALS}f"
            if lo is not None and hi is not None:
                changed, new = imgui.slider_float(label, value, lo, hi, fmt, imgui.SliderFlags_.always_clamp)
            else:
                changed, new = imgui.drag_float(label, value, 0.01, FLT_LOWEST if lo is None else lo,
                                                FLT_MAX if hi is None else hi, fmt,
                                                0 if lo is hi is None else imgui.SliderFlags_.always_clamp)
        elif spec.widget == "ints" and spec.length in (2, 3, 4):
            fn = {2: imgui.input_int2, 3: imgui.input_int3, 4: imgui.input_int4}[spec.length]
            changed, new = fn(label, list(value), imgui.InputTextFlags_.enter_returns_true)
            new = tuple(int(x) for x in new)
            if imgui.is_item_hovered() and not spec.doc:
                imgui.set_tooltip("press Enter to apply")
        elif spec.widget == "color" and spec.length == 3:
            changed, new = imgui.color_edit3(label, list(value))
            new = tuple(float(x) for x in new)
        elif spec.widget == "color" and spec.length == 4:
            changed, c4 = imgui.color_edit4(label, imgui.ImVec4(*value))
            new = (float(c4.x), float(c4.y), float(c4.z), float(c4.w))
        elif spec.widget == "floats" and spec.length in (2, 3, 4):
            fn = {2: imgui.drag_float2, 3: imgui.drag_float3, 4: imgui.drag_float4}[spec.length]
            changed, new = fn(label, list(value), 0.01)
            new = tuple(float(x) for x in new)
        elif spec.widget == "text":
            changed, new = imgui.input_text(label, value, imgui.InputTextFlags_.enter_returns_true)
        else:
            imgui.text_disabled(f"{spec.name}: {value!r}")
        if spec.doc and imgui.is_item_hovered():
            imgui.set_tooltip(spec.doc)
        if changed and new != value:
            s.edit(lambda sc, f=full, v=new: set_path(sc, f, v), full)


# -- blending ----------------------------------------------------------------------

_PRESET_CUSTOM = "(custom: no preset)"
_PRESET_MIXED = "(mixed: not one preset)"


def _preset_combo(label: str, current: str | None, mixed: bool = False) -> str | None:
    """A preset combo that shows the preset in effect (never a prompt that snaps back); the preset chosen now."""
    first = _PRESET_MIXED if mixed else _PRESET_CUSTOM
    names = [first] + list(blending.PRESETS)
    k = names.index(current) if current in blending.PRESETS else 0
    changed, j = imgui.combo(label, k, names)
    return names[j] if changed and j > 0 and j != k else None


def transparent_preset(session, view) -> None:
    """One preset for every transparent object (each gets it as its own override; opaque ones keep the scene's)."""
    s = session
    sc = s.scene
    which = blending.transparent_objects(sc)
    if not which:
        imgui.push_style_color(imgui.Col_.text, imgui.get_color_u32(imgui.Col_.text_disabled))
        imgui.text_wrapped("no transparent objects (alpha < 1): the scene's preset below applies to every object")
        imgui.pop_style_color()
        return
    names = {blending.preset_name(blending.effective_blend(sc, i)) for i in which}
    current = next(iter(names)) if len(names) == 1 else None
    chosen = _preset_combo(f"transparent ({len(which)})##tpreset", current, mixed=len(names) > 1)
    if imgui.is_item_hovered():
        imgui.set_tooltip("a preset for the transparent objects only: each gets it as its own blend state "
                          f"(objects {', '.join(map(str, which))}); the opaque objects keep the scene's")
    if chosen is not None:
        blending.apply_preset(s, "transparent", chosen)


def blend_panel(session, view) -> None:
    """The transparency method, the scene's blend state and the selected object's override, each written out."""
    from softrender.transparency.registry import methods as registered

    s = session
    sc = s.scene
    methods = list(registered())
    cur = sc.render.transparency
    changed, k = imgui.combo("transparency", methods.index(cur) if cur in methods else 0, methods)
    if cur in methods and imgui.is_item_hovered():
        imgui.set_tooltip(registered()[cur].describe())
    if changed and methods[k] != cur:
        s.edit(lambda x, m=methods[k]: set_path(x, "render.transparency", m), "render.transparency")
    imgui.separator_text("preset for the transparent objects")
    transparent_preset(session, view)
    imgui.separator_text("scene (render.blend)")
    blend_widgets(session, view, "scene", sc.render.blend)
    if not sc.objects:
        return
    i = min(s.selected_object, len(sc.objects) - 1)
    o = sc.objects[i]
    imgui.separator_text(f"object {i}: {object_label(o)}")
    changed, on = imgui.checkbox(f"own blend state (override)##override{i}", o.blend is not None)
    if changed:
        blending.set_override(s, i, on)
    if imgui.is_item_hovered():
        imgui.set_tooltip("objects[i].blend: this object blends with its own state (starting as a copy of the "
                          "scene's); select the object in the Objects panel or with [ ]")
    if o.blend is not None:
        blend_widgets(session, view, i, o.blend)
    else:
        imgui.text_disabled("blends with the scene's state")


def blend_widgets(session, view, target, blend) -> None:
    """Combos for the factors and equations, the blend colour, a preset, the equation per channel."""
    s = session
    imgui.push_id(f"blend-{target}")
    chosen = _preset_combo("preset##preset", blending.preset_name(blend))
    if imgui.is_item_hovered():
        imgui.set_tooltip("the preset this state is, by name; choosing one sets this state ("
                          + ("every object without its own state, opaque ones too" if target == "scene"
                             else f"object {target}'s own") + ")")
    if chosen is not None:
        blending.apply_preset(s, target, chosen)
    note = blending.opaque_note(s.scene, target)
    if note:
        _text_colored("warning", note)
    for name in blending.FACTOR_FIELDS + blending.EQUATION_FIELDS:
        values = blending.allowed(name)
        labels = [blending.SAME if v is None else v for v in values]
        cur = getattr(blend, name)
        changed, k = imgui.combo(name, values.index(cur) if cur in values else 0, labels)
        if changed and values[k] != cur:
            blending.set_blend(s, target, name, values[k])
    changed, c4 = imgui.color_edit4("color", imgui.ImVec4(*blend.color))
    if changed:
        new = (float(c4.x), float(c4.y), float(c4.z), float(c4.w))
        if new != tuple(blend.color):
            blending.set_blend(s, target, "color", new)
    if imgui.is_item_hovered():
        imgui.set_tooltip("glBlendColor: K in the equations")
    for line in blending.equation_lines(blend):
        imgui.text(line)
    imgui.pop_id()


def _grid_scene_key(session, view):
    """What the grid depends on in the current scene (everything but the blend state), once per generation."""
    s = session
    ps = view.panel
    if ps.grid_key[0] != s.generation:
        ps.grid_key = (s.generation, bgrid.scene_key(s.scene))
    return ps.grid_key[1]


def grid_panel(session, view) -> None:
    """Start the blend grid (equation, cell size), its progress, and a way back to its window."""
    equations = list(bgrid.EQUATIONS)
    _, k = imgui.combo("equation##grid", equations.index(view.grid.equation), equations)
    view.grid.equation = equations[k]
    sizes = [f"{w} x {h}" for w, h in bgrid.CELL_SIZES]
    cur = bgrid.CELL_SIZES.index(view.grid.cell) if view.grid.cell in bgrid.CELL_SIZES else 0
    _, k = imgui.combo("cell size", cur, sizes)
    view.grid.cell = bgrid.CELL_SIZES[k]
    job = view.grid.job
    if job is not None and job.state == "running":
        imgui.progress_bar(job.fraction, imgui.ImVec2(-1, 0), f"{job.done} / {bgrid.TOTAL}  {job.seconds:.0f} s")
        if imgui.button("cancel##grid"):
            view.intend("grid_cancel")
    elif imgui.button("compute the blend grid (225 renders on each path)"):
        view.intend("grid")
    _text_disabled("runs in a separate process: the viewer stays usable meanwhile")
    if view.grid.done is not None:
        _, view.grid.show = imgui.checkbox("show the grid window", view.grid.show)
        g = view.grid.done
        imgui.text_wrapped(f"{g.equation}, {g.cell[0]} x {g.cell[1]}: {g.differing} of {bgrid.TOTAL} cells differ")


def grid_window(session, view, ratio: float) -> None:
    """The grid image at one image pixel per framebuffer pixel; hover a cell for its pair, click to select it."""
    s = session
    job, g = view.grid.job, view.grid.done
    if job is None and g is None:
        return
    imgui.set_next_window_pos(imgui.ImVec2((view.sidebar_width + 16) / ratio, 24 / ratio), imgui.Cond_.first_use_ever)
    opened, keep = imgui.begin("Blend grid", True, imgui.WindowFlags_.always_auto_resize)
    pos, size = imgui.get_window_pos(), imgui.get_window_size()
    view.grid.window_rect = (pos.x * ratio, pos.y * ratio, size.x * ratio, size.y * ratio)
    if opened:
        if job is not None and job.state == "running":
            imgui.progress_bar(job.fraction, imgui.ImVec2(_px(300), 0),
                               f"{job.done} / {bgrid.TOTAL} cells  {job.seconds:.0f} s")
            imgui.same_line()
            if imgui.small_button("cancel"):
                view.intend("grid_cancel")
        tex = view.grid.texture
        if g is not None and tex is not None:
            h, w = g.image.shape[:2]
            imgui.image(imgui.ImTextureRef(tex.glo), imgui.ImVec2(w / ratio, h / ratio))
            o = imgui.get_item_rect_min()
            if imgui.is_item_hovered():
                m = imgui.get_mouse_pos()
                gx, gy = (m.x - o.x) * ratio, (m.y - o.y) * ratio
                ij = bgrid.cell_at(gx, gy, g.cell)
                if ij is not None:
                    src, dst = bgrid.pair(*ij)
                    from dataclasses import replace as _replace
                    preview = _replace(s.scene.render.blend, src=src, dst=dst, src_alpha=None, dst_alpha=None,
                                       equation=g.equation, equation_alpha=None)
                    imgui.set_tooltip(f"src {src}, dst {dst} ({g.equation}): click to blend with it\n"
                                      + "\n".join(blending.equation_lines(preview)))
                if imgui.is_item_clicked(0):
                    view.intend("grid_click", gx, gy)
            cell = bgrid.current_cell(s.scene.render.blend, g.equation)
            if cell is not None:
                x, y, cw, ch = bgrid.cell_box(*cell, g.cell)
                yellow = imgui.color_convert_float4_to_u32(imgui.ImVec4(1.0, 0.85, 0.1, 1.0))
                imgui.get_window_draw_list().add_rect(imgui.ImVec2(o.x + (x - 1) / ratio, o.y + (y - 1) / ratio),
                                                      imgui.ImVec2(o.x + (x + cw + 1) / ratio,
                                                                   o.y + (y + ch + 1) / ratio), yellow, 0.0, 2.0)
            imgui.push_text_wrap_pos(imgui.get_cursor_pos_x() + w / ratio)
            imgui.text_wrapped(f"rows: source factor, columns: destination factor ({g.equation}); red frame, "
                               f"magenta pixels: software and OpenGL differ by more than 1/255 ({g.differing} of "
                               f"{bgrid.TOTAL} cells)")
            if _grid_scene_key(session, view) != g.key:
                _text_colored("warning", "the scene changed since (other than its blend state): "
                                                "compute the grid again to see it")
            if cell is not None:
                src, dst = bgrid.pair(*cell)
                imgui.text(f"selected: src {src}, dst {dst}")
                for line in blending.equation_lines(s.scene.render.blend):
                    imgui.text("  " + line)
            else:
                imgui.text_disabled("the scene's blend state is no cell of this grid (separate alpha factors or "
                                    "equation, or another equation): click a cell to select one")
            imgui.pop_text_wrap_pos()
    imgui.end()
    if keep is False:
        view.grid.show = False


# -- numbers -----------------------------------------------------------------------


def _ms(x) -> str:
    return "-" if x is None else f"{1000 * x:.1f} ms"


def _avg(q):
    return sum(q) / len(q) if q else None


def timing_panel(session, view) -> None:
    soft_avg, gl_avg, ui_avg = _avg(view.shown.soft_times), _avg(view.shown.gl_times), _avg(view.shown.ui_times)
    soft_last = view.shown.soft_times[-1] if view.shown.soft_times else None
    imgui.text_wrapped(f"software  {_ms(soft_last)}  (avg {_ms(soft_avg)}"
               + (f", {1 / soft_avg:.1f} fps)" if soft_avg else ")"))
    first = view.shown.soft_first
    if first is not None:
        _text_disabled(f"first frame of a configuration: {first.seconds:.1f} s (includes compiling; "
                            "not counted above)")
    imgui.text_wrapped(f"OpenGL    {_ms(view.shown.gl_seconds)}  (avg {_ms(gl_avg)}" + (f", {1 / gl_avg:.1f} fps)" if gl_avg else ")"))
    shown = _avg(view.shown.ui_intervals)
    imgui.text_wrapped(f"interface {_ms(ui_avg)} of work per frame" + (f" (up to {1 / ui_avg:.0f} fps)" if ui_avg else ""))
    if shown:
        _text_disabled(f"shown at {1 / shown:.0f} fps (it waits for events when nothing moves)")
    behind = session.generation - (view.shown.soft.generation if view.shown.soft else -1)
    _text_disabled("software frame is current" if behind == 0 else
                        f"software frame {behind} edit(s) behind (rendering on the worker thread)")


def comparison_panel(session, view) -> None:
    c = view.shown.comparison
    if c is None:
        _text_disabled("waiting for both frames" if view.shown.can_compare else "softrender.compare is missing")
    else:
        stale = view.shown.comparison_generation != session.generation
        _text_colored("info" if c.passed else "error", c.summary() + ("  (previous frame)" if stale else ""))
        imgui.text_wrapped(f"max diff {c.max_diff}/255, within {100 * c.within_fraction:.3f}%, outliers "
                   f"{100 * c.outlier_fraction:.4f}%, coverage mismatch {100 * c.coverage_fraction:.4f}%")
    _, view.auto_compare = imgui.checkbox("compare every frame", view.auto_compare)


def inspector_panel(session, view) -> None:
    if view.inspector.pixel is None:
        imgui.text_disabled("move the cursor over an image")
    else:
        for line in view.inspector.pixel.lines():
            _values(line)
    imgui.separator_text("fragments at the pixel")
    fragments_section(session, view)


def fragments_section(session, view) -> None:
    """The transparent fragments at the inspected pixel, in blending order, each blend step, the selected
    fragment's blend equation (``softrender.pipeline.inspect.pixel_fragments``, computed on the worker thread)."""
    s = session
    _, view.inspector.pinned = imgui.checkbox("pin this pixel", view.inspector.pinned)
    if imgui.is_item_hovered():
        imgui.set_tooltip("keep listing this pixel while the cursor moves elsewhere (the list still follows "
                          "scene edits)")
    if view.inspector.fragments_error:
        _text_colored("error", view.inspector.fragments_error)
    f = view.inspector.fragments
    if f is None:
        imgui.text_wrapped("rest the cursor on a pixel: its opaque fragments (the depth test's winner and losers), "
                           "its transparent fragments (the A-buffer list there) and what blending each one did")
        return
    stale = f.generation != s.generation or (f.col, f.row) != view.inspector.inspect_at
    imgui.text_wrapped(f"pixel ({f.col}, {f.row}): {len(f.opaque_fragments)} opaque fragment(s), "
                       f"{len(f.steps)} transparent ({s.scene.render.transparency}), {1000 * f.seconds:.0f} ms"
                       + ("  (updating)" if stale else ""))
    if f.opaque_fragments:
        imgui.separator_text("opaque: the depth test (LESS)")
    for k in range(len(f.opaque_fragments)):
        head, shaded = f.opaque_lines(k)
        winner = f.opaque_fragments[k].winner
        if winner:
            imgui.push_style_color(imgui.Col_.text, imgui.color_convert_float4_to_u32(
                imgui.ImVec4(*LEVEL_COLORS["info"])))
        imgui.text_wrapped(head)
        if winner:
            imgui.pop_style_color()
        _values(shaded)
    _values(f"opaque pass   {fmt_color(f.opaque)}")
    if f.steps:
        imgui.separator_text("transparent: blended in this order")
    for k in range(len(f.steps)):
        head, shaded, step = f.lines(k)
        if f.steps[k].dropped:
            imgui.push_style_color(imgui.Col_.text, imgui.color_convert_float4_to_u32(
                imgui.ImVec4(*LEVEL_COLORS["warning"])))
        # a short selectable (labels do not wrap), the rest of the line wrapped beside it
        clicked, _ = imgui.selectable(f"{k}:##frag{k}", k == view.inspector.selected_fragment,
                                      0, imgui.ImVec2(imgui.calc_text_size(f"{k}: ").x, 0))
        imgui.same_line()
        imgui.text_wrapped(head.split(": ", 1)[1])
        if f.steps[k].dropped:
            imgui.pop_style_color()
        if clicked:
            view.inspector.selected_fragment = k
        _values(shaded)
        imgui.text_wrapped(step)
    soft = view.shown.soft
    note = ""
    if soft is not None and soft.image is not None and soft.generation == f.generation \
            and soft.scale == 1.0:  # (a reduced drag frame has other pixels)
        shown = tuple(int(v) for v in soft.image[f.row, f.col])
        note = "  (= software image)" if shown == f.final else \
            f"  (software image: {fmt_rgba8(shown)}: {s.scene.render.transparency} does not composite " \
            "one blend step at a time)"
    imgui.text_wrapped(f"result        {fmt_rgba8(f.final)}{note}")
    if f.steps:
        k = min(view.inspector.selected_fragment, len(f.steps) - 1)
        imgui.text(f"fragment {k} blends with:")
        for line in f.steps[k].equation:
            imgui.text_wrapped("  " + line)
        imgui.push_style_color(imgui.Col_.text, imgui.get_color_u32(imgui.Col_.text_disabled))
        imgui.text_wrapped("S: the fragment, D: the framebuffer, K: the blend colour")
        imgui.pop_style_color()


def keys_table(view=None) -> None:
    if imgui.begin_table("keys", 2):
        # the keys column as wide as its widest entry (a table clips its cells), the descriptions wrap beside it
        imgui.table_setup_column("keys", imgui.TableColumnFlags_.width_fixed)
        imgui.table_setup_column("what", imgui.TableColumnFlags_.width_stretch)
        for keys, what in HELP:
            imgui.table_next_row()
            imgui.table_next_column()
            if view is not None:
                _record(view, "keys table", keys, imgui.calc_text_size(keys).x, imgui.get_content_region_avail().x)
            imgui.text(keys)
            imgui.table_next_column()
            imgui.text_wrapped(what)
        imgui.end_table()


def help_window(session, view) -> None:
    imgui.set_next_window_size(imgui.ImVec2(_px(620), 0), imgui.Cond_.appearing)
    opened, keep = imgui.begin("Keys and mouse", True)
    if opened:
        keys_table(view)
    imgui.end()
    if keep is False:
        view.show_help = False


# -- overlays ----------------------------------------------------------------------


def captions(session, view, ratio: float) -> None:
    """Captions above the images, and the error figures on the difference view."""
    dl = imgui.get_background_draw_list()
    white = imgui.color_convert_float4_to_u32(imgui.ImVec4(0.9, 0.9, 0.9, 1.0))
    shown = view.shown
    for p in view.placements:
        text = p.label
        if p.scale != 1:
            text += f"  ({p.scale:g}x)" if p.scale == int(p.scale) else f"  ({100 * p.scale:.0f}%)"
        if p.source == "diff" and shown.comparison is not None:
            text += "  " + shown.comparison.summary()
        pane = p.pane or p.rect
        x = max(p.rect.x, pane.x)
        y = pane.y - view.ui_scale * 20
        text = _fitted(view, f"caption {p.source}", text, (pane.x + pane.w - x) / ratio)
        dl.add_text(imgui.ImVec2(x / ratio, y / ratio), white, text)
        if p.source in ("soft", "wipe"):
            pane_notes(dl, p, shown, ratio, view)
        elif p.source == "gl" and shown.gl_scale != 1.0:
            _draw_notes(dl, p, [reduced_note(shown.gl_scale)], ratio, view)


def pane_notes(dl, p, shown, ratio: float, view=None) -> None:
    """On the software pane: a reduced frame (while dragging), a frame still coming after a second."""
    notes = []
    soft = shown.soft
    if soft is not None and soft.scale != 1.0:
        notes.append(reduced_note(soft.scale))
    if shown.soft_busy is not None:
        seconds, first = shown.soft_busy
        notes.append(f"compiling kernels... {seconds:.0f} s (first frame of this configuration)" if first
                     else f"rendering... {seconds:.0f} s")
    elif soft is None:
        notes.append("software frame pending")
    _draw_notes(dl, p, notes, ratio, view)


def reduced_note(scale: float) -> str:
    return f"reduced to {100 * scale:.0f}% while dragging: full size when the drag stops"


def _draw_notes(dl, p, notes, ratio: float, view=None) -> None:
    """``notes`` one per line at the top left of placement ``p``, on a dark box."""
    y = p.rect.y + 6
    for text in notes:
        room = (p.rect.w - 12) / ratio
        text = elide(text, room) if view is None else _fitted(view, "pane note", text, room)
        size = imgui.calc_text_size(text)
        x0, y0 = p.rect.x / ratio + 6, y / ratio
        dl.add_rect_filled(imgui.ImVec2(x0 - 4, y0 - 2), imgui.ImVec2(x0 + size.x + 4, y0 + size.y + 2),
                           imgui.color_convert_float4_to_u32(imgui.ImVec4(0.0, 0.0, 0.0, 0.7)))
        dl.add_text(imgui.ImVec2(x0, y0), imgui.color_convert_float4_to_u32(imgui.ImVec4(1.0, 0.85, 0.3, 1.0)), text)
        y += (size.y + 6) * ratio


def soft_time_text(shown) -> str:
    """The software figure for the status line: a frame time, never a compile wait."""
    soft = shown.soft
    if soft is not None and soft.first:
        return f"software first frame {soft.seconds:.1f} s (includes compiling)"
    if shown.soft_busy is not None:
        seconds, first = shown.soft_busy
        return f"software {'compiling' if first else 'rendering'}... {seconds:.0f} s"
    return f"software {_ms(shown.soft_times[-1] if shown.soft_times else None)}"


def figures_line(shown) -> str:
    """The status bar's second line: frame times, the comparison of the two paths and, for an approximate
    transparency method, both paths' figures against the exact A-buffer."""
    ui_avg = _avg(shown.ui_times)
    line = f"{soft_time_text(shown)} | OpenGL {_ms(shown.gl_seconds)} | interface {_ms(ui_avg)}/frame" + \
        (f" (up to {1 / ui_avg:.0f} fps)" if ui_avg else "")
    if shown.comparison is not None:
        line += " | " + shown.comparison.summary()
    if shown.approximation is not None and shown.approximation_generation == shown.comparison_generation:
        line += " | " + shown.approximation
    return line


def status_bar(session, view, w: float, h: float, status_h: float) -> None:
    """Three lines under the images: state and the latest message; frame times and the comparison; the pixel."""
    imgui.set_next_window_pos(imgui.ImVec2(0, h - status_h))
    imgui.set_next_window_size(imgui.ImVec2(w, status_h))
    flags = (imgui.WindowFlags_.no_decoration | imgui.WindowFlags_.no_move | imgui.WindowFlags_.no_saved_settings
             | imgui.WindowFlags_.no_focus_on_appearing | imgui.WindowFlags_.no_nav)
    bg = begin_without_background()
    imgui.begin("##status", None, flags)
    panel_background(view, bg)
    s = session
    sel = ""
    if view.target == "object" and s.scene.objects:
        o = s.scene.objects[min(s.selected_object, len(s.scene.objects) - 1)]
        sel = f" {s.selected_object}: {o.name or o.shape or o.mesh}"
    elif view.target == "light" and s.scene.lights:
        sel = f" {s.selected_light}: {s.scene.lights[min(s.selected_light, len(s.scene.lights) - 1)].kind}"
    room = imgui.get_content_region_avail().x
    first = _fitted(view, "status line 1", f"{LAYOUT_LABELS[view.layout]} | keys move: {view.target}{sel} | "
                    f"view {_view_text(view)} | F1 help |", room)
    imgui.text(first)
    m = s.last_message
    if m is not None:
        imgui.same_line()
        rest = imgui.get_content_region_avail().x
        imgui.push_style_color(imgui.Col_.text, imgui.color_convert_float4_to_u32(imgui.ImVec4(*LEVEL_COLORS[m.level])))
        imgui.text(_fitted(view, "status message", m.text, rest))
        imgui.pop_style_color()
    imgui.text(_fitted(view, "status line 2", figures_line(view.shown), room))
    p = view.inspector.pixel
    if p is None:
        imgui.text_disabled(_fitted(view, "status line 3", "pixel inspector: move the cursor over an image", room))
    else:
        fmt = lambda v: "-" if v is None else "(" + ",".join(str(x) for x in v) + ")"
        fz = lambda z: "-" if z is None else f"{z:.6f}"
        dd = p.depth_diff
        imgui.text(_fitted(view, "status line 3",
                           f"pixel ({p.col},{p.row}) rgba8: soft {fmt(p.soft)} GL {fmt(p.gl)} diff {fmt(p.color_diff)}"
                           f" | depth: soft {fz(p.soft_depth)} GL {fz(p.gl_depth)} diff "
                           f"{'-' if dd is None else f'{dd:+.2e}'}" + ("  [software frame pending]" if p.stale else ""),
                           room))
    _check_window(view, "status bar")
    if view.check_text:  # and nothing below its bottom edge
        win = imgui.internal.get_current_window()
        _record(view, "status bar (height)", "", win.dc.cursor_max_pos.y - win.pos.y, win.size.y)
    imgui.end()


def _view_text(view) -> str:
    """The image view in a few characters: "fit" or the zoom, and the render size when it follows the window."""
    text = "fit" if view.zoom is None else (f"{view.zoom:g}x" if view.zoom >= 1 else f"{100 * view.zoom:.0f}%")
    if view.render_size is not None:
        text += f", rendered at {view.render_size[0]} x {view.render_size[1]}"
    return text
