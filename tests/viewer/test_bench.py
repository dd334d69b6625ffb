"""``softrender view SCENE --bench SECONDS`` under Xvfb: one JSON line of sane figures; an idle viewer draws nothing.

The bench drives the real window and event loop with pointer events (XTEST
where the X server has it, like xdotool). The figures' sizes depend on the
machine, so the tests check what must hold anywhere: every key is there, a
drag produced software frames, the software half stayed within one edit or
two of the scene, a slider click reached a software frame, and while nothing
changed the viewer drew (next to) no frame and used (next to) no CPU.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from support import early, process_record, result

pytestmark = pytest.mark.display

ROOT = Path(__file__).resolve().parents[2]
KEYS = ("software_fps", "max_edits_behind", "slider_latency_ms", "interface_fps", "idle_cpu", "first_frame_s")
SCENE = """\
[render]
size = [160, 120]
[camera]
eye = [0.0, -1.2, 3.4]
[[lights]]
kind = "directional"
[[objects]]
shape = "torus"
shader = "blinn_phong"
"""


@early("bench")
def bench_the_viewer(folder) -> dict:
    """``softrender view --bench 2`` under Xvfb: a fresh Python that depends on nothing else the suite does, so it
    runs beside it from its start (``early`` in tests/support.py), on an X server number of its own (``-n``: never
    the one the suite's own ``xvfb-run -a`` picks at the same moment)."""
    xvfb = shutil.which("xvfb-run")
    if xvfb is None:
        return {"skip": "xvfb-run is not installed (apt-get install xvfb xauth): the viewer needs a display"}
    scene = Path(folder) / "small.toml"
    scene.write_text(SCENE)
    proc = subprocess.run([xvfb, "-a", "-n", "500", "-s", "-screen 0 1280x800x24", sys.executable, "-m",
                           "softrender_tools.cli", "view", str(scene), "--bench", "2"], cwd=ROOT, capture_output=True,
                          text=True, timeout=400, env={**os.environ, "PYTHONPATH": str(ROOT)})
    return {**process_record(proc)}


@pytest.fixture(scope="module")
def bench():
    proc = result("bench")
    assert proc["returncode"] == 0, f"{proc['stdout']}\n{proc['stderr']}"
    lines = proc["stdout"].strip().splitlines()
    assert len(lines) == 1, proc["stdout"]
    return json.loads(lines[0])


def test_bench_prints_the_figures(bench):
    assert all(k in bench for k in KEYS), bench
    assert "error" not in bench, bench
    assert bench["first_frame_s"] > 0
    assert bench["software_fps"] > 0 and bench["interface_fps"] > 0  # the drag made software frames
    assert bench["edits"] >= 2
    assert 0 <= bench["max_edits_behind"] <= 2   # one edit in flight (two only past the pacing limit)
    assert bench["slider_latency_ms"] is not None and bench["slider_latency_ms"] > 0
    assert bench["size"] == [160, 120]
    # the full frame inside the viewer and with the interface idle, measured in the same run
    assert bench["full_frames_ms"] > 0 and bench["idle_full_frame_ms"] > 0, bench
    assert len(bench["loadavg"]) == 2


def test_idle_viewer_draws_nothing(bench):
    # Over two idle seconds: no frame (the loop waits for events) and under 5 % of a core.
    assert bench["idle_frames"] <= 2, bench
    assert 0 <= bench["idle_cpu"] < 0.05, bench
