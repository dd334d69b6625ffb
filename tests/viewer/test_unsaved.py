"""Never losing work: the unsaved mark, asking before edits are lost, undo / redo, shortcuts and text fields.

The session's history and the dialog's logic are tested without a window; the
display test drives the real window through the scripted harness under Xvfb.
"""

from __future__ import annotations

import json
import types
from pathlib import Path

import pytest
from support import early, finished_process, process_record, result, viewer_helpers

import softrender
from viewer.compositor import Rect, place
from viewer.controllers import keyboard, script, unsaved
from viewer.controllers.camera import CameraController
from viewer.state import UNDO_STEPS, Session
from viewer.view import ViewState


def _session(tmp_path, text):
    p = tmp_path / "a.toml"
    p.write_text(text)
    return Session(softrender.load_scene(str(p)), str(p)), p


def _app(s):
    v = ViewState()
    v.placements = place("side_by_side", Rect(0, 0, 400, 300), s.scene.render.size, False)
    app = types.SimpleNamespace(session=s, view=v, camera=CameraController(s, v))
    app.set_layout = lambda name: setattr(v, "layout", name)
    return app


def _fov(s, value):
    return s.edit(lambda sc: setattr(sc.camera, "fov_y", float(value)), "fov")


def test_edits_mark_the_scene_dirty_and_saving_or_undoing_clears_it(tmp_path, small_scene_text):
    s, p = _session(tmp_path, small_scene_text)
    assert not s.dirty
    _fov(s, 30.0)
    assert s.dirty and s.undo_depth == 1
    assert s.save()
    assert not s.dirty
    _fov(s, 31.0)
    assert s.dirty
    s.undo()  # back to the saved state: clean again
    assert not s.dirty and s.scene.camera.fov_y == 30.0
    s.redo()
    assert s.dirty and s.scene.camera.fov_y == 31.0
    assert s.open(str(p))  # opening starts a clean history
    assert not s.dirty and s.undo_depth == 0 and s.redo_depth == 0


def test_undo_redo_over_more_than_100_steps(tmp_path, small_scene_text):
    s, _ = _session(tmp_path, small_scene_text)
    fov0 = s.scene.camera.fov_y
    values = [20.0 + 0.25 * k for k in range(150)]
    for v in values:
        assert _fov(s, v)
    assert s.undo_depth == 150
    for k in range(149, 0, -1):  # each undo restores the value before that step
        assert s.undo()
        assert s.scene.camera.fov_y == values[k - 1]
    assert s.undo() and s.scene.camera.fov_y == fov0 and not s.dirty
    assert not s.undo()  # nothing more: said so, the scene stays
    assert s.messages[-1].text == "nothing to undo" and s.scene.camera.fov_y == fov0
    for k in range(150):
        assert s.redo() and s.scene.camera.fov_y == values[k]
    assert not s.redo()
    s.undo()
    _fov(s, 99.0)  # a new edit after an undo drops the redo steps
    assert s.redo_depth == 0


def test_history_keeps_the_last_UNDO_STEPS(tmp_path, small_scene_text):
    s, _ = _session(tmp_path, small_scene_text)
    for k in range(UNDO_STEPS + 20):
        _fov(s, 10.0 + 0.1 * k)
    assert s.undo_depth == UNDO_STEPS
    while s.undo_depth:
        s.undo()
    assert s.scene.camera.fov_y == pytest.approx(10.0 + 0.1 * 19)


def test_a_held_widget_or_a_drag_is_one_step(tmp_path, small_scene_text):
    s, _ = _session(tmp_path, small_scene_text)
    fov0 = s.scene.camera.fov_y
    s.merging = True  # what the app sets while a slider is held
    for v in (21.0, 22.0, 23.0):
        _fov(s, v)
    assert s.undo_depth == 1
    s.edit(lambda sc: setattr(sc.render, "cull", "back"), "cull")  # another widget: its own step
    s.merging = False
    assert s.undo_depth == 2
    s.undo()
    s.undo()
    assert s.scene.camera.fov_y == fov0
    app = _app(s)
    eye0 = s.scene.camera.eye
    for _ in range(2):  # two drags, each applied in several pieces: two steps
        app.camera.mouse_button("left", True, 100, 150)
        for k in range(5):
            app.camera.cursor_moved(100 + 8 * (k + 1), 150)
            app.camera.apply_drag()
        app.camera.mouse_button("left", False, 140, 150)
        app.camera.apply_drag()
    assert s.undo_depth == 2
    s.undo()
    s.undo()
    assert s.scene.camera.eye == eye0


