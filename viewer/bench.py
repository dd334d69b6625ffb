"""``softrender view SCENE --bench SECONDS``: the viewer measures itself, in its real window and event loop.

A :class:`BenchDriver` runs inside the interactive loop (:meth:`viewer.app.App.loop`
calls :meth:`BenchDriver.tick` whenever it wakes, and sleeps no longer than
``next_time``). It feeds input the way a mouse does: through the X server's
XTEST extension (what ``xdotool`` uses), so the events reach GLFW, imgui and
the viewer's callbacks as a person's would; where XTEST is missing (or
``SOFTRENDER_BENCH_INPUT=callbacks``), through the same callbacks GLFW would
call, imgui's input events included. The phases:

1. launch to the first software frame on screen: ``first_frame_s``;
2. idle for ``IDLE_SECONDS`` (nothing changes): ``idle_cpu``, the process's CPU time over the wall time (a
   fraction of one core), and ``idle_frames``, the frames drawn meanwhile;
3. an orbit drag for SECONDS (the left button down on the software image, the pointer swept back and
   forth at 60 events a second, sent from a thread of its own as a mouse sends them whatever the viewer
   is doing; through the callbacks, from the loop when it wakes): ``software_fps`` (software frames shown per second), ``interface_fps``
   (frames drawn per second), ``max_edits_behind`` (at every frame drawn, the session's generation
   less the shown software frame's), ``edits`` (camera edits made), ``min_drag_scale`` (the smallest
   reduced frame), ``drag_frame_ms`` (the median drag frame's render time) and ``full_frame_ms`` (the
   expected full-size frame time at the drag's end, which decides the reduction; see
   :mod:`viewer.controllers.renderers`);
4. the refinement to full size once the button is up;
5. three clicks on a shader parameter's slider in the Objects panel: ``slider_latency_ms``, the longest
   from the button press to the frame drawn with a full-size software frame of the changed scene;
6. (XTEST) the same slider dragged back and forth for ``SLIDER_DRAG_SECONDS``: ``slider_drag_fps``,
   ``slider_drag_edits``, ``slider_drag_max_edits_behind`` and ``slider_drag_min_scale``, as for the orbit;
7. the full frame inside against outside the interface's work, in the same run: ``full_frames_ms`` (the
   median render time of the full-size software frames shown during the bench, compiling frames aside) and
   ``idle_full_frame_ms`` (the median of ``IDLE_FULL_FRAMES`` renders of the same scene on the same worker
   thread once the bench is over, the interface waiting for events meanwhile), with ``loadavg`` (the
   machine's 1-minute load average at the start and the end: the figures depend on what else runs).

The result is one JSON line on stdout.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import json
import math
import os
import threading
import time

IDLE_SECONDS = 2.0
SETTLE_SECONDS = 0.5
EVENT_RATE = 60.0          # pointer events a second while dragging
FIRST_FRAME_TIMEOUT = 300.0
STEP_TIMEOUT = 60.0
SLIDER_DRAG_SECONDS = 2.0
IDLE_FULL_FRAMES = 5


class XTestInput:
    """Pointer events through the X server's XTEST extension (like xdotool), at window coordinates."""

    name = "xtest"

    def __init__(self, app):
        self.app = app
        x11 = ctypes.CDLL(ctypes.util.find_library("X11") or "libX11.so.6")
        xtst = ctypes.CDLL(ctypes.util.find_library("Xtst") or "libXtst.so.6")
        x11.XOpenDisplay.restype = ctypes.c_void_p
        x11.XOpenDisplay.argtypes = [ctypes.c_char_p]
        x11.XFlush.argtypes = [ctypes.c_void_p]
        xtst.XTestFakeMotionEvent.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_int, ctypes.c_int,
                                              ctypes.c_ulong]
        xtst.XTestFakeButtonEvent.argtypes = [ctypes.c_void_p, ctypes.c_uint, ctypes.c_int, ctypes.c_ulong]
        xtst.XTestQueryExtension.argtypes = [ctypes.c_void_p] + [ctypes.POINTER(ctypes.c_int)] * 4
        self.dpy = x11.XOpenDisplay(None)
        if not self.dpy:
            raise OSError("cannot open the X display")
        a, b, c, d = (ctypes.c_int() for _ in range(4))
        if not xtst.XTestQueryExtension(self.dpy, *(ctypes.byref(v) for v in (a, b, c, d))):
            raise OSError("the X server has no XTEST extension")
        self.x11, self.xtst = x11, xtst

    def move(self, x: float, y: float, window_pos=None) -> None:
        """The pointer to window point ``(x, y)``; ``window_pos``: the window's position, if known (GLFW
        may only be asked on the main thread)."""
        wx, wy = window_pos or self.app.glfw.get_window_pos(self.app.window)
        self.xtst.XTestFakeMotionEvent(self.dpy, -1, int(round(wx + x)), int(round(wy + y)), 0)
        self.x11.XFlush(self.dpy)

    def button(self, pressed: bool, number: int = 1) -> None:
        """Button ``number`` (1 left, 2 middle, 3 right, 4 / 5 the wheel up / down) pressed or released."""
        self.xtst.XTestFakeButtonEvent(self.dpy, int(number), bool(pressed), 0)
        self.x11.XFlush(self.dpy)

    def key(self, keysym: str, pressed: bool) -> None:
        """The key of X keysym ``keysym`` (e.g. ``"Control_L"``) pressed or released."""
        x11 = self.x11
        x11.XStringToKeysym.restype = ctypes.c_ulong
        x11.XStringToKeysym.argtypes = [ctypes.c_char_p]
        x11.XKeysymToKeycode.restype = ctypes.c_ubyte
        x11.XKeysymToKeycode.argtypes = [ctypes.c_void_p, ctypes.c_ulong]
        self.xtst.XTestFakeKeyEvent.argtypes = [ctypes.c_void_p, ctypes.c_uint, ctypes.c_int, ctypes.c_ulong]
        code = x11.XKeysymToKeycode(self.dpy, x11.XStringToKeysym(keysym.encode()))
        self.xtst.XTestFakeKeyEvent(self.dpy, code, bool(pressed), 0)
        x11.XFlush(self.dpy)


