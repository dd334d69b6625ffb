"""Without a display the viewer says so in one line, points at the headless ways, and returns 2."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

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


def test_no_display_in_a_fresh_process(small_scene):
    # The same through a new interpreter, with no window system libraries touched before the check.
    env = {"PATH": "/usr/bin:/bin", "HOME": "/tmp"}
    code = f"import sys; from viewer.app import run; sys.exit(run({str(small_scene)!r}, frames=1))"
    p = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True, timeout=60)
    assert p.returncode == 2
    assert p.stderr.count("\n") == 1 and "no display" in p.stderr


def test_display_that_does_not_answer(small_scene):
    # DISPLAY is set but no X server is there: glfw.init() fails, and the viewer says so the same way.
    env = {"PATH": "/usr/bin:/bin", "HOME": "/tmp", "DISPLAY": ":987"}
    code = f"import sys; from viewer.app import run; sys.exit(run({str(small_scene)!r}, frames=1))"
    p = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True, timeout=60)
    assert p.returncode == 2
    assert p.stderr.count("\n") == 1 and "no display" in p.stderr and "softrender compare SCENE" in p.stderr