def test_the_file_does_not_reload_over_unsaved_edits(tmp_path, small_scene_text):
    s, p = _session(tmp_path, small_scene_text)
    _fov(s, 33.0)
    p.write_text(small_scene_text.replace("[0.95, 0.95, 0.95, 1.0]", "[0.1, 0.1, 0.1, 1.0]"))
    assert not s.poll_file(now=1e9, interval=0.0)
    assert s.scene.camera.fov_y == 33.0 and "not reloaded over the unsaved edits" in s.messages[-1].text


def test_open_reload_quit_ask_first_with_unsaved_edits(tmp_path, small_scene_text):
    s, p = _session(tmp_path, small_scene_text)
    other = tmp_path / "b.toml"
    other.write_text(small_scene_text)
    app = _app(s)
    script.run_action(app, ["open", str(other)])  # clean: opens at once
    assert s.path == str(other) and app.view.confirm is None
    _fov(s, 35.0)
    for action in (["open", str(p)], ["reload"], ["quit"]):
        script.run_action(app, action)
        assert app.view.confirm == action and s.path == str(other) and not app.view.quit
        script.run_action(app, ["confirm", "cancel"])
        assert app.view.confirm is None and s.dirty and s.scene.camera.fov_y == 35.0
    keyboard.press(app, "ESCAPE")
    assert app.view.confirm == ["quit"] and not app.view.quit
    keyboard.press(app, "4")  # the dialog is up: no other shortcut
    assert app.view.layout == "side_by_side"
    keyboard.press(app, "ESCAPE")  # Esc in the dialog cancels
    assert app.view.confirm is None and not app.view.quit
    script.run_action(app, ["open", str(p)])
    script.run_action(app, ["confirm", "save"])  # saved to b.toml, then opened a.toml
    assert s.path == str(p) and not s.dirty
    assert softrender.load_scene(str(other)).camera.fov_y == 35.0
    _fov(s, 36.0)
    script.run_action(app, ["quit"])
    script.run_action(app, ["confirm", "discard"])
    assert app.view.quit


def test_save_that_fails_keeps_asking(small_scene_text):
    s = Session(softrender.Scene(objects=[softrender.Object(shape="torus")]))  # built-in: no file
    app = _app(s)
    _fov(s, 40.0)
    unsaved.request(app, "quit")
    unsaved.confirm(app, "save")
    assert app.view.confirm == ["quit"] and not app.view.quit and "no file name" in s.messages[-1].text


def test_ctrl_z_and_shift_undo_and_redo(tmp_path, small_scene_text):
    s, _ = _session(tmp_path, small_scene_text)
    app = _app(s)
    fov0 = s.scene.camera.fov_y
    _fov(s, 25.0)
    keyboard.press(app, "Z", ctrl=True)
    assert s.scene.camera.fov_y == fov0
    keyboard.press(app, "Z", shift=True, ctrl=True)
    assert s.scene.camera.fov_y == 25.0
    keyboard.press(app, "Z", ctrl=True)
    keyboard.press(app, "Y", ctrl=True)
    assert s.scene.camera.fov_y == 25.0


# -- the real window -------------------------------------------------------------------------------


# 60 characters in one burst, shortcut letters among them (target camera / light, layout 2, move forward /
# back, screenshot, if they fired)
TYPED = ("scenes/cl2wsp-" * 5)[:60]
FOVS = [30.0 + 0.125 * k for k in range(110)]


