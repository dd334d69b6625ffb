"""Scripted actions: tests, ``--frames`` runs and the panels' intents drive the viewer through one table.

An action is a list, its name first, e.g. ``["drag", "left", 40, 10]`` (from
the centre of the first image), ``["key", "W", "shift"]``, ``["shader", 0,
"blinn_phong"]``, ``["param", 0, "shininess", 64]``, ``["set", "render.cull",
"back"]``, ``["layout", "wipe"]``, ``["screenshot", "out/a.png"]``. For
blending: ``["blend", "scene", "dst", "one"]``, ``["blend_override", 2,
true]``, ``["blend", 2, "src", "one"]``, ``["blend_preset", "scene",
"additive"]``, ``["wait_fragments"]`` (until the inspector's fragment list is
that of the pixel under the cursor in the current scene), ``["fragment", 1]``
(select one), ``["grid", "add", 16, 12]``, ``["wait_grid"]``, ``["grid_click",
x, y]`` (grid-image pixels) and ``["dump", "out/state.json"]`` (what the
inspector, the blend panel, the grid and the document state show, as JSON).
Never losing work: ``["focus", "open"]`` (the keyboard to the Open path
field), ``["type", "text"]`` (characters and key presses in one burst, as the
window system delivers them), ``["blur"]``, ``["undo", N]``, ``["redo", N]``,
``["quit"]``, ``["close_window"]`` and ``["confirm", "save" | "discard" |
"cancel"]`` (the unsaved-edits dialog); ``open``, ``reload`` and ``quit`` ask
first when the scene has unsaved edits. Editing: ``["add_shape", "torus",
{"minor": 0.2}]``, ``["add_mesh", PATH]``, ``["remove_object", i]``,
``["duplicate", i]``, ``["shape_param", i, NAME, VALUE]``, ``["click", x,
y]`` (window pixels: picks the object there), ``["click_image", "gl", col,
row]`` (the centre of an image pixel; ``"mouse_image"``: the cursor there), ``["drag", "left", dx, dy, steps,
"ctrl"]`` (moves the selected object; ``"right"``: turns it), ``["scroll",
steps, "shift"]`` (scales it) and ``["overlay", false]``. :data:`HANDLERS` maps
each name to a function ``(app, *args)``; :data:`ACTIONS` lists them.

The :class:`ScriptRunner` runs one action per frame, unless a screenshot or a
wait is pending; the panels' intents (:meth:`viewer.view.ViewState.intend`)
run through :func:`run_action` at once.
"""

from __future__ import annotations

import json
import time
from collections import deque
from pathlib import Path

from softrender.image_io import save_png

from .. import blending, editing, overlay, zoom
from .. import grid as bgrid
from ..fields import set_path
from ..state import scene_for_file
from . import keyboard, unsaved

WAIT_TIMEOUT = 90.0      # scripted waits (fragments) give up after this long
GRID_WAIT_TIMEOUT = 300.0   # the blend grid's 450 renders run niced: on a busy machine they take minutes


def _drag(app, button, dx, dy, steps=4, *mods):
    r = app.view.placements[0].rect
    x0, y0 = r.x + r.w / 2, r.y + r.h / 2
    _drag_from(app, button, x0, y0, x0 + float(dx), y0 + float(dy), steps, *mods)


def _drag_from(app, button, x0, y0, x1, y1, steps=4, *mods):
    """A drag from window pixel ``(x0, y0)`` to ``(x1, y1)`` in ``steps`` motions; ``"ctrl"`` among ``mods``:
    with Ctrl held (the selected object moves, :mod:`viewer.controllers.objects`)."""
    x0, y0, x1, y1, steps = float(x0), float(y0), float(x1), float(y1), int(steps)
    if "ctrl" in mods:
        cc = app.objects
        cc.cursor_moved(x0, y0)
        cc.mouse_button(button, True, x0, y0, ctrl=True)
    else:
        cc = app.camera
        cc.cursor_moved(x0, y0)
        cc.mouse_button(button, True, x0, y0)
    for k in range(1, steps + 1):
        cc.cursor_moved(x0 + (x1 - x0) * k / steps, y0 + (y1 - y0) * k / steps)
    cc.mouse_button(button, False, x1, y1)


