"""While a drag renders reduced software frames, the GL half renders at the same reduced size (it shares the
cores with the software worker), and both come back at full size when the drag stops: the renderers controller
on a headless context, no window, a stub software path."""

from __future__ import annotations

import time

import numpy as np
import pytest
from support import SCENES

from softrender.resolve import load_scene
from viewer.controllers.renderers import MIN_SCALE, Renderers
from viewer.state import Session
from viewer.view import ViewState
from viewer.worker import SoftWorker

pytestmark = pytest.mark.gl


class Textures:
    """The compositor's part the renderers use: uploaded images by name."""

    def __init__(self):
        self.images = {}

    def upload(self, name, image):
        self.images[name] = image

    def texture(self, name):
        return self.images.get(name)


def _blank(scene):
    w, h = scene.render.size
    return np.zeros((h, w, 4), np.uint8), np.ones((h, w))


def _until(r, done, timeout=30.0, **update):
    deadline = time.monotonic() + timeout
    while True:
        r.update(**update)
        if done():
            return
        assert time.monotonic() < deadline
        time.sleep(0.01)


def test_drag_frames_are_reduced_on_both_halves_then_refined():
    import glref
    import glref.context

    scene = load_scene(SCENES / "default.toml").with_size(160, 120)
    session, view = Session(scene), ViewState()
    worker = SoftWorker(draw=_blank)
    try:
        r = Renderers(glref.context.get_context(), session, view, worker, Textures(), interactive=False)
        _until(r, r.current)
        full = r.gl_image()
        r.full_seconds = 10.0  # a full-size software frame far over the drag budget: drag frames shrink
        session.view_changed()  # an edit while dragging
        _until(r, lambda: view.shown.soft.generation == session.generation, dragging=True)
        w, h = int(160 * MIN_SCALE), int(120 * MIN_SCALE)
        assert view.shown.soft.scale == MIN_SCALE and view.shown.soft.image.shape == (h, w, 4)
        assert view.shown.gl_scale == MIN_SCALE and r.gl_fbo.size == (w, h)
        assert r.gl_full_fbo() is None  # the inspector reads no reduced pixels
        # the reduced GL frame is OpenGL's render of the reduced scene
        assert np.array_equal(r.gl_image(), glref.render(view.rendered(session.scene).with_size(w, h)))
        assert not r.current() and r.needs_refine(False) and not r.comparison_due()
        _until(r, r.current, dragging=False)  # the drag stopped: both at full size again
        assert view.shown.gl_scale == 1.0 and r.gl_fbo.size == (160, 120) and r.gl_full_fbo() is r.gl_fbo
        assert np.array_equal(r.gl_image(), full)
        assert view.shown.soft.scale == 1.0 and not r.needs_refine(False)
    finally:
        worker.close()


class _Latest:
    """The worker's part take_frame uses: the newest frame."""

    latest = None


def _frame(scene, seconds, scale, first=False):
    from viewer.worker import SoftFrame

    w, h = scene.render.size
    return SoftFrame(0, scene, np.zeros((h, w, 4), np.uint8), None, seconds, None, scale, first)


def test_the_drag_size_follows_the_frame_times_measured_at_each_size():
    # A reduced frame costs more than its share of the pixels (a frame's fixed costs, and the interface's work
    # on the same cores): its time must not be scaled up into the full size's, which had kept every drag at
    # the smallest size (37 ms at a quarter of each side read as 16 x 37 = 600 ms for a full frame).
    import glref.context
    from viewer.controllers.renderers import DRAG_BUDGET

    scene = load_scene(SCENES / "default.toml").with_size(160, 120)
    worker = _Latest()
    r = Renderers(glref.context.get_context(), Session(scene), ViewState(), worker, Textures(), interactive=False)
    assert r.drag_scale() == 1.0  # nothing measured: full size
    worker.latest = _frame(scene, 0.5, 1.0, first=True)  # compiling: an upper bound only
    r.take_frame()
    assert r.full_seconds == 0.5 and r.drag_scale() == MIN_SCALE
    worker.latest = _frame(scene, 0.08, 1.0)  # a measured full frame replaces it
    r.take_frame()
    assert r.full_seconds == 0.08
    worker.latest = _frame(scene.with_size(40, 30), 0.036, MIN_SCALE)
    r.take_frame()
    assert r.full_seconds == 0.08 and r.expected_seconds(MIN_SCALE) == 0.036
    # between the two: linear in the area; the largest eighth expected within the budget
    assert r.expected_seconds(0.5) == pytest.approx(0.036 + 0.044 * (0.25 - 0.0625) / 0.9375)
    assert r.drag_scale() == 0.5 and r.expected_seconds(0.625) > DRAG_BUDGET >= r.expected_seconds(0.5)
    worker.latest = _frame(scene.with_size(80, 60), 0.06, 0.5)  # slower than expected there: one size down
    r.take_frame()
    assert r.expected_seconds(0.5) == 0.06 and r.drag_scale() == 0.375


