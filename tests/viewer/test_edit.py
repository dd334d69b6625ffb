"""Editing scenes in the viewer: models opened as scenes, objects added, removed, duplicated, picked and moved.

The editing functions are tested without a window; the display tests drive the
real window through the scripted harness (and the command line) under Xvfb.
"""

from __future__ import annotations

import copy
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import softrender

ROOT = Path(__file__).resolve().parents[2]


def shared_model(name: str) -> Path:
    """``shared/models/NAME`` beside the checkout (or beside a folder above it: a worktree); skip if absent."""
    for parent in ROOT.parents:
        p = parent / "shared" / "models" / name
        if p.exists():
            return p
    pytest.skip(f"test model {name} not found in a shared/models/ folder beside the checkout")


def run_cli(*args, timeout=180) -> subprocess.CompletedProcess:
    """``softrender ARGS`` under ``xvfb-run``."""
    xvfb = shutil.which("xvfb-run")
    if xvfb is None:
        pytest.skip("xvfb-run is not installed (apt-get install xvfb xauth): the viewer needs a display")
    return subprocess.run([xvfb, "-a", "-s", "-screen 0 1600x900x24", sys.executable, "-m", "softrender_tools.cli",
                           *map(str, args)], cwd=ROOT, capture_output=True, text=True, timeout=timeout,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})


def _load_png(path):
    from PIL import Image

    return np.asarray(Image.open(path).convert("RGBA"))


def test_view_a_model_opens_the_default_scene_around_it(tmp_path):
    teapot = shared_model("teapot.obj")
    out = tmp_path / "teapot.png"
    proc = run_cli("view", teapot, "--frames", "3", "--screenshot", out, "--size", "160x120")
    assert proc.returncode == 0, proc.stderr
    assert "malformed" not in proc.stderr and "torus" not in proc.stderr, proc.stderr
    shown = softrender.load_scene(tmp_path / "teapot-scene.toml")
    assert [Path(o.mesh).name for o in shown.objects] == ["teapot.obj"]
    assert shown.camera == softrender.load_scene(teapot).camera  # the same builder as render and compare
    for half in ("soft", "gl"):
        img = _load_png(tmp_path / f"teapot-{half}.png")
        covered = np.abs(img[..., :3].astype(int) - img[0, 0, :3].astype(int)).max(axis=2) > 8
        assert covered.mean() > 0.08, half  # the teapot fills a good part of the image


def test_view_a_file_that_is_neither_a_scene_nor_a_mesh_is_one_line_and_exit_2(tmp_path):
    notes = tmp_path / "notes.txt"
    notes.write_text("not a scene [\n")
    proc = run_cli("view", notes, "--frames", "2")
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        f"softrender view: {notes}: is neither a scene file (TOML, or Collada .dae) nor a mesh file "
        "(.obj, .ply, .stl, .gltf, .glb)"]
    proc = run_cli("view", tmp_path / "missing.stl", "--frames", "2")
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1 and "does not exist" in proc.stderr


# -- without a window -------------------------------------------------------------------------------------------------

from softrender.transform import look_at, perspective  # noqa: E402
from viewer import editing, overlay  # noqa: E402
from viewer.state import Session  # noqa: E402

FLAT = """
[render]
size = [96, 72]
clear_color = [0.0, 0.0, 0.0, 1.0]

[camera]
eye = [0.4, -3.0, 2.0]
target = [0.0, 0.0, 0.0]
up = [0.0, 0.0, 1.0]

[[objects]]
name = "ring"
shape = "torus"
shader = "color"
color = [1.0, 0.0, 0.0]

[[objects]]
name = "ball"
shape = "sphere"
shader = "color"
color = [0.0, 1.0, 0.0]
translate = [0.5, -0.6, 0.3]
scale = [0.5, 0.5, 0.5]

[[objects]]
name = "box"
shape = "cube"
shader = "color"
color = [0.0, 0.0, 1.0]
translate = [-0.9, 0.3, -0.2]
rotate = [20.0, 10.0, 35.0]
"""


def _flat(tmp_path, text=FLAT):
    p = tmp_path / "flat.toml"
    p.write_text(text)
    return Session(softrender.load_scene(str(p)), str(p))


