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
