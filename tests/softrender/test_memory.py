"""``memory.keep_freed_memory``: on glibc it takes effect when ``softrender.pipeline.draw`` is imported; the variable
``SOFTRENDER_KEEP_MEMORY=0`` leaves malloc alone."""

from __future__ import annotations

import os
import platform
import subprocess
import sys

import pytest

from softrender.memory import keep_freed_memory

glibc = pytest.mark.skipif(platform.libc_ver()[0] != "glibc", reason="mallopt is glibc's")


@glibc
def test_takes_effect_on_glibc():
    assert keep_freed_memory() is True


def test_switched_off_by_the_variable(monkeypatch):
    monkeypatch.setenv("SOFTRENDER_KEEP_MEMORY", "0")
    assert keep_freed_memory() is False


@glibc
@pytest.mark.slow  # two fresh processes: the setting takes effect at import
def test_a_frame_reuses_the_previous_frames_memory():
    """After the first frames, rendering the transparent cube again takes (almost) no new pages from the kernel;
    with the setting off it takes thousands a frame. On the array path (``SOFTRENDER_FUSED=0``), whose fragment
    arrays are the frame-sized blocks the setting is for: the fused A-buffer works in band-sized arrays and takes
    a few hundred pages a frame either way."""
    code = """
import resource
from softrender_tools.bench import transparent
from softrender.pipeline.draw import render
from softrender.resolve import load_scene
s = transparent(load_scene("scenes/cube.toml").with_size(400, 300), "soft")
for _ in range(3):
    render(s)
before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for _ in range(5):
    render(s)
print((resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before) / 5)
"""
    from support import ROOT

    faults = {}
    for keep in ("1", "0"):
        done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True,
                              env={**os.environ, "SOFTRENDER_KEEP_MEMORY": keep, "SOFTRENDER_FUSED": "0"})
        faults[keep] = float(done.stdout.split()[-1])
    assert faults["1"] < 50 and faults["0"] > 1000, faults
