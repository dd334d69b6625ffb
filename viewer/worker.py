"""The software path on a background thread, so the interface never waits for it.

The UI thread :meth:`~SoftWorker.submit` s a snapshot of the scene (a deep
copy, tagged with the session's generation) whenever the scene changes; the
worker always renders the *latest* snapshot, dropping any it had not started
(:attr:`~SoftWorker.dropped` counts them), and publishes a finished
:class:`SoftFrame` in one assignment, then calls ``on_done`` (the viewer
passes ``glfw.post_empty_event``, so an interface waiting for events wakes up
to show it). The UI shows the last published frame: never a half-drawn one,
and it never blocks on the worker (only the scripted ``--frames`` mode waits,
through :meth:`wait_for`).

Compile waits are labelled, not hidden: numba compiles a kernel the first
time it meets a new combination of shaders, transparency method, render mode
and variants, so the first frame of each such *configuration*
(:func:`configuration`) is published with ``first=True``: its time includes
compiling, and the viewer shows it as such, never as a frame time.
:meth:`~SoftWorker.in_flight` says what is being rendered and for how long.

Only this thread runs the software pipeline: numba's default threading layer
must not be entered from two threads at once. Other software work the viewer
needs (the pixel inspector's fragments, :func:`softrender.pipeline.inspect.pixel_fragments`)
runs on the same thread as a *job* (:meth:`~SoftWorker.submit_job`): latest
wins per key, frames first, the result published as a :class:`JobResult`.
"""

from __future__ import annotations

import copy
import os
import threading
import time
import traceback
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class SoftFrame:
    """One finished software frame (equal only to itself: two renders of one scene are two frames, and
    comparing their images to tell would be the work of a comparison).

    Attributes
    ----------
    generation : int, the session generation of the scene it shows
    scene : Scene, the snapshot rendered
    image : (H, W, 4) uint8, row 0 at the top (None when the render failed)
    depth : (H, W) float64 in [0, 1], row 0 at the top (None when it failed)
    seconds : float, time spent in ``draw_frame``
    error : str or None, why the render failed
    scale : float, the render's size over the scene's (below 1: a reduced frame while dragging)
    first : bool, the first frame of its :func:`configuration` in this process (its time includes compiling)
    """

    generation: int
    scene: object
    image: np.ndarray | None
    depth: np.ndarray | None
    seconds: float
    error: str | None = None
    scale: float = 1.0
    first: bool = False


@dataclass(frozen=True)
class JobResult:
    """One finished job.

    Attributes
    ----------
    token : object, what the caller tagged the job with (e.g. ``(generation, col, row)``)
    value : object, what the job returned (None when it failed)
    seconds : float
    error : str or None, why it failed
    """

    token: object
    value: object
    seconds: float
    error: str | None = None


def configuration(scene) -> tuple:
    """What selects the compiled kernels a frame of ``scene`` runs: a new value may mean compiling.

    The render mode, the transparency method, culling and the depth state, the
    algorithm variants, and per visible object its shader, whether it is
    transparent (alpha below 1 or its own blend state) and whether it is
    textured. Camera, colours, sizes and parameter values select nothing.
    """
    r = scene.render
    objects = sorted({(o.shader, o.alpha < 1.0 or o.blend is not None, bool(o.textures))
                      for o in scene.objects if o.visible})
    return (r.mode, r.transparency, r.cull, r.depth_test, r.depth_write, tuple(sorted(r.variants.items())),
            tuple(objects))


def _draw(scene):
    from softrender import draw_frame

    fb = draw_frame(scene)
    return fb.image(), fb.depth_image()