def test_pick_finds_the_object_opengl_draws_at_the_pixel(tmp_path, gl):
    """The oracle is OpenGL's image of flat-coloured objects: each pixel's colour names the object in front."""
    s = _flat(tmp_path)
    sc = s.scene
    img = gl.render(sc)[..., :3].astype(int)
    colours = {(255, 0, 0): 0, (0, 255, 0): 1, (0, 0, 255): 2, (0, 0, 0): None}
    h, w = img.shape[:2]
    checked = {k: 0 for k in colours.values()}
    for row in range(1, h - 1, 4):
        for col in range(1, w - 1, 4):
            block = img[row - 1:row + 2, col - 1:col + 2].reshape(-1, 3)
            if (block != block[0]).any():
                continue  # an edge: a pixel centre there may fall either way
            want = colours[tuple(block[0])]
            assert editing.pick(sc, col, row) == want, (col, row)
            checked[want] += 1
    assert all(n > 5 for n in checked.values()), checked  # every object (and the background) was tried
    for col, row in ((10, 10), (48, 36), (60, 50), (30, 40), (70, 20)):  # the slow reference agrees
        assert editing.pick(sc, col, row) == editing.pick_reference(sc, col, row)


def test_pick_skips_hidden_objects_and_what_is_outside_near_and_far(tmp_path):
    s = _flat(tmp_path)
    sc = s.scene
    col, row = _image_xy(sc, np.array(sc.objects[1].translate))  # the ball's centre: nothing in front of it
    assert editing.pick(sc, col, row) == 1
    sc.objects[1].visible = False
    assert editing.pick(sc, col, row) != 1
    sc.objects[1].visible = True
    sc.camera.far = 1.0  # everything beyond the far plane
    assert editing.pick(sc, col, row) is None


def test_add_remove_duplicate_are_undoable_steps(tmp_path):
    s = _flat(tmp_path)
    names0 = [o.name for o in s.scene.objects]
    assert editing.add_shape(s, "helix", {"turns": 2.0, "sides": 16})  # sides = 16 is the default: left out
    o = s.scene.objects[-1]
    assert (o.shape, o.shape_params, o.name, s.selected_object) == ("helix", {"turns": 2.0}, "helix", 3)
    assert not editing.add_shape(s, "helix", {"turns": 0.0})  # out of the declared range: refused, said why
    assert "turns" in s.messages[-1].text and len(s.scene.objects) == 4
    assert not editing.add_shape(s, "teacup")
    assert editing.duplicate_object(s, 1)
    dup = s.scene.objects[-1]
    assert dup.name == "ball copy" and dup.shape == "sphere" and dup.translate != s.scene.objects[1].translate
    assert editing.remove_object(s, 0)
    assert [o.name for o in s.scene.objects] == ["ball", "box", "helix", "ball copy"]
    assert s.undo_depth == 3 and s.dirty
    for _ in range(3):
        assert s.undo()
    assert [o.name for o in s.scene.objects] == names0 and not s.dirty
    assert s.redo() and s.scene.objects[-1].shape == "helix"


def test_add_mesh_from_a_typed_path(tmp_path, monkeypatch):
    s = _flat(tmp_path)
    sub = tmp_path / "models"
    sub.mkdir()
    (sub / "tri.obj").write_text("v 10 10 10\nv 30 10 10\nv 10 30 10\nf 1 2 3\n")
    monkeypatch.chdir(tmp_path)  # a typed path is relative to the working folder
    assert editing.add_mesh(s, "models/tri.obj")
    o = s.scene.objects[-1]
    assert o.mesh == "models/tri.obj"  # relative to the scene file's folder, as scene files name meshes
    # scaled to fit the view, centred on the camera's target
    lo, hi = np.array([10, 10, 10.0]), np.array([30, 30, 10.0])
    centre = np.array(o.translate) + np.array(o.scale) * (lo + hi) / 2
    assert np.allclose(centre, s.scene.camera.target, atol=1e-9)
    assert np.linalg.norm((hi - lo) * o.scale) == pytest.approx(editing.FIT_FRACTION * np.linalg.norm(
        np.subtract(s.scene.camera.eye, s.scene.camera.target)))
    assert not editing.add_mesh(s, "models/none.obj") and "does not exist" in s.messages[-1].text
    assert not editing.add_mesh(s, "flat.toml") and "not a mesh file" in s.messages[-1].text
    assert softrender.load_scene(tmp_path / "flat.toml") is not None and s.save()
    assert softrender.load_scene(tmp_path / "flat.toml").objects[-1].mesh == "models/tri.obj"


