"""The viewer's window and frame loop.

One GLFW window whose OpenGL 3.3 core context is created through EGL
(``CONTEXT_CREATION_API = EGL_CONTEXT_API``: an EGL headless context and a GLX
window in one process can kill it), one moderngl context on it, Dear ImGui
through imgui-bundle's own C++ GLFW and OpenGL3 backends.

A frame::

    events (mouse and keys edit the session) -> file watch -> script step -> one camera edit for the drag
    -> scene changed? submit a snapshot to the software worker; draw it with glref into the GL framebuffer
    -> a new software frame finished? upload it; both at the same generation? compare, heat map
    -> panels (imgui widgets edit the session; the renderers see it next frame)
    -> compositor draws the layout -> (screenshot: cut out the images) -> imgui draws over it
    -> (screenshot: the window) -> swap

A frame is drawn straight into the window, except a screenshot frame: that one
goes into the viewer's own framebuffer, which is read back and then blitted to
the window (reading the default framebuffer leaves a GL error pending).

Responsiveness on a 2-core machine with llvmpipe: the software path runs on a
worker thread at a lower priority; while the scene keeps changing (a drag) the
GL path redraws at most every ``GL_THROTTLE`` times its own duration; camera
navigation skips the full scene check (the maths only makes valid cameras).

Scripts (tests, ``--frames``) drive the same code paths as the mouse and the
keys: :meth:`App.step_script` runs one action per frame, e.g.
``["drag", "left", 40, 10]`` (from the centre of the first image),
``["key", "W", "shift"]``, ``["shader", 0, "blinn_phong"]``,
``["param", 0, "shininess", 64]``, ``["set", "render.cull", "back"]``,
``["layout", "wipe"]``, ``["screenshot", "out/a.png"]``; see ``ACTIONS``. For blending:
``["blend", "scene", "dst", "one"]``, ``["blend_override", 2, true]``, ``["blend", 2, "src", "one"]``,
``["blend_preset", "scene", "additive"]``, ``["wait_fragments"]`` (until the inspector's fragment list
is that of the pixel under the cursor in the current scene), ``["fragment", 1]`` (select one),
``["grid", "add", 16, 12]``, ``["wait_grid"]``, ``["grid_click", x, y]`` (grid-image pixels) and
``["dump", "out/state.json"]`` (what the inspector, the blend panel and the grid show, as JSON).

The pixel inspector's fragment list (:func:`softrender.pipeline.inspect.pixel_fragments`)
is computed as a job on the software worker's thread once the cursor rests on
a pixel for ``INSPECT_REST`` seconds, and again whenever the scene changes;
the blend grid runs in a child process (:mod:`viewer.grid`).
"""

from __future__ import annotations

import ctypes
import json
import os
import sys
import time
import traceback
from collections import deque
from pathlib import Path

import numpy as np

from softrender.pipeline.framebuffer import to_unorm8
from softrender.image_io import save_png

from . import blending
from . import camera as cam
from . import grid as bgrid
from . import motion
from .compositor import LAYOUTS, Compositor, Rect, crop, place
from .fields import set_path
from .inspector import fragments_job, probe, read_gl_pixel
from .keys import LAYOUT_KEYS, MOVE_KEYS, ROTATE_KEYS, TARGETS
from .panels import SIDEBAR_W, STATUS_H
from .state import Session, scene_for_file
from .worker import SoftWorker

SCREENSHOT_TIMEOUT = 120.0
INSPECT_REST = 0.25      # seconds the cursor rests on a pixel before its fragments are computed
WAIT_TIMEOUT = 90.0      # scripted waits (fragments, grid) give up after this long
MAX_FPS = 60.0
GL_THROTTLE = 3.0   # interactive: after a GL redraw taking t, the next waits t * GL_THROTTLE
NO_DISPLAY = ("softrender view: no display (DISPLAY and WAYLAND_DISPLAY are unset or no window system answered); "
              "compare without one with `softrender compare SCENE`, or render the viewer to a PNG with "
              "`xvfb-run -a softrender view SCENE --frames N --screenshot OUT.png`")


class NoDisplay(RuntimeError):
    """No window system to open a window on."""


def has_display() -> bool:
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def _compare_functions():
    """``(compare_images, diff_image)`` from softrender.compare, or a plain heat map when it is not there."""
    try:
        from softrender.compare import compare_images, diff_image
        return compare_images, diff_image
    except ImportError:
        def diff_image(soft, gl, clear):
            d = np.abs(soft.astype(np.int16) - gl.astype(np.int16)).max(axis=2)
            out = np.zeros(soft.shape[:2] + (4,), np.uint8)
            out[..., 0] = np.clip(d * 8, 0, 255)
            out[..., 1] = np.where(d > 0, 255 - np.clip(d * 8, 0, 255), 40)
            out[..., 3] = 255
            return out
        return None, diff_image


def _screenshot_paths(out: str) -> dict[str, Path]:
    p = Path(out)
    stem = p.with_suffix("")
    suffix = p.suffix or ".png"
    return {"window": p.with_suffix(suffix), "soft": Path(f"{stem}-soft{suffix}"),
            "gl": Path(f"{stem}-gl{suffix}"), "scene": Path(f"{stem}-scene.toml")}


