"""The viewer's window and frame loop: small; the state is data, the behaviour is in the controllers.

One GLFW window whose OpenGL 3.3 core context is created through EGL
(``CONTEXT_CREATION_API = EGL_CONTEXT_API``: an EGL headless context and a GLX
window in one process can kill it), one moderngl context on it, Dear ImGui
through imgui-bundle's own C++ GLFW and OpenGL3 backends.

:class:`App` holds the session (:class:`viewer.state.Session`, the scene), the
view state (:class:`viewer.view.ViewState`, plain data) and one controller per
concern (:mod:`viewer.controllers`): ``camera`` (drags, wheel, movement keys),
``objects`` (a click picks an object, Ctrl + drags and Shift + wheel move it),
``renderers`` (the software worker and glref), ``shots`` (screenshots),
``inspector``, ``grid`` (the blend grid) and ``script`` (scripted actions, a
table of handlers). GLFW's callbacks turn input into calls on them.

A frame::

    events (mouse and keys edit the session) -> file watch -> script step -> one camera edit for the drag
    -> scene changed? submit a snapshot to the software worker; draw it with glref into the GL framebuffer
    -> a new software frame finished? upload it; else both at the same generation? compare, heat map
    (a new frame goes on screen first, compared at the next frame; interactive: the comparison runs on a
    thread of its own and its result is taken in at a later frame)
    -> panels (imgui widgets edit the session and the view, and record intents) -> a panel's edit to the
    software worker (it starts now, not a frame later) -> the overlay (the selection's outline, the axes, the
    lights: imgui lines over the images) -> the intents run -> their edits to the software worker
    -> (interactive) a software frame finished meanwhile is taken in, and a drag's newest motion goes to the
    worker if it is free -> compositor draws the layout -> (screenshot: cut out the images) -> imgui draws over it
    -> (screenshot: the window) -> swap

A frame is drawn straight into the window, except a screenshot frame: that one
goes into the viewer's own framebuffer, which is read back and then blitted to
the window (reading the default framebuffer leaves a GL error pending).

Scripts (tests, ``--frames``) drive the same code paths as the mouse and the
keys: one action per frame, see :mod:`viewer.controllers.script`.

The interactive loop draws a frame only when something changed: input (and
a few frames after it, for imgui's hover and click states), a finished
software frame or job (the worker posts an empty event to wake the loop), a
changed scene (an edit, a reloaded file), a GL redraw the drag throttle held
back, an animation (the automatic flip), a running blend grid or a slow
software frame (their progress, twice a second), the cursor coming to rest
(the inspector). Otherwise it sleeps in ``glfw.wait_events_timeout``, waking
four times a second to watch the scene file. A drag's motion becomes a
camera edit only when the software worker can take it, so the software half
is never more than one edit behind (see :mod:`viewer.controllers.renderers`).
"""

from __future__ import annotations

import ctypes
import os
import sys
import time
import traceback
from pathlib import Path

import numpy as np

from softrender import SceneError

from . import overlay, zoom
from .compositor import LAYOUTS, Compositor, Rect, pane_size, place
from .controllers import keyboard, unsaved
from .controllers.camera import CameraController
from .controllers.grid import GridController
from .controllers.inspector import Inspector
from .controllers.objects import ObjectController
from .controllers.renderers import Renderers
from .controllers.screenshot import SCREENSHOT_TIMEOUT, Screenshots, screenshot_paths
from .controllers.script import ScriptRunner, run_action
from .state import Session
from .view import SIDEBAR_W, STATUS_H, UNSAVED_MARK, ViewState
from .worker import SoftWorker

MAX_FPS = 60.0
INPUT_FRAMES = 3      # frames drawn after an input event (imgui settles hover, press and release states)
FILE_POLL = 0.25      # seconds between looks at the scene file while idle
PROGRESS_EVERY = 0.5  # seconds between redraws that only show progress (blend grid, a slow software frame)
NO_DISPLAY = ("softrender view: no display (DISPLAY and WAYLAND_DISPLAY are unset or no window system answered); "
              "compare without one with `softrender compare SCENE`, or render the viewer to a PNG with "
              "`xvfb-run -a softrender view SCENE --frames N --screenshot OUT.png`")