def _image_xy(sc, p):
    w, h = sc.render.size
    c = sc.camera
    clip = perspective(c.fov_y, w / h, c.near, c.far) @ look_at(c.eye, c.target, c.up) @ np.r_[p, 1.0]
    return np.array([(clip[0] / clip[3] + 1) * w / 2, (1 - clip[1] / clip[3]) * h / 2])


def test_a_ctrl_drag_moves_the_object_with_the_cursor(tmp_path):
    s = _flat(tmp_path)
    sc = s.scene
    o = sc.objects[1]
    before = _image_xy(sc, np.array(o.translate))
    # an image shown at 2x: 40 window pixels right and 10 up are 20 and 5 image pixels
    moved = editing.drag_translate(o, sc.camera, 40.0, -10.0, 2 * sc.render.size[1])
    after = _image_xy(sc, np.array(moved.translate))
    assert np.allclose(after - before, [20.0, -5.0], atol=0.05)
    f = np.subtract(sc.camera.target, sc.camera.eye)  # in the plane parallel to the image: same depth
    assert np.dot(np.subtract(moved.translate, o.translate), f) == pytest.approx(0.0, abs=1e-9)
    turned = editing.drag_rotate(o, sc.camera, 20.0, 0.0)
    assert turned.rotate != o.rotate and turned.translate == o.translate
    assert editing.wheel_scale(o, 2).scale == pytest.approx(tuple(0.5 * 1.1 ** 2 for _ in range(3)))
    assert editing.wheel_scale(o, -1).scale == pytest.approx(tuple(0.5 / 1.1 for _ in range(3)))


def test_the_outline_is_the_silhouette(tmp_path, gl):
    """The cube's outline from a general view is its six silhouette edges; every outline segment of each object
    runs along a boundary of that object's pixels in OpenGL's image of the object alone."""
    s = _flat(tmp_path)
    sc = s.scene
    assert len(overlay.outline(sc, 2)) == 6
    for i in range(3):
        alone = copy.deepcopy(sc)
        for j, o in enumerate(alone.objects):
            o.visible = i == j
        img = gl.render(alone)[..., :3].astype(int)
        mask = (img != 0).any(axis=2)
        segs = overlay.outline(sc, i)
        assert len(segs)
        for a, b in segs:
            for t in (0.25, 0.5, 0.75):  # points along the segment: object and background pixels next to it
                x, y = a + t * (b - a)
                c0, r0 = int(np.clip(x, 0, 95)), int(np.clip(y, 0, 71))
                near = mask[max(r0 - 2, 0):r0 + 3, max(c0 - 2, 0):c0 + 3]
                assert near.any() and not near.all(), (i, x, y)
    sc.objects[1].visible = False
    assert len(overlay.outline(sc, 1)) == 0


def test_the_gizmo_and_the_lights(tmp_path):
    s = _flat(tmp_path, FLAT.replace("[render]", "[[lights]]\nkind = \"point\"\nposition = [1.0, -1.0, 1.0]\n\n"
                                              "[[lights]]\nkind = \"directional\"\ndirection = [0.0, 0.0, -1.0]\n\n"
                                              "[render]"))
    sc = s.scene
    g = overlay.gizmo(sc, sc.objects[1].translate)
    assert [label for _, _, label in g] == ["x", "y", "z"]
    o = _image_xy(sc, np.array(sc.objects[1].translate))
    for seg, _, label in g:
        assert np.allclose(seg[0], o)  # every axis starts at the object's origin
    x_end = _image_xy(sc, np.array(sc.objects[1].translate) + [0.1 * np.linalg.norm(
        np.subtract(sc.camera.eye, sc.objects[1].translate)), 0, 0])
    assert np.allclose(g[0][0][1], x_end)
    marks = overlay.lights(sc, selected=0)
    assert [(k, label, chosen) for k, _, label, chosen in marks] == [("point", "L0", True),
                                                                      ("directional", "L1", False)]
    assert np.allclose(marks[0][1][0], _image_xy(sc, np.array([1.0, -1.0, 1.0])))
    a, b = marks[1][1]
    assert b[1] > a[1]  # a light shining down (-z) points down the image


# -- in the window ------------------------------------------------------------------------------------------------


