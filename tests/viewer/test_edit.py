"""Editing scenes in the viewer: models opened as scenes, objects added, removed, duplicated, picked and moved.

The editing functions are tested without a window; the display tests drive the
real window through the scripted harness (and the command line) under Xvfb.
"""

from __future__ import annotations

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
        assert covered.mean() > 0.15, half  # the teapot fills a good part of the image


def test_view_a_file_that_is_neither_a_scene_nor_a_mesh_is_one_line_and_exit_2(tmp_path):
    notes = tmp_path / "notes.txt"
    notes.write_text("not a scene [\n")
    proc = run_cli("view", notes, "--frames", "2")
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        f"softrender view: {notes}: is neither a scene file (TOML) nor a mesh file "
        "(.obj, .ply, .stl, .gltf, .glb, .dae)"]
    proc = run_cli("view", tmp_path / "missing.stl", "--frames", "2")
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1 and "does not exist" in proc.stderr
