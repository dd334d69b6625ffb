"""The viewer's status line gives an approximate method's error against the exact A-buffer as figures (issue 11),
the same figures ``softrender compare`` prints: the renderers controller on a headless context, no window."""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np
import pytest
from support import SCENES

from softrender.compare import approximation_summary, exact_reference
from softrender.resolve import load_scene
from viewer.controllers.renderers import Renderers
from viewer.panels import figures_line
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


def _settle(method: str, until, timeout: float = 300.0):
    import glref.context

    scene = load_scene(SCENES / "transparency_intersecting.toml")
    scene = replace(scene, render=replace(scene.render, transparency=method)).with_size(96, 72)
    session, view = Session(scene), ViewState()
    view.auto_compare = True
    worker = SoftWorker()
    try:
        r = Renderers(glref.context.get_context(), session, view, worker, Textures(), interactive=False)
        deadline = time.monotonic() + timeout
        while not until(view.shown, worker):
            assert time.monotonic() < deadline, figures_line(view.shown)
            r.update()
            time.sleep(0.02)
        return scene, view.shown, r.gl_image()
    finally:
        worker.close()


def test_weighted_shows_both_paths_figures_against_the_exact_abuffer():
    scene, shown, gl = _settle("weighted", lambda s, w: s.approximation is not None
                               and "largest difference" in s.approximation)
    assert shown.comparison is not None and shown.approximation_generation == shown.comparison_generation
    # the figures are compare's: recomputed here from the two images on screen and a fresh exact render
    exact = exact_reference(scene)
    expected = approximation_summary(scene, {"soft": shown.soft.image, "gl": gl}, exact)
    assert shown.approximation == expected
    assert expected.startswith("weighted is approximate; against the exact abuffer: soft ")
    assert "; gl " in expected and not np.array_equal(shown.soft.image, exact)  # weighted is not exact here
    line = figures_line(shown)
    assert shown.comparison.summary() in line and line.endswith(expected)


def test_an_exact_method_shows_no_approximation():
    _, shown, _ = _settle("abuffer", lambda s, w: s.comparison is not None and not w.busy)
    assert shown.approximation is None
    assert "approximate" not in figures_line(shown)
