"""The software worker: latest snapshot wins, finished frames only, errors reported, never blocks the caller."""

from __future__ import annotations

import threading
import time

import numpy as np

from softrender import Scene
from viewer.worker import SoftWorker


def test_latest_snapshot_wins_and_frames_are_whole():
    gate = threading.Event()
    seen = []

    def draw(scene):
        seen.append(scene.render.size)
        gate.wait(5)
        w, h = scene.render.size
        return np.full((h, w, 4), w % 256, np.uint8), np.ones((h, w))

    wk = SoftWorker(draw, nice=0)
    try:
        wk.submit(1, Scene().with_size(10, 10))
        time.sleep(0.05)  # the worker is now inside draw for generation 1
        for g in range(2, 6):
            wk.submit(g, Scene().with_size(10 + g, 10))
        t0 = time.perf_counter()
        assert wk.latest is None  # submit never waits for the render
        assert time.perf_counter() - t0 < 0.05
        gate.set()
        assert wk.wait_for(5, 5.0)
        f = wk.latest
        assert f.generation == 5 and f.image.shape == (10, 15, 4) and (f.image == 15).all()
        assert seen == [(10, 10), (15, 10)]  # 2..4 were superseded before they started
    finally:
        gate.set()
        wk.close()


def test_snapshot_is_a_copy():
    out = {}

    def draw(scene):
        out["size"] = scene.render.size
        return np.zeros((1, 1, 4), np.uint8), np.zeros((1, 1))

    wk = SoftWorker(draw, nice=0)
    try:
        s = Scene().with_size(7, 7)
        wk.submit(1, s)
        s.render.size = (99, 99)  # the UI keeps editing its own scene
        assert wk.wait_for(1, 5.0)
        assert out["size"] == (7, 7) and wk.latest.scene is not s
    finally:
        wk.close()


def test_errors_are_published_and_the_thread_survives():
    def draw(scene):
        if scene.render.size[0] == 13:
            raise ValueError("bad thing")
        return np.zeros((1, 1, 4), np.uint8), np.zeros((1, 1))

    wk = SoftWorker(draw, nice=0)
    try:
        wk.submit(1, Scene().with_size(13, 1))
        assert wk.wait_for(1, 5.0)
        assert wk.latest.image is None and "bad thing" in wk.latest.error
        wk.submit(2, Scene().with_size(2, 1))
        assert wk.wait_for(2, 5.0) and wk.latest.error is None
        assert not wk.wait_for(3, 0.05)  # nothing submitted: times out instead of hanging
    finally:
        wk.close()


def test_real_pipeline_matches_render():
    import softrender

    scene = Scene(objects=[softrender.Object(shape="torus")]).with_size(64, 48)
    wk = SoftWorker()
    try:
        wk.submit(1, scene)
        assert wk.wait_for(1, 60.0)
        f = wk.latest
    finally:
        wk.close()
    assert np.array_equal(f.image, softrender.render(scene))
    assert np.array_equal(f.depth, softrender.draw_frame(scene).depth_image())


def test_stale_requests_are_dropped_and_counted():
    # While one frame renders, five more edits arrive: only the newest is rendered next, four are dropped,
    # and each publication calls on_done (the viewer wakes its event loop with it).
    gate = threading.Event()
    seen, done = [], []

    def draw(scene):
        seen.append(scene.render.size[0])
        gate.wait(5)
        return np.zeros((1, 1, 4), np.uint8), np.zeros((1, 1))

    wk = SoftWorker(draw, on_done=lambda: done.append(wk.latest.generation if wk.latest else None))
    try:
        wk.submit(1, Scene().with_size(1, 1))
        deadline = time.monotonic() + 5
        while wk.in_flight() is None and time.monotonic() < deadline:
            time.sleep(0.01)
        g, seconds, first = wk.in_flight()
        assert g == 1 and seconds >= 0 and first  # the first frame of its configuration
        for k in range(2, 7):
            wk.submit(k, Scene().with_size(k, 1))
        assert wk.dropped == 4 and wk.frame_pending
        gate.set()
        assert wk.wait_for(6, 5.0)
        deadline = time.monotonic() + 5
        while len(done) < 2 and time.monotonic() < deadline:
            time.sleep(0.01)
        assert seen == [1, 6] and done == [1, 6]
        assert not wk.latest.first  # same configuration (only the size differs): no compile expected
    finally:
        gate.set()
        wk.close()


def test_first_frame_of_each_configuration_is_labelled():
    import softrender
    from viewer.worker import configuration

    def draw(scene):
        return np.zeros((1, 1, 4), np.uint8), np.zeros((1, 1))

    a = Scene(objects=[softrender.Object(shape="torus", shader="lambert_phong")])
    b = Scene(objects=[softrender.Object(shape="torus", shader="lambert_phong", alpha=0.5)])
    moved = Scene(objects=[softrender.Object(shape="torus", shader="lambert_phong", translate=(1.0, 0.0, 0.0))])
    assert configuration(a) == configuration(moved) != configuration(b)
    wk = SoftWorker(draw)
    try:
        firsts = []
        for g, scene in enumerate((a, moved, b, a), start=1):
            wk.submit(g, scene)
            assert wk.wait_for(g, 5.0)
            firsts.append(wk.latest.first)
        assert firsts == [True, False, True, False]
    finally:
        wk.close()
