"""Without a display the viewer says so in one line, points at the headless ways, and returns 2."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from support import early, result, viewer_helpers

ROOT = Path(__file__).resolve().parents[2]


def test_no_display_message(monkeypatch, capsys, small_scene):
    from viewer.app import run

    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert run(str(small_scene)) == 2
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1
    assert "no display" in lines[0]
    assert "softrender compare SCENE" in lines[0]
    assert "xvfb-run" in lines[0] and "--frames N --screenshot OUT.png" in lines[0]


@early("fresh_processes")
def run_the_viewer_in_fresh_processes(folder) -> dict:
    """The viewer in a new interpreter, with no window system libraries touched before the check: without a
    display, and with a display that does not answer. Two interpreter starts that depend on nothing else the suite
    does, so they run beside it from its start (``early`` in tests/support.py)."""
    small_scene = Path(folder) / "small.toml"  # the small_scene fixture's scene
    small_scene.write_text(viewer_helpers().SMALL_SCENE)
    code = f"import sys; from viewer.app import run; sys.exit(run({str(small_scene)!r}, frames=1))"
    runs = {}
    for name, env in (("no_display", {"PATH": "/usr/bin:/bin", "HOME": "/tmp"}),
                      # DISPLAY is set but no X server is there: glfw.init() fails
                      ("not_answering", {"PATH": "/usr/bin:/bin", "HOME": "/tmp", "DISPLAY": ":987"})):
        p = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True, timeout=60)
        runs[name] = {"returncode": p.returncode, "stderr": p.stderr}
    return runs


@pytest.fixture(scope="module")
def fresh_processes():
    return result("fresh_processes")


def test_no_display_in_a_fresh_process(fresh_processes):
    # The same through a new interpreter, with no window system libraries touched before the check.
    p = fresh_processes["no_display"]
    assert p["returncode"] == 2
    assert p["stderr"].count("\n") == 1 and "no display" in p["stderr"]


def test_display_that_does_not_answer(fresh_processes):
    # DISPLAY is set but no X server is there: glfw.init() fails, and the viewer says so the same way.
    p = fresh_processes["not_answering"]
    assert p["returncode"] == 2
    assert p["stderr"].count("\n") == 1 and "no display" in p["stderr"] and "softrender compare SCENE" in p["stderr"]
