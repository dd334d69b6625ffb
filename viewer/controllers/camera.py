"""Mouse and movement keys -> edits: orbit and pan drags, the wheel, the W A S D Q E steps.

The middle drag, and the left drag with Space held, move the images themselves (:mod:`viewer.zoom`): a
change of the view, not of the scene.

Mouse motion of a frame is collected and applied once, as one camera edit
(:meth:`CameraController.apply_drag`), however many motion events came; the
application applies it when the software worker can take the edit, so the
software half stays within one edit of the scene (see :mod:`viewer.app`).

A press and release of the left button that moves less than ``CLICK_SLOP``
pixels in all is a click, not an orbit: the motion is held back until the
cursor has gone that far, and a click is handed to ``on_click(x, y)`` (the
viewer picks the object there: :mod:`viewer.controllers.objects`).
"""

from __future__ import annotations

import time

from .. import camera as cam
from .. import motion, zoom
from ..keys import MOVE_KEYS, ROTATE_KEYS

CLICK_SLOP = 3.0  # window pixels a click may move (in all) and still be a click


class CameraController:
    """Drags, the wheel and keyboard steps for one session and view.

    Parameters
    ----------
    session : Session
    view : ViewState, its placements (where the images are) and the keyboard target and steps
    """

    def __init__(self, session, view):
        self.session, self.view = session, view
        self.drag = None                # (kind, button, last x, last y) while a button is down
        self._drag_kind = None          # the kind of the drag whose motion is still pending
        self._pending = [0.0, 0.0]      # mouse motion not yet applied
        self._drag_applied = False      # the current drag has made its undo step (later motion merges into it)
        self._last_scroll = -1e9        # when the wheel last zoomed (a burst of wheel steps is one undo step)
        self.on_click = None            # called with (x, y) for a left click on an image
        self._press = None              # (x, y) where the left button went down, while it may still be a click
        self._held = [0.0, 0.0]         # motion held back while the press may still be a click

    @property
    def dragging(self) -> bool:
        return self.drag is not None

    @property
    def motion_pending(self) -> bool:
        return self._pending != [0.0, 0.0] and (self.drag is not None or self._drag_kind is not None)

    def mouse_button(self, button: str, pressed: bool, x: float, y: float, space: bool = False) -> None:
        """A mouse button went down or up at window pixel ``(x, y)``; ``space``: the Space key is held (a left
        drag then pans the images, as the middle drag does)."""
        v = self.view
        if not pressed:
            if self.drag is not None and self.drag[1] == button:
                self._drag_kind = self.drag[0]  # motion still pending belongs to it
                self.drag = None
                if self._press is not None and self.on_click is not None:
                    self.on_click(*self._press)
                self._press = None
            return
        p = v.placement_at(x, y)
        if p is None:
            return
        kind = {"left": "image" if space else "orbit", "middle": "image"}.get(button, "pan")
        if button == "left" and not space and p.source == "wipe" and abs(x - p.split_x(v.split)) <= 8:
            kind = "wipe"
        self.drag = (kind, button, x, y)
        self._drag_kind = kind
        self._drag_applied = False
        self._press = (x, y) if kind == "orbit" else None
        self._held = [0.0, 0.0]
        v.cursor = (x, y)

    def cursor_moved(self, x: float, y: float) -> None:
        v = self.view
        v.cursor = (x, y)
        if self.drag is None:
            return
        kind, button, lx, ly = self.drag
        dx, dy = x - lx, y - ly
        self.drag = (kind, button, x, y)
        if dx == 0 and dy == 0:
            return
        if kind == "wipe":
            p = next((q for q in v.placements if q.source == "wipe"), None)
            if p is not None:
                v.split = min(max((x - p.origin[0]) / (p.size[0] * p.scale), 0.0), 1.0)
        elif kind == "image":  # middle or Space + left: the images themselves move (viewer.zoom), not the camera
            zoom.pan(v, dx, dy)
        elif self._press is not None:  # maybe a click: hold the motion back until it has gone CLICK_SLOP
            self._held[0] += dx
            self._held[1] += dy
            if abs(x - self._press[0]) + abs(y - self._press[1]) >= CLICK_SLOP or \
                    abs(self._held[0]) + abs(self._held[1]) >= CLICK_SLOP:
                self._press = None  # a drag after all: the held motion counts
                self._pending[0] += self._held[0]
                self._pending[1] += self._held[1]
        else:  # orbit and pan: collected, applied once (one edit however many motion events)
            self._pending[0] += dx
            self._pending[1] += dy

    def apply_drag(self) -> None:
        """Turn the mouse motion collected so far into one camera edit."""
        dx, dy = self._pending
        kind = self.drag[0] if self.drag is not None else self._drag_kind
        self._pending = [0.0, 0.0]
        if self.drag is None:
            self._drag_kind = None
        if (dx == 0 and dy == 0) or not kind:
            return
        c = self.session.scene.camera
        merge, self._drag_applied = self._drag_applied, True   # one undo step per drag
        if kind == "orbit":
            self.session.set_camera(cam.orbit_drag(c, dx, dy), "orbit", merge)
        elif kind == "pan":
            v = self.view
            p = v.placements[0] if v.placements else None
            h = p.size[1] * p.scale if p is not None else self.session.scene.render.size[1]  # the image's height on screen
            self.session.set_camera(cam.pan(c, dx, dy, h), "pan", merge)

    def scrolled(self, steps: float) -> None:
        now = time.monotonic()
        merge, self._last_scroll = now - self._last_scroll < 0.5, now   # wheel steps half a second apart or less
        self.session.set_camera(cam.zoom(self.session.scene.camera, steps), "zoom", merge)

    def reset(self) -> None:
        s = self.session
        s.edit(lambda sc: setattr(sc, "camera", cam.reset(s.home_camera)), "reset camera")

    def nudge(self, key: str, rotate: bool = False) -> None:
        """Move (or with ``rotate``, turn) the current target by one step for ``key`` (W A S D Q E)."""
        s, v = self.session, self.view
        c = s.scene.camera
        if rotate:
            axis, sign = ROTATE_KEYS[key]
            amount = {"pitch": 0.0, "yaw": 0.0, "roll": 0.0}
            amount[axis] = sign * v.angle_step
        else:
            axis, sign = MOVE_KEYS[key]
            amount = {"forward": 0.0, "right": 0.0, "up": 0.0}
            amount[axis] = sign * v.move_fraction * cam.distance(c)
        if v.target == "camera":
            if rotate:
                if axis == "roll":
                    return  # the camera keeps the scene's up vector: no roll
                change = lambda sc: setattr(sc, "camera", cam.turn(sc.camera, amount["yaw"], amount["pitch"]))
            else:
                change = lambda sc: setattr(sc, "camera", cam.move(sc.camera, **amount))
        elif v.target == "object":
            if not s.scene.objects:
                return s.report("warning", "no object to move")
            i = s.selected_object
            fn = motion.rotate_object if rotate else motion.translate_object

            def change(sc):
                sc.objects[i] = fn(sc.objects[i], sc.camera, **amount)
        else:
            if not s.scene.lights:
                return s.report("warning", "no light to move")
            i = s.selected_light
            light = s.scene.lights[i]
            if light.kind == "ambient":
                return s.report("warning", "an ambient light has no position or direction to move")
            if light.kind == "directional" and not rotate:
                return s.report("warning", "a directional light has no position: Shift + keys turn its direction")
            fn = motion.rotate_light if rotate else motion.move_light

            def change(sc):
                sc.lights[i] = fn(sc.lights[i], sc.camera, **amount)
        s.edit(change, f"move {v.target}")