def _image_point(app, source, col, row):
    """The window pixel at the centre of image pixel ``(col, row)`` in the pane showing ``source``."""
    p = next((q for q in app.view.placements if q.source == source), None)
    if p is None:
        raise ValueError(f"no {source!r} image in the layout {app.view.layout!r}")
    x0, y0 = overlay.image_origin(p)
    return x0 + (float(col) + 0.5) * p.scale, y0 + (float(row) + 0.5) * p.scale


def _click(app, x, y):
    """A left click (press and release, no motion) at window pixel ``(x, y)``: picks the object there."""
    x, y = float(x), float(y)
    app.camera.cursor_moved(x, y)
    app.camera.mouse_button("left", True, x, y)
    app.camera.mouse_button("left", False, x, y)


def _add_shape(app, shape, params=None):
    """What the panel's "add shape" does: its shape and parameter fields set (as shown), then the shape added."""
    e = app.view.edit
    e.shape, e.shape_params = shape, dict(params or {})
    editing.add_shape(app.session, shape, dict(e.shape_params))


def _scroll(app, steps, *mods):
    if "shift" in mods:
        app.objects.scrolled(float(steps))
    else:
        app.camera.scrolled(float(steps))


def _select(app, what, index):
    if what == "light":
        app.session.selected_light = int(index)
    else:
        app.session.selected_object = int(index)


def _flip(app, *args):
    v = app.view
    v.flip_auto = False
    v.flip_shows_gl = bool(args[0]) if args else not v.flip_shows_gl


def _wait_fragments(app):
    if app.view.inspector.pixel is None:
        app.session.report("error", "script: wait_fragments: the cursor is over no image pixel")
    else:
        app.script.wait_until(app.inspector.current, "the pixel inspector's fragments")


def _grid(app, *args):
    app.grid.start(args[0] if args else None, (int(args[1]), int(args[2])) if len(args) > 2 else None)


def _set_view(attr, convert, default=None):
    def handler(app, *args):
        setattr(app.view, attr, convert(args[0]) if args else default)
    return handler


def _set_panel(attr, convert, default=None):
    def handler(app, *args):
        setattr(app.view.panel, attr, convert(args[0]) if args else default)
    return handler


def _type(app, text):
    """Type ``text`` as the window system would: each character to Dear ImGui (the focused field takes it)
    and its key press to the viewer's key callback (where a shortcut letter must not fire while a field has
    the keyboard). All in one burst, in one frame."""
    glfw, io = app.glfw, app.imgui.get_io()
    for ch in str(text):
        key = getattr(glfw, f"KEY_{ch.upper()}", None) if ch.isalnum() else None
        if key is not None:
            app.on_key(app.window, key, 0, glfw.PRESS, 0)
        io.add_input_character(ord(ch))
        if key is not None:
            app.on_key(app.window, key, 0, glfw.RELEASE, 0)


def _zoom(app, *args):
    """``["zoom"]``: fit; ``["zoom", k]``: zoom k, the image centred; ``["zoom", k, cx, cy]``: zoom k with
    image point (cx, cy) at the panes' centre."""
    if not args or args[0] is None:
        zoom.fit(app.view)
    else:
        app.view.zoom = float(args[0])
        app.view.center = (float(args[1]), float(args[2])) if len(args) >= 3 else None


def _ui_move(app, x, y):
    """The pointer to framebuffer pixel ``(x, y)`` as the window system would report it: to Dear ImGui and to
    the viewer's callback."""
    r = app.view.pixel_ratio
    sx, sy = float(x) / r, float(y) / r
    app.glfw.set_cursor_pos(app.window, sx, sy)  # so that glfw.get_cursor_pos agrees
    app.imgui.get_io().add_mouse_pos_event(sx, sy)
    app.on_cursor_pos(app.window, sx, sy)


def _ui_button(app, pressed):
    glfw = app.glfw
    app.imgui.get_io().add_mouse_button_event(0, bool(pressed))
    app.on_mouse_button(app.window, glfw.MOUSE_BUTTON_LEFT, glfw.PRESS if pressed else glfw.RELEASE, 0)


