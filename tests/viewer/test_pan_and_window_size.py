"""Under Xvfb, input through the X server (XTEST, as xdotool sends it): Space + left drag pans the images as
the middle drag does (a view change: no edit, no new render), a left drag without Space still orbits; and the
default window grows with the monitor's content scale (Xft.dpi, as a HiDPI X11 desktop sets it), within the
screen's work area."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from support import early, finished_process, process_record, result, viewer_helpers

from viewer.view import SIDEBAR_W, STATUS_H

pytestmark = pytest.mark.display

ROOT = Path(__file__).resolve().parents[2]


def _dump(d, name):
    return json.loads((d / f"{name}.json").read_text())


@early("pan_run")
def drag_with_and_without_space(folder) -> dict:
    """The viewer's drags through the X server: a fresh Python under Xvfb that depends on nothing else the suite
    does, so it runs beside it from its start (``early`` in tests/support.py), on an X server number of its own."""
    if shutil.which("xvfb-run") is None:
        return {"skip": "xvfb-run is not installed (apt-get install xvfb xauth): the viewer needs a display"}
    d = Path(folder)
    small_scene = d / "small.toml"  # the small_scene fixture's scene
    small_scene.write_text(viewer_helpers().SMALL_SCENE)
    dump = lambda name: ["dump", str(d / f"{name}.json")]
    script = [
        ["zoom", 2, 80, 60], ["wait", 2], ["x_move_image", "soft", 80, 60], ["wait", 3], dump("before"),
        ["x_key", "space", True], ["wait", 3], ["x_button", 1, True], ["wait", 3],
        ["x_move_image", "soft", 90, 65], ["wait", 3], ["x_button", 1, False], ["wait", 3],
        ["x_key", "space", False], ["wait", 3], dump("panned"),
        ["x_button", 1, True], ["wait", 3], ["x_move_image", "soft", 60, 50], ["wait", 3],
        ["x_button", 1, False], ["wait", 3], dump("orbited"),
    ]
    proc = viewer_helpers().run_viewer(small_scene, script=script, frames=2, timeout=240, server=800)
    return {"folder": str(d), **process_record(proc)}


@pytest.fixture(scope="module")
def pan_run():
    return result("pan_run")


def test_space_left_drag_pans_the_images_a_plain_left_drag_orbits(pan_run):
    d, proc = Path(pan_run["folder"]), finished_process(pan_run)
    assert proc.returncode == 0, f"viewer failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}"
    assert "Traceback" not in proc.stderr and "script: x_" not in proc.stderr, proc.stderr
    before, panned, orbited = _dump(d, "before"), _dump(d, "panned"), _dump(d, "orbited")
    assert before["view"]["zoom"] == 2 and before["view"]["center"] == [80.0, 60.0]
    # the pointer went 10 x 5 image pixels right and down: the image followed it, so the image point at the
    # pane's centre is 10 x 5 pixels further up and left
    assert panned["view"]["zoom"] == 2 and panned["view"]["center"] == pytest.approx([70.0, 55.0])
    assert panned["document"]["camera_eye"] == before["document"]["camera_eye"]
    assert panned["generation"] == before["generation"] and not panned["document"]["dirty"]
    # Space up again: the same left drag is an orbit (the camera moves, the images' view stays)
    assert orbited["document"]["camera_eye"] != panned["document"]["camera_eye"]
    assert orbited["view"]["center"] == panned["view"]["center"]
    assert orbited["generation"] > panned["generation"]


def _open_default_window(tmp_path, screen, dpi=None, scene_size=(160, 120), server=None) -> dict:
    """A viewer opened with no window size on a virtual screen of ``screen`` pixels whose X resources say
    ``Xft.dpi: dpi`` (None: none, a plain 96 dpi screen): the process, and the view it dumped."""
    xvfb = shutil.which("xvfb-run")
    if xvfb is None or (dpi is not None and shutil.which("xrdb") is None):
        return {"skip": "xvfb-run (and xrdb, x11-xserver-utils) are needed: the viewer needs a display"}
    scene = tmp_path / "s.toml"
    scene.write_text(f"[render]\nsize = [{scene_size[0]}, {scene_size[1]}]\n[[objects]]\nshape = \"cube\"\n")
    out = tmp_path / "state.json"
    code = ("import sys\nfrom viewer.app import run\n"
            f"sys.exit(run({str(scene)!r}, frames=2, script=[['dump', {str(out)!r}]]))\n")
    py = f"{sys.executable} -c \"$0\""
    # (-noreset: Xvfb resets when its last client leaves, and xrdb's resources would go with it)
    shell = (f"echo 'Xft.dpi: {dpi}' | xrdb -nocpp -merge && " if dpi is not None else "") + f"exec {py}"
    env = {k: v for k, v in os.environ.items() if k != "SOFTRENDER_UI_SCALE"}
    number = [] if server is None else ["-n", str(server)]
    proc = subprocess.run([xvfb, "-a", *number, "-s", f"-screen 0 {screen[0]}x{screen[1]}x24 -noreset", "sh", "-c",
                           shell, code], cwd=ROOT, capture_output=True, text=True, timeout=240,
                          env={**env, "PYTHONPATH": str(ROOT)})
    return {**process_record(proc),
            "view": json.loads(out.read_text())["view"] if proc.returncode == 0 else None}


# the default windows the tests below open: name -> (screen, Xft.dpi, the scene's size)
DEFAULT_WINDOWS = {
    "plain": ((1600, 900), None, (160, 120)),
    "plain, a large scene": ((2600, 1500), None, (800, 600)),
    "192 dpi": ((2600, 1500), 192, (160, 120)),
    "144 dpi": ((2600, 1500), 144, (320, 240)),
    "192 dpi, a small screen": ((1600, 900), 192, (160, 120)),
}


@early("default_windows")
def open_the_default_windows(folder) -> dict:
    """Each of DEFAULT_WINDOWS opened (:func:`_open_default_window`): five fresh Pythons under Xvfb that depend on
    nothing else the suite does, so they run beside it from its start (``early`` in tests/support.py), on X
    server numbers of their own."""
    runs = {}
    for i, (name, (screen, dpi, scene_size)) in enumerate(DEFAULT_WINDOWS.items()):
        d = Path(folder) / f"window-{i}"
        d.mkdir()
        runs[name] = _open_default_window(d, screen, dpi, scene_size, server=900)
    return runs


@pytest.fixture(scope="module")
def default_windows():
    return result("default_windows")


def _default_window(default_windows, name):
    """The framebuffer size and interface scale of the default window ``name`` (DEFAULT_WINDOWS)."""
    proc = default_windows[name]
    if "skip" in proc:
        pytest.skip(proc["skip"])
    assert proc["returncode"] == 0, f"viewer failed ({proc['returncode']}):\n{proc['stdout']}\n{proc['stderr']}"
    return tuple(proc["view"]["framebuffer"]), proc["view"]["ui_scale"]


def test_default_window_on_a_plain_screen(default_windows):
    # scale 1: the images side by side beside the panel, at least 1000 x 640 (the size it always had)
    assert _default_window(default_windows, "plain") == ((1000, 640), 1.0)
    w, h = DEFAULT_WINDOWS["plain, a large scene"][2]  # 800 x 600
    size, _ = _default_window(default_windows, "plain, a large scene")
    assert size == (SIDEBAR_W + 2 * w + 32, h + STATUS_H + 48)


def test_default_window_scales_with_the_content_scale(default_windows):
    # 192 dpi: content scale 2, the interface drawn twice as large, and the window with it
    size, scale = _default_window(default_windows, "192 dpi")
    assert scale == 2.0 and size == (2000, 1280)
    w, h = DEFAULT_WINDOWS["144 dpi"][2]  # 320 x 240
    size, _ = _default_window(default_windows, "144 dpi")  # 1.5
    assert size == (round(1.5 * (SIDEBAR_W + 2 * w + 32)), round(1.5 * 640))


def test_default_window_stays_within_the_work_area(default_windows):
    # scale 2 would want 2000 x 1280 on a 1600 x 900 screen: 95 % x 92 % of it instead
    size, scale = _default_window(default_windows, "192 dpi, a small screen")
    assert scale == 2.0 and size == (int(1600 * 0.95), int(900 * 0.92))
