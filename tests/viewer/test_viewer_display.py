"""The viewer under Xvfb: scripted orbit, shader switch, parameter change, layouts, and checked screenshots.

One viewer process (started through ``xvfb-run``) runs a script and writes a
screenshot at each checkpoint: the window, the two images and the scene state
they show (``-soft.png``, ``-gl.png``, ``-scene.toml``). This process then
renders that scene state itself and checks

- the software image equals ``softrender.render`` exactly,
- the OpenGL image equals ``glref.render`` within 1/255 (the same llvmpipe),
- the window shows those images where the layout puts them (side by side at
  a whole zoom, the wipe's two sides, the flip, the difference heat map),
- the scene state is what the scripted input should have made of it.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from support import early, finished_process, process_record, result, viewer_helpers

import softrender
from softrender.image_io import load_png
from softrender.pipeline.framebuffer import to_unorm8
from viewer import camera as cam
from viewer import motion
from viewer.compositor import Rect, crop, place
from viewer.panels import SIDEBAR_W, STATUS_H

pytestmark = pytest.mark.display

WINDOW = (1100, 700)
VIEW = Rect(SIDEBAR_W, 0, WINDOW[0] - SIDEBAR_W, WINDOW[1] - STATUS_H)


@early("session_run")
def run_the_viewer_through_the_session_script(folder) -> dict:
    """Run the viewer once through the whole script: a fresh Python under Xvfb that depends on nothing else the
    suite does, so it runs beside it from its start (``early`` in tests/support.py), on an X server number of its
    own."""
    import shutil

    if shutil.which("xvfb-run") is None:
        return {"skip": "xvfb-run is not installed (apt-get install xvfb xauth): the viewer needs a display"}
    d = Path(folder)
    scene = d / "small.toml"
    scene.write_text(viewer_helpers().SMALL_SCENE)
    broken = d / "broken.toml"
    broken.write_text("[render]\nsize = [160, 120]\n[camera]\nfov_y = 0.0\n")
    shot = lambda name: ["screenshot", str(d / f"{name}.png")]
    script = [
        ["overlay", False],  # the window's images alone: the editing overlay draws over them (test_edit.py)
        ["zoom", 2],  # a whole zoom: each image pixel is 2 x 2 window pixels, and the window shows it exactly
        shot("s0"),
        ["drag", "left", 40, -20], shot("orbit"),
        ["mouse", 5, 5],  # the cursor off the images: no crosshair or magnifier over them in the window shots
        ["shader", 0, "blinn_phong"], ["param", 0, "shininess", 300.0], shot("shader"),
        ["key", "TAB"], ["key", "D"], ["key", "A", "shift"], shot("object"),
        ["set", "render.cull", "back"], ["layout", "wipe"], ["split", 0.25], shot("wipe"),
        ["layout", "flip"], ["flip", True], shot("flip"),
        ["layout", "difference"], shot("diff"),
        ["open", str(broken)], ["confirm", "discard"], ["layout", "side_by_side"], shot("broken"),
    ]
    proc = viewer_helpers().run_viewer(scene, script=script, frames=2, screenshot=d / "final.png", window_size=WINDOW,
                                       server=400)
    return {"folder": str(d), **process_record(proc)}


@pytest.fixture(scope="module")
def session_run():
    """The checkpoints' files and the process of :func:`run_the_viewer_through_the_session_script`."""
    data = result("session_run")
    proc = finished_process(data)
    assert proc.returncode == 0, f"viewer failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}"
    return Path(data["folder"]), proc


def _load(d, name):
    soft = load_png(d / f"{name}-soft.png")
    gl = load_png(d / f"{name}-gl.png")
    window = load_png(d / f"{name}.png")
    scene = softrender.load_scene(d / f"{name}-scene.toml")
    return soft, gl, window, scene


def _check_images(d, name):
    """Both images against the two renderers of the scene state they claim to show."""
    import glref

    soft, gl, window, scene = _load(d, name)
    assert window.shape[:2] == (WINDOW[1], WINDOW[0])
    expected = softrender.render(scene)
    assert soft.shape == expected.shape
    assert np.array_equal(soft, expected), f"{name}: software image differs from softrender.render"
    ref = glref.render(scene)
    diff = np.abs(gl.astype(int) - ref.astype(int)).max()
    assert diff <= 1, f"{name}: OpenGL image differs from glref.render by {diff}/255"
    # The scene is actually drawn (not a blank): a torus covers a good part of the image.
    clear = to_unorm8(scene.render.clear_color)
    assert (soft != clear).any(axis=2).mean() > 0.1
    return soft, gl, window, scene


def _shown(window, layout, scene, flip_shows_gl=False):
    return [(p, crop(window, p)) for p in place(layout, VIEW, scene.render.size, flip_shows_gl, zoom=2)]


def test_side_by_side_shows_both_renders(session_run, gl_context):
    d, _ = session_run
    soft, gl, window, scene = _check_images(d, "s0")
    (ps, shown_soft), (pg, shown_gl) = _shown(window, "side_by_side", scene)
    assert ps.scale == 2  # a whole zoom: each image pixel is 2 x 2 window pixels
    assert np.array_equal(shown_soft, soft) and np.array_equal(shown_gl, gl)
    # ... and every window pixel of the block, not just the sampled one.
    r = ps.rect
    assert np.array_equal(window[r.y:r.y + r.h, r.x:r.x + r.w], soft.repeat(2, 0).repeat(2, 1))


