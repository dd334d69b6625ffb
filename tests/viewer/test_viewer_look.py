"""The viewer under Xvfb, looking closely: fit, zoom and pan of the images, 1:1, the panel hidden, the render
size following the window, the crosshair and magnifier, the inspector's units and opaque fragments, the
resizable side panel, every text fitting its room at 1280 x 720, and a HiDPI content scale.

One viewer process runs a script at 1280 x 720 and writes, at each checkpoint,
a screenshot (window, both images, the scene they show) and a dump of the view
state (placements, image view, inspector, the text report). This process
checks them against ``softrender.render`` of the dumped scene and against the
placement maths of :mod:`viewer.compositor`, worked out here from the dumped
view (never from the viewer's own screenshot alone).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from support import early, finished_process, process_record, result, viewer_helpers

import softrender
from softrender.image_io import load_png
from softrender.pipeline.inspect import inspect_pixel
from viewer import compositor as comp
from viewer import zoom
from viewer.compositor import Rect, fit_scale, pane_size, panes
from viewer.view import SIDEBAR_W, STATUS_H

pytestmark = pytest.mark.display

WINDOW = (1280, 720)
LOOK_SCENE = """\
# a sphere in front of a wall: at the middle pixel the depth test has a winner and losers
[render]
size = [160, 120]
clear_color = [0.95, 0.95, 0.95, 1.0]
cull = "none"

[camera]
eye = [0.0, -4.0, 0.0]
target = [0.0, 0.0, 0.0]
up = [0.0, 0.0, 1.0]

[[objects]]
name = "ball"
shape = "sphere"
shader = "blinn_phong"
color = [0.85, 0.35, 0.3]
scale = 0.8