class App:
    """The viewer: a window, the two renderers, the layouts, the panels.

    Parameters
    ----------
    session : Session, the scene under edit
    window_size : (int, int) or None, in screen coordinates (None: fit the images and the side panel)
    interactive : bool, False for scripted runs (no vsync, no idle waiting)
    """

    def __init__(self, session: Session, window_size=None, interactive: bool = True):
        import glfw
        import moderngl
        from imgui_bundle import imgui

        import glref

        self.glfw, self.imgui = glfw, imgui
        self.session = session
        self.interactive = interactive

        glfw.ERROR_REPORTING = "ignore"
        self._glfw_error = ""
        glfw.set_error_callback(lambda code, text: setattr(self, "_glfw_error", text.decode(errors="replace")
                                                           if isinstance(text, bytes) else str(text)))
        if not glfw.init():
            raise NoDisplay(self._glfw_error or "glfw.init() failed")
        try:
            glfw.window_hint(glfw.CONTEXT_CREATION_API, glfw.EGL_CONTEXT_API)
            glfw.window_hint(glfw.CONTEXT_VERSION_MAJOR, 3)
            glfw.window_hint(glfw.CONTEXT_VERSION_MINOR, 3)
            glfw.window_hint(glfw.OPENGL_PROFILE, glfw.OPENGL_CORE_PROFILE)
            glfw.window_hint(glfw.OPENGL_FORWARD_COMPAT, True)
            w, h = window_size or self._default_window_size()
            self.window = glfw.create_window(int(w), int(h), self._title(), None, None)
            if not self.window:
                raise NoDisplay(f"cannot create an OpenGL 3.3 window through EGL: {self._glfw_error}")
        except Exception:
            glfw.terminate()
            raise
        glfw.make_context_current(self.window)
        glfw.swap_interval(1 if interactive else 0)
        self.ctx = moderngl.create_context(require=330)

        # Our callbacks first: imgui's backend chains to the ones installed before it.
        glfw.set_mouse_button_callback(self.window, self._on_mouse_button)
        glfw.set_cursor_pos_callback(self.window, self._on_cursor_pos)
        glfw.set_scroll_callback(self.window, self._on_scroll)
        glfw.set_key_callback(self.window, self._on_key)
        glfw.set_drop_callback(self.window, self._on_drop)
        imgui.create_context()
        io = imgui.get_io()
        io.set_ini_filename("")
        # A panel that raises must not take the window down: imgui closes what it left open.
        io.config_error_recovery = True
        io.config_error_recovery_enable_assert = False
        io.config_error_recovery_enable_tooltip = False
        imgui.style_colors_dark()
        imgui.backends.glfw_init_for_opengl(ctypes.cast(self.window, ctypes.c_void_p).value, True)
        imgui.backends.opengl3_init("#version 330")
        self._key_names = {getattr(glfw, f"KEY_{n}"): n for n in
                           ("W", "A", "S", "D", "Q", "E", "C", "O", "L", "R", "P", "TAB", "SPACE", "LEFT_BRACKET",
                            "RIGHT_BRACKET", "F1", "F2", "F5", "F12", "ESCAPE", "1", "2", "3", "4", "5", "6")}

        self.renderer = glref.GLRenderer(self.ctx)
        self.compositor = Compositor(self.ctx)
        self.worker = SoftWorker()
        self.compare_images, self.diff_image = _compare_functions()

        # view state
        self.layout = "side_by_side"
        self.split = 0.5
        self.flip_shows_gl = False
        self.flip_auto = True
        self.flip_every = 30
        self.target = "camera"
        self.move_fraction = 0.05      # keyboard translation step, as a fraction of the camera's distance
        self.angle_step = 5.0          # keyboard rotation step, degrees
        self.show_help = False
        self.show_sidebar = True
        self.expand_panels = False      # open every panel section (scripts and tests)
        self.sidebar_scroll = None      # scroll the side panel to this (scripts: screenshots of its lower panels)
        self.quit = False
        self.auto_compare = True

        # frame state
        self.frame_index = 0
        self.submitted_gen = -1
        self.gl_gen = -1
        self.gl_seconds = None
        self.gl_error = None
        self.gl_fbo = None
        self.window_fbo = None
        self.shown_soft = None          # the SoftFrame on screen
        self.reported_soft = None       # the last SoftFrame whose error was reported
        self.comparison = None
        self.comparison_gen = -1
        self.placements = []
        self.cursor = (-1.0, -1.0)
        self.drag = None                # (kind, button, last x, last y)
        self._drag_kind = None
        self.pixel = None               # PixelProbe under the cursor
        self.ui_times = deque(maxlen=120)       # seconds of work per interface frame
        self.ui_intervals = deque(maxlen=120)   # seconds between frames (includes waiting for events)
        self._fb_size = None
        self._ratio = 1.0
        self._screen = None
        self._gl_next = 0.0                     # earliest time for the next GL redraw (interactive throttle)
        self._pending_drag = [0.0, 0.0]         # mouse motion of this frame, applied once per frame
        self.soft_times = deque(maxlen=30)
        self.gl_times = deque(maxlen=30)
        self._last_frame_t = None
        self._screenshot = None         # pending screenshot path
        self._captured = None           # the images of a pending screenshot
        self.screenshots_written: list[Path] = []
        self.script: deque = deque()
        self._last_exception = None
        self._script_wait = 0
        self._script_until = None       # (predicate, deadline, what): a scripted wait for a condition

        # the pixel inspector's fragment list (computed on the worker thread)
        self.fragments = None           # FragmentList shown
        self.fragments_error = None
        self.selected_fragment = 0
        self.inspect_pinned = False     # keep the inspected pixel while the cursor moves
        self.inspect_at = None          # (col, row) whose fragments are listed
        self._rest = None               # ((col, row), since): the pixel the cursor rests on
        self._frag_token = None         # (generation, col, row) last requested
        self._frag_seen = None          # the last JobResult taken in

        # the blend grid (child process)
        self.grid_job = None            # GridJob running (or the last one)
        self.grid = None                # the last finished GridJob with an image
        self.grid_equation = "add"
        self.grid_cell = bgrid.DEFAULT_CELL
        self.show_grid = False          # the grid window
        self.grid_window_rect = None    # where it was last frame (framebuffer pixels), None when hidden

    # -- setup helpers -------------------------------------------------------

    def _title(self) -> str:
        name = Path(self.session.path).name if self.session.path else "built-in scene"
        return f"softrender view - {name}"

    def _default_window_size(self):
        w, h = self.session.scene.render.size
        want_w = SIDEBAR_W + 2 * w + 32
        want_h = h + STATUS_H + 48
        max_w, max_h = 1600, 900
        try:
            mode = self.glfw.get_video_mode(self.glfw.get_primary_monitor())
            max_w, max_h = int(mode.size.width * 0.95), int(mode.size.height * 0.92)
        except Exception:
            pass
        return max(min(want_w, max_w), min(1000, max_w)), max(min(want_h, max_h), min(640, max_h))

    def close(self) -> None:
        if self.grid_job is not None:
            self.grid_job.cancel()
        self.worker.close()
        imgui, glfw = self.imgui, self.glfw
        try:
            imgui.backends.opengl3_shutdown()
            imgui.backends.glfw_shutdown()
            imgui.destroy_context()
        except Exception:
            pass
        glfw.destroy_window(self.window)
        glfw.terminate()

    # -- geometry ------------------------------------------------------------

    def _query_sizes(self) -> None:
        """Ask the window system once per frame (each query is a round trip to the X server)."""
        fw, fh = self.glfw.get_framebuffer_size(self.window)
        ww, _ = self.glfw.get_window_size(self.window)
        self._fb_size = (max(int(fw), 1), max(int(fh), 1))
        self._ratio = fw / ww if ww else 1.0

    def framebuffer_size(self) -> tuple[int, int]:
        if self._fb_size is None:
            self._query_sizes()
        return self._fb_size

    def _pixel_ratio(self) -> float:
        if self._fb_size is None:
            self._query_sizes()
        return self._ratio

    def view_rect(self) -> Rect:
        fw, fh = self.framebuffer_size()
        left = SIDEBAR_W if self.show_sidebar else 0
        return Rect(left, 0, max(fw - left, 1), max(fh - STATUS_H, 1))

    def placement_at(self, x: float, y: float):
        return next((p for p in self.placements if p.rect.contains(x, y)), None)

    # -- input: GLFW callbacks (screen coordinates) -> methods (framebuffer pixels) --

    def _imgui_wants_mouse(self) -> bool:
        return self.imgui.get_io().want_capture_mouse

    def _on_mouse_button(self, window, button, action, mods):
        glfw = self.glfw
        names = {glfw.MOUSE_BUTTON_LEFT: "left", glfw.MOUSE_BUTTON_RIGHT: "right", glfw.MOUSE_BUTTON_MIDDLE: "middle"}
        if button not in names:
            return
        if action == glfw.PRESS and self._imgui_wants_mouse():
            return
        x, y = glfw.get_cursor_pos(window)
        r = self._pixel_ratio()
        self.mouse_button(names[button], action == glfw.PRESS, x * r, y * r)

    def _on_cursor_pos(self, window, x, y):
        r = self._pixel_ratio()
        self.cursor_moved(x * r, y * r)

    def _on_scroll(self, window, dx, dy):
        if not self._imgui_wants_mouse():
            self.scrolled(dy)

    def _on_key(self, window, key, scancode, action, mods):
        glfw = self.glfw
        if action not in (glfw.PRESS, glfw.REPEAT) or self.imgui.get_io().want_capture_keyboard:
            return
        name = self._key_names.get(key)
        if name is not None:
            self.key(name, shift=bool(mods & glfw.MOD_SHIFT), ctrl=bool(mods & glfw.MOD_CONTROL))

    def _on_drop(self, window, paths):
        if paths:
            self.open_scene(paths[0])

    def mouse_button(self, button: str, pressed: bool, x: float, y: float) -> None:
        """A mouse button went down or up at window pixel ``(x, y)``."""
        if not pressed:
            if self.drag is not None and self.drag[1] == button:
                self._drag_kind = self.drag[0]  # motion still pending this frame belongs to it
                self.drag = None
            return
        p = self.placement_at(x, y)
        if p is None:
            return
        kind = "orbit" if button == "left" else "pan"
        if button == "left" and p.source == "wipe" and abs(x - (p.rect.x + self.split * p.rect.w)) <= 8:
            kind = "wipe"
        self.drag = (kind, button, x, y)
        self._drag_kind = kind
        self.cursor = (x, y)

    def cursor_moved(self, x: float, y: float) -> None:
        self.cursor = (x, y)
        if self.drag is None:
            return
        kind, button, lx, ly = self.drag
        dx, dy = x - lx, y - ly
        self.drag = (kind, button, x, y)
        if dx == 0 and dy == 0:
            return
        if kind == "wipe":
            p = next((q for q in self.placements if q.source == "wipe"), None)
            if p is not None:
                self.split = min(max((x - p.rect.x) / p.rect.w, 0.0), 1.0)
        else:  # orbit and pan: collected, applied once per frame (one edit however many motion events)
            self._pending_drag[0] += dx
            self._pending_drag[1] += dy

    def apply_drag(self) -> None:
        """Turn this frame's mouse motion into one camera edit."""
        dx, dy = self._pending_drag
        if (dx == 0 and dy == 0) or self.drag is None and not self._drag_kind:
            self._pending_drag = [0.0, 0.0]
            return
        kind = self.drag[0] if self.drag is not None else self._drag_kind
        self._pending_drag = [0.0, 0.0]
        c = self.session.scene.camera
        if kind == "orbit":
            self.session.set_camera(cam.orbit_drag(c, dx, dy))
        elif kind == "pan":
            h = self.placements[0].rect.h if self.placements else self.session.scene.render.size[1]
            self.session.set_camera(cam.pan(c, dx, dy, h))

    def scrolled(self, steps: float) -> None:
        self.session.set_camera(cam.zoom(self.session.scene.camera, steps))

    def key(self, name: str, shift: bool = False, ctrl: bool = False) -> None:
        """Dispatch one key press (names as in :mod:`viewer.keys`)."""
        s = self.session
        if ctrl and name == "S":
            s.save()
        elif name in MOVE_KEYS:
            self.nudge(name, rotate=shift)
        elif name in LAYOUT_KEYS:
            self.set_layout(LAYOUT_KEYS[name])
        elif name == "TAB":
            self.target = TARGETS[(TARGETS.index(self.target) + 1) % len(TARGETS)]
        elif name in ("C", "O", "L"):
            self.target = {"C": "camera", "O": "object", "L": "light"}[name]
        elif name in ("LEFT_BRACKET", "RIGHT_BRACKET"):
            step = -1 if name == "LEFT_BRACKET" else 1
            if self.target == "light":
                n = len(s.scene.lights)
                s.selected_light = (s.selected_light + step) % n if n else 0
            else:
                n = len(s.scene.objects)
                s.selected_object = (s.selected_object + step) % n if n else 0
        elif name == "R":
            s.edit(lambda sc: setattr(sc, "camera", cam.reset(s.home_camera)), "reset camera")
        elif name == "SPACE":
            self.flip_auto = False
            self.flip_shows_gl = not self.flip_shows_gl
        elif name in ("P", "F12"):
            stamp = time.strftime("%Y%m%d-%H%M%S") + f"-{int(time.time() * 1000) % 1000:03d}"
            self.request_screenshot(f"out/screenshot-{stamp}.png")
        elif name == "F5":
            s.reload()
        elif name == "F1":
            self.show_help = not self.show_help
        elif name == "F2":
            self.show_sidebar = not self.show_sidebar
        elif name == "ESCAPE":
            self.quit = True

    def nudge(self, key: str, rotate: bool = False) -> None:
        """Move (or with ``rotate``, turn) the current target by one step for ``key`` (W A S D Q E)."""
        s = self.session
        c = s.scene.camera
        if rotate:
            axis, sign = ROTATE_KEYS[key]
            amount = {"pitch": 0.0, "yaw": 0.0, "roll": 0.0}
            amount[axis] = sign * self.angle_step
        else:
            axis, sign = MOVE_KEYS[key]
            amount = {"forward": 0.0, "right": 0.0, "up": 0.0}
            amount[axis] = sign * self.move_fraction * cam.distance(c)
        if self.target == "camera":
            if rotate:
                if axis == "roll":
                    return  # the camera keeps the scene's up vector: no roll
                change = lambda sc: setattr(sc, "camera", cam.turn(sc.camera, amount["yaw"], amount["pitch"]))
            else:
                change = lambda sc: setattr(sc, "camera", cam.move(sc.camera, **amount))
        elif self.target == "object":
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
        s.edit(change, f"move {self.target}")

    # -- commands ------------------------------------------------------------

    def set_layout(self, layout: str) -> None:
        if layout not in LAYOUTS:
            self.session.report("error", f"unknown layout {layout!r}; valid: {', '.join(LAYOUTS)}")
            return
        self.layout = layout

    def open_scene(self, path: str) -> bool:
        ok = self.session.open(path)
        if ok:
            self.glfw.set_window_title(self.window, self._title())
        return ok

    def request_screenshot(self, path: str) -> None:
        """Write the window and both images at the next frame where both show the current scene."""
        self._screenshot = str(path)
        self._screenshot_t0 = time.monotonic()
        self._captured = None

    @property
    def screenshot_pending(self) -> bool:
        return self._screenshot is not None

    # -- scripts ---------------------------------------------------------------

    ACTIONS = ("drag", "drag_from", "mouse", "scroll", "key", "layout", "shader", "param", "set", "select",
               "target", "open", "save", "reload", "split", "flip", "add_light", "remove_light", "expand_panels",
               "wait", "screenshot", "blend", "blend_override", "blend_preset", "fragment", "pin",
               "wait_fragments", "grid", "wait_grid", "grid_click", "dump", "scroll_sidebar")

    def step_script(self) -> None:
        """Run the next scripted action, unless a screenshot or a wait is still pending."""
        if self.screenshot_pending:
            return
        if self._script_wait > 0:
            self._script_wait -= 1
            return
        if self._script_until is not None:
            predicate, deadline, what = self._script_until
            if predicate():
                self._script_until = None
            elif time.monotonic() > deadline:
                self._script_until = None
                self.session.report("error", f"script: gave up waiting for {what} after {WAIT_TIMEOUT:.0f} s")
            else:
                return
        if not self.script:
            return
        if not self.placements:  # nothing laid out yet (first frame): mouse actions need the images' places
            return
        action = list(self.script.popleft())
        name, args = action[0], action[1:]
        s = self.session
        centre = None
        if self.placements:
            r = self.placements[0].rect
            centre = (r.x + r.w / 2, r.y + r.h / 2)
        if name in ("drag", "drag_from"):
            if name == "drag":
                button, dx, dy = args[0], float(args[1]), float(args[2])
                x0, y0 = centre
                x1, y1 = x0 + dx, y0 + dy
                steps = int(args[3]) if len(args) > 3 else 4
            else:
                button, x0, y0, x1, y1 = args[0], *map(float, args[1:5])
                steps = int(args[5]) if len(args) > 5 else 4
            self.cursor_moved(x0, y0)
            self.mouse_button(button, True, x0, y0)
            for k in range(1, steps + 1):
                self.cursor_moved(x0 + (x1 - x0) * k / steps, y0 + (y1 - y0) * k / steps)
            self.mouse_button(button, False, x1, y1)
        elif name == "mouse":
            self.cursor_moved(float(args[0]), float(args[1]))
        elif name == "scroll":
            self.scrolled(float(args[0]))
        elif name == "key":
            self.key(args[0], shift="shift" in args[1:], ctrl="ctrl" in args[1:])
        elif name == "layout":
            self.set_layout(args[0])
        elif name == "shader":
            s.set_shader(int(args[0]), args[1])
        elif name == "param":
            s.set_param(int(args[0]), args[1], args[2])
        elif name == "set":
            s.edit(lambda sc: set_path(sc, args[0], args[1]), f"set {args[0]}")
        elif name == "select":
            if args[0] == "light":
                s.selected_light = int(args[1])
            else:
                s.selected_object = int(args[1])
        elif name == "target":
            self.target = args[0]
        elif name == "open":
            self.open_scene(args[0])
        elif name == "save":
            s.save(args[0] if args else None)
        elif name == "reload":
            s.reload()
        elif name == "split":
            self.split = float(args[0])
        elif name == "flip":
            self.flip_auto = False
            self.flip_shows_gl = bool(args[0]) if args else not self.flip_shows_gl
        elif name == "add_light":
            s.add_light(args[0])
        elif name == "remove_light":
            s.remove_light(int(args[0]))
        elif name == "expand_panels":
            self.expand_panels = bool(args[0]) if args else True
        elif name == "wait":
            self._script_wait = int(args[0])
        elif name == "screenshot":
            self.request_screenshot(args[0])
        elif name == "blend":
            blending.set_blend(s, args[0], args[1], args[2])
        elif name == "blend_override":
            blending.set_override(s, int(args[0]), bool(args[1]) if len(args) > 1 else True)
        elif name == "blend_preset":
            blending.apply_preset(s, args[0], args[1])
        elif name == "fragment":
            self.selected_fragment = int(args[0])
        elif name == "pin":
            self.inspect_pinned = bool(args[0]) if args else True
        elif name == "wait_fragments":
            if self.pixel is None:
                s.report("error", "script: wait_fragments: the cursor is over no image pixel")
            else:
                self._wait_until(self.fragments_current, "the pixel inspector's fragments")
        elif name == "grid":
            self.start_grid(args[0] if args else None, (int(args[1]), int(args[2])) if len(args) > 2 else None)
        elif name == "wait_grid":
            self._wait_until(lambda: self.grid_job is None or self.grid_job.state != "running", "the blend grid")
        elif name == "grid_click":
            self.click_grid(float(args[0]), float(args[1]))
        elif name == "dump":
            self.dump(args[0])
        elif name == "scroll_sidebar":
            self.sidebar_scroll = float(args[0])  # pixels; -1: to the bottom
        else:
            s.report("error", f"unknown script action {name!r}; valid: {', '.join(self.ACTIONS)}")

    # -- the two renderers ---------------------------------------------------

    def _drain_gl_errors(self) -> None:
        for _ in range(16):
            if self.ctx.error == "GL_NO_ERROR":
                return

    def _gl_framebuffer(self, size):
        if self.gl_fbo is None or self.gl_fbo.size != tuple(size):
            if self.gl_fbo is not None:
                for a in (*self.gl_fbo.color_attachments, self.gl_fbo.depth_attachment):
                    a.release()
                self.gl_fbo.release()
            self.gl_fbo = self.ctx.framebuffer(color_attachments=[self.ctx.texture(tuple(size), 4)],
                                               depth_attachment=self.ctx.depth_renderbuffer(tuple(size)))
        return self.gl_fbo

    def update_renderers(self) -> None:
        """Hand a changed scene to both paths, and take in a finished software frame."""
        s = self.session
        gen = s.generation
        if self.submitted_gen != gen:
            self.worker.submit(gen, s.scene)
            self.submitted_gen = gen
        now = time.perf_counter()
        if self.gl_gen != gen and (not self.interactive or now >= self._gl_next or self.screenshot_pending):
            self._drain_gl_errors()
            scene = s.scene
            t0 = time.perf_counter()
            try:
                self.renderer.draw(scene, self._gl_framebuffer(scene.render.size))
                self.ctx.finish()
                self.gl_seconds = time.perf_counter() - t0
                self.gl_times.append(self.gl_seconds)
                # While the scene keeps changing (a drag), GL redraws take at most about a quarter of the
                # interface's time: on llvmpipe a frame of GL can cost more than the whole interface.
                self._gl_next = time.perf_counter() + GL_THROTTLE * self.gl_seconds
                self.gl_error = None
            except Exception as e:  # never crash on a scene the GL path cannot draw: say so, keep going
                self.gl_error = f"OpenGL render failed: {e}"
                s.report("error", self.gl_error)
                self._drain_gl_errors()
            self.gl_gen = gen
        frame = self.worker.latest
        if frame is not None and frame is not self.shown_soft and frame is not self.reported_soft:
            if frame.error:
                self.reported_soft = frame
                s.report("error", frame.error)
            else:
                self.compositor.upload("soft", frame.image)
                self.shown_soft = frame
                self.soft_times.append(frame.seconds)
        self._update_comparison()

    def gl_image(self) -> np.ndarray | None:
        """The GL framebuffer as ``(H, W, 4) uint8``, row 0 at the top."""
        if self.gl_fbo is None:
            return None
        w, h = self.gl_fbo.size
        return np.frombuffer(self.gl_fbo.read(components=4, alignment=1), np.uint8).reshape(h, w, 4)[::-1].copy()

    def _update_comparison(self) -> None:
        """Compare and build the heat map once per generation that both paths have finished."""
        soft = self.shown_soft
        if soft is None or soft.generation != self.gl_gen or self.comparison_gen == self.gl_gen or self.gl_error:
            return
        if not (self.auto_compare or self.layout == "difference"):
            return
        gl = self.gl_image()
        if gl is None or gl.shape != soft.image.shape:
            return
        self.comparison_gen = self.gl_gen
        if self.compare_images is not None:
            try:
                self.comparison = self.compare_images(soft.image, gl, soft.scene)
            except Exception as e:
                self.comparison = None
                self.session.report("error", f"compare failed: {e}")
        self.compositor.upload("diff", self.diff_image(soft.image, gl, to_unorm8(soft.scene.render.clear_color)))

    # -- the frame -----------------------------------------------------------

    def _window_framebuffer(self):
        size = self.framebuffer_size()
        if self.window_fbo is None or self.window_fbo.size != size:
            if self.window_fbo is not None:
                self.window_fbo.color_attachments[0].release()
                self.window_fbo.release()
            self.window_fbo = self.ctx.framebuffer(color_attachments=[self.ctx.texture(size, 4)])
        return self.window_fbo

    def _read_window(self) -> np.ndarray:
        fbo = self.window_fbo
        w, h = fbo.size
        return np.frombuffer(fbo.read(components=4, alignment=1), np.uint8).reshape(h, w, 4)[::-1].copy()

    def _screenshot_ready(self) -> bool:
        soft = self.shown_soft
        gen = self.session.generation
        return (soft is not None and soft.generation == gen and self.gl_gen == gen
                and self.submitted_gen == gen)

    def frame(self) -> None:
        """One frame: see the module docstring."""
        imgui = self.imgui
        from . import panels

        t_start = time.perf_counter()
        if self._last_frame_t is not None:
            self.ui_intervals.append(t_start - self._last_frame_t)
        self._last_frame_t = t_start
        self._query_sizes()

        if self.session.poll_file():
            self.glfw.set_window_title(self.window, self._title())
        self.step_script()
        self.apply_drag()
        self._drag_kind = None if self.drag is None else self._drag_kind

        self.update_renderers()
        if self.layout == "flip" and self.flip_auto and self.frame_index % max(self.flip_every, 1) == 0 \
                and self.frame_index:
            self.flip_shows_gl = not self.flip_shows_gl
        size = self.session.scene.render.size
        self.placements = place(self.layout, self.view_rect(), size, self.flip_shows_gl)
        self._update_pixel()
        self._update_fragments()
        self._update_grid()

        # The panels come after the renderers so that they show this frame's numbers; their edits
        # reach the renderers next frame.
        imgui.backends.opengl3_new_frame()
        imgui.backends.glfw_new_frame()
        imgui.new_frame()
        try:
            panels.draw(self)
        except Exception as e:  # a bug in a panel: say so, keep the frame going
            self.report_exception("panels", e)

        failed = self.reported_soft
        if self.screenshot_pending and failed is not None and failed.generation == self.session.generation:
            self.session.report("error", f"screenshot {self._screenshot} not written: {failed.error}")
            self._screenshot = None
        capture = self.screenshot_pending and self._screenshot_ready()

        # Normally straight to the window; a screenshot frame goes through our own framebuffer,
        # which is read back (the default framebuffer is not read) and then blitted to the window.
        target = self._window_framebuffer() if capture else self._screen_framebuffer()
        textures = {}
        if self.compositor.texture("soft") is not None:
            textures["soft"] = (self.compositor.texture("soft"), True)
        if self.gl_fbo is not None and self.gl_error is None:
            textures["gl"] = (self.gl_fbo.color_attachments[0], False)
        if self.compositor.texture("diff") is not None and self.comparison_gen == self.gl_gen:
            textures["diff"] = (self.compositor.texture("diff"), True)
        self.compositor.draw(target, self.framebuffer_size(), self.placements, textures, self.split)
        if capture:
            self._captured = self._capture_images(self._read_window())

        imgui.render()
        target.use()
        imgui.backends.opengl3_render_draw_data(imgui.get_draw_data())
        if capture:
            self._write_screenshot(self._read_window())
            self.ctx.copy_framebuffer(self._screen_framebuffer(), target)
        elif self.screenshot_pending and time.monotonic() - self._screenshot_t0 > SCREENSHOT_TIMEOUT:
            self.session.report("error", f"screenshot {self._screenshot}: the software frame did not arrive "
                                         f"within {SCREENSHOT_TIMEOUT:.0f} s")
            self._screenshot = None
        self._drain_gl_errors()
        self.glfw.swap_buffers(self.window)
        self.frame_index += 1
        self.ui_times.append(time.perf_counter() - t_start)

    def _screen_framebuffer(self):
        size = self.framebuffer_size()
        if self._screen is None or self._screen_size != size:
            self._screen = self.ctx.detect_framebuffer(0)
            self._screen_size = size
        return self._screen

    def report_exception(self, where: str, e: Exception) -> None:
        """An unexpected error: in the messages, and its traceback once on stderr."""
        text = f"{where}: {type(e).__name__}: {e}"
        if text != self._last_exception:
            self._last_exception = text
            print(f"softrender view: internal error in {where}:\n" + traceback.format_exc(), file=sys.stderr)
        self.session.report("error", text)

    def _update_pixel(self) -> None:
        x, y = self.cursor
        p = self.placement_at(x, y)
        if p is None or self.gl_fbo is None or self.gl_error:
            self.pixel = None
            return
        w, h = self.gl_fbo.size
        at = p.image_pixel(x, y, (w, h))
        if at is None:
            self.pixel = None
            return
        try:
            gl_px = read_gl_pixel(self.gl_fbo, at[0], at[1], h)
        except Exception:
            gl_px = None
        soft = self.shown_soft
        self.pixel = probe(at[0], at[1], soft, gl_px, stale=soft is None or soft.generation != self.gl_gen)

    # -- the fragments at the pixel (pixel inspector) ----------------------------------

    def _update_fragments(self) -> None:
        """Pick the pixel to list (the cursor rested on it), ask the worker for its fragments when it or the
        scene changed, take in a finished list. Never waits: the list shows when the worker has it."""
        s = self.session
        now = time.monotonic()
        p = self.pixel
        r = self.grid_window_rect
        if p is not None and r is not None and Rect(*r).contains(*self.cursor):
            p = None  # the cursor is on the grid window, not on the image under it
        if p is not None and not self.inspect_pinned:
            at = (p.col, p.row)
            if self._rest is None or self._rest[0] != at:
                self._rest = (at, now)
            elif now - self._rest[1] >= INSPECT_REST and self.inspect_at != at:
                self.inspect_at = at
                self.selected_fragment = 0
        elif p is None:
            self._rest = None
        w, h = s.scene.render.size
        if self.inspect_at is not None and not (0 <= self.inspect_at[0] < w and 0 <= self.inspect_at[1] < h):
            self.inspect_at = None  # the image shrank
        if self.inspect_at is not None and self.drag is None:  # not while dragging: once it stops
            token = (s.generation, *self.inspect_at)
            if token != self._frag_token:
                self._frag_token = token
                self.worker.submit_job("fragments", token,
                                       lambda sc=s.snapshot(), g=token[0], c=token[1], r=token[2]:
                                       fragments_job(sc, c, r, g))
        r = self.worker.result("fragments")
        if r is not None and r is not self._frag_seen:
            self._frag_seen = r
            if r.error:
                self.fragments_error = f"pixel inspector: {r.error}"
                s.report("error", self.fragments_error)
            else:
                self.fragments, self.fragments_error = r.value, None
                n = len(r.value.steps)
                self.selected_fragment = min(max(self.selected_fragment, 0), max(n - 1, 0))

    def fragments_current(self) -> bool:
        """The fragment list (or its error) is that of the pixel under the cursor in the current scene."""
        p = self.pixel
        if p is None or self.inspect_at != (p.col, p.row):
            return False
        token = (self.session.generation, p.col, p.row)
        r = self._frag_seen
        return r is not None and r.token == token

    # -- the blend grid --------------------------------------------------------------

    def start_grid(self, equation: str | None = None, cell=None) -> None:
        """Compute the blend grid of the current scene in a child process (cancelling one still running)."""
        if self.grid_job is not None:
            self.grid_job.cancel()
        self.grid_equation = equation or self.grid_equation
        self.grid_cell = tuple(cell) if cell else self.grid_cell
        try:
            self.grid_job = bgrid.GridJob(self.session.snapshot(), self.grid_equation, self.grid_cell,
                                          self.session.generation)
        except (OSError, ValueError, TypeError) as e:
            self.grid_job = None
            self.session.report("error", f"blend grid: {e}")
            return
        self.show_grid = True
        self.session.report("info", f"blend grid: computing 225 cells of {self.grid_cell[0]} x "
                                    f"{self.grid_cell[1]} ({self.grid_equation}) on both paths")

    def cancel_grid(self) -> None:
        if self.grid_job is not None and self.grid_job.state == "running":
            self.grid_job.cancel()
            self.session.report("info", "blend grid cancelled")

    def _update_grid(self) -> None:
        job = self.grid_job
        if job is None or not job.poll():
            return
        if job.state == "done":
            self.grid = job
            self.compositor.upload("grid", job.image)
            self.session.report("info", f"blend grid: {job.differing} of 225 cells differ between software and "
                                        f"OpenGL by more than 1/255 ({job.seconds:.1f} s)")
        else:
            self.session.report("error", f"blend grid failed: {job.error}")

    def click_grid(self, x: float, y: float) -> bool:
        """A click at grid-image pixel ``(x, y)``: set the scene's blend state to that cell's factor pair."""
        g = self.grid
        if g is None:
            self.session.report("warning", "no blend grid yet: compute one first")
            return False
        ij = bgrid.cell_at(x, y, g.cell)
        if ij is None:
            return False
        src, dst = bgrid.pair(*ij)
        notes = []

        def change(sc):
            notes[:] = bgrid.select_cell(sc, src, dst, g.equation)
        ok = self.session.edit(change, f"blend grid cell {src} / {dst}")
        if ok:
            self.session.report("info", f"blend: src {src}, dst {dst}, {g.equation}" +
                                ("".join(f"; {n}" for n in notes)))
        return ok

    # -- what the inspector, the blend panel and the grid show, for scripts ------------------

    def state_dump(self) -> dict:
        """The blend-related state the panels show, as plain values."""
        s = self.session
        sc = s.scene
        f = self.fragments
        out = {"generation": s.generation, "inspect_at": list(self.inspect_at) if self.inspect_at else None,
               "fragments": None, "fragments_error": self.fragments_error, "selected_fragment": None,
               "selected_equation": None, "soft_pixel": None,
               "blend": {"scene": blending.equation_lines(sc.render.blend), "object_index": None,
                         "object_override": None, "object": None},
               "grid": None}
        if f is not None:
            out["fragments"] = {"col": f.col, "row": f.row, "generation": f.generation, "opaque": list(f.opaque),
                                "final": list(f.final), "steps": f.rows()}
            if f.steps:
                k = min(self.selected_fragment, len(f.steps) - 1)
                out["selected_fragment"] = k
                out["selected_equation"] = list(f.steps[k].equation)
            soft = self.shown_soft
            if soft is not None and soft.image is not None and soft.generation == f.generation:
                out["soft_pixel"] = [int(v) for v in soft.image[f.row, f.col]]
        if sc.objects:
            i = min(s.selected_object, len(sc.objects) - 1)
            o = sc.objects[i]
            out["blend"].update(object_index=i, object_override=o.blend is not None,
                                object=blending.equation_lines(blending.effective_blend(sc, i)))
        job = self.grid_job
        if job is not None:
            g = self.grid
            cell = bgrid.current_cell(sc.render.blend, g.equation) if g is not None else None
            out["grid"] = {"state": job.state, "done": job.done, "total": bgrid.TOTAL, "error": job.error,
                           "equation": job.equation, "cell": list(job.cell),
                           "shape": list(g.image.shape) if g is not None else None,
                           "differing": g.differing if g is not None else None,
                           "selected": list(bgrid.pair(*cell)) if cell is not None else None,
                           "selected_equation": blending.equation_lines(sc.render.blend) if cell is not None
                           else None}
        return out

    def dump(self, path: str) -> None:
        """Write :meth:`state_dump` to ``path`` (JSON), the scene to ``PATH-scene.toml`` and the grid image
        (if any) to ``PATH-grid.png``."""
        from softrender import save_scene

        p = Path(path)
        stem = p.with_suffix("")
        try:
            p.parent.mkdir(parents=True, exist_ok=True)
            p.write_text(json.dumps(self.state_dump(), indent=1))
            scene_path = Path(f"{stem}-scene.toml")
            save_scene(scene_for_file(self.session.scene, scene_path), scene_path)
            if self.grid is not None:
                save_png(f"{stem}-grid.png", self.grid.image)
        except (OSError, TypeError, ValueError) as e:
            self.session.report("error", f"dump {path} failed: {e}")

    def _wait_until(self, predicate, what: str) -> None:
        self._script_until = (predicate, time.monotonic() + WAIT_TIMEOUT, what)

    def _capture_images(self, window_image: np.ndarray) -> dict:
        """The two images of a screenshot: cut from the window when shown side by side at a whole zoom,
        otherwise the frames themselves."""
        out = {}
        for p in self.placements:
            if p.source in ("soft", "gl") and self.layout == "side_by_side":
                img = crop(window_image, p)
                if img is not None:
                    out[p.source] = img
        out.setdefault("soft", self.shown_soft.image)
        if "gl" not in out:
            out["gl"] = self.gl_image()
        out["scene"] = self.shown_soft.scene
        return out

    def _write_screenshot(self, window_image: np.ndarray) -> None:
        paths = _screenshot_paths(self._screenshot)
        try:
            save_png(paths["window"], window_image)
            save_png(paths["soft"], self._captured["soft"])
            save_png(paths["gl"], self._captured["gl"])
            scene = scene_for_file(self._captured["scene"], paths["scene"])
            from softrender import save_scene
            save_scene(scene, paths["scene"])
            self.screenshots_written += [paths["window"], paths["soft"], paths["gl"], paths["scene"]]
            self.session.report("info", f"screenshot: {paths['window']} (+ -soft, -gl, -scene.toml)")
        except (OSError, ValueError, TypeError) as e:
            self.session.report("error", f"screenshot {paths['window']} failed: {e}")
        self._screenshot = None
        self._captured = None

    # -- the loop ------------------------------------------------------------

    def _idle(self) -> bool:
        return (self.drag is None and not self.worker.busy and not self.script and not self.screenshot_pending
                and not (self.layout == "flip" and self.flip_auto))
        # (a running blend grid or a resting cursor need no more than the idle rate: 20 frames a second
        # show the progress and start the inspector in time, and leave the cores to the grid's process)

    def loop(self, frames: int | None = None, screenshot: str | None = None) -> int:
        """Run until the window closes (interactive) or ``frames`` frames and the script are done; the exit status."""
        glfw = self.glfw
        final_requested = False
        failures = 0
        # Scripted runs: a watchdog, reset by progress (a frame of the N, a script action, a screenshot).
        stalled_since, progress = time.monotonic(), None
        while not glfw.window_should_close(self.window) and not self.quit:
            if self.interactive:
                # At most MAX_FPS frames a second (Xvfb has no vsync), and fewer while nothing moves:
                # the spare time goes to the software worker and llvmpipe.
                spent = self.ui_times[-1] if self.ui_times else 0.0
                glfw.wait_events_timeout(0.05 if self._idle() else max(1.0 / MAX_FPS - spent, 0.0005))
            else:
                glfw.poll_events()
            try:
                self.frame()
                failures = 0
            except Exception as e:  # never crash on a bug in one frame; give up only if every frame fails
                failures += 1
                self.report_exception("frame", e)
                try:
                    self.imgui.end_frame()  # close the imgui frame the failure left open, if any
                except Exception:
                    pass
                if failures >= 50:
                    print("softrender view: giving up after 50 failed frames in a row", file=sys.stderr)
                    return 1
            if frames is None:
                continue
            if self.screenshot_pending and not self._screenshot_ready():
                # scripted: let the worker finish instead of spinning (the interactive loop never waits)
                self.worker.wait_for(self.session.generation, 0.02)
            if self._script_until is not None:
                time.sleep(0.05)  # scripted wait: leave the cores to the worker and the grid process
            done = (self.frame_index >= frames and not self.script and self._script_wait == 0
                    and self._script_until is None)
            if done and screenshot and not final_requested:
                self.request_screenshot(screenshot)
                final_requested = True
                continue
            if done and not self.screenshot_pending:
                break
            now_progress = (min(self.frame_index, frames), len(self.script), self._script_wait,
                            len(self.screenshots_written), self._screenshot,
                            self.grid_job.done if self.grid_job is not None else None)
            if now_progress != progress:
                progress, stalled_since = now_progress, time.monotonic()
            elif time.monotonic() - stalled_since > SCREENSHOT_TIMEOUT + 10:
                print(f"softrender view: gave up: no progress for {SCREENSHOT_TIMEOUT + 10:.0f} s", file=sys.stderr)
                return 1
        if screenshot and not any(Path(p) == _screenshot_paths(screenshot)["window"]
                                  for p in self.screenshots_written):
            print(f"softrender view: no screenshot written to {screenshot}", file=sys.stderr)
            return 1
        return 0