def _ui_drag(app, x0, y0, x1, y1, steps=6):
    """A left-button drag through the window system's path (imgui widgets and windows take it: the side
    panel's edge), one event per frame: queued at the front of the script."""
    steps = int(steps)
    moves = [["ui_move", x0 + (x1 - x0) * k / steps, y0 + (y1 - y0) * k / steps] for k in range(1, steps + 1)]
    actions = [["ui_move", x0, y0], ["ui_move", x0, y0], ["ui_button", True], *moves, ["ui_move", x1, y1],
               ["ui_button", False], ["wait", 2]]
    app.script.queue.extendleft(reversed(actions))


def _xtest(app):
    """The X server's XTEST input (as xdotool uses): events go through the window system, GLFW and its key
    state, as a person's do (viewer.bench); made once per app."""
    from ..bench import XTestInput

    x = getattr(app, "_xtest", None)
    if x is None:
        x = app._xtest = XTestInput(app)
    return x


def _x_action(what):
    def handler(app, *args):
        try:
            x = _xtest(app)
        except OSError as e:
            app.session.report("error", f"script: x_{what}: {e}")
            return
        if what == "move":  # framebuffer pixels
            r = app.view.pixel_ratio
            x.move(float(args[0]) / r, float(args[1]) / r)
        elif what == "button":
            x.button(bool(args[1]), int(args[0]))
        else:
            x.key(str(args[0]), bool(args[1]))
    return handler


def _set_inspector(attr, convert, default=None):
    def handler(app, *args):
        setattr(app.view.inspector, attr, convert(args[0]) if args else default)
    return handler


HANDLERS = {
    "drag": _drag,
    "drag_from": _drag_from,
    "mouse": lambda app, x, y: app.camera.cursor_moved(float(x), float(y)),
    "scroll": _scroll,
    "click": _click,
    "click_image": lambda app, source, col, row: _click(app, *_image_point(app, source, col, row)),
    "mouse_image": lambda app, source, col, row: app.camera.cursor_moved(*_image_point(app, source, col, row)),
    "add_shape": _add_shape,
    "add_mesh": lambda app, path: editing.add_mesh(app.session, path),
    "remove_object": lambda app, i: editing.remove_object(app.session, int(i)),
    "duplicate": lambda app, i: editing.duplicate_object(app.session, int(i)),
    "shape_param": lambda app, i, name, value: editing.set_shape_param(app.session, int(i), name, value),
    "overlay": lambda app, on=True: setattr(app.view.edit.overlay, "show", bool(on)),
    "key": lambda app, name, *mods: keyboard.press(app, name, shift="shift" in mods, ctrl="ctrl" in mods),
    "layout": lambda app, name: app.set_layout(name),
    "shader": lambda app, i, name: app.session.set_shader(int(i), name),
    "param": lambda app, i, name, value: app.session.set_param(int(i), name, value),
    "set": lambda app, path, value: app.session.edit(lambda sc: set_path(sc, path, value), f"set {path}"),
    "select": _select,
    "target": lambda app, target: setattr(app.view, "target", target),
    "open": lambda app, path: unsaved.request(app, "open", path),      # asks first with unsaved edits
    "save": lambda app, *path: app.session.save(path[0] if path else None),
    "reload": lambda app: unsaved.request(app, "reload"),
    "quit": lambda app: unsaved.request(app, "quit"),
    "close_window": lambda app: app.on_close(app.window),                # the window's close button
    "confirm": lambda app, choice: unsaved.confirm(app, choice),          # "save", "discard", "cancel"
    "undo": lambda app, n=1: [app.session.undo() for _ in range(int(n))],
    "redo": lambda app, n=1: [app.session.redo() for _ in range(int(n))],
    "focus": _set_panel("focus", str),                                    # a text field: "open", "saveas"
    "type": _type,
    "blur": lambda app: app.imgui.internal.clear_active_id(),            # no widget has the keyboard
    "split": _set_view("split", float),
    "flip": _flip,
    "add_light": lambda app, kind: app.session.add_light(kind),
    "remove_light": lambda app, i: app.session.remove_light(int(i)),
    "expand_panels": _set_view("expand_panels", bool, True),
    "wait": lambda app, n: setattr(app.script, "frames_to_wait", int(n)),
    "screenshot": lambda app, path: app.shots.request(path),
    "blend": lambda app, target, name, value: blending.set_blend(app.session, target, name, value),
    "blend_override": lambda app, i, *on: blending.set_override(app.session, int(i), bool(on[0]) if on else True),
    "blend_preset": lambda app, target, name: blending.apply_preset(app.session, target, name),
    "fragment": _set_inspector("selected_fragment", int),
    "pin": _set_inspector("pinned", bool, True),
    "wait_fragments": _wait_fragments,
    "grid": _grid,
    "grid_cancel": lambda app: app.grid.cancel(),
    "wait_grid": lambda app: app.script.wait_until(lambda: not app.grid.running, "the blend grid", GRID_WAIT_TIMEOUT),
    "grid_click": lambda app, x, y: app.grid.click(float(x), float(y)),
    "dump": lambda app, path: dump(app, path),
    "scroll_sidebar": _set_view("sidebar_scroll", float),  # pixels; -1: to the bottom
    "zoom": _zoom,                                                        # the images' view (viewer.zoom)
    "zoom_by": lambda app, steps, *at: zoom.zoom_by(app.view, int(steps), tuple(map(float, at)) if at else None),
    "pan_image": lambda app, dx, dy: zoom.pan(app.view, float(dx), float(dy)),
    "follow_window": _set_view("follow_window", bool, True),            # render at the pane's pixel size
    "sidebar_width": _set_view("sidebar_w", float),                      # framebuffer pixels
    "check_text": _set_view("check_text", bool, True),                  # record every text against its room
    "ui_move": _ui_move,                                                  # framebuffer pixels
    "ui_button": _ui_button,
    "ui_drag": _ui_drag,                                                  # x0 y0 x1 y1 [steps]
    "x_move": _x_action("move"),                                         # through the X server (XTEST)
    "x_button": _x_action("button"),                                     # number (4, 5: the wheel), pressed
    "x_key": _x_action("key"),                                           # X keysym ("Control_L"), pressed
    "x_move_image": lambda app, source, col, row: _x_action("move")(app, *_image_point(app, source, col, row)),
}
ACTIONS = tuple(HANDLERS)


