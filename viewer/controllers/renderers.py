"""The two renderers: the scene to the software worker and to glref, finished frames in, their comparison.

The GL path draws on the interface thread into its own framebuffer; the
software path renders on the worker's thread (:class:`viewer.worker.SoftWorker`)
and the interface only takes in finished frames. While the scene keeps
changing (a drag) the GL path redraws at most every ``GL_THROTTLE`` times its
own duration: on llvmpipe a GL frame can cost more than the whole interface.
While the software half renders reduced drag frames, the GL half renders at
the same reduced size (``view.shown.gl_scale``): llvmpipe runs on the same
cores as the software worker, and a full-size GL frame per edit took the
cores the worker needed (measured on 2 cores: llvmpipe's threads used half a
core during a drag). Both are redrawn at full size when the drag stops. A reduced
GL frame is flushed, not finished: llvmpipe's threads rasterize it while the
interface thread goes on with the panels (a full-size one is finished and timed,
for the figures shown).

After an edit outside a drag (a slider click, a key) the GL half waits for the
software frame of the new scene, up to ``GL_WAIT`` (:meth:`Renderers.gl_due_at`),
instead of drawing at the same time, and is redrawn in the frame after the one
that shows that software frame (whose buffer swap then waits for no GL frame): measured on 2 cores, the worker's thread
spent most of a full frame inside the viewer runnable but waiting for a core
(the kernel scheduler's run-queue time, /proc/<pid>/task/<tid>/schedstat), not
waiting for the GIL, while llvmpipe's two threads drew the GL half's 800 x 600
frame (17 ms of their CPU) beside it.

Keeping up with a drag: the software half is never more than one edit behind.
The worker renders the newest snapshot and drops the ones it had not started;
the application applies a drag's motion as a camera edit only when the worker
can take it (:meth:`Renderers.can_take_edit`), so the edit in flight is the
only one the software half lags. When a full-size software frame takes longer
than ``DRAG_BUDGET``, drag frames are rendered at a reduced size (the
largest eighth of each side, at least ``MIN_SCALE``, whose frames are expected
to fit the budget), shown stretched over the pane and marked on it; once the
drag stops, the same scene is rendered at full size (progressive refinement).

The expectation comes from frames measured in the viewer, per size: the last
full-size frames for the full size (``full_seconds``), the drag frames of each
reduced size for that size (:meth:`Renderers.expected_seconds`); a size not
measured yet is interpolated, linear in the area, between the nearest measured
sizes on either side, or scaled by area from the nearest measured smaller size
(an overestimate: a frame has costs that do not grow with its pixels) or, with
none smaller, from the nearest larger one. A reduced frame's time is never scaled up
into the full size's: on scenes/default.toml a 200 x 150 drag frame took 37 ms
where full-size frames took 40 to 110 ms in the same run (load 4 to 7 on 2
cores), and the extrapolation (16 x 37 = 600 ms) had kept every drag at the
smallest size.

An approximate transparency method (``weighted``): once both paths have shown a generation, the exact
A-buffer of the same scene is rendered as a worker job (after any frame, so it never delays one), and both
images' figures against it go to ``view.shown.approximation`` for the status line, as ``compare`` prints them.

Comparing off the interface thread: comparing two 800 x 600 images and building the heat map took 120 +
180 ms of numpy on the shared 2-core machine, enough to hold up the next input by a third of a second. With a
``comparer`` (the interactive viewer passes a second :class:`~viewer.worker.SoftWorker`, used only for jobs:
numpy, no numba, so it may run beside the software worker's thread), the comparison of each generation is a
job on it (latest wins); the figures and the heat map are taken in when it is done, tagged with the generation
they belong to. Without one (scripted runs, tests) the comparison runs in the frame, as before.

Compile waits: a frame that is the first of its kernel configuration
(``SoftFrame.first``) is kept out of the frame times; while a frame takes
over ``BUSY_AFTER`` seconds, ``view.shown.soft_busy`` says so for the pane
("compiling kernels... N s" or "rendering... N s").
"""

from __future__ import annotations

import copy
import time

import numpy as np

from softrender.pipeline.framebuffer import to_unorm8