[[objects]]
name = "wall"
shape = "plane"
shader = "color"
color = [0.3, 0.5, 0.8]
rotate = [90.0, 0.0, 0.0]
translate = [0.0, 1.0, 0.0]
scale = 3.0
"""
PIXEL = (80, 60)


def _view_area(sidebar=SIDEBAR_W, window=WINDOW, status=STATUS_H):
    return Rect(sidebar, 0, window[0] - sidebar, window[1] - status)


@early("look_run")
def run_the_viewer_through_the_look_script(folder) -> dict:
    """The viewer's one process through the script below: a fresh Python under Xvfb that depends on nothing else
    the suite does, so it runs beside it from its start (``early`` in tests/support.py), on an X server number of
    its own."""
    import shutil

    if shutil.which("xvfb-run") is None:
        return {"skip": "xvfb-run is not installed (apt-get install xvfb xauth): the viewer needs a display"}
    d = Path(folder)
    scene = d / "look.toml"
    scene.write_text(LOOK_SCENE)
    fit_pane = panes("side_by_side", _view_area())[0]
    s = fit_scale(fit_pane.w, fit_pane.h, 160, 120)
    ox, oy = int(fit_pane.x + (fit_pane.w - 160 * s) / 2 + 0.5), int(fit_pane.y + (fit_pane.h - 120 * s) / 2 + 0.5)
    x, y = ox + (PIXEL[0] + 0.5) * s, oy + (PIXEL[1] + 0.5) * s
    at = lambda name: [["screenshot", str(d / f"{name}.png")], ["dump", str(d / f"{name}.json")]]
    dump = lambda name: [["dump", str(d / f"{name}.json")]]
    script = [
        ["overlay", False],  # the window's images alone: the editing overlay draws over them (test_edit.py)
        ["check_text"], ["expand_panels"],
        ["mouse", x, y], ["wait_fragments"], ["wait", 2], *at("fit"),
        ["zoom_by", 2, x, y], ["wait", 1], *at("zoomed"),
        ["drag", "middle", 30, 20], ["wait", 1], *at("panned"),
        ["key", "0"], ["wait", 1], *dump("one"),
        ["key", "EQUAL"], ["wait", 1], *dump("plus"),
        ["key", "MINUS"], ["key", "MINUS"], ["wait", 1], *dump("minus"),
        ["key", "F"], ["wait", 1], *dump("fitagain"),
        # Ctrl + wheel through the X server (GLFW's own key state decides): the images zoom, not the camera
        ["x_move", x, y], ["wait", 3], ["x_key", "Control_L", True], ["wait", 3],
        ["x_button", 4, True], ["x_button", 4, False], ["wait", 3], ["x_key", "Control_L", False], ["wait", 3],
        *dump("ctrlwheel"),
        ["x_button", 4, True], ["x_button", 4, False], ["wait", 3], *dump("wheel"),  # the wheel alone: the camera
        ["undo"], ["key", "F"], ["wait", 1],
        ["key", "F2"], ["wait", 1], *dump("nopanel"), ["key", "F2"],
        ["follow_window"], ["wait", 1], *at("follow"), ["follow_window", False],
        ["mouse", 5, 5], ["wait", 1],
        ["ui_drag", SIDEBAR_W - 2, 300, SIDEBAR_W + 98, 300], *dump("resized"),
        ["key", "F1"],  # the help window too
        ["open", str(d / ("a-folder-with-a-rather-long-name-" * 4) / "missing-scene.toml")], ["wait", 2],
        *at("texts"),
    ]
    proc = viewer_helpers().run_viewer(scene, script=script, frames=2, window_size=WINDOW, timeout=240, server=200)
    return {"folder": str(d), **process_record(proc)}


@pytest.fixture(scope="module")
def look_run():
    data = result("look_run")
    proc = finished_process(data)
    assert proc.returncode == 0, f"viewer failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}"
    assert "internal error" not in proc.stderr and "Traceback" not in proc.stderr, proc.stderr
    assert "gave up" not in proc.stderr, proc.stderr
    return Path(data["folder"])


def _dump(d, name):
    return json.loads((d / f"{name}.json").read_text())


def _shot(d, name):
    soft = load_png(d / f"{name}-soft.png")
    window = load_png(d / f"{name}.png")
    scene = softrender.load_scene(d / f"{name}-scene.toml")
    assert np.array_equal(soft, softrender.render(scene)), f"{name}: software image differs from softrender.render"
    return soft, load_png(d / f"{name}-gl.png"), window, scene


def _placements(dump):
    return {p["source"]: p for p in dump["view"]["placements"]}


def _sampled(image, p):
    """What the window shows in placement ``p`` (a dumped one): nearest sampling of ``image`` at each window
    pixel centre, as the compositor's texture lookup does."""
    x, y, w, h = p["rect"]
    ox, oy = p["origin"]
    s = p["scale"]
    ys, xs = np.mgrid[y:y + h, x:x + w]
    rows = np.clip(np.floor((ys + 0.5 - oy) / s).astype(int), 0, image.shape[0] - 1)
    cols = np.clip(np.floor((xs + 0.5 - ox) / s).astype(int), 0, image.shape[1] - 1)
    return image[rows, cols]


def _outside_overlays(p, dump, mask):
    """``mask`` (over placement ``p``'s rect) with the crosshair's neighbourhood and the magnifier cleared."""
    x, y, w, h = p["rect"]
    out = mask.copy()
    ins = dump["view"]["inspected"]
    if ins is not None:
        ox, oy = p["origin"]
        s = p["scale"]
        cx, cy = ox + (ins[0] + 0.5) * s, oy + (ins[1] + 0.5) * s
        r = s / 2 + 20
        out[max(int(cy - r - y), 0):max(int(cy + r - y) + 1, 0), max(int(cx - r - x), 0):max(int(cx + r - x) + 1, 0)] \
            = False
    return out


def test_fit_fills_the_pane_aspect_kept_both_halves_alike(look_run):
    d = look_run
    soft, gl, window, scene = _shot(d, "fit")
    dump = _dump(d, "fit")
    ps = _placements(dump)
    pane = panes("side_by_side", _view_area())[0]
    s = fit_scale(pane.w, pane.h, 160, 120)
    assert ps["soft"]["scale"] == pytest.approx(s) and ps["gl"]["scale"] == pytest.approx(s)
    assert s > 2.5  # the 160 x 120 image fills its pane's width (not the 2x a whole zoom would give)
    assert ps["soft"]["rect"][2] >= pane.w - 1
    # nearest magnification: every window pixel is the image pixel under its centre (away from the overlays)
    for name, image in (("soft", soft), ("gl", gl)):
        p = ps[name]
        x, y, w, h = p["rect"]
        shown = window[y:y + h, x:x + w]
        same = (shown == _sampled(image, p)).all(axis=2)
        keep = _outside_overlays(p, dump, np.ones_like(same))
        assert same[keep].mean() > 0.995, f"{name}: {same[keep].mean():.4f} of the pixels match"