class SoftWorker:
    """Renders the latest submitted scene on a daemon thread.

    Parameters
    ----------
    draw : callable, ``scene -> (image, depth)``; the software pipeline by default (tests pass a stub)
    nice : int, how much to lower the thread's scheduling priority (0: not at all; the viewer's interface
        waits for events when nothing changes, so the worker need not yield to it)
    on_done : callable or None, called (on the worker's thread) after each published frame or job result
    """

    def __init__(self, draw=_draw, nice: int = 0, on_done=None):
        self._draw = draw
        self._nice = nice
        self._on_done = on_done
        self._cond = threading.Condition()
        self._pending: tuple[int, object, float] | None = None
        self._latest: SoftFrame | None = None
        self._busy_with: int | None = None
        self._started = 0.0             # monotonic time the frame in flight started
        self._first = False             # the frame in flight is the first of its configuration
        self._configurations: set = set()
        self.dropped = 0                # snapshots replaced before they started (stale requests)
        self._jobs: dict[str, tuple[object, object]] = {}   # key -> (token, fn), not started yet
        self._job_running: str | None = None
        self._results: dict[str, JobResult] = {}
        self._stop = False
        self._thread = threading.Thread(target=self._loop, name="softrender-worker", daemon=True)
        self._thread.start()

    def submit(self, generation: int, scene, copy_scene: bool = True, scale: float = 1.0) -> None:
        """Queue ``scene`` for rendering, replacing (dropping) any snapshot still waiting.

        ``scale``: ``scene`` is the current scene at this fraction of its size (a reduced frame); the
        published frame carries it.
        """
        snap = copy.deepcopy(scene) if copy_scene else scene
        with self._cond:
            if self._pending is not None:
                self.dropped += 1
            self._pending = (generation, snap, scale)
            self._cond.notify_all()

    def in_flight(self) -> tuple[int, float, bool] | None:
        """``(generation, seconds so far, first of its configuration)`` of the frame being rendered, or None."""
        with self._cond:
            if self._busy_with is None:
                return None
            return self._busy_with, time.monotonic() - self._started, self._first

    @property
    def frame_pending(self) -> bool:
        """A frame is being rendered or waits to be (jobs aside)."""
        with self._cond:
            return self._pending is not None or self._busy_with is not None

    def submit_job(self, key: str, token, fn) -> None:
        """Run ``fn()`` on the worker thread after any pending frame, replacing a job of the same ``key``
        that has not started; its :class:`JobResult` (tagged ``token``) appears in :meth:`result`."""
        with self._cond:
            self._jobs[key] = (token, fn)
            self._cond.notify_all()

    def result(self, key: str) -> JobResult | None:
        """The last finished job of ``key``, or None."""
        return self._results.get(key)

    def job_pending(self, key: str) -> bool:
        """A job of ``key`` waits or runs."""
        with self._cond:
            return key in self._jobs or self._job_running == key

    @property
    def latest(self) -> SoftFrame | None:
        """The last finished frame (successful or not), or None before the first."""
        return self._latest

    @property
    def busy(self) -> bool:
        """A snapshot is being rendered or waits to be."""
        with self._cond:
            return (self._pending is not None or self._busy_with is not None or bool(self._jobs)
                    or self._job_running is not None)

    def wait_for(self, generation: int, timeout: float) -> bool:
        """Block until a frame of ``generation`` or later is published; False on timeout."""
        deadline = time.monotonic() + timeout
        with self._cond:
            while self._latest is None or self._latest.generation < generation:
                left = deadline - time.monotonic()
                if left <= 0 or self._stop:
                    return False
                self._cond.wait(left)
            return True

    def close(self, timeout: float = 5.0) -> None:
        with self._cond:
            self._stop = True
            self._pending = None
            self._jobs.clear()
            self._cond.notify_all()
        self._thread.join(timeout)

    def _loop(self) -> None:
        # Lower this thread's priority (Linux: per thread). numba's pool threads start from the first
        # parallel call, made here, and inherit it: the interface and llvmpipe come first on 2 cores.
        if self._nice and hasattr(os, "setpriority"):
            try:
                os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), self._nice)
            except OSError:
                pass
        while True:
            with self._cond:
                while self._pending is None and not self._jobs and not self._stop:
                    self._cond.wait()
                if self._stop:
                    return
                job = None
                if self._pending is None:  # no frame waiting: the oldest job
                    key = next(iter(self._jobs))
                    job = (key, *self._jobs.pop(key))
                    self._job_running = key
                else:
                    generation, scene, scale = self._pending
                    self._pending = None
                    self._busy_with = generation
                    key = configuration(scene)
                    self._first = key not in self._configurations
                    self._started = time.monotonic()
            if job is not None:
                self._run_job(*job)
                self._done()
                continue
            t0 = time.perf_counter()
            try:
                image, depth = self._draw(scene)
                frame = SoftFrame(generation, scene, image, depth, time.perf_counter() - t0, None, scale,
                                  self._first)
            except Exception as e:  # a bad scene must not kill the thread: report it
                msg = f"software render failed: {e}"
                if not str(e):
                    msg += " " + traceback.format_exc(limit=2)
                frame = SoftFrame(generation, scene, None, None, time.perf_counter() - t0, msg, scale, self._first)
            with self._cond:
                self._configurations.add(key)
                self._latest = frame
                self._busy_with = None
                self._cond.notify_all()
            self._done()

    def _done(self) -> None:
        if self._on_done is not None:
            try:
                self._on_done()
            except Exception:  # the window may be gone at shutdown
                pass

    def _run_job(self, key, token, fn) -> None:
        t0 = time.perf_counter()
        try:
            result = JobResult(token, fn(), time.perf_counter() - t0)
        except Exception as e:  # a failing job must not kill the thread either
            result = JobResult(token, None, time.perf_counter() - t0, f"{type(e).__name__}: {e}")
        with self._cond:
            self._results[key] = result
            self._job_running = None
            self._cond.notify_all()
