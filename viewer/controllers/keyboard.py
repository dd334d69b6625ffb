"""Key presses -> controllers: the bindings of :mod:`viewer.keys` as a table of handlers.

A handler takes ``(app, name, shift)``; ``app`` is the :class:`viewer.app.App`
that holds the session, the view state and the controllers.

No shortcut fires while a text field has the keyboard (the keys are the
field's text), and while the unsaved-edits dialog is up only Esc does (it
cancels). Keys that would throw unsaved edits away (F5, Esc) ask first
(:mod:`viewer.controllers.unsaved`).
"""

from __future__ import annotations

import time

from .. import editing, zoom
from ..keys import LAYOUT_KEYS, MOVE_KEYS, TARGETS, ZOOM_KEYS
from . import unsaved


def _select(app, name, shift) -> None:
    s, step = app.session, (-1 if name == "LEFT_BRACKET" else 1)
    if app.view.target == "light":
        n = len(s.scene.lights)
        s.selected_light = (s.selected_light + step) % n if n else 0
    else:
        n = len(s.scene.objects)
        s.selected_object = (s.selected_object + step) % n if n else 0


def _flip(app, name, shift) -> None:
    app.view.flip_auto = False
    app.view.flip_shows_gl = not app.view.flip_shows_gl


def _screenshot(app, name, shift) -> None:
    stamp = time.strftime("%Y%m%d-%H%M%S") + f"-{int(time.time() * 1000) % 1000:03d}"
    app.shots.request(f"out/screenshot-{stamp}.png")


def _toggle(attr):
    def handler(app, name, shift):
        setattr(app.view, attr, not getattr(app.view, attr))
    return handler


def _set_target(target):
    def handler(app, name, shift):
        app.view.target = target
    return handler


def _remove_selected(app, name, shift) -> None:
    s = app.session
    if not s.scene.objects:
        s.report("warning", "no object to remove")
        return
    editing.remove_object(s, min(s.selected_object, len(s.scene.objects) - 1))


def _toggle_overlay(app, name, shift) -> None:
    o = app.view.edit.overlay
    o.show = not o.show


def _zoom(app, name, shift) -> None:
    what = ZOOM_KEYS[name]
    if what == "fit":
        zoom.fit(app.view)
    elif what == "1:1":
        zoom.one_to_one(app.view)
    else:
        zoom.zoom_by(app.view, 1 if what == "in" else -1)


def _cycle_target(app, name, shift) -> None:
    v = app.view
    v.target = TARGETS[(TARGETS.index(v.target) + 1) % len(TARGETS)]


KEY_HANDLERS = {
    **{k: (lambda app, name, shift: app.camera.nudge(name, rotate=shift)) for k in MOVE_KEYS},
    **{k: (lambda app, name, shift: app.set_layout(LAYOUT_KEYS[name])) for k in LAYOUT_KEYS},
    "TAB": _cycle_target,
    "C": _set_target("camera"), "O": _set_target("object"), "L": _set_target("light"),
    "LEFT_BRACKET": _select, "RIGHT_BRACKET": _select,
    "R": lambda app, name, shift: app.camera.reset(),
    "SPACE": _flip,
    "P": _screenshot, "F12": _screenshot,
    "F5": lambda app, name, shift: unsaved.request(app, "reload"),
    "F1": _toggle("show_help"),
    "F2": _toggle("show_sidebar"),
    "ESCAPE": lambda app, name, shift: unsaved.request(app, "quit"),
    "DELETE": _remove_selected,
    "G": _toggle_overlay,
    **{k: _zoom for k in ZOOM_KEYS},
}


def text_field_focused(imgui) -> bool:
    """A Dear ImGui text field has the keyboard, now.

    ``io.want_text_input`` is worked out at the start of a frame, so it is
    stale for keys that arrive right after the click that focused a field
    (a fast burst): the context's active item, set as the field is clicked,
    says it at once.
    """
    if imgui.get_io().want_text_input:
        return True
    ctx = imgui.get_current_context()
    if not ctx.active_id:
        return False
    state = ctx.input_text_state  # (imgui-bundle spells its ID ``id_``: ``id`` raised while a slider was held)
    return getattr(state, "id_", getattr(state, "id", None)) == ctx.active_id or ctx.want_text_input_next_frame == 1


def press(app, name: str, shift: bool = False, ctrl: bool = False) -> None:
    """Dispatch one key press (names as in :mod:`viewer.keys`)."""
    if getattr(app, "imgui", None) is not None and text_field_focused(app.imgui):
        return
    if app.view.confirm is not None:
        if name == "ESCAPE":
            unsaved.confirm(app, "cancel")
        return
    if ctrl and name == "S":
        app.session.save()
        return
    if ctrl and name == "Z":
        app.session.redo() if shift else app.session.undo()
        return
    if ctrl and name == "Y":
        app.session.redo()
        return
    if ctrl and name == "D":
        s = app.session
        if s.scene.objects:
            editing.duplicate_object(s, min(s.selected_object, len(s.scene.objects) - 1))
        return
    handler = KEY_HANDLERS.get(name)
    if handler is not None:
        handler(app, name, shift)