def test_zoom_at_the_cursor_keeps_the_point_and_shows_exact_pixels(look_run):
    d = look_run
    fit, zoomed = _dump(d, "fit"), _dump(d, "zoomed")
    soft, gl, window, scene = _shot(d, "zoomed")
    s0 = _placements(fit)["soft"]["scale"]
    k = zoom.step_zoom(zoom.step_zoom(s0, 1), 1)
    assert k == int(k) and k >= 4
    ps = _placements(zoomed)
    assert zoomed["view"]["zoom"] == k
    # the image point under the cursor stays under it
    p0, p1 = _placements(fit)["soft"], ps["soft"]
    u = (PIXEL[0] + 0.5, PIXEL[1] + 0.5)
    before = (p0["origin"][0] + u[0] * s0, p0["origin"][1] + u[1] * s0)
    after = (p1["origin"][0] + u[0] * k, p1["origin"][1] + u[1] * k)
    assert abs(before[0] - after[0]) <= 1 and abs(before[1] - after[1]) <= 1
    # locked: the same view in both panes
    assert ps["soft"]["origin"][0] - ps["soft"]["pane"][0] == ps["gl"]["origin"][0] - ps["gl"]["pane"][0]
    assert ps["soft"]["origin"][1] == ps["gl"]["origin"][1]
    # k x k blocks, exactly (nearest), in both halves
    for name, image in (("soft", soft), ("gl", gl)):
        p = ps[name]
        x, y, w, h = p["rect"]
        same = (window[y:y + h, x:x + w] == _sampled(image, p)).all(axis=2)
        keep = _outside_overlays(p, zoomed, np.ones_like(same))
        mx, my, mw, mh = magnifier_rect_of(p)
        keep[max(my - 2 - y, 0):my + mh + 2 - y, max(mx - 2 - x, 0):mx + mw + 2 - x] = False
        assert same[keep].all(), f"{name}: {(~same[keep]).sum()} pixels differ"


def magnifier_rect_of(p):
    from viewer.compositor import Placement

    pl = Placement("soft", Rect(*p["rect"]), p["scale"], "", tuple(p["origin"]), Rect(*p["pane"]), tuple(p["size"]))
    m = comp.magnifier_rect(pl)
    return m.x, m.y, m.w, m.h


def test_middle_drag_pans_the_images_not_the_camera(look_run):
    d = look_run
    zoomed, panned = _dump(d, "zoomed"), _dump(d, "panned")
    k = zoomed["view"]["zoom"]
    assert panned["view"]["zoom"] == k
    (cx, cy), (px, py) = zoomed["view"]["center"], panned["view"]["center"]
    assert px == pytest.approx(cx - 30 / k) and py == pytest.approx(cy - 20 / k)
    assert panned["document"]["camera_eye"] == zoomed["document"]["camera_eye"]
    assert panned["generation"] == zoomed["generation"]  # no edit, no new render
    assert not panned["document"]["dirty"]


def test_zoom_keys_one_to_one_and_fit(look_run):
    d = look_run
    assert _dump(d, "one")["view"]["zoom"] == 1.0
    assert all(p["scale"] == 1.0 for p in _dump(d, "one")["view"]["placements"])
    assert _dump(d, "plus")["view"]["zoom"] == 2.0
    assert _dump(d, "minus")["view"]["zoom"] == pytest.approx(2 / 3)
    fit = _dump(d, "fitagain")["view"]
    assert fit["zoom"] is None and fit["center"] is None
    assert fit["placements"] == _dump(d, "fit")["view"]["placements"]


