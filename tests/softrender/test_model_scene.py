"""The default scene around a model file: framing, lights, the extension rule of ``load_scene``."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import softrender
from softrender import SceneError
from softrender.scene.framing import frame_bounds
from softrender.scene.model_scene import scene_for_mesh
from softrender.transform import look_at, perspective


def shared_model(name: str) -> Path:
    """``shared/models/NAME`` beside the checkout (or beside a folder above it: a worktree); skip if absent."""
    for parent in Path(__file__).resolve().parents:
        p = parent / "shared" / "models" / name
        if p.exists():
            return p
    pytest.skip(f"test model {name} not found in a shared/models/ folder beside the checkout")


def _ndc(cam, aspect, points):
    m = perspective(cam.fov_y, aspect, cam.near, cam.far) @ look_at(cam.eye, cam.target, cam.up)
    clip = np.c_[points, np.ones(len(points))] @ m.T
    assert np.all(clip[:, 3] > 0)
    return clip[:, :3] / clip[:, 3:]


@pytest.mark.parametrize("lo, hi, aspect, fov, up, view_from", [
    ((-1, -1, -1), (1, 1, 1), 4 / 3, 45.0, (0, 0, 1), (0, -1, 0.5)),
    ((-3, 0, -2), (3.4, 3.15, 2), 4 / 3, 45.0, (0, 1, 0), (0, 0.5, 1)),     # the teapot's bounds, y up
    ((10, 20, 30), (10.1, 20.5, 30.02), 0.5, 30.0, (0, 0, 1), (0, -1, 0.5)),  # far from the origin, thin, tall
    ((0, 0, 0), (8, 1, 1), 2.0, 60.0, (0, 1, 0), (0, 0.5, 1)),               # long, a wide image
])
def test_the_camera_shows_the_whole_box(lo, hi, aspect, fov, up, view_from):
    cam = frame_bounds(lo, hi, aspect, fov, up=up, view_from=view_from)
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])], float)
    ndc = _ndc(cam, aspect, corners)
    assert np.all(np.abs(ndc[:, :2]) <= 1.0)            # every corner inside the image
    assert np.all((ndc[:, 2] > -1) & (ndc[:, 2] < 1))    # and between near and far
    assert np.abs(ndc[:, :2]).max() > 0.2                # and the box is not a speck
    assert np.allclose(cam.target, (np.array(lo) + np.array(hi)) / 2)
    assert cam.up == tuple(float(x) for x in up) and cam.fov_y == fov


def test_a_point_still_gets_a_camera():
    cam = frame_bounds((1, 1, 1), (1, 1, 1), 1.0)
    assert np.linalg.norm(np.subtract(cam.eye, cam.target)) > 0 and 0 < cam.near < cam.far


def test_load_scene_builds_the_default_scene_around_a_mesh_file(tmp_path):
    # a mesh written here: two triangles, z up (STL) and y up (OBJ)
    obj = tmp_path / "quad.obj"
    obj.write_text("v 0 0 0\nv 2 0 0\nv 2 1 0\nv 0 1 0\nf 1 2 3\nf 1 3 4\n")
    s = softrender.load_scene(obj)
    assert s.path is None and len(s.objects) == 1
    o = s.objects[0]
    assert o.mesh == str(obj.resolve()) and o.shape is None and o.name == "quad" and o.shader == "lambert_phong"
    assert [light.kind for light in s.lights] == ["ambient", "directional"]
    assert s.camera.up == (0.0, 1.0, 0.0) and np.allclose(s.camera.target, (1.0, 0.5, 0.0))
    assert s.render.size == (800, 600)
    img = softrender.render(s.with_size(64, 48))
    assert (img[..., :3] != img[0, 0, :3]).any(axis=2).sum() > 100  # the quad is in the picture
    assert scene_for_mesh(obj).camera == s.camera  # one builder


def test_a_file_that_is_neither_a_scene_nor_a_mesh_says_so(tmp_path):
    notes = tmp_path / "notes.txt"
    notes.write_text("some notes [\n")
    with pytest.raises(SceneError, match=r"notes.txt: is neither a scene file \(TOML, or Collada .dae\) nor a mesh "
                                         r"file \(.obj, "):
        softrender.load_scene(notes)
    bad = tmp_path / "bad.toml"
    bad.write_text("a = [")
    with pytest.raises(SceneError, match="malformed TOML"):  # a scene file with a mistake keeps its message
        softrender.load_scene(bad)
    with pytest.raises(SceneError, match="does not exist"):
        softrender.load_scene(tmp_path / "missing.obj")


def test_the_teapot_is_framed():
    s = softrender.load_scene(shared_model("teapot.obj"))
    img = softrender.render(s.with_size(160, 120))
    covered = (np.abs(img[..., :3].astype(int) - img[0, 0, :3].astype(int)).max(axis=2) > 8)
    rows, cols = np.nonzero(covered)
    assert covered.sum() > 0.08 * covered.size
    assert rows.min() > 0 and cols.min() > 0 and rows.max() < 119 and cols.max() < 159  # whole, with a border


def test_render_and_compare_take_a_model_file(tmp_path):
    """The command line's render and compare build the same default scene around a model as the viewer."""
    import os
    import subprocess
    import sys

    root = Path(__file__).resolve().parents[2]
    obj = tmp_path / "quad.obj"
    obj.write_text("v 0 0 0\nv 2 0 0\nv 2 1 0\nv 0 1 0\nf 1 2 3\nf 1 3 4\n")
    run = lambda *a: subprocess.run([sys.executable, "-m", "softrender_tools.cli", *map(str, a)], cwd=tmp_path,
                                    capture_output=True, text=True, timeout=600,
                                    env={**os.environ, "PYTHONPATH": str(root)})
    r = run("render", obj, "-o", tmp_path / "q.png", "--size", "64x48")
    assert r.returncode == 0 and "wrote" in r.stdout, r.stderr
    c = run("compare", obj, "--out", tmp_path / "cmp", "--size", "64x48")
    assert c.returncode == 0 and "PASS" in c.stdout, c.stdout + c.stderr
    notes = tmp_path / "notes.txt"
    notes.write_text("[ not toml")
    bad = run("render", notes)
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "neither a scene file" in bad.stderr