def test_editing_in_the_window(tmp_path, viewer_runner, small_scene_text, gl):
    """Add a cube, pick it and the torus by clicking either image, move, turn and scale it with Ctrl + mouse,
    duplicate and remove with the keys, undo; the overlay is in the window, not in the compared images."""
    scene = tmp_path / "small.toml"
    scene.write_text(small_scene_text)
    # where things are: the scene with the cube, in this process (160 x 120, shown at 2x in a 1100 x 700 window)
    s = Session(softrender.load_scene(str(scene)), str(scene))
    editing.add_shape(s, "cube", {"size": 0.5})
    cube_px = tuple(round(v) for v in _image_xy(s.scene, np.zeros(3)))
    torus_px = next((c, r) for c in range(0, 160, 4) for r in (60,) if editing.pick(s.scene, c, r) == 0)
    assert editing.pick(s.scene, *cube_px) == 1
    d = lambda name: ["dump", str(tmp_path / f"{name}.json")]
    tri = tmp_path / "tri.obj"
    tri.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    script = [
        ["zoom", 2],  # a whole zoom: 2 window pixels per image pixel
        ["add_shape", "cube", {"size": 0.5}], ["wait", 2], d("added"),
        ["click_image", "soft", *torus_px], ["wait", 1], d("torus"),
        ["click_image", "gl", *cube_px], ["wait", 1], d("cube"),
        ["click_image", "gl", 2, 2], ["wait", 1], d("background"),
        ["drag", "left", 40, 0, 4, "ctrl"], ["wait", 3], d("moved"),
        ["drag", "right", 0, 30, 4, "ctrl"], ["wait", 3], d("turned"),
        ["scroll", 2, "shift"], ["wait", 2], d("scaled"),
        ["key", "D", "ctrl"], ["wait", 2], d("duplicated"),
        ["key", "DELETE"], ["wait", 2], d("deleted"),
        ["key", "Z", "ctrl"], ["wait", 2], d("undone"),
        ["add_mesh", str(tri)], ["wait", 2], d("mesh"),
    ]
    out = tmp_path / "shot.png"
    proc = viewer_runner(scene, script=script, frames=2, screenshot=out, timeout=400)
    assert proc.returncode == 0, f"viewer failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}"
    assert "internal error" not in proc.stderr and "Traceback" not in proc.stderr, proc.stderr

    def state(name):
        return json.loads((tmp_path / f"{name}.json").read_text())

    def scene_of(name):
        return softrender.load_scene(str(tmp_path / f"{name}-scene.toml"))

    assert state("added")["edit"]["objects"] == ["torus", "cube"] and state("added")["document"]["undo"] == 1
    assert state("torus")["edit"]["selected_object"] == 0  # a click in the software image
    assert state("cube")["edit"]["selected_object"] == 1   # a click in the OpenGL image
    assert state("background")["edit"]["selected_object"] == 1  # the background keeps the selection
    assert state("background")["document"]["undo"] == 1  # clicks are no edits (and no orbit)
    added, moved = scene_of("added"), scene_of("moved")
    shift = _image_xy(moved, np.array(moved.objects[1].translate)) - _image_xy(added, np.zeros(3))
    assert np.allclose(shift, [20.0, 0.0], atol=0.1)  # 40 window pixels at 2x: the cube followed the cursor
    assert moved.objects[0] == added.objects[0] and state("moved")["document"]["undo"] == 2  # one step per drag
    turned = scene_of("turned")
    assert turned.objects[1].rotate != moved.objects[1].rotate and turned.objects[1].translate == \
        moved.objects[1].translate
    assert scene_of("scaled").objects[1].scale == pytest.approx((1.21, 1.21, 1.21))
    assert state("duplicated")["edit"]["objects"] == ["torus", "cube", "cube copy"]
    assert state("deleted")["edit"]["objects"] == ["torus", "cube"]
    assert state("undone")["edit"]["objects"] == ["torus", "cube", "cube copy"]
    assert state("undone")["edit"]["outline_segments"] > 0
    m = state("mesh")
    assert m["edit"]["objects"] == ["torus", "cube", "cube copy", "tri"] and m["edit"]["selected_object"] == 3
    assert Path(scene_of("mesh").objects[3].mesh).name == "tri.obj"
    # the overlay: in the window, not in the images that are compared
    window, soft, gl_img = (_load_png(tmp_path / n)[..., :3].astype(int)
                            for n in ("shot.png", "shot-soft.png", "shot-gl.png"))
    orange = np.array([int(round(255 * c)) for c in overlay.OUTLINE_COLOR[:3]])
    is_outline = lambda img: (np.abs(img - orange).max(axis=2) <= 2).sum()
    assert is_outline(window) > 40
    assert is_outline(soft) == 0 and is_outline(gl_img) == 0
    ref = gl.render(scene_of("shot"))[..., :3].astype(int)  # OpenGL here, on the scene the window showed
    assert np.abs(ref - gl_img).max() <= 1