def test_ctrl_wheel_zooms_the_images_the_wheel_the_camera(look_run):
    d = look_run
    fit, ctrl, wheel = _dump(d, "fitagain"), _dump(d, "ctrlwheel"), _dump(d, "wheel")
    s0 = _placements(fit)["soft"]["scale"]
    assert ctrl["view"]["zoom"] == zoom.step_zoom(s0, 1)
    assert ctrl["document"]["camera_eye"] == fit["document"]["camera_eye"] and not ctrl["document"]["dirty"]
    # about the cursor: the image point under it stays
    p0, p1 = _placements(fit)["soft"], _placements(ctrl)["soft"]
    k = ctrl["view"]["zoom"]
    u = (PIXEL[0] + 0.5, PIXEL[1] + 0.5)
    assert abs((p0["origin"][0] + u[0] * s0) - (p1["origin"][0] + u[0] * k)) <= 1
    assert abs((p0["origin"][1] + u[1] * s0) - (p1["origin"][1] + u[1] * k)) <= 1
    assert wheel["view"]["zoom"] == k and wheel["document"]["camera_eye"] != ctrl["document"]["camera_eye"]


def test_hidden_panel_lets_the_images_fill_the_window(look_run):
    v = _dump(look_run, "nopanel")["view"]
    assert v["sidebar_width"] == 0
    pane = panes("side_by_side", _view_area(sidebar=0))[0]
    soft = _placements({"view": v})["soft"]
    assert soft["pane"] == [pane.x, pane.y, pane.w, pane.h] and pane.x == comp.GAP
    assert soft["scale"] == pytest.approx(fit_scale(pane.w, pane.h, 160, 120))
    assert soft["scale"] > _placements(_dump(look_run, "fit"))["soft"]["scale"]


def test_render_size_follows_the_window(look_run):
    d = look_run
    soft, gl, window, scene = _shot(d, "follow")
    v = _dump(d, "follow")["view"]
    want = pane_size("side_by_side", _view_area())
    assert tuple(v["render_size"]) == want == tuple(scene.render.size)
    assert soft.shape[:2] == (want[1], want[0]) == gl.shape[:2]
    assert all(p["scale"] == 1.0 for p in v["placements"])
    import glref

    assert np.abs(gl.astype(int) - glref.render(scene).astype(int)).max() <= 1
    # the scene itself keeps its size: following the window is no edit
    assert _dump(d, "follow")["document"]["dirty"] is False
    assert softrender.load_scene(d / "look.toml").render.size == (160, 120)


def test_crosshair_and_magnifier_at_the_inspected_pixel(look_run):
    d = look_run
    soft, gl, window, scene = _shot(d, "fit")
    dump = _dump(d, "fit")
    assert dump["view"]["inspected"] == list(PIXEL)
    magenta = np.array([round(255 * c) for c in comp.CROSSHAIR[:3]])
    for name, image in (("soft", soft), ("gl", gl)):
        p = _placements(dump)[name]
        s, (ox, oy) = p["scale"], p["origin"]
        # the frame around the pixel: the row just above it is magenta across the pixel's width
        x0, y0 = int(np.floor(ox + PIXEL[0] * s)), int(np.floor(oy + PIXEL[1] * s))
        x1 = int(np.floor(ox + (PIXEL[0] + 1) * s))
        assert (window[y0 - 1, x0:x1, :3] == magenta).all()
        # the magnifier: the square of pixels around it, MAGNIFIER_ZOOM x, its centre framed
        mx, my, mw, mh = magnifier_rect_of(p)
        half = comp.MAGNIFIER_PIXELS // 2
        for i in range(comp.MAGNIFIER_PIXELS):
            for j in range(comp.MAGNIFIER_PIXELS):
                row, col = PIXEL[1] - half + i, PIXEL[0] - half + j
                block = window[my + i * comp.MAGNIFIER_ZOOM + 2:my + (i + 1) * comp.MAGNIFIER_ZOOM - 2,
                               mx + j * comp.MAGNIFIER_ZOOM + 2:mx + (j + 1) * comp.MAGNIFIER_ZOOM - 2]
                assert (block == image[row, col]).all(), f"{name}: magnifier block ({i}, {j})"
        c = mx + half * comp.MAGNIFIER_ZOOM
        assert (window[my + half * comp.MAGNIFIER_ZOOM - 1, c:c + comp.MAGNIFIER_ZOOM, :3] == magenta).all()


