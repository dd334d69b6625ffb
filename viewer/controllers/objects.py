"""The mouse on objects: a click picks the object under the cursor; Ctrl + drags and the wheel move it.

- a left click (press and release within ``CLICK_SLOP`` pixels, see
  :mod:`viewer.controllers.camera`) in either image selects the object under
  the cursor (:func:`viewer.editing.pick`); on the background it keeps the selection;
- Ctrl + left drag moves the selected object in the plane of the image, so it
  follows the cursor; Ctrl + right (or middle) drag turns it; Shift + wheel scales it.

As with the camera, the motion of a frame is collected and applied once
(:meth:`ObjectController.apply_drag`), and a whole drag (or a burst of wheel
steps) is one undo step.
"""

from __future__ import annotations

import time

from .. import editing, overlay


class ObjectController:
    """Picking and mouse moves of the selected object, for one session and view."""

    def __init__(self, session, view):
        self.session, self.view = session, view
        self.drag = None                # (kind, button, last x, last y) while a Ctrl drag lasts
        self._pending = [0.0, 0.0]
        self._kind = None               # the kind of the drag whose motion is pending
        self._height = 1.0
        self._applied = False           # the drag has made its undo step
        self._last_scroll = -1e9

    @property
    def dragging(self) -> bool:
        return self.drag is not None

    @property
    def motion_pending(self) -> bool:
        return self._pending != [0.0, 0.0] and self._kind is not None

    def _selected(self):
        s = self.session
        if not s.scene.objects:
            s.report("warning", "no object to move: add one in the Objects panel")
            return None
        return min(s.selected_object, len(s.scene.objects) - 1)

    def click(self, x: float, y: float) -> int | None:
        """Select the object under window pixel ``(x, y)``; its index, or None (background, no image)."""
        s, v = self.session, self.view
        p = v.placement_at(x, y)
        if p is None:
            return None
        shown = overlay.shown_scene(s, v)  # image pixels count in the size the images are rendered at
        px = p.image_pixel(x, y, shown.render.size)
        if px is None:
            return None
        i = editing.pick(shown, *px)
        if i is None:
            s.report("info", f"nothing at pixel {px}: the selection stays")
            return None
        s.selected_object = i
        o = s.scene.objects[i]
        s.report("info", f"selected object {i}: {o.name or o.shape or o.mesh} (Ctrl + drag moves it)")
        return i

    def mouse_button(self, button: str, pressed: bool, x: float, y: float, ctrl: bool = False) -> bool:
        """A button went down or up; True when it was ours (a Ctrl drag on an image), so the camera ignores it."""
        if not pressed:
            if self.drag is not None and self.drag[1] == button:
                self.drag = None
                return True
            return False
        if not ctrl:
            return False
        p = self.view.placement_at(x, y)
        if p is None:
            return False
        if self._selected() is None:
            return True
        self.drag = ("move" if button == "left" else "turn", button, x, y)
        # the image's height on screen: one window pixel there is one image pixel / scale
        self._height = p.scale * overlay.shown_scene(self.session, self.view).render.size[1]
        self._kind, self._applied = self.drag[0], False
        self.view.cursor = (x, y)
        return True

    def cursor_moved(self, x: float, y: float) -> None:
        if self.drag is None:
            return
        kind, button, lx, ly = self.drag
        self.drag = (kind, button, x, y)
        self._pending[0] += x - lx
        self._pending[1] += y - ly

    def apply_drag(self) -> None:
        """Turn the motion collected so far into one edit of the selected object (one undo step per drag)."""
        dx, dy = self._pending
        kind = self._kind
        self._pending = [0.0, 0.0]
        if self.drag is None:
            self._kind = None
        if (dx == 0 and dy == 0) or kind is None:
            return
        i = self._selected()
        if i is None:
            return
        merge, self._applied = self._applied, True
        h = self._height

        def change(sc):
            o = sc.objects[i]
            sc.objects[i] = (editing.drag_translate(o, sc.camera, dx, dy, h) if kind == "move"
                             else editing.drag_rotate(o, sc.camera, dx, dy))
        self.session.edit(change, f"{kind} object", merge)

    def scrolled(self, steps: float) -> None:
        """Shift + wheel: scale the selected object (wheel steps half a second apart or less are one undo step)."""
        i = self._selected()
        if i is None or not steps:
            return
        now = time.monotonic()
        merge, self._last_scroll = now - self._last_scroll < 0.5, now

        def change(sc):
            sc.objects[i] = editing.wheel_scale(sc.objects[i], steps)
        self.session.edit(change, "scale object", merge)