KEY_NAMES = ("W", "A", "S", "D", "Q", "E", "C", "O", "L", "R", "P", "TAB", "SPACE", "LEFT_BRACKET",
             "RIGHT_BRACKET", "F1", "F2", "F5", "F12", "ESCAPE", "1", "2", "3", "4", "5", "6", "Z", "Y", "F", "0", "EQUAL",
             "MINUS", "KP_ADD", "KP_SUBTRACT", "G", "DELETE")
# The interface thread hands the GIL back and forth with the software worker (numba's kernels run without it,
# their Python glue with it). Each of the interface's calls that release it (GLFW through ctypes, the swap)
# waits for the worker's next switch to get it back: at Python's default of 5 ms a frame lost 8 to 13 ms so.
SWITCH_INTERVAL = 0.0005
UI_SCALE_ENV = "SOFTRENDER_UI_SCALE"   # overrides the window's content scale (HiDPI; tests fake one with it)


class NoDisplay(RuntimeError):
    """No window system to open a window on."""


def has_display() -> bool:
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def content_scale(glfw, window) -> float:
    """The interface scale: :data:`UI_SCALE_ENV` if set, else the window's content scale (1 on a plain screen)."""
    text = os.environ.get(UI_SCALE_ENV, "").strip()
    if text:
        try:
            value = float(text)
        except ValueError:
            value = 0.0
        if 0.5 <= value <= 4.0:
            return value
        print(f"softrender view: {UI_SCALE_ENV}={text!r} is not a scale from 0.5 to 4: ignored", file=sys.stderr)
    try:
        xs, ys = glfw.get_window_content_scale(window)
        return min(max(float(max(xs, ys)), 0.5), 4.0)
    except Exception:
        return 1.0


def monitor_scale(glfw, monitor) -> float:
    """The content scale a window opened on ``monitor`` will have: :data:`UI_SCALE_ENV` if set, else the
    monitor's (1 on a plain screen)."""
    text = os.environ.get(UI_SCALE_ENV, "").strip()
    if text:
        try:
            value = float(text)
        except ValueError:
            value = 0.0
        if 0.5 <= value <= 4.0:
            return value
    try:
        xs, ys = glfw.get_monitor_content_scale(monitor)
        return min(max(float(max(xs, ys)), 0.5), 4.0)
    except Exception:
        return 1.0


def window_title(session) -> str:
    name = Path(session.path or session.origin).name if (session.path or session.origin) else "built-in scene"
    return f"softrender view - {UNSAVED_MARK if session.dirty else ''}{name}"


class WidgetDrag:
    """A panel widget held across frames that keeps editing the scene (a slider dragged) is a drag, as an
    orbit is: its frames may be reduced, and the full-size frame follows the release.

    The edit of the frame a widget is pressed in (a click on a slider: the value jumps there) comes while
    no widget was held yet: it renders at full size, so a click shows at full size at once. Only the edits
    made while the widget is held from an earlier frame make it a drag.

    While it is a drag, the pointer's motion draws a frame (in which the slider edits) only when the worker
    can take the edit, as an orbit's motion does: the software half stays within one edit of the slider.
    """

    def __init__(self):
        self.edits = 0
        self.motion = False  # the pointer moved since the last frame, while a drag

    def update(self, held: bool, edited: bool) -> None:
        """After the panels of a frame: ``held``, a widget was held from the last frame; ``edited``, the
        panels changed the scene."""
        self.edits = (self.edits + int(edited)) if held else 0
        self.motion = False

    @property
    def dragging(self) -> bool:
        return self.edits > 0