GL_THROTTLE = 3.0   # interactive: after a GL redraw taking t, the next waits t * GL_THROTTLE
GL_WAIT = 0.1       # interactive, no drag: the longest the GL redraw waits for the software frame of the scene
DRAG_BUDGET = 1.0 / 20.0   # seconds a software frame may take while dragging before drag frames shrink
MIN_SCALE = 0.25           # the smallest reduced frame, per side
BUSY_AFTER = 1.0           # seconds after which the pane says that the software frame is still coming
SCALE_STEP = 1.0 / 8       # reduced sizes: eighths of each side
DRAG_RATE = 20.0           # software frames a second a drag aims for
PACE_FRAMES = 4            # drag frames whose turnaround (submitted to taken in) judges the pace
TIME_WEIGHT = 0.5          # a new frame's weight in the running per-size frame time


def compare_functions():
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


class Renderers:
    """Both paths for one session; what they show goes to ``view.shown``.

    Parameters
    ----------
    ctx : moderngl.Context, the window's
    session, view : Session, ViewState
    worker : SoftWorker
    compositor : Compositor, holds the uploaded textures ("soft", "diff")
    interactive : bool, throttle GL redraws while the scene keeps changing
    comparer : SoftWorker or None, where comparisons run as jobs (None: in the frame; see the module)
    """

    def __init__(self, ctx, session, view, worker, compositor, interactive: bool, comparer=None):
        import glref

        self.ctx, self.session, self.view = ctx, session, view
        self.worker, self.compositor, self.interactive = worker, compositor, interactive
        self.gl = glref.GLRenderer(ctx)
        self.gl_fbo = None
        self.submitted = -1             # the generation last handed to the worker
        self.submitted_scale = 1.0      # and at what fraction of its size
        self.full_seconds = None        # what a full-size software frame takes (the last full-size frames)
        self.reduced_seconds = {}       # scale -> what a reduced frame of that scale takes (its last frames)
        self._full_measured = False     # full_seconds comes from a full-size frame without compiling
        self.drag_cap = 1.0             # the largest drag scale the pace allows (see drag_scale)
        self._submit_time = 0.0         # perf_counter time of the last submission to the worker
        self._submitted_at = None       # (generation, perf_counter time) of a drag frame's submission
        self.turnarounds = []           # seconds from submission to taking in, of the last drag frames
        self.reported = None            # the last failed SoftFrame whose error was reported
        self._gl_next = 0.0             # earliest time for the next GL redraw (interactive throttle)
        self.compare_images, self.diff_image = compare_functions()
        self._approximated = None       # (generation, scene, {"soft": image, "gl": image}) the exact job is for
        self.comparer = comparer
        self._comparing = None          # the generation whose comparison job runs on the comparer, if any
        self._gl_flush = None           # glFlush through ctypes (False: not to be had)
        self._soft_upload = None        # the software frame taken in and not uploaded yet (see textures)
        view.shown.can_compare = self.compare_images is not None

    # -- state -----------------------------------------------------------------

    def current(self) -> bool:
        """Both paths show the current scene, the software one at full size."""
        soft, gen = self.view.shown.soft, self.session.generation
        return soft is not None and soft.generation == gen and soft.scale == 1.0 \
            and self.view.shown.gl_generation == gen and self.view.shown.gl_scale == 1.0 and self.submitted == gen

    def can_take_edit(self) -> bool:
        """The worker can take another edit without the software half falling more than one edit behind:
        nothing waits and nothing renders, or what renders is the first frame of its configuration
        (compiling, for seconds: the GL half keeps following the drag meanwhile)."""
        if not self.worker.frame_pending:
            return True
        busy = self.worker.in_flight()
        return busy is not None and busy[2]

    def expected_seconds(self, scale: float) -> float | None:
        """What a software frame at ``scale`` of each side is expected to take (None: nothing measured yet).

        Measured at that scale if it was; between two measured scales, linear in the area between them; else
        scaled by area from the nearest measured smaller scale (an overestimate), or from the nearest larger
        one when none is smaller (see the module).
        """
        known = dict(self.reduced_seconds)
        if self.full_seconds is not None:
            known[1.0] = self.full_seconds
        if scale in known:
            return known[scale]
        if not known:
            return None
        smaller, larger = [k for k in known if k < scale], [k for k in known if k > scale]
        if smaller and larger:  # between two measured sizes: linear in the area
            a, b = max(smaller), min(larger)
            f = (scale ** 2 - a ** 2) / (b ** 2 - a ** 2)
            return known[a] + f * (known[b] - known[a])
        k = max(smaller) if smaller else min(larger)
        return known[k] * (scale / k) ** 2

    def drag_scale(self) -> float:
        """The fraction of each side to render drag frames at: the largest eighth (at least ``MIN_SCALE``)
        whose frames are expected to fit ``DRAG_BUDGET``, and no larger than the pace allows
        (:attr:`drag_cap`); 1 while full-size frames fit and the pace holds.

        The pace: a drag frame's turnaround, from its submission to the frame that takes it in, is the
        drag's frame period (the next edit is submitted as the frame is taken in). Over ``PACE_FRAMES``
        frames, a median turnaround slower than ``DRAG_RATE`` lowers the cap to one eighth below the size
        rendered; faster than 1.25 x ``DRAG_RATE`` raises it one eighth above. The frame's own time cannot
        judge this: a bigger software frame also slows the interface's frames, which share the cores (on
        scenes/default.toml under Xvfb on 2 cores: 300 x 225 drag frames, 11 to 15 frames a second; 200 x 150,
        16 to 28).
        """
        if len(self.turnarounds) >= PACE_FRAMES:
            m = float(np.median(self.turnarounds[-PACE_FRAMES:]))
            if m > 1.0 / DRAG_RATE:
                self.drag_cap = max(MIN_SCALE, self.submitted_scale - SCALE_STEP)
                self.turnarounds.clear()
            elif m < 0.8 / DRAG_RATE:
                self.drag_cap = min(1.0, self.submitted_scale + SCALE_STEP)
                self.turnarounds.clear()
        steps = int(round(1.0 / SCALE_STEP))
        for i in range(steps, 0, -1):
            k = i / steps
            if k < MIN_SCALE:
                break
            t = self.expected_seconds(k)
            if k <= self.drag_cap + 1e-9 and (t is None or t <= DRAG_BUDGET):
                return k
        return MIN_SCALE

    def needs_refine(self, dragging: bool) -> bool:
        """The drag stopped and the software half shows (or renders) a reduced frame of the current scene,
        or the GL half shows one."""
        return not dragging and ((self.submitted == self.session.generation and self.submitted_scale != 1.0)
                                 or self.view.shown.gl_scale != 1.0)

    def gl_due_at(self, dragging: bool = False) -> float:
        """When (``time.perf_counter()``) the GL half may be redrawn for a changed scene.

        Interactive: not within the drag throttle (``GL_THROTTLE``); and after an edit outside a drag (a
        slider click, a key), not while the worker renders that scene's frame, for up to ``GL_WAIT``: llvmpipe's
        threads and the kernels' on the same cores each ran at half speed, and the software frame came
        later by the GL frame's time (see the module).
        """
        if not self.interactive:
            return 0.0
        due = self._gl_next
        if not dragging and self.submitted == self.session.generation and self.worker.frame_pending:
            busy = self.worker.in_flight()  # (waiting or rendering; not while it compiles: that takes seconds)
            if busy is None or not busy[2]:
                due = max(due, self._submit_time + GL_WAIT)
        return due

    def gl_full_fbo(self):
        """The GL framebuffer when it holds a full-size frame (what the pixel inspector may read), else None."""
        return self.gl_fbo if self.view.shown.gl_scale == 1.0 else None

    def busy_status(self) -> tuple[float, bool] | None:
        """``(seconds, first)`` of a software frame in flight for over ``BUSY_AFTER`` seconds, else None."""
        busy = self.worker.in_flight()
        if busy is None or busy[1] < BUSY_AFTER:
            return None
        return busy[1], busy[2]

    def new_frame(self) -> bool:
        """The worker has a frame that is not on screen yet (or a failure not reported yet)."""
        f = self.worker.latest
        return f is not None and f is not self.view.shown.soft and f is not self.reported

    def textures(self) -> dict:
        """What the compositor draws: name -> (texture, rows top-down)."""
        shown, c = self.view.shown, self.compositor
        if self._soft_upload is not None:  # the frame taken in last, uploaded once it is to be drawn
            c.upload("soft", self._soft_upload.image)
            self._soft_upload = None
        out = {}
        if c.texture("soft") is not None:
            out["soft"] = (c.texture("soft"), True)
        if self.gl_fbo is not None and shown.gl_error is None:
            out["gl"] = (self.gl_fbo.color_attachments[0], False)
        if c.texture("diff") is not None and shown.comparison_generation == shown.gl_generation:
            out["diff"] = (c.texture("diff"), True)
        return out

    # -- the frame ---------------------------------------------------------------

    def drain_gl_errors(self) -> None:
        for _ in range(16):
            if self.ctx.error == "GL_NO_ERROR":
                return

    def _framebuffer(self, size):
        if self.gl_fbo is None or self.gl_fbo.size != tuple(size):
            if self.gl_fbo is not None:
                for a in (*self.gl_fbo.color_attachments, self.gl_fbo.depth_attachment):
                    a.release()
                self.gl_fbo.release()
            self.gl_fbo = self.ctx.framebuffer(color_attachments=[self.ctx.texture(tuple(size), 4)],
                                               depth_attachment=self.ctx.depth_renderbuffer(tuple(size)))
        return self.gl_fbo

    def update(self, urgent: bool = False, dragging: bool = False) -> None:
        """Hand a changed scene to both paths, and take in a finished software frame.

        ``urgent``: redraw GL now even within the throttle (a screenshot waits for it).
        ``dragging``: a drag lasts; software frames may be reduced (:meth:`drag_scale`).
        """
        s, shown = self.session, self.view.shown
        gen = s.generation
        self.submit(urgent, dragging)
        # a finished software frame first: interactive, outside a drag, the frame that shows the software
        # half's new scene does not wait for the GL half's redraw too (llvmpipe's frame before the swap); the
        # GL half follows in the next frame
        took = self.take_frame()
        fresh = took and self.interactive and not dragging and not urgent and shown.soft is not None \
            and shown.soft.generation == gen and shown.gl_generation != gen
        now = time.perf_counter()
        # the GL half at the software half's size: reduced while a drag renders reduced software frames
        gl_scale = self.submitted_scale if dragging and not urgent and self.submitted == gen else 1.0
        if (shown.gl_generation != gen or (shown.gl_scale != gl_scale and not dragging)) \
                and (now >= self.gl_due_at(dragging) or urgent) and not fresh:
            self.drain_gl_errors()
            scene = self.view.rendered(s.scene)
            if gl_scale != 1.0:
                w, h = scene.render.size
                scene = scene.with_size(max(int(w * gl_scale), 1), max(int(h * gl_scale), 1))
            t0 = time.perf_counter()
            try:
                if gl_scale == 1.0 or not self.interactive:
                    self.gl.draw(scene, self._framebuffer(scene.render.size))
                    self.ctx.finish()
                    seconds = time.perf_counter() - t0
                    if gl_scale == 1.0:  # the figures shown are full-size frames'
                        shown.gl_seconds = seconds
                        shown.gl_times.append(seconds)
                    self._gl_next = time.perf_counter() + GL_THROTTLE * seconds
                else:  # a reduced drag frame: llvmpipe draws it while the interface goes on (see the module)
                    self._draw_unfinished(scene, t0, gl_scale)
                shown.gl_error = None
            except Exception as e:  # never crash on a scene the GL path cannot draw: say so, keep going
                shown.gl_error = f"OpenGL render failed: {e}"
                s.report("error", shown.gl_error)
                self.drain_gl_errors()
            shown.gl_generation, shown.gl_scale = gen, gl_scale
        took = self.take_frame() or took
        shown.soft_busy = self.busy_status()
        if not took:  # a new software frame goes on screen first; its comparison (tens of ms) next frame
            self._update_comparison()
        self._take_comparison()
        self._take_exact_reference()

    def _draw_unfinished(self, scene, t0: float, gl_scale: float) -> None:
        """Draw a reduced drag frame of the GL half without waiting for it: flushed, so that llvmpipe's threads
        rasterize it while the interface thread builds the panels and the overlay; the compositor's draw, which
        samples it, is where the driver waits for it, if at all.

        Its time for the throttle: the interface's part (the vertex work runs on the calling thread), or the
        last full-size frame's time scaled by the area if that is more (llvmpipe's timer queries gave
        nonsense: 0 or 4295 ms for a 200 x 150 frame)."""
        self.gl.draw(scene, self._framebuffer(scene.render.size))
        cpu = time.perf_counter() - t0
        seconds = max(cpu, (self.view.shown.gl_seconds or 0.0) * gl_scale ** 2)
        self._gl_next = time.perf_counter() + GL_THROTTLE * seconds
        self._flush()

    def _flush(self) -> None:
        """glFlush: the driver starts on what was drawn (moderngl has only finish, which waits)."""
        if self._gl_flush is None:
            self._gl_flush = False
            try:
                import ctypes

                import glfw

                address = glfw.get_proc_address("glFlush")
                if address:
                    self._gl_flush = ctypes.CFUNCTYPE(None)(address)
            except Exception:
                pass
        if self._gl_flush:
            self._gl_flush()

    def take_frame(self) -> bool:
        """Take in the worker's newest frame if it is not on screen yet (upload it); True if there was one.

        Called at the start of the frame (:meth:`update`) and once more just before the compositor draws
        (:meth:`viewer.app.App.frame`): a frame finished while the interface was busy goes on screen with
        this frame, not the next.
        """
        took = self.new_frame()
        if not took:
            return False
        s, shown = self.session, self.view.shown
        frame = self.worker.latest
        if frame.error:
            self.reported = frame
            s.report("error", frame.error)
            return True
        # uploaded when the compositor asks for it (textures): a drag frame taken in at the frame's start is
        # often replaced by a newer one just before the compositor draws (App._late_take), and was uploaded
        # for nothing
        self._soft_upload = frame
        shown.soft = frame
        if self._submitted_at is not None and self._submitted_at[0] == frame.generation and not frame.first:
            self.turnarounds = self.turnarounds[-PACE_FRAMES:] + [time.perf_counter() - self._submitted_at[1]]
            self._submitted_at = None
        if frame.first:
            shown.soft_first = frame  # includes compiling: not a frame time
            if self.full_seconds is None:
                self.full_seconds = frame.seconds / frame.scale ** 2  # an overestimate until a measured frame
        else:
            shown.soft_times.append(frame.seconds)
            if frame.scale == 1.0:
                self.full_seconds = frame.seconds if self.full_seconds is None or not self._full_measured else \
                    TIME_WEIGHT * frame.seconds + (1 - TIME_WEIGHT) * self.full_seconds
                self._full_measured = True
            else:  # per size: a reduced frame's time says little about a full one's (see the module)
                old = self.reduced_seconds.get(frame.scale)
                self.reduced_seconds[frame.scale] = frame.seconds if old is None else \
                    TIME_WEIGHT * frame.seconds + (1 - TIME_WEIGHT) * old
        return True

    def submit(self, urgent: bool = False, dragging: bool = False) -> None:
        """Hand the scene to the software worker if it changed (or needs refining); see :meth:`update`."""
        s = self.session
        gen = s.generation
        # (the software half's own refinement only: a GL half left reduced is redrawn by update, and the
        # software frame it already has at full size is not rendered again)
        if self.submitted != gen or (not dragging and self.submitted_scale != 1.0):
            scale = self.drag_scale() if dragging and not urgent else 1.0
            scene = self.view.rendered(s.scene)
            if scale != 1.0:
                w, h = scene.render.size
                scene = scene.with_size(max(int(w * scale), 1), max(int(h * scale), 1))
            # The snapshot: a shallow copy, not the worker's deep one (1.4 ms of the interface's CPU per submission,
            # two submissions a drag frame): the session never changes a scene's parts in place (Session.edit
            # works on a deep copy and installs it; Session.set_camera, a drag's edit, rebinds the camera of the
            # scene itself, which the copy does not see)
            self.worker.submit(gen, copy.copy(scene), copy_scene=False, scale=scale)
            self.submitted, self.submitted_scale = gen, scale
            self._submit_time = time.perf_counter()
            # a drag frame's turnaround judges the pace (not a compiling one's: see drag_scale)
            busy = self.worker.in_flight()
            self._submitted_at = (gen, time.perf_counter()) if dragging and not urgent and \
                not (busy is not None and busy[2]) else None

    def gl_image(self) -> np.ndarray | None:
        """The GL framebuffer as ``(H, W, 4) uint8``, row 0 at the top."""
        if self.gl_fbo is None:
            return None
        w, h = self.gl_fbo.size
        return np.frombuffer(self.gl_fbo.read(components=4, alignment=1), np.uint8).reshape(h, w, 4)[::-1].copy()

    def comparison_due(self) -> bool:
        """Both paths show the same generation at full size, and it has not been compared yet (and comparing
        is on)."""
        shown, v = self.view.shown, self.view
        soft = shown.soft
        if soft is None or soft.generation != shown.gl_generation or shown.comparison_generation == \
                shown.gl_generation or shown.gl_error or soft.scale != 1.0 or shown.gl_scale != 1.0 \
                or self._comparing == shown.gl_generation:
            return False  # (reduced drag frames are not compared: the full-size pair follows)
        if self.gl_fbo is None or tuple(self.gl_fbo.size) != soft.image.shape[1::-1]:
            return False
        return v.auto_compare or v.layout == "difference"

    def _update_comparison(self) -> None:
        """Compare and build the heat map once per generation that both paths have finished."""
        shown = self.view.shown
        soft = shown.soft
        if not self.comparison_due():
            return
        gl = self.gl_image()
        if self.comparer is not None:  # on the comparer's thread (see the module); taken in by _take_comparison
            self._comparing = generation = shown.gl_generation
            compare, diff, clear = self.compare_images, self.diff_image, to_unorm8(soft.scene.render.clear_color)
            self.comparer.submit_job("compare", (generation, soft, gl), lambda: (
                None if compare is None else compare(soft.image, gl, soft.scene), diff(soft.image, gl, clear)))
            return
        shown.comparison_generation = shown.gl_generation
        if self.compare_images is not None:
            try:
                shown.comparison = self.compare_images(soft.image, gl, soft.scene)
            except Exception as e:
                shown.comparison = None
                self.session.report("error", f"compare failed: {e}")
            self._request_exact_reference(shown.gl_generation, soft.scene, soft.image, gl)
        self.compositor.upload("diff", self.diff_image(soft.image, gl, to_unorm8(soft.scene.render.clear_color)))

    def _take_comparison(self) -> None:
        """The comparer's job for ``_comparing`` has finished: its figures and heat map go on screen."""
        if self._comparing is None:
            return
        r = self.comparer.result("compare")
        if r is None or r.token[0] != self._comparing:
            return
        self._comparing = None
        generation, soft, gl = r.token
        shown = self.view.shown
        shown.comparison_generation = generation
        if r.error is not None:
            shown.comparison = None
            self.session.report("error", f"compare failed: {r.error}")
            return
        shown.comparison, diff = r.value
        if self.compare_images is not None:
            self._request_exact_reference(generation, soft.scene, soft.image, gl)
        self.compositor.upload("diff", diff)

    def _request_exact_reference(self, generation: int, scene, soft: np.ndarray, gl: np.ndarray) -> None:
        """For an approximate method: queue the exact A-buffer of ``scene`` as a worker job (see the module)."""
        from softrender.compare import exact_reference, is_approximate

        shown = self.view.shown
        try:
            approximate = is_approximate(scene)
        except Exception:  # an unknown method: the frame itself reports it
            approximate = False
        if not approximate:
            shown.approximation, shown.approximation_generation, self._approximated = None, generation, None
            return
        shown.approximation = f"{scene.render.transparency} is approximate; the exact abuffer is rendering..."
        shown.approximation_generation = generation
        self._approximated = (generation, scene, {"soft": soft, "gl": gl})
        self.worker.submit_job("exact", generation, lambda: exact_reference(scene))

    def _take_exact_reference(self) -> None:
        """The exact job of the generation compared has finished: its figures to ``view.shown.approximation``."""
        from softrender.compare import approximation_summary

        r, pending = self.worker.result("exact"), self._approximated
        if r is None or pending is None or r.token != pending[0]:
            return
        generation, scene, images = pending
        self._approximated = None
        shown = self.view.shown
        shown.approximation_generation = generation
        if r.error is not None:
            shown.approximation = None
            self.session.report("error", f"the exact abuffer for {scene.render.transparency}'s figures failed: "
                                         f"{r.error}")
        else:
            shown.approximation = approximation_summary(scene, images, r.value)