def test_view_script_option_checks_its_file(tmp_path, small_scene, capsys):
    """The bad scripts through the command line in this process (they are refused before any window opens: three
    interpreter starts saved); the good one opens the window in a real process."""
    from softrender_tools.cli import main

    bad = tmp_path / "bad.json"
    for text, what in (("[[\"add_shape\", \"cube\"], [\"teleport\"]]", "action 1: unknown action 'teleport'"),
                       ("{\"a\": 1}", "must be a JSON list of actions"), ("[[", "is not JSON")):
        bad.write_text(text)
        capsys.readouterr()
        rc = main(["view", str(small_scene), "--frames", "2", "--script", str(bad)])
        err = capsys.readouterr().err
        assert rc == 2 and err.count("\n") == 1 and what in err and "Traceback" not in err, err
    good = tmp_path / "good.json"
    good.write_text(json.dumps([["add_shape", "cylinder", {"segments": 12}], ["dump", str(tmp_path / "d.json")]]))
    proc = run_cli("view", small_scene, "--frames", "2", "--script", good)
    assert proc.returncode == 0, proc.stderr
    assert json.loads((tmp_path / "d.json").read_text())["edit"]["objects"] == ["torus", "cylinder"]


def test_the_mouse_through_the_window_system(tmp_path, viewer_runner, small_scene_text):
    """A click, a Ctrl + drag and Shift + wheel through the X server (XTEST): GLFW's callbacks and key state
    route them to the object, not the camera."""
    scene = tmp_path / "small.toml"
    scene.write_text(small_scene_text)
    s = Session(softrender.load_scene(str(scene)), str(scene))
    editing.add_shape(s, "cube", {"size": 0.5})
    torus_px = next((c, 60) for c in range(0, 160, 4) if editing.pick(s.scene, c, 60) == 0)
    d = lambda name: ["dump", str(tmp_path / f"{name}.json")]
    c, r = torus_px
    script = [
        ["zoom", 2], ["add_shape", "cube", {"size": 0.5}], ["wait", 2], d("added"),
        ["x_move_image", "gl", c, r], ["wait", 3], ["x_button", 1, True], ["wait", 2], ["x_button", 1, False],
        ["wait", 3], d("clicked"),
        ["x_key", "Control_L", True], ["wait", 3], ["x_button", 1, True], ["wait", 2],
        *[a for k in range(1, 5) for a in (["x_move_image", "gl", c + 3 * k, r], ["wait", 2])],
        ["x_button", 1, False], ["wait", 2], ["x_key", "Control_L", False], ["wait", 3], d("dragged"),
        ["x_key", "Shift_L", True], ["wait", 3], ["x_button", 4, True], ["x_button", 4, False], ["wait", 3],
        ["x_key", "Shift_L", False], ["wait", 3], d("scaled"),
    ]
    proc = viewer_runner(scene, script=script, frames=2, timeout=300)
    assert proc.returncode == 0, f"viewer failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}"
    assert "internal error" not in proc.stderr and "Traceback" not in proc.stderr, proc.stderr
    state = lambda name: json.loads((tmp_path / f"{name}.json").read_text())
    scene_of = lambda name: softrender.load_scene(str(tmp_path / f"{name}-scene.toml"))
    assert state("added")["edit"]["selected_object"] == 1
    clicked = state("clicked")
    assert clicked["edit"]["selected_object"] == 0 and clicked["document"]["undo"] == 1  # a pick, no orbit
    before, after = scene_of("clicked"), scene_of("dragged")
    assert after.camera == before.camera                                      # the camera stayed
    assert after.objects[0].translate != before.objects[0].translate         # the torus moved
    assert after.objects[1] == before.objects[1] and state("dragged")["document"]["undo"] == 2
    moved = _image_xy(after, np.array(after.objects[0].translate)) - _image_xy(before, np.zeros(3))
    assert moved[0] == pytest.approx(12.0, abs=0.6) and abs(moved[1]) < 0.6  # 4 x 3 image pixels right
    scaled = scene_of("scaled")
    assert scaled.camera == before.camera and scaled.objects[0].scale == pytest.approx((1.1, 1.1, 1.1))