class App:
    """The viewer: a window, the session, the view state and the controllers.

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

        self.glfw, self.imgui = glfw, imgui
        self._switch_interval = sys.getswitchinterval()
        if interactive:
            sys.setswitchinterval(SWITCH_INTERVAL)
        self.session = session
        self.view = ViewState()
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
            self.view.title = window_title(session)
            self.window = glfw.create_window(int(w), int(h), self.view.title, None, None)
            if not self.window:
                raise NoDisplay(f"cannot create an OpenGL 3.3 window through EGL: {self._glfw_error}")
        except Exception:
            glfw.terminate()
            raise
        glfw.make_context_current(self.window)
        glfw.swap_interval(1 if interactive else 0)
        self.ctx = moderngl.create_context(require=330)

        # Our callbacks first: imgui's backend chains to the ones installed before it.
        glfw.set_mouse_button_callback(self.window, self.on_mouse_button)
        glfw.set_cursor_pos_callback(self.window, self.on_cursor_pos)
        glfw.set_scroll_callback(self.window, self.on_scroll)
        glfw.set_key_callback(self.window, self.on_key)
        glfw.set_drop_callback(self.window, self.on_drop)
        glfw.set_window_close_callback(self.window, self.on_close)
        for setter in (glfw.set_char_callback, glfw.set_cursor_enter_callback, glfw.set_window_focus_callback):
            setter(self.window, lambda *a: self.touch())
        imgui.create_context()
        io = imgui.get_io()
        io.set_ini_filename("")
        # A panel that raises must not take the window down: imgui closes what it left open.
        io.config_error_recovery = True
        io.config_error_recovery_enable_assert = False
        io.config_error_recovery_enable_tooltip = False
        self._apply_scale()
        # the window moved to a screen of another scale: applied at the next frame
        glfw.set_window_content_scale_callback(self.window, lambda *a: (setattr(self, "_scale_changed", True),
                                                                         self.touch()))
        imgui.backends.glfw_init_for_opengl(ctypes.cast(self.window, ctypes.c_void_p).value, True)
        imgui.backends.opengl3_init("#version 330")
        self._key_names = {getattr(glfw, f"KEY_{n}"): n for n in KEY_NAMES}
        glfw.set_window_refresh_callback(self.window, lambda *a: self.touch())
        glfw.set_framebuffer_size_callback(self.window, self._on_resize)
        glfw.set_window_size_callback(self.window, self._on_resize)

        self.compositor = Compositor(self.ctx)
        self.worker = SoftWorker(on_done=glfw.post_empty_event)  # wakes the loop when a frame is done
        v = self.view
        self.camera = CameraController(session, v)
        self.objects = ObjectController(session, v)
        self.camera.on_click = self.objects.click   # a left click on an image picks the object there
        # interactive: the comparisons of the two halves on a thread of their own (numpy only; see Renderers).
        # Normal priority: a lowered one would hold the GIL while the scheduler keeps it waiting.
        self.comparer = SoftWorker(on_done=glfw.post_empty_event) if interactive else None
        self.renderers = Renderers(self.ctx, session, v, self.worker, self.compositor, interactive, self.comparer)
        self.shots = Screenshots(session, v)
        self.inspector = Inspector(session, v, self.worker)
        self.grid = GridController(session, v, self.compositor)
        self.script = ScriptRunner(self)

        self._fb_size = None
        self._screen = None
        self._window_fbo = None
        self._last_frame_t = None
        self._last_exception = None
        self._input_frames = INPUT_FRAMES   # frames still to draw for input (and the first frames)
        self._drawn = None                  # what the last frame showed (see _drawn_state)
        self._last_progress_t = 0.0
        self.widget_drag = WidgetDrag()     # a slider dragged: its edits are a drag (reduced frames)
        self.driver = None                  # the --bench driver: feeds input, measures (viewer.bench)
        self.frame_hook = None              # called after each frame (the bench counts frames)

    @property
    def dragging(self) -> bool:
        """A drag lasts: the mouse on the images (camera, object) or a widget held that keeps editing."""
        return self.camera.dragging or self.objects.dragging or self.widget_drag.dragging

    # -- setup ---------------------------------------------------------------

    def _default_window_size(self):
        """The window's size before it exists: the images side by side at 1:1 beside the panel, times the
        monitor's content scale, within the screen's work area.

        On a HiDPI screen (content scale 2: 192 dpi on X11, 200 % on Windows) the interface is drawn at that
        scale (:meth:`_apply_scale`), so the window grows with it: at scale k, k times the size it has on a
        plain screen, images included, never past 95 % x 92 % of the work area (the screen less the task
        bars). Where screen coordinates are already scaled points (macOS) the factor is 1: the framebuffer
        carries the scale. :data:`UI_SCALE_ENV` overrides the monitor's scale, as it does the interface's.
        """
        glfw = self.glfw
        w, h = self.session.scene.render.size
        k = 1.0
        monitor = None
        try:
            monitor = glfw.get_primary_monitor()
            if sys.platform != "darwin":
                k = monitor_scale(glfw, monitor)
        except Exception:
            pass
        want_w = k * (SIDEBAR_W + 2 * w + 32)
        want_h = k * (h + STATUS_H + 48)
        max_w, max_h = 1600, 900
        try:
            _, _, aw, ah = glfw.get_monitor_workarea(monitor)
            if aw <= 0 or ah <= 0:
                raise ValueError("no work area")
        except Exception:
            try:
                mode = glfw.get_video_mode(monitor)
                aw, ah = mode.size.width, mode.size.height
            except Exception:
                aw, ah = None, None
        if aw is not None:
            max_w, max_h = int(aw * 0.95), int(ah * 0.92)
        out_w = max(min(want_w, max_w), min(1000 * k, max_w))
        out_h = max(min(want_h, max_h), min(640 * k, max_h))
        return int(round(out_w)), int(round(out_h))

    def _apply_scale(self) -> None:
        """Honour the content scale: the layout's sizes (framebuffer pixels) and imgui's fonts and sizes.

        imgui works in screen coordinates; where the framebuffer has more pixels
        than the window has screen coordinates (``pixel_ratio`` > 1, macOS) the
        backend already draws at that ratio, so imgui scales by what is left:
        ``content scale / pixel ratio``.
        """
        self._query_sizes()
        v, imgui = self.view, self.imgui
        v.ui_scale = content_scale(self.glfw, self.window)
        k = v.ui_scale / max(v.pixel_ratio, 1e-6)
        style = imgui.Style()  # from the defaults each time: scale_all_sizes multiplies what is there
        imgui.style_colors_dark(style)
        if abs(k - 1.0) > 1e-6:
            style.scale_all_sizes(k)
            style.font_scale_dpi = k
        imgui.get_current_context().style = style
        self._scale_changed = False

    def close(self) -> None:
        if self.view.grid.job is not None:
            self.view.grid.job.cancel()
        self.worker.close()
        if self.comparer is not None:
            self.comparer.close()
        imgui, glfw = self.imgui, self.glfw
        try:
            imgui.backends.opengl3_shutdown()
            imgui.backends.glfw_shutdown()
            imgui.destroy_context()
        except Exception:
            pass
        glfw.destroy_window(self.window)
        glfw.terminate()
        sys.setswitchinterval(self._switch_interval)

    # -- geometry ------------------------------------------------------------

    def _on_resize(self, *args) -> None:
        self._fb_size = None  # asked again at the next frame
        self.touch()

    def _query_sizes(self) -> None:
        """Ask the window system for the sizes (each query is a round trip to the X server): at the first
        frame and after a resize, which GLFW reports through callbacks."""
        fw, fh = self.glfw.get_framebuffer_size(self.window)
        ww, _ = self.glfw.get_window_size(self.window)
        self._fb_size = (max(int(fw), 1), max(int(fh), 1))
        self.view.pixel_ratio = fw / ww if ww else 1.0

    def framebuffer_size(self) -> tuple[int, int]:
        if self._fb_size is None:
            self._query_sizes()
        return self._fb_size

    def view_rect(self) -> Rect:
        fw, fh = self.framebuffer_size()
        left = int(round(self.view.sidebar_width))
        return Rect(left, 0, max(fw - left, 1), max(fh - int(round(self.view.status_height)), 1))

    # -- input: GLFW callbacks (screen coordinates) -> controllers (framebuffer pixels) --

    def _imgui_wants_mouse(self) -> bool:
        return self.imgui.get_io().want_capture_mouse

    def touch(self) -> None:
        """Input arrived: draw the next few frames."""
        self._input_frames = INPUT_FRAMES

    def on_mouse_button(self, window, button, action, mods):
        self.touch()
        glfw = self.glfw
        names = {glfw.MOUSE_BUTTON_LEFT: "left", glfw.MOUSE_BUTTON_RIGHT: "right", glfw.MOUSE_BUTTON_MIDDLE: "middle"}
        if button not in names:
            return
        if action == glfw.PRESS and self._imgui_wants_mouse():
            return
        x, y = glfw.get_cursor_pos(window)
        r = self.view.pixel_ratio
        if self.objects.mouse_button(names[button], action == glfw.PRESS, x * r, y * r,
                                     ctrl=bool(mods & glfw.MOD_CONTROL)):
            return  # a Ctrl drag moves the selected object
        # Space held: a left drag pans the images, as the middle drag does (GLFW's key state: the X server's)
        space = action == glfw.PRESS and glfw.get_key(window, glfw.KEY_SPACE) == glfw.PRESS
        self.camera.mouse_button(names[button], action == glfw.PRESS, x * r, y * r, space=space)

    def on_cursor_pos(self, window, x, y):
        if self.widget_drag.dragging:
            self.widget_drag.motion = True  # (a slider's motion draws when the worker can take the edit)
        elif not self.camera.dragging or self.camera.drag[0] in ("wipe", "image"):
            self.touch()  # (a drag's motion draws when the worker takes it: see wants_frame)
        r = self.view.pixel_ratio
        self.objects.cursor_moved(x * r, y * r)
        self.camera.cursor_moved(x * r, y * r)

    def on_scroll(self, window, dx, dy):
        self.touch()
        if self._imgui_wants_mouse():
            return
        glfw = self.glfw
        if any(glfw.get_key(window, k) == glfw.PRESS for k in (glfw.KEY_LEFT_CONTROL, glfw.KEY_RIGHT_CONTROL)):
            zoom.zoom_by(self.view, 1 if dy > 0 else -1, self.view.cursor)  # Ctrl + wheel: the images
        elif any(glfw.get_key(window, k) == glfw.PRESS for k in (glfw.KEY_LEFT_SHIFT, glfw.KEY_RIGHT_SHIFT)):
            self.objects.scrolled(dy)  # Shift + wheel scales the selected object
        else:
            self.camera.scrolled(dy)

    def on_key(self, window, key, scancode, action, mods):
        self.touch()
        glfw = self.glfw
        if action not in (glfw.PRESS, glfw.REPEAT) or self.imgui.get_io().want_capture_keyboard:
            return
        name = self._key_names.get(key)
        if name == "SPACE" and action == glfw.REPEAT:
            return  # a held Space is the pan modifier (Space + left drag), not a stream of flips
        if name is not None:
            keyboard.press(self, name, shift=bool(mods & glfw.MOD_SHIFT), ctrl=bool(mods & glfw.MOD_CONTROL))

    def on_drop(self, window, paths):
        self.touch()
        if paths:
            unsaved.request(self, "open", paths[0])

    def on_close(self, window):
        """The window's close button: with unsaved edits, ask first (Save / Discard / Cancel)."""
        self.touch()
        if self.session.dirty:
            self.glfw.set_window_should_close(window, False)
            unsaved.request(self, "quit")

    # -- commands ------------------------------------------------------------

    def set_layout(self, layout: str) -> None:
        if layout not in LAYOUTS:
            self.session.report("error", f"unknown layout {layout!r}; valid: {', '.join(LAYOUTS)}")
            return
        self.view.layout = layout

    # -- the frame -----------------------------------------------------------

    def _window_framebuffer(self):
        size = self.framebuffer_size()
        if self._window_fbo is None or self._window_fbo.size != size:
            if self._window_fbo is not None:
                self._window_fbo.color_attachments[0].release()
                self._window_fbo.release()
            self._window_fbo = self.ctx.framebuffer(color_attachments=[self.ctx.texture(size, 4)])
        return self._window_fbo

    def _read_window(self) -> np.ndarray:
        fbo = self._window_fbo
        w, h = fbo.size
        return np.frombuffer(fbo.read(components=4, alignment=1), np.uint8).reshape(h, w, 4)[::-1].copy()

    def _screen_framebuffer(self):
        size = self.framebuffer_size()
        if self._screen is None or self._screen_size != size:
            self._screen = self.ctx.detect_framebuffer(0)
            self._screen_size = size
        return self._screen

    def frame(self) -> None:
        """One frame: see the module docstring."""
        imgui, v, s = self.imgui, self.view, self.session
        from . import panels

        t_start = time.perf_counter()
        if self._last_frame_t is not None:
            v.shown.ui_intervals.append(t_start - self._last_frame_t)
        self._last_frame_t = t_start
        if self._fb_size is None:
            self._query_sizes()
        if self._scale_changed:
            self._apply_scale()

        s.poll_file()
        self.script.step()
        if not self.interactive or self.renderers.can_take_edit():
            self.camera.apply_drag()  # else the motion waits for the worker (at most one edit behind)
            self.objects.apply_drag()

        self._follow_window()
        self.renderers.update(urgent=self.shots.pending, dragging=self.dragging)
        if v.layout == "flip" and v.flip_auto and v.frame_index % max(v.flip_every, 1) == 0 and v.frame_index:
            v.flip_shows_gl = not v.flip_shows_gl
        v.placements = place(v.layout, self.view_rect(), v.rendered(s.scene).render.size, v.flip_shows_gl,
                             v.zoom, v.center, v.ui_scale)
        self.inspector.update_pixel(self.renderers.gl_full_fbo(), v.shown.gl_error)
        self.inspector.update_fragments(self.camera.dragging)
        self.grid.update()

        # The panels come after the renderers so that they show this frame's numbers; their edits
        # reach the renderers next frame, their intents run right after them.
        imgui.backends.opengl3_new_frame()
        imgui.backends.glfw_new_frame()
        imgui.new_frame()
        # a widget held since the last frame (a slider being dragged): its edits merge into one undo step
        s.merging = imgui.is_any_item_active()
        generation = s.generation
        try:
            panels.draw(s, v)
        except Exception as e:  # a bug in a panel: say so, keep the frame going
            self.report_exception("panels", e)
        finally:
            # (a text field holds the keyboard as long as it has focus: typing is no drag)
            self.widget_drag.update(s.merging and not keyboard.text_field_focused(imgui), s.generation != generation)
            s.merging = False
        # a panel's edit (a slider) to the worker at once: the overlay and the intents take tens of ms
        self.renderers.submit(urgent=self.shots.pending, dragging=self.dragging)
        try:  # the outline, the axes and the lights over the images (never in the compared images)
            overlay.draw(v.edit.overlay, s, v, v.pixel_ratio)
        except Exception as e:
            self.report_exception("overlay", e)
        intents, v.intents = v.intents, []
        for action in intents:
            try:
                run_action(self, action)
            except Exception as e:
                self.report_exception(f"panel action {action[0]}", e)
        # a panel's edit to the worker now, not at the next frame's update (a slider's latency)
        self.renderers.submit(urgent=self.shots.pending, dragging=self.dragging)
        if window_title(s) != v.title:
            v.title = window_title(s)
            self.glfw.set_window_title(self.window, v.title)

        if self.interactive:
            self._late_take()
        self.shots.check_failed(self.renderers.reported)
        capture = self.shots.ready(self.renderers)

        # Normally straight to the window; a screenshot frame goes through our own framebuffer,
        # which is read back (the default framebuffer is not read) and then blitted to the window.
        target = self._window_framebuffer() if capture else self._screen_framebuffer()
        self.compositor.draw(target, self.framebuffer_size(), v.placements, self.renderers.textures(), v.split,
                             v.panel_backgrounds)
        if capture:
            self.shots.capture(self._read_window(), self.renderers.gl_image)
        inspected = v.inspected()
        if inspected is not None:  # over the images, after the screenshot cut them out
            self.compositor.draw_inspected(target, self.framebuffer_size(), v.placements, self.renderers.textures(),
                                           inspected, v.split, v.ui_scale)

        imgui.render()
        target.use()
        imgui.backends.opengl3_render_draw_data(imgui.get_draw_data())
        if capture:
            self.shots.write(self._read_window())
            self.ctx.copy_framebuffer(self._screen_framebuffer(), target)
        else:
            self.shots.check_timeout()
        self.renderers.drain_gl_errors()
        self.glfw.swap_buffers(self.window)
        v.frame_index += 1
        v.shown.ui_times.append(time.perf_counter() - t_start)
        self._input_frames = max(self._input_frames - 1, 0)
        self._drawn = self._drawn_state()
        if self.frame_hook is not None:
            self.frame_hook(self)

    def _late_take(self) -> None:
        """Just before the compositor draws: a software frame finished during this frame goes on screen now,
        and while a drag lasts its motion so far goes to the worker if it has become free.

        The worker would otherwise wait for the next frame's start (measured under Xvfb on 2 cores: a frame
        of the interface took 60 to 120 ms, the worker stood idle a median 57 ms after each drag frame).
        The frame then shows software frame g with the session at g + 1: one edit behind, as at the start.
        """
        r = self.renderers
        dragging = self.dragging
        if dragging and r.can_take_edit():
            # the motion since the frame's start (the events' callbacks only record input here; a key's
            # action that changes the view shows at the next frame)
            self.glfw.poll_events()
        r.take_frame()
        if (self.camera.motion_pending or self.objects.motion_pending) and r.can_take_edit():
            self.camera.apply_drag()
            self.objects.apply_drag()
            r.submit(urgent=self.shots.pending, dragging=dragging)

    def _follow_window(self) -> None:
        """While the render size follows the window, render at the pane's pixel size (a new size: a new render)."""
        v = self.view
        size = pane_size(v.layout, self.view_rect(), v.ui_scale) if v.follow_window else None
        if size != v.render_size:
            v.render_size = size
            self.session.view_changed()

    def report_exception(self, where: str, e: Exception) -> None:
        """An unexpected error: in the messages, and its traceback once on stderr."""
        text = f"{where}: {type(e).__name__}: {e}"
        if text != self._last_exception:
            self._last_exception = text
            print(f"softrender view: internal error in {where}:\n" + traceback.format_exc(), file=sys.stderr)
        self.session.report("error", text)

    # -- the loop ------------------------------------------------------------

    def _drawn_state(self) -> tuple:
        """What a frame shows that can change without input: when it differs from the last frame's, draw."""
        v = self.view
        return (self.session.generation, v.shown.soft, self.worker.latest, self.worker.result("fragments"),
                self.comparer.result("compare") if self.comparer is not None else None,
                v.shown.gl_generation, self.grid.progress(), v.shown.soft_busy is not None,
                v.inspector.inspect_at, len(self.session.messages), v.zoom, v.center, v.follow_window,
                v.sidebar_w, v.show_sidebar)

    def wants_frame(self, now: float) -> bool:
        """Something changed since the last frame, or an animation or a progress display is due."""
        v, r = self.view, self.renderers
        if self._input_frames > 0 or self.script.busy or self.shots.pending:
            return True
        if (self.camera.motion_pending or self.objects.motion_pending or self.widget_drag.motion) \
                and r.can_take_edit():
            return True
        if v.layout == "flip" and v.flip_auto:
            return True  # an animation
        if self._drawn_state() != self._drawn or self.session.generation != r.submitted \
                or r.needs_refine(self.dragging) or r.comparison_due():
            return True
        if v.shown.gl_generation != self.session.generation and now >= r.gl_due_at(self.dragging):
            return True  # the GL redraw that the drag throttle (or the software frame) held back
        rest = self.inspector.rest_deadline()
        if rest is not None and time.monotonic() >= rest:
            return True
        if (self.grid.running or r.busy_status() is not None) and now - self._last_progress_t >= PROGRESS_EVERY:
            self._last_progress_t = now
            return True
        return False

    def _sleep_for(self, now: float) -> float:
        """How long the loop may wait for events before it must look again."""
        deadlines = [FILE_POLL]
        if self.view.shown.gl_generation != self.session.generation:
            deadlines.append(self.renderers.gl_due_at(self.dragging) - now)
        rest = self.inspector.rest_deadline()
        if rest is not None:
            deadlines.append(rest - time.monotonic())
        if self.grid.running or self.worker.frame_pending:
            deadlines.append(PROGRESS_EVERY)
        if self.driver is not None:
            deadlines.append(self.driver.next_time - now)
        return max(min(deadlines), 0.0)

    def _wait(self) -> None:
        """Interactive: sleep until there is something to draw, and not more often than ``MAX_FPS``."""
        glfw = self.glfw
        while not glfw.window_should_close(self.window) and not self.view.quit:
            now = time.perf_counter()
            if self.driver is not None:
                self.driver.tick(self, now)
            self.session.poll_file(interval=FILE_POLL)
            if self.wants_frame(now):
                gap = (self._last_frame_t or 0.0) + 1.0 / MAX_FPS - now
                if gap > 0:
                    glfw.wait_events_timeout(gap)  # events arriving meanwhile are taken in, then we draw
                else:
                    glfw.poll_events()
                return
            glfw.wait_events_timeout(max(self._sleep_for(now), 0.001))

    def loop(self, frames: int | None = None, screenshot: str | None = None) -> int:
        """Run until the window closes (interactive) or ``frames`` frames and the script are done; the exit status."""
        glfw = self.glfw
        final_requested = False
        failures = 0
        # Scripted runs: a watchdog, reset by progress (a frame of the N, a script action, a screenshot).
        stalled_since, progress = time.monotonic(), None
        while not glfw.window_should_close(self.window) and not self.view.quit:
            if self.interactive:
                self._wait()
                if glfw.window_should_close(self.window) or self.view.quit:
                    break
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
            if self.shots.pending and not self.renderers.current():
                # scripted: let the worker finish instead of spinning (the interactive loop never waits)
                self.worker.wait_for(self.session.generation, 0.02)
            if self.script.until is not None:
                time.sleep(0.05)  # scripted wait: leave the cores to the worker and the grid process
            done = (self.view.frame_index >= frames and not self.script.busy)
            if done and screenshot and not final_requested:
                self.shots.request(screenshot)
                final_requested = True
                continue
            if done and not self.shots.pending:
                break
            job = self.view.grid.job
            now_progress = (min(self.view.frame_index, frames), len(self.script.queue), self.script.frames_to_wait,
                            len(self.shots.written), self.shots.path, job.done if job is not None else None)
            if now_progress != progress:
                progress, stalled_since = now_progress, time.monotonic()
            elif time.monotonic() - stalled_since > SCREENSHOT_TIMEOUT + 10:
                print(f"softrender view: gave up: no progress for {SCREENSHOT_TIMEOUT + 10:.0f} s", file=sys.stderr)
                return 1
        if screenshot and not any(Path(p) == screenshot_paths(screenshot)["window"] for p in self.shots.written):
            print(f"softrender view: no screenshot written to {screenshot}", file=sys.stderr)
            return 1
        return 0