def run_action(app, action) -> None:
    """Run one action now."""
    name, args = action[0], list(action[1:])
    handler = HANDLERS.get(name)
    if handler is None:
        app.session.report("error", f"unknown script action {name!r}; valid: {', '.join(ACTIONS)}")
        return
    handler(app, *args)


class ScriptRunner:
    """The queue of scripted actions and the waits between them."""

    def __init__(self, app):
        self.app = app
        self.queue: deque = deque()
        self.frames_to_wait = 0
        self.until = None               # (predicate, deadline, what): a scripted wait for a condition

    def extend(self, actions) -> None:
        self.queue.extend(actions)

    @property
    def busy(self) -> bool:
        """Actions or waits remain."""
        return bool(self.queue) or self.frames_to_wait > 0 or self.until is not None

    def wait_until(self, predicate, what: str, timeout: float = WAIT_TIMEOUT) -> None:
        self.until = (predicate, time.monotonic() + timeout, what, timeout)

    def step(self) -> None:
        """Run the next action, unless a screenshot or a wait is still pending."""
        app = self.app
        if app.shots.pending:
            return
        if self.frames_to_wait > 0:
            self.frames_to_wait -= 1
            return
        if self.until is not None:
            predicate, deadline, what, timeout = self.until
            if predicate():
                self.until = None
            elif time.monotonic() > deadline:
                self.until = None
                app.session.report("error", f"script: gave up waiting for {what} after {timeout:.0f} s")
            else:
                return
        if not self.queue or not app.view.placements:  # mouse actions need the images' places
            return
        run_action(app, list(self.queue.popleft()))


# -- what the inspector, the blend panel and the grid show, for scripts ------------------