def test_orbit_by_drag(session_run, gl_context):
    d, _ = session_run
    before = _load(d, "s0")[3].camera
    _, _, window, scene = _check_images(d, "orbit")
    expected = cam.orbit_drag(before, 40, -20)
    assert np.allclose(scene.camera.eye, expected.eye, atol=1e-9)
    assert math.isclose(cam.distance(scene.camera), cam.distance(before), rel_tol=1e-9)
    assert scene.camera.target == before.target and scene.camera.up == before.up
    assert not np.array_equal(_load(d, "s0")[0], _load(d, "orbit")[0])  # the picture moved


def test_shader_switch_and_clamped_parameter(session_run, gl_context):
    d, _ = session_run
    _, _, window, scene = _check_images(d, "shader")
    obj = scene.objects[0]
    p = {q.name: q for q in softrender.get_shader("blinn_phong").params}["shininess"]
    assert obj.shader == "blinn_phong"
    assert obj.params["shininess"] == p.max  # 300 was typed: clamped to the declared range
    (_, shown_soft), (_, shown_gl) = _shown(window, "side_by_side", scene)
    assert np.array_equal(shown_soft, _load(d, "shader")[0])


def test_keyboard_moves_the_selected_object(session_run, gl_context):
    d, _ = session_run
    before = _load(d, "shader")[3]
    _, _, _, scene = _check_images(d, "object")
    step = 0.05 * cam.distance(before.camera)
    o = motion.translate_object(before.objects[0], before.camera, right=step)
    o = motion.rotate_object(o, before.camera, yaw=5.0)
    assert np.allclose(scene.objects[0].translate, o.translate, atol=1e-9)
    assert np.allclose(motion.euler_matrix(scene.objects[0].rotate), motion.euler_matrix(o.rotate), atol=1e-9)
    assert scene.camera == before.camera  # the keys went to the object, not the camera


def test_wipe_layout(session_run, gl_context):
    d, _ = session_run
    soft, gl, window, scene = _check_images(d, "wipe")
    assert scene.render.cull == "back"
    (p, shown), = _shown(window, "wipe", scene)
    k = int(p.scale)
    split = int(round(p.rect.x + 0.25 * p.rect.w))
    cols = (split - p.rect.x) // k  # image columns fully left of the line
    assert 2 <= cols < soft.shape[1] - 2
    assert np.array_equal(shown[:, :cols - 2], soft[:, :cols - 2])       # software left of the line (and its handle)
    assert np.array_equal(shown[:, cols + 2:], gl[:, cols + 2:])         # OpenGL right of it
    assert (window[p.rect.y:p.rect.y + p.rect.h, split - 1, :3] == (255, 217, 26)).all()  # the line itself


def test_flip_layout(session_run, gl_context):
    d, _ = session_run
    soft, gl, window, scene = _check_images(d, "flip")
    (p, shown), = _shown(window, "flip", scene, flip_shows_gl=True)
    assert np.array_equal(shown, gl)


def test_difference_layout(session_run, gl_context):
    from softrender.compare import diff_image

    d, _ = session_run
    soft, gl, window, scene = _check_images(d, "diff")
    (p, shown), = _shown(window, "difference", scene)
    assert np.array_equal(shown, diff_image(soft, gl, to_unorm8(scene.render.clear_color)))


def test_broken_scene_keeps_the_last_good_one(session_run, gl_context):
    d, proc = session_run
    good = _load(d, "diff")[3]
    _, _, _, scene = _check_images(d, "broken")
    scene.path = good.path = None
    assert softrender.dumps_scene(scene) == softrender.dumps_scene(good)
    assert "broken.toml" in proc.stderr and "camera.fov_y" in proc.stderr  # said what is wrong
    _, _, _, final = _check_images(d, "final")
    final.path = None
    assert softrender.dumps_scene(final) == softrender.dumps_scene(good)


def test_every_panel_runs(tmp_path, viewer_runner, small_scene_text, gl_context):
    # Every panel section and tree open, with a light of each kind: every widget's code runs without error.
    scene = tmp_path / "small.toml"
    scene.write_text(small_scene_text)
    script = [["expand_panels"], ["add_light", "point"], ["select", "light", 2], ["wait", 2],
              ["add_light", "ambient"], ["shader", 0, "blinn_gouraud"], ["mouse", 700, 300], ["wait", 2],
              ["remove_light", 0], ["layout", "opengl"], ["wait", 2]]
    proc = viewer_runner(scene, script=script, frames=2, screenshot=tmp_path / "all.png", window_size=WINDOW)
    assert proc.returncode == 0, proc.stderr
    assert "internal error" not in proc.stderr and "Traceback" not in proc.stderr, proc.stderr
    soft, gl, window, state = _check_images(tmp_path, "all")
    assert [light.kind for light in state.lights] == ["directional", "point", "ambient"]
    assert state.objects[0].shader == "blinn_gouraud"
