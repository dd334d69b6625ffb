"""The interactive viewer compares the two halves off the interface thread: with a comparer, a frame's update
never waits for the comparison, and the figures and heat map that arrive are compare's for the two images on
screen, tagged with their generation (the renderers controller on a headless context, no window)."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest
from support import SCENES

from softrender.compare import compare_images, diff_image
from softrender.pipeline.framebuffer import to_unorm8
from softrender.resolve import load_scene
from viewer.controllers.renderers import Renderers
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


def _until(r, done, timeout=300.0):
    deadline = time.monotonic() + timeout
    while not done():
        assert time.monotonic() < deadline
        r.update()
        time.sleep(0.01)


def test_the_comparison_runs_on_the_comparer_and_shows_compares_figures():
    import glref.context

    scene = load_scene(SCENES / "default.toml").with_size(96, 72)
    session, view = Session(scene), ViewState()
    view.auto_compare = True
    worker, comparer = SoftWorker(), SoftWorker()
    release = threading.Event()
    try:
        textures = Textures()
        r = Renderers(glref.context.get_context(), session, view, worker, textures, interactive=False,
                      comparer=comparer)
        slow = r.compare_images

        def held_compare(*args):  # the comparison waits until the test lets it go
            assert threading.current_thread() is not threading.main_thread()
            release.wait(30)
            return slow(*args)

        r.compare_images = held_compare
        _until(r, lambda: view.shown.soft is not None and view.shown.soft.generation == session.generation
               and r.comparer.job_pending("compare"))
        t0 = time.perf_counter()
        for _ in range(5):
            r.update()   # the frames go on while the comparison is held
        assert time.perf_counter() - t0 < 5.0
        assert view.shown.comparison is None and view.shown.comparison_generation != session.generation
        assert not r.comparison_due()  # in flight: not asked again
        release.set()
        _until(r, lambda: view.shown.comparison_generation == session.generation)
        soft, gl = view.shown.soft.image, r.gl_image()
        assert view.shown.comparison == compare_images(soft, gl, view.shown.soft.scene)
        clear = to_unorm8(view.shown.soft.scene.render.clear_color)
        assert np.array_equal(textures.images["diff"], diff_image(soft, gl, clear))
    finally:
        release.set()
        worker.close()
        comparer.close()
