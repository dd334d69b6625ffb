"""Key presses -> controllers: the bindings of :mod:`viewer.keys` as a table of handlers.

A handler takes ``(app, name, shift)``; ``app`` is the :class:`viewer.app.App`
that holds the session, the view state and the controllers.
"""

from __future__ import annotations

import time

from ..keys import LAYOUT_KEYS, MOVE_KEYS, TARGETS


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
    "F5": lambda app, name, shift: app.session.reload(),
    "F1": _toggle("show_help"),
    "F2": _toggle("show_sidebar"),
    "ESCAPE": lambda app, name, shift: setattr(app.view, "quit", True),
}


def press(app, name: str, shift: bool = False, ctrl: bool = False) -> None:
    """Dispatch one key press (names as in :mod:`viewer.keys`)."""
    if ctrl and name == "S":
        app.session.save()
        return
    handler = KEY_HANDLERS.get(name)
    if handler is not None:
        handler(app, name, shift)