class CallbackInput:
    """Pointer events through the callbacks GLFW calls: imgui's input events, then the viewer's."""

    name = "callbacks"

    def __init__(self, app):
        self.app = app

    def move(self, x: float, y: float) -> None:
        app = self.app
        app.glfw.set_cursor_pos(app.window, x, y)  # so that glfw.get_cursor_pos agrees
        app.imgui.get_io().add_mouse_pos_event(x, y)
        app.on_cursor_pos(app.window, x, y)

    def button(self, pressed: bool) -> None:
        app, glfw = self.app, self.app.glfw
        app.imgui.get_io().add_mouse_button_event(0, bool(pressed))
        app.on_mouse_button(app.window, glfw.MOUSE_BUTTON_LEFT, glfw.PRESS if pressed else glfw.RELEASE, 0)


def sweep_point(centre, amplitude: float, t: float) -> tuple[float, float]:
    """Where the drag's pointer is ``t`` seconds into it: back and forth across the image, a little up and down."""
    return (centre[0] + amplitude * math.sin(2 * math.pi * t / 2.0),
            centre[1] + 20 * math.sin(2 * math.pi * t / 3.0))


class Sweep(threading.Thread):
    """The drag's pointer motion at ``EVENT_RATE`` events a second on a thread and X connection of its own:
    a mouse moves whatever the viewer is doing (drawing a frame, waiting for its buffer swap), and its
    events queue up in the X server until the viewer takes them in."""

    def __init__(self, app, centre, amplitude: float, seconds: float):
        super().__init__(name="bench-sweep", daemon=True)
        self.input = XTestInput(app)
        self.window_pos = app.glfw.get_window_pos(app.window)  # asked here, on the main thread
        self.centre, self.amplitude, self.seconds = centre, amplitude, seconds

    def run(self) -> None:
        t0 = time.perf_counter()
        while True:
            t = time.perf_counter() - t0
            if t >= self.seconds:
                return
            self.input.move(*sweep_point(self.centre, self.amplitude, t), window_pos=self.window_pos)
            time.sleep(max(t0 + (math.floor(t * EVENT_RATE) + 1) / EVENT_RATE - time.perf_counter(), 0.0))


def _loadavg() -> float | None:
    try:
        return round(os.getloadavg()[0], 2)
    except OSError:
        return None