def run(scene_path: str | None, frames: int | None = None, screenshot: str | None = None, size=None, *,
        window_size=None, script=None, bench: float | None = None) -> int:
    """Open the viewer on ``scene_path`` (None: ``scenes/default.toml``); the exit status.

    Parameters
    ----------
    scene_path : str or None
    frames : int or None, render this many frames and exit (None: until the window closes)
    screenshot : str or None, after the frames, write the window to this PNG, the two images to
        ``OUT-soft.png`` and ``OUT-gl.png`` and the scene they show to ``OUT-scene.toml``
    size : (width, height) or None, overrides the scene's render size
    window_size : (width, height) or None, the window's size
    script : list of actions or None, run one per frame before the screenshot (see :mod:`viewer.controllers.script`)
    bench : float or None, run the interactive loop with a scripted orbit drag of this many seconds and a
        slider change, then print one JSON line of figures (see :mod:`viewer.bench`)

    Returns
    -------
    0 on success, 1 when a requested screenshot could not be written (or the bench could not measure),
    2 without a display, or for a file that is not a scene (``.toml``) and does not load (a model that
    fails, a file that is neither a scene nor a mesh: one line on stderr).
    """
    t_launch = time.perf_counter()
    if not has_display():
        print(NO_DISPLAY, file=sys.stderr)
        return 2
    if screenshot and frames is None and bench is None:
        frames = 2
    try:
        session = Session.open_initial(scene_path)
    except SceneError as e:  # a model that does not load, a file that is neither a scene nor a mesh
        print(f"softrender view: {e}", file=sys.stderr)
        return 2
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
        if bench is not None:
            from .bench import BenchDriver

            app.driver = BenchDriver(bench, t_launch)
            app.frame_hook = app.driver.frame_drawn
            app.loop(None, None)
            print(app.driver.report(), flush=True)
            return 1 if app.driver.error else 0
        status = app.loop(frames, screenshot)
        if frames is not None:  # scripted: the errors the interface showed, once each, for the log
            for text in dict.fromkeys(m.text for m in session.messages[n_startup:] if m.level == "error"):
                print(f"softrender view: {text}", file=sys.stderr)
        return status
    finally:
        app.close()