def run(scene_path: str | None, frames: int | None = None, screenshot: str | None = None, size=None, *,
        window_size=None, script=None) -> int:
    """Open the viewer on ``scene_path`` (None: ``scenes/default.toml``); the exit status.

    Parameters
    ----------
    scene_path : str or None
    frames : int or None, render this many frames and exit (None: until the window closes)
    screenshot : str or None, after the frames, write the window to this PNG, the two images to
        ``OUT-soft.png`` and ``OUT-gl.png`` and the scene they show to ``OUT-scene.toml``
    size : (width, height) or None, overrides the scene's render size
    window_size : (width, height) or None, the window's size
    script : list of actions or None, run one per frame before the screenshot (see :meth:`App.step_script`)

    Returns
    -------
    0 on success, 1 when a requested screenshot could not be written, 2 without a display.
    """
    if not has_display():
        print(NO_DISPLAY, file=sys.stderr)
        return 2
    if screenshot and frames is None:
        frames = 2
    session = Session.open_initial(scene_path)
    if size is not None:
        session.scene = session.scene.with_size(*size)
    for m in session.messages:
        if m.level == "error":
            print(f"softrender view: {m.text}", file=sys.stderr)
    n_startup = len(session.messages)
    try:
        app = App(session, window_size=window_size, interactive=frames is None)
    except NoDisplay as e:
        print(f"{NO_DISPLAY} ({e})", file=sys.stderr)
        return 2
    except Exception as e:  # no EGL, no GL 3.3, a broken imgui: one line, no traceback
        print(f"softrender view: cannot open the viewer window: {type(e).__name__}: {e}", file=sys.stderr)
        return 2
    try:
        app.script.extend(script or ())
        status = app.loop(frames, screenshot)
        if frames is not None:  # scripted: the errors the interface showed, once each, for the log
            for text in dict.fromkeys(m.text for m in session.messages[n_startup:] if m.level == "error"):
                print(f"softrender view: {text}", file=sys.stderr)
        return status
    finally:
        app.close()