def test_inspector_values_in_both_units_and_the_opaque_fragments(look_run):
    d = look_run
    soft, gl, window, scene = _shot(d, "fit")
    dump = _dump(d, "fit")
    lines = dump["view"]["pixel_lines"]
    c = soft[PIXEL[1], PIXEL[0]]
    want = "rgba8 " + " ".join(f"{int(v):3d}" for v in c) + "  float " + " ".join(f"{v / 255:.3f}" for v in c)
    assert lines[1] == "software  " + want
    assert lines[3].startswith("OpenGL    rgba8 ") and "  float " in lines[3]
    f = dump["fragments"]
    assert (f["col"], f["row"]) == PIXEL and f["steps"] == []
    expected = inspect_pixel(scene, *PIXEL).opaque_fragments
    rows = f["opaque_fragments"]
    assert len(rows) == len(expected) >= 3  # the ball's front and back, the wall
    for row, e in zip(rows, expected):
        assert (row["object_index"], row["fate"], row["color8"]) == (e.object_index, e.fate, list(e.color8))
        assert row["depth"] == pytest.approx(e.depth, abs=1e-12)
    winner = [r for r in rows if r["winner"]]
    assert len(winner) == 1 and winner[0]["object"] == "ball" and winner[0]["color8"] == c.tolist()
    assert {r["object"] for r in rows if not r["winner"]} == {"ball", "wall"}  # the losers: the back, the wall
    assert any("WINNER" in line[0] for line in f["lines"]) and all("rgba8" in line[1] for line in f["lines"])


def test_side_panel_resizes_by_its_edge(look_run):
    v = _dump(look_run, "resized")["view"]
    assert abs(v["sidebar_width"] - (SIDEBAR_W + 100)) <= 3
    pane = panes("side_by_side", _view_area(sidebar=int(round(v["sidebar_width"]))))[0]
    assert _placements({"view": v})["soft"]["pane"] == [pane.x, pane.y, pane.w, pane.h]


def _check_texts(dump):
    report = dump["view"]["text_report"]
    names = {r[0] for r in report}
    assert {"status line 1", "status line 2", "status line 3", "status bar", "caption soft",
            "caption gl"} <= names
    assert any(n.startswith("side panel: ") for n in names) and "keys table" in names
    cut = [r for r in report if r[2] > r[3] + 0.5]
    assert not cut, "cut off (where, text, width, room): " + "; ".join(map(str, cut))


@pytest.mark.parametrize("name", ["fit", "zoomed", "resized", "texts"])
def test_no_text_is_cut_off_at_1280x720(look_run, name):
    dump = _dump(look_run, name)
    assert dump["view"]["framebuffer"] == list(WINDOW)
    _check_texts(dump)
    if name == "texts":  # a long error message is shortened to its room, with an ellipsis
        msg = [r for r in dump["view"]["text_report"] if r[0] == "status message"]
        assert msg and msg[-1][1].endswith("...") and "missing-scene.toml" not in msg[-1][1]


def test_hidpi_content_scale(tmp_path, viewer_runner):
    scene = tmp_path / "look.toml"
    scene.write_text(LOOK_SCENE)
    window = (2560, 1440)  # a 1280 x 720 screen at twice the pixels
    script = [["check_text"], ["expand_panels"], ["wait", 2], ["dump", str(tmp_path / "hidpi.json")]]
    proc = viewer_runner(scene, script=script, frames=2, window_size=window, screen=(2600, 1500),
                         env={"SOFTRENDER_UI_SCALE": "2"}, timeout=240)
    assert proc.returncode == 0, f"viewer failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}"
    assert "Traceback" not in proc.stderr, proc.stderr
    dump = json.loads((tmp_path / "hidpi.json").read_text())
    v = dump["view"]
    assert v["ui_scale"] == 2.0 and v["pixel_ratio"] == 1.0 and v["framebuffer"] == list(window)
    assert v["font_scale"] == 2.0           # fonts and imgui's sizes twice as large
    assert v["sidebar_width"] == 2 * SIDEBAR_W
    pane = panes("side_by_side", Rect(2 * SIDEBAR_W, 0, window[0] - 2 * SIDEBAR_W, window[1] - 2 * STATUS_H), 2.0)[0]
    assert _placements(dump)["soft"]["pane"] == [pane.x, pane.y, pane.w, pane.h]
    _check_texts(dump)