@early("window_run")
def run_the_viewer_through_the_unsaved_script(folder) -> dict:
    """The viewer through the script of :func:`test_in_the_window`: a fresh Python under Xvfb that depends on
    nothing else the suite does, so it runs beside it from its start (``early`` in tests/support.py), on an X
    server number of its own."""
    import shutil

    if shutil.which("xvfb-run") is None:
        return {"skip": "xvfb-run is not installed (apt-get install xvfb xauth): the viewer needs a display"}
    tmp_path = Path(folder)
    small_scene_text = viewer_helpers().SMALL_SCENE
    scene = tmp_path / "small.toml"
    scene.write_text(small_scene_text)
    other = tmp_path / "other.toml"
    other.write_text(small_scene_text.replace("[0.95, 0.95, 0.95, 1.0]", "[0.2, 0.3, 0.4, 1.0]"))
    d = lambda name: ["dump", str(tmp_path / f"{name}.json")]
    typed, fovs = TYPED, FOVS
    script = [
        d("clean"),
        ["focus", "open"], ["wait", 2], ["type", typed], ["wait", 2], d("typed"),
        ["blur"], ["wait", 2], ["key", "L"], ["wait", 1], d("shortcut"), ["key", "C"],
        ["set", "render.clear_color", [0.5, 0.1, 0.1, 1.0]], ["wait", 2], d("edited"),
        ["open", str(other)], ["wait", 2], d("asked"),
        ["confirm", "cancel"], ["wait", 2], d("cancelled"),
        ["open", str(other)], ["wait", 1], ["confirm", "discard"], ["wait", 2], d("discarded"),
        *[["set", "camera.fov_y", f] for f in fovs], d("edits"),
        ["undo", 60], d("undo60"), ["undo", 50], ["wait", 2], d("undo110"),
        ["redo", 110], d("redo110"),
        ["drag", "left", 40, -20, 8], ["wait", 3], d("dragged"),
        ["key", "Z", "ctrl"], d("drag_undone"),
        ["key", "ESCAPE"], ["wait", 2], d("esc"), ["confirm", "cancel"],
        ["close_window"], ["wait", 2], d("close"), ["confirm", "discard"],
        ["wait", 2], d("after_quit"),  # never run: the viewer quit
    ]
    proc = viewer_helpers().run_viewer(scene, script=script, frames=2, timeout=300, server=600)
    return {"folder": str(tmp_path), "scene": str(scene), "other": str(other), **process_record(proc)}


@pytest.fixture(scope="module")
def window_run():
    return result("window_run")


@pytest.mark.display
def test_in_the_window(window_run):
    proc = finished_process(window_run)
    tmp_path, scene, other = Path(window_run["folder"]), window_run["scene"], window_run["other"]
    typed, fovs = TYPED, FOVS
    assert proc.returncode == 0, f"viewer failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}"
    assert "internal error" not in proc.stderr and "Traceback" not in proc.stderr, proc.stderr

    def doc(name):
        return json.loads((tmp_path / f"{name}.json").read_text())["document"]

    def scene_of(name):
        return softrender.load_scene(str(tmp_path / f"{name}-scene.toml"))

    clean = doc("clean")
    assert not clean["dirty"] and clean["title"] == "softrender view - small.toml"
    t = doc("typed")  # the field has every character; no shortcut fired
    assert len(typed) == 60 and t["open_path"] == typed
    assert (t["target"], t["layout"], t["camera_eye"]) == ("camera", "side_by_side", clean["camera_eye"])
    assert t["screenshot_pending"] is None and t["screenshots"] == [] and not t["dirty"]
    assert doc("shortcut")["target"] == "light"  # the same key outside the field does fire
    e = doc("edited")
    assert e["dirty"] and e["title"] == "softrender view - *small.toml"
    a = doc("asked")
    assert a["confirm"] == ["open", str(other)] and a["path"] == str(scene)
    c = doc("cancelled")
    assert c["confirm"] is None and c["path"] == str(scene) and c["dirty"]
    assert scene_of("cancelled").render.clear_color == (0.5, 0.1, 0.1, 1.0)
    x = doc("discarded")
    assert x["path"] == str(other) and not x["dirty"] and x["undo"] == 0
    assert x["title"] == "softrender view - other.toml"
    assert scene_of("discarded").render.clear_color == (0.2, 0.3, 0.4, 1.0)
    fov0 = scene_of("discarded").camera.fov_y
    assert doc("edits")["undo"] == 110 and scene_of("edits").camera.fov_y == fovs[-1]
    assert scene_of("undo60").camera.fov_y == fovs[110 - 60 - 1] and doc("undo60")["redo"] == 60
    u = doc("undo110")
    assert scene_of("undo110").camera.fov_y == fov0 and not u["dirty"] and u["title"] == "softrender view - other.toml"
    assert scene_of("redo110").camera.fov_y == fovs[-1] and doc("redo110")["dirty"]
    dragged = doc("dragged")
    assert dragged["undo"] == 111 and dragged["camera_eye"] != doc("redo110")["camera_eye"]  # one step
    assert doc("drag_undone")["camera_eye"] == doc("redo110")["camera_eye"]
    assert doc("esc")["confirm"] == ["quit"] and doc("close")["confirm"] == ["quit"]
    assert not (tmp_path / "after_quit.json").exists()