def test_two_frames_of_one_scene_are_two_frames():
    # the viewer compares what it showed with what there is (App._drawn_state): by identity, never the images
    scene = load_scene(SCENES / "default.toml").with_size(16, 12)
    a, b = _frame(scene, 0.01, 1.0), _frame(scene, 0.01, 1.0)
    assert a != b and (a,) != (b,) and a == a


def test_the_drag_pace_caps_the_drag_size():
    # a drag frame's turnaround (submitted to taken in) is the drag's frame period: slower than DRAG_RATE, one
    # eighth smaller than the size rendered; well faster, one eighth larger (never past what the frame times
    # allow)
    import glref.context
    from viewer.controllers.renderers import DRAG_RATE, PACE_FRAMES, SCALE_STEP

    scene = load_scene(SCENES / "default.toml").with_size(160, 120)
    r = Renderers(glref.context.get_context(), Session(scene), ViewState(), _Latest(), Textures(), interactive=False)
    r.full_seconds = 0.01  # full-size frames well within the budget
    assert r.drag_scale() == 1.0
    r.submitted_scale = 0.5
    r.turnarounds = [1.5 / DRAG_RATE] * PACE_FRAMES
    assert r.drag_scale() == 0.5 - SCALE_STEP and r.turnarounds == []
    r.submitted_scale = 0.375
    r.turnarounds = [1.0 / DRAG_RATE] * (PACE_FRAMES - 1)  # too few to judge: the cap holds
    assert r.drag_scale() == 0.375
    r.turnarounds.append(0.5 / DRAG_RATE)  # the median still on the pace's edge: it holds
    assert r.drag_scale() == 0.375
    r.turnarounds = [0.5 / DRAG_RATE] * PACE_FRAMES
    assert r.drag_scale() == 0.5
    r.full_seconds = 10.0  # ... but not past what the frame times allow
    r.turnarounds = [0.5 / DRAG_RATE] * PACE_FRAMES
    assert r.drag_scale() == MIN_SCALE


def test_after_an_edit_the_gl_half_waits_for_the_software_frame_then_follows_it():
    # interactive, outside a drag: the GL half does not draw beside the worker's frame of the new scene (they
    # would share the cores), nor in the frame that takes that software frame in (its swap would wait for
    # llvmpipe's frame too); it follows in the next frame
    import threading

    import glref.context

    gate = threading.Event()

    def held(scene):
        gate.wait(30)
        return _blank(scene)

    scene = load_scene(SCENES / "default.toml").with_size(160, 120)
    session, view = Session(scene), ViewState()
    worker = SoftWorker(draw=held)
    try:
        r = Renderers(glref.context.get_context(), session, view, worker, Textures(), interactive=True)
        gate.set()
        _until(r, r.current)
        gate.clear()
        session.view_changed()
        gen = session.generation
        time.sleep(max(r._gl_next - time.perf_counter(), 0.0))  # past the drag throttle
        r.update()  # the edit goes to the worker, which is held: the GL half waits
        assert r.submitted == gen and worker.frame_pending and view.shown.gl_generation != gen
        gate.set()
        assert worker.wait_for(gen, 30)
        r.update()  # the software frame goes on screen, alone
        assert view.shown.soft.generation == gen and view.shown.gl_generation != gen
        r.update()  # and the GL half follows
        assert view.shown.gl_generation == gen and r.current()
    finally:
        gate.set()
        worker.close()


def test_the_snapshot_the_worker_renders_does_not_follow_later_edits():
    # the renderers hand the worker a shallow copy of the scene (the deep one cost the interface 1.4 ms a
    # submission): a drag's camera edit and a panel's edit after the submission leave what it renders alone
    import threading

    import glref.context
    from viewer import camera as cam

    gate, seen = threading.Event(), []

    def held(scene):
        gate.wait(30)
        seen.append((scene.camera.eye, scene.objects[0].color, scene.lights[1].color))
        return _blank(scene)

    scene = load_scene(SCENES / "default.toml").with_size(160, 120)
    session, view = Session(scene), ViewState()
    worker = SoftWorker(draw=held)
    try:
        r = Renderers(glref.context.get_context(), session, view, worker, Textures(), interactive=False)
        before = (scene.camera.eye, scene.objects[0].color, scene.lights[1].color)
        r.submit()
        gen = r.submitted
        session.set_camera(cam.orbit(session.scene.camera, 30.0, 10.0))
        assert session.edit(lambda sc: setattr(sc.objects[0], "color", (0.1, 0.2, 0.3)))
        assert session.edit(lambda sc: setattr(sc.lights[1], "color", (0.3, 0.2, 0.1)))
        assert session.scene.camera.eye != before[0]
        gate.set()
        assert worker.wait_for(gen, 30)
        assert seen[0] == before
    finally:
        gate.set()
        worker.close()
