"""Blend grid cells <-> factor pairs, the blend panel's edits and the worker's jobs (no display, no GL)."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

import softrender
from softrender.resolve import loads_scene
from softrender.scene.blend import EQUATIONS, FACTORS, BlendState
from softrender.scene.toml_io import dumps_scene
from softrender_tools.blendgrid import BORDER, HEADER, LABEL, describe
from viewer import blending
from viewer import grid as bgrid
from viewer.state import Session
from viewer.worker import SoftWorker

CELL = (8, 6)
SCENE = """\
[render]
size = [40, 30]
transparency = "ordered"
[render.blend]
src = "src_alpha"
dst = "one_minus_src_alpha"
src_alpha = "one"
dst_alpha = "one_minus_src_alpha"
[[objects]]
name = "a"
shape = "plane"
shader = "color"
alpha = 0.5
[[objects]]
name = "b"
shape = "plane"
shader = "color"
alpha = 0.5
"""


def _code(i, j):
    return (16 * i + 3, 16 * j + 5, 77, 255)


@pytest.fixture()
def fake_grid(monkeypatch):
    """``softrender_tools.blendgrid.blend_grid``'s real layout, with each cell's renders replaced by a colour that
    names the factor pair the cell was rendered with (both paths the same: no cell differs)."""
    import glref
    import softrender.pipeline.draw

    def fake(scene):
        w, h = scene.render.size
        b = scene.render.blend
        return np.tile(np.array(_code(*bgrid.cell_of(b.src, b.dst)), np.uint8), (h, w, 1))

    monkeypatch.setattr(softrender.pipeline.draw, "render", fake)
    monkeypatch.setattr(glref, "render", fake)
    from softrender_tools.blendgrid import blend_grid

    image, differing = blend_grid(loads_scene(SCENE), "subtract", CELL)
    assert differing == 0
    return image


def test_factor_order_is_the_grids():
    assert bgrid.FACTOR_NAMES == tuple(FACTORS) and bgrid.TOTAL == 225
    for i, j in [(0, 0), (3, 11), (14, 14)]:
        assert bgrid.cell_of(*bgrid.pair(i, j)) == (i, j)


def test_cells_map_to_the_pairs_blend_grid_rendered(fake_grid):
    img = fake_grid
    assert (img.shape[1], img.shape[0]) == bgrid.grid_size(CELL)
    w, h = CELL
    for i in range(bgrid.N):
        for j in range(bgrid.N):
            x, y, cw, ch = bgrid.cell_box(i, j, CELL)
            assert (cw, ch) == (w + 2 * BORDER, h + 2 * BORDER)
            # every pixel of the cell's image shows the pair the cell maps to ...
            inner = img[y + BORDER:y + BORDER + h, x + BORDER:x + BORDER + w]
            shown = inner if i else inner[-2:]  # the column labels reach into row 0's top
            assert (shown == _code(i, j)).all(), (i, j)
            # ... and every pixel of the cell, its frame included, maps back to that cell
            for px, py in [(x, y), (x + cw - 1, y + ch - 1), (x + cw / 2, y + ch / 2), (x + BORDER + 0.5, y + 1)]:
                assert bgrid.cell_at(px, py, CELL) == (i, j)
            # the frame is green: software and GL agree (its bottom edge: the column labels reach into row 0's top)
            assert (img[y + ch - 1, x:x + cw] == (60, 170, 60, 255)).all()


def test_labels_and_outside_are_no_cell():
    gw, gh = bgrid.grid_size(CELL)
    for px, py in [(0, 0), (LABEL - 1, HEADER + 5), (LABEL + 5, HEADER - 1), (gw, HEADER + 1), (LABEL + 1, gh),
                   (-1, -1)]:
        assert bgrid.cell_at(px, py, CELL) is None


def test_select_cell_is_the_cells_blend_state():
    scene = loads_scene(SCENE.replace('transparency = "ordered"', 'transparency = "none"'))
    scene.render.blend = BlendState(src="one", dst="zero", src_alpha="one", equation_alpha="max",
                                    color=(0.2, 0.4, 0.6, 0.8))
    scene.objects[1].blend = BlendState(src="one", dst="one")
    notes = bgrid.select_cell(scene, "dst_color", "one_minus_src_alpha", "reverse_subtract")
    b = scene.render.blend
    assert b == BlendState(src="dst_color", dst="one_minus_src_alpha", equation="reverse_subtract",
                           color=(0.2, 0.4, 0.6, 0.8))
    assert scene.render.transparency == "ordered" and len(notes) == 2  # "none" blends nothing; 1 override kept
    assert bgrid.current_cell(b, "reverse_subtract") == bgrid.cell_of("dst_color", "one_minus_src_alpha")
    assert bgrid.current_cell(b, "add") is None
    assert bgrid.current_cell(BlendState(src="one", dst="one", src_alpha="zero"), "add") is None
    with pytest.raises(ValueError):
        bgrid.select_cell(scene, "one", "half", "add")


def test_blend_edits_go_through_the_session():
    s = Session(loads_scene(SCENE))
    assert blending.set_blend(s, "scene", "dst", "one")
    assert blending.set_blend(s, "scene", "equation_alpha", "max")
    assert blending.set_blend(s, "scene", "color", [0.1, 0.2, 0.3, 0.4])
    b = s.scene.render.blend
    assert (b.dst, b.equation_alpha, b.color) == ("one", "max", (0.1, 0.2, 0.3, 0.4))
    assert blending.equation_lines(b) == describe(b)
    # bad values and objects without an override are refused, with a message, and change nothing
    gen = s.generation
    assert not blending.set_blend(s, "scene", "dst", "half")
    assert not blending.set_blend(s, 1, "src", "one")
    assert not blending.set_blend(s, "scene", "colour", (0, 0, 0, 0))
    assert s.generation == gen and s.error
    # an override starts as a copy of the scene's and is edited on its own
    assert blending.set_override(s, 1, True)
    assert s.scene.objects[1].blend == s.scene.render.blend
    assert blending.set_blend(s, 1, "src", "constant_alpha")
    assert s.scene.objects[1].blend.src == "constant_alpha" and s.scene.render.blend.src == "src_alpha"
    assert blending.effective_blend(s.scene, 1).src == "constant_alpha"
    assert blending.effective_blend(s.scene, 0) is s.scene.render.blend
    assert blending.apply_preset(s, "scene", "additive")
    assert s.scene.render.blend.resolved()[:4] == ("src_alpha", "one", "src_alpha", "one")
    assert blending.set_override(s, 1, False) and s.scene.objects[1].blend is None


def test_an_unset_separate_factor_in_an_override_survives_the_file(tmp_path):
    # "(same as colour)" in an override: an object's blend table is a whole state of its own, so a key it
    # leaves out reads back as unset, whatever the scene's [render.blend] says.
    from viewer.state import scene_for_file

    s = Session(loads_scene(SCENE))
    blending.set_override(s, 0, True)
    assert blending.set_blend(s, 0, "src_alpha", blending.SAME)
    assert blending.set_blend(s, 0, "src", "constant_color")
    o = s.scene.objects[0].blend
    assert o.src_alpha is None and o.resolved()[2] == "constant_color"   # alpha follows the colour's factor
    assert loads_scene(dumps_scene(s.scene)).objects[0].blend == o
    back = loads_scene(dumps_scene(scene_for_file(s.scene, tmp_path / "x.toml")))
    assert back.objects[0].blend.resolved() == o.resolved()
    assert s.scene.objects[0].blend.src_alpha is None  # the scene in the viewer keeps "(same as colour)"
    assert blending.set_blend(s, "scene", "src_alpha", blending.SAME)  # the scene's own may be unset
    assert loads_scene(dumps_scene(scene_for_file(s.scene, tmp_path / "x.toml"))).render.blend.src_alpha is None


def test_jobs_run_on_the_worker_thread_after_frames_latest_wins():
    gate = threading.Event()
    threads = []

    def draw(scene):
        threads.append(threading.current_thread().name)
        gate.wait(5)
        w, h = scene.render.size
        return np.zeros((h, w, 4), np.uint8), np.ones((h, w))

    wk = SoftWorker(draw, nice=0)
    try:
        wk.submit(1, softrender.Scene().with_size(4, 4))
        time.sleep(0.05)  # inside draw
        ran = []
        for k in range(3):
            wk.submit_job("fragments", k, lambda k=k: ran.append(k) or threading.current_thread().name)
        wk.submit_job("boom", "b", lambda: 1 / 0)
        assert wk.job_pending("fragments") and wk.busy and wk.result("fragments") is None
        gate.set()
        deadline = time.monotonic() + 5
        while (wk.result("fragments") is None or wk.result("boom") is None) and time.monotonic() < deadline:
            time.sleep(0.01)
        r = wk.result("fragments")
        assert r.token == 2 and r.error is None and ran == [2]  # 0 and 1 were replaced before they started
        assert r.value == threads[0] == "softrender-worker"     # the one thread that runs the pipeline
        assert "ZeroDivisionError" in wk.result("boom").error and wk.result("boom").value is None
        assert not wk.job_pending("fragments")
    finally:
        gate.set()
        wk.close()


def test_equations_listed():
    assert set(bgrid.EQUATIONS) == set(EQUATIONS)
    assert blending.allowed("src_alpha")[0] is None and blending.allowed("src")[0] == "zero"
