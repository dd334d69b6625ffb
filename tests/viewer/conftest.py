"""Viewer test helpers: a small scene file, and the viewer run in a subprocess under Xvfb.

The display tests start their own virtual screen through ``xvfb-run`` (a
separate process, so the window's context never shares a process with the
test's headless glref context) and are skipped, with the reason, where
``xvfb-run`` is missing.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

SMALL_SCENE = """\
# A small scene for the viewer tests.
[render]
size = [160, 120]
clear_color = [0.95, 0.95, 0.95, 1.0]

[camera]
eye = [0.0, -1.2, 3.4]
target = [0.0, 0.0, 0.0]
up = [0.0, 0.0, 1.0]

[[objects]]
name = "torus"
shape = "torus"
shader = "lambert_phong"
color = [0.85, 0.55, 0.3]
"""


@pytest.fixture()
def small_scene(tmp_path) -> Path:
    p = tmp_path / "small.toml"
    p.write_text(SMALL_SCENE)
    return p


@pytest.fixture(scope="session")
def viewer_runner():
    """:func:`run_viewer`, for tests (test modules do not import conftest)."""
    return run_viewer


@pytest.fixture(scope="session")
def small_scene_text() -> str:
    return SMALL_SCENE


def run_viewer(scene, *, script=None, frames=2, screenshot=None, window_size=(1100, 700), timeout=120,
               env=None, screen=(1600, 900), server=None) -> subprocess.CompletedProcess:
    """``viewer.app.run(...)`` in a fresh Python under ``xvfb-run`` (a virtual screen of ``screen`` pixels);
    returns the finished process. ``server``: the first X server number tried (``xvfb-run -a`` tries 99 and up),
    for a viewer run beside the suite's own (an early job, tests/support.py), so that two ``xvfb-run`` started at
    once never pick the same free number."""
    xvfb = shutil.which("xvfb-run")
    if xvfb is None:
        pytest.skip("xvfb-run is not installed (apt-get install xvfb xauth): the viewer needs a display")
    code = ("import json, sys\nfrom viewer.app import run\n"
            "a = json.loads(sys.argv[1])\n"
            "sys.exit(run(a['scene'], frames=a['frames'], screenshot=a['screenshot'], "
            "window_size=tuple(a['window_size']), script=a['script']))\n")
    args = json.dumps({"scene": None if scene is None else str(scene), "frames": frames,
                       "screenshot": None if screenshot is None else str(screenshot),
                       "window_size": list(window_size), "script": script or []})
    number = [] if server is None else ["-n", str(server)]
    return subprocess.run([xvfb, "-a", *number, "-s", f"-screen 0 {screen[0]}x{screen[1]}x24", sys.executable, "-c",
                           code, args],
                          cwd=ROOT, capture_output=True, text=True, timeout=timeout,
                          env={**os.environ, **(env or {})})