def state_dump(app) -> dict:
    """The blend-related state the panels show, as plain values."""
    s, v = app.session, app.view
    sc = s.scene
    st = v.inspector
    f = st.fragments
    out = {"generation": s.generation, "inspect_at": list(st.inspect_at) if st.inspect_at else None,
           "fragments": None, "fragments_error": st.fragments_error, "selected_fragment": None,
           "selected_equation": None, "soft_pixel": None,
           "blend": {"scene": blending.equation_lines(sc.render.blend), "object_index": None,
                     "object_override": None, "object": None,
                     "scene_preset": blending.preset_name(sc.render.blend),
                     "scene_note": blending.opaque_note(sc, "scene"),
                     "presets": [blending.preset_name(blending.effective_blend(sc, i))
                                 for i in range(len(sc.objects))]},
           "grid": None,
           "edit": {"selected_object": s.selected_object, "objects": [o.name for o in sc.objects],
                    "overlay": v.edit.overlay.show, "outline_segments": len(v.edit.overlay.outline)},
           "document": {"dirty": s.dirty, "title": v.title, "path": s.path, "undo": s.undo_depth,
                        "redo": s.redo_depth, "confirm": v.confirm, "open_path": v.panel.open_path,
                        "target": v.target, "layout": v.layout, "camera_eye": list(sc.camera.eye),
                        "screenshots": [str(x) for x in app.shots.written],
                        "screenshot_pending": str(app.shots.path) if app.shots.pending else None}}
    if f is not None:
        out["fragments"] = {"col": f.col, "row": f.row, "generation": f.generation, "opaque": list(f.opaque),
                            "final": list(f.final), "steps": f.rows(), "opaque_fragments": f.opaque_rows(),
                            "lines": [list(f.opaque_lines(k)) for k in range(len(f.opaque_fragments))]
                            + [list(f.lines(k)) for k in range(len(f.steps))]}
        if f.steps:
            k = min(st.selected_fragment, len(f.steps) - 1)
            out["selected_fragment"] = k
            out["selected_equation"] = list(f.steps[k].equation)
        soft = v.shown.soft
        if soft is not None and soft.image is not None and soft.generation == f.generation \
                and soft.scale == 1.0:
            out["soft_pixel"] = [int(x) for x in soft.image[f.row, f.col]]
    out["view"] = {"zoom": v.zoom, "center": list(v.center) if v.center is not None else None,
                   "follow_window": v.follow_window, "render_size": list(v.render_size) if v.render_size else None,
                   "sidebar_width": v.sidebar_width, "ui_scale": v.ui_scale, "pixel_ratio": v.pixel_ratio,
                   "inspected": list(v.inspected()) if v.inspected() is not None else None,
                   "pixel_lines": v.inspector.pixel.lines() if v.inspector.pixel is not None else None,
                   "placements": [{"source": p.source, "rect": [p.rect.x, p.rect.y, p.rect.w, p.rect.h],
                                   "pane": [p.pane.x, p.pane.y, p.pane.w, p.pane.h], "scale": p.scale,
                                   "origin": list(p.origin), "size": list(p.size)} for p in v.placements],
                   "text_report": [list(r) for r in v.text_report]}
    if hasattr(app, "framebuffer_size"):
        out["view"]["framebuffer"] = list(app.framebuffer_size())
        out["view"]["font_scale"] = app.imgui.get_style().font_scale_dpi
    if sc.objects:
        i = min(s.selected_object, len(sc.objects) - 1)
        o = sc.objects[i]
        out["blend"].update(object_index=i, object_override=o.blend is not None,
                            object=blending.equation_lines(blending.effective_blend(sc, i)))
    job = v.grid.job
    if job is not None:
        g = v.grid.done
        cell = bgrid.current_cell(sc.render.blend, g.equation) if g is not None else None
        out["grid"] = {"state": job.state, "done": job.done, "total": bgrid.TOTAL, "error": job.error,
                       "equation": job.equation, "cell": list(job.cell),
                       "shape": list(g.image.shape) if g is not None else None,
                       "differing": g.differing if g is not None else None,
                       "selected": list(bgrid.pair(*cell)) if cell is not None else None,
                       "selected_equation": blending.equation_lines(sc.render.blend) if cell is not None
                       else None}
    return out


def dump(app, path: str) -> None:
    """Write :func:`state_dump` to ``path`` (JSON), the scene to ``PATH-scene.toml`` and the grid image
    (if any) to ``PATH-grid.png``."""
    from softrender import save_scene

    p = Path(path)
    stem = p.with_suffix("")
    try:
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(json.dumps(state_dump(app), indent=1))
        scene_path = Path(f"{stem}-scene.toml")
        # the scene as shown (at the pane's size while the render size follows the window)
        save_scene(scene_for_file(app.view.rendered(app.session.scene), scene_path), scene_path)
        if app.view.grid.done is not None:
            save_png(f"{stem}-grid.png", app.view.grid.done.image)
    except (OSError, TypeError, ValueError) as e:
        app.session.report("error", f"dump {path} failed: {e}")