def make_input(app):
    if os.environ.get("SOFTRENDER_BENCH_INPUT") != "callbacks":
        try:
            return XTestInput(app)
        except OSError:
            pass
    return CallbackInput(app)


def app_state(app) -> dict:
    """What the loop is waiting for, for a bench that gets stuck."""
    r = app.renderers
    soft = app.view.shown.soft
    return {"generation": app.session.generation, "submitted": r.submitted,
            "shown": None if soft is None else (soft.generation, soft.scale),
            "gl": app.view.shown.gl_generation, "in_flight": app.worker.in_flight(),
            "wants_frame": app.wants_frame(time.perf_counter()), "dragging": app.camera.dragging}


class BenchDriver:
    """The scripted session of ``--bench``, as a state machine ticked by the event loop.

    Parameters
    ----------
    seconds : float, how long the drag lasts
    t_launch : float, ``time.perf_counter()`` when the viewer was launched
    """

    def __init__(self, seconds: float, t_launch: float):
        self.seconds = float(seconds)
        self.t_launch = t_launch
        self.next_time = 0.0
        self.phase = "first_frame"
        self.t_phase = None
        self.input = None
        self.result: dict = {}
        self.error: str | None = None
        self._frames = []       # (time, generation, shown soft frame) per frame drawn in the current phase
        self._slider_at = None
        self._full_shown = {}   # id -> full-size software frame (not the first of its configuration) shown
        self._load0 = _loadavg()

    # -- bookkeeping, called after each frame drawn -------------------------------------------

    def frame_drawn(self, app) -> None:
        now = time.perf_counter()
        soft = app.view.shown.soft
        self._frames.append((now, app.session.generation, soft))
        if soft is not None and soft.scale == 1.0 and not soft.first and soft.image is not None:
            self._full_shown[id(soft)] = soft
        if self.phase == "first_frame" and soft is not None and "first_frame_s" not in self.result:
            self.result["first_frame_s"] = round(now - self.t_launch, 3)

    def _to(self, phase: str, now: float) -> None:
        self.phase, self.t_phase, self._frames = phase, now, []
        self.next_time = now

    def _finish(self, app, error: str | None = None) -> None:
        self.error = error
        self.phase = "done"
        app.view.quit = True

    # -- the phases ------------------------------------------------------------------------------

    def tick(self, app, now: float) -> None:
        if now < self.next_time or self.phase == "done":
            return
        if self.input is None:
            self.input = make_input(app)
            self.t_phase = now
        limit = {"first_frame": FIRST_FRAME_TIMEOUT, "idle": IDLE_SECONDS, "drag": self.seconds,
                 "idle_full": STEP_TIMEOUT}.get(self.phase, 0.0)
        if now - self.t_phase > limit + STEP_TIMEOUT:
            why = "; ".join(f"{k} {v}" for k, v in app_state(app).items())
            return self._finish(app, f"the {self.phase} phase did not end within {limit + STEP_TIMEOUT:.0f} s ({why})")
        getattr(self, f"_{self.phase}")(app, now)

    def _first_frame(self, app, now):
        if "first_frame_s" in self.result and app.renderers.current():
            self._to("settle", now)
        elif app.renderers.reported is not None:
            self._finish(app, f"the software render failed: {app.renderers.reported.error}")
        elif now - self.t_phase > FIRST_FRAME_TIMEOUT:
            self._finish(app, f"no software frame within {FIRST_FRAME_TIMEOUT:.0f} s")
        else:
            self.next_time = now + 0.05

    def _settle(self, app, now):
        # the pointer away from the images and the panels; then nothing for a moment
        if not getattr(self, "_moved_away", False):
            self._moved_away = True
            self.input.move(app.framebuffer_size()[0] / app.view.pixel_ratio - 2, 2)
        comparer = getattr(app, "comparer", None)
        comparing = comparer is not None and comparer.busy  # the first frame's comparison is still work
        if now - self.t_phase >= SETTLE_SECONDS and not app.wants_frame(now) and app.renderers.current() \
                and not comparing:
            self._to("idle", now)
            self._cpu0, self._frames0 = time.process_time(), app.view.frame_index
            self.next_time = now + IDLE_SECONDS
        else:
            self.next_time = now + 0.05

    def _idle(self, app, now):
        self.result["idle_cpu"] = round((time.process_time() - self._cpu0) / (now - self.t_phase), 4)
        self.result["idle_frames"] = app.view.frame_index - self._frames0
        p = next((q for q in app.view.placements if q.source in ("soft", "wipe")), app.view.placements[0])
        ratio = app.view.pixel_ratio
        self._centre = ((p.rect.x + p.rect.w / 2) / ratio, (p.rect.y + p.rect.h / 2) / ratio)
        self._amplitude = min(p.rect.w / ratio / 3, 200.0)
        self.input.move(*self._centre)
        self._to("press", now)
        self.next_time = now + 0.1

    def _press(self, app, now):
        self.input.button(True)
        self._to("drag", now)
        self._gen0 = app.session.generation
        self._sweep = None
        if isinstance(self.input, XTestInput):  # the motion from a thread of its own, as a mouse's
            self._sweep = Sweep(app, self._centre, self._amplitude, self.seconds)
            self._sweep.start()

    def _drag(self, app, now):
        t = now - self.t_phase
        if self._sweep is not None and self._sweep.is_alive():
            self.next_time = now + 0.05
            return
        if self._sweep is None and t < self.seconds:  # callbacks: the motion from the loop, at its wakes
            self.input.move(*sweep_point(self._centre, self._amplitude, t))
            self.next_time = self.t_phase + (math.floor(t * EVENT_RATE) + 1) / EVENT_RATE
            return
        self.input.button(False)
        # the pointer off the images: resting there would start the inspector's job on the worker
        self.input.move(app.framebuffer_size()[0] / app.view.pixel_ratio - 2, 2)
        frames = self._frames
        shown = {id(f[2]): f[2] for f in frames if f[2] is not None and f[2].generation > self._gen0}
        self.result["software_fps"] = round(len(shown) / t, 2)
        self.result["interface_fps"] = round(len(frames) / t, 2)
        self.result["max_edits_behind"] = max((g - s.generation for _, g, s in frames if s is not None), default=0)
        self.result["edits"] = app.session.generation - self._gen0
        self.result["min_drag_scale"] = min((s.scale for s in shown.values()), default=1.0)
        times = sorted(s.seconds for s in shown.values())
        self.result["drag_frame_ms"] = round(1000 * times[len(times) // 2], 1) if times else None
        full = app.renderers.full_seconds
        self.result["full_frame_ms"] = None if full is None else round(1000 * full, 1)
        self._to("refine", now)

    def _refine(self, app, now):
        if app.renderers.current() and not app.camera.dragging:
            self._to("slider", now)
            self._clicks, self._latencies = [0.25, 0.75, 0.5], []
        elif now - self.t_phase > STEP_TIMEOUT:
            self._finish(app, "the full-size frame after the drag did not arrive")
        else:
            self.next_time = now + 0.02

    def _slider_rect(self, app):
        s = app.session
        keys = [k for k in app.view.panel.rects if k.startswith(f"objects[{s.selected_object}].params.")]
        return app.view.panel.rects[keys[0]] if keys else None

    def _slider(self, app, now):
        rect = self._slider_rect(app)
        h = app.framebuffer_size()[1] / app.view.pixel_ratio
        if rect is None:
            self.result["slider_latency_ms"] = None
            return self._done(app)
        if rect[3] > h - 80:  # below the visible part of the side panel: scroll it up
            app.view.sidebar_scroll = max(rect[1] - 200, 0)
            app.touch()
            self.next_time = now + 0.2
            return
        if not self._clicks:
            self.result["slider_latency_ms"] = round(1000 * max(self._latencies), 1)
            if not isinstance(self.input, XTestInput):
                return self._done(app)
            # then the slider dragged back and forth for SLIDER_DRAG_SECONDS (from the sweep's thread)
            self._centre = ((rect[0] + rect[2]) / 2, (rect[1] + rect[3]) / 2)
            self._amplitude = (rect[2] - rect[0]) / 3
            self.input.move(*self._centre)
            self._to("slider_drag_press", now)
            self.next_time = now + 0.15
            return
        f = self._clicks.pop(0)
        self._slider_at = (rect[0] + f * (rect[2] - rect[0]), (rect[1] + rect[3]) / 2)
        self.input.move(*self._slider_at)
        self._to("slider_press", now)
        self.next_time = now + 0.15  # imgui sees the pointer over the slider first

    def _slider_press(self, app, now):
        self._gen_before = app.session.generation
        self.input.button(True)
        self._t_press = now
        self._to("slider_release", now)
        self.next_time = now + 0.05

    def _slider_release(self, app, now):
        self.input.button(False)
        self.phase = "slider_wait"  # the frames since the press still count

    def _slider_wait(self, app, now):
        gen = app.session.generation
        for t, g, soft in self._frames:
            if g > self._gen_before and soft is not None and soft.generation == g and soft.scale == 1.0:
                self._latencies.append(t - self._t_press)
                self._to("slider", now)
                self.next_time = now + 0.3
                return
        if now - self.t_phase > STEP_TIMEOUT:
            what = "the slider did not change the scene" if gen == self._gen_before else \
                "the software frame after the slider change did not arrive"
            return self._finish(app, f"{what} within {STEP_TIMEOUT:.0f} s")
        self.next_time = now + 0.01

    def _slider_drag_press(self, app, now):
        self.input.button(True)
        self._to("slider_drag", now)
        self._gen0 = app.session.generation
        self._sweep = Sweep(app, self._centre, self._amplitude, SLIDER_DRAG_SECONDS)
        self._sweep.start()

    def _slider_drag(self, app, now):
        if self._sweep.is_alive():
            self.next_time = now + 0.05
            return
        self.input.button(False)
        t = now - self.t_phase
        frames = self._frames
        shown = {id(f[2]): f[2] for f in frames if f[2] is not None and f[2].generation > self._gen0}
        self.result["slider_drag_fps"] = round(len(shown) / t, 2)
        self.result["slider_drag_edits"] = app.session.generation - self._gen0
        self.result["slider_drag_max_edits_behind"] = max((g - f.generation for _, g, f in frames if f is not None),
                                                          default=0)
        self.result["slider_drag_min_scale"] = min((f.scale for f in shown.values()), default=1.0)
        self.input.move(app.framebuffer_size()[0] / app.view.pixel_ratio - 2, 2)
        self._done(app)

    def _done(self, app):
        self._to("idle_full_wait", time.perf_counter())

    def _idle_full_wait(self, app, now):
        # the same full-size scene on the worker's thread, the interface idle (waiting for events) meanwhile:
        # once the last edits are shown and compared
        comparer = getattr(app, "comparer", None)
        if app.wants_frame(now) or not app.renderers.current() or app.worker.busy or \
                (comparer is not None and comparer.busy):
            if now - self.t_phase > STEP_TIMEOUT:
                return self._finish(app, "the viewer did not come to rest after the slider")
            self.next_time = now + 0.05
            return
        scene = app.view.rendered(app.session.scene)
        draw = app.worker._draw

        def renders():
            times = []
            for _ in range(IDLE_FULL_FRAMES):
                t0 = time.perf_counter()
                draw(scene)
                times.append(time.perf_counter() - t0)
            return times

        app.worker.submit_job("bench-idle-full", None, renders)
        self._to("idle_full", now)

    def _idle_full(self, app, now):
        r = app.worker.result("bench-idle-full")
        if r is None:
            if now - self.t_phase > STEP_TIMEOUT:
                return self._finish(app, "the idle full-size renders did not finish")
            self.next_time = now + 0.1
            return
        times = sorted(self._full_shown[k].seconds for k in self._full_shown)
        self.result["full_frames_ms"] = round(1000 * times[len(times) // 2], 1) if times else None
        self.result["idle_full_frame_ms"] = None if r.error else round(1000 * sorted(r.value)[len(r.value) // 2], 1)
        self.result["loadavg"] = [self._load0, _loadavg()]
        self.result["input"] = self.input.name
        self.result["size"] = list(app.session.scene.render.size)
        self._finish(app)

    def report(self) -> str:
        keys = ("software_fps", "max_edits_behind", "slider_latency_ms", "interface_fps", "idle_cpu", "first_frame_s")
        out = {k: self.result.get(k) for k in keys}
        out.update({k: v for k, v in self.result.items() if k not in out})
        if self.error:
            out["error"] = self.error
        return json.dumps(out)
