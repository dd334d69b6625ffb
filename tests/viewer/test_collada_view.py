"""``softrender view SCENE.dae``: a Collada scene opens, edits and saves as a Collada scene."""

from __future__ import annotations

import copy
from pathlib import Path

import softrender
from softrender.image_io import load_png
from softrender.scene.export_scene import export_scene
from viewer.state import Session

ROOT = Path(__file__).resolve().parents[2]


def exported(tmp_path, name="default") -> Path:
    out = tmp_path / f"{name}.dae"
    scene = softrender.load_scene(ROOT / "scenes" / f"{name}.toml").with_size(160, 120)
    export_scene(scene, out)
    return out


def without_path(scene):
    s = copy.deepcopy(scene)
    s.path = None
    return s


def test_a_dae_opens_and_saves_as_collada(tmp_path):
    path = exported(tmp_path)
    s = Session.open_initial(str(path))
    assert s.error is None, s.messages
    assert without_path(s.scene) == without_path(softrender.load_scene(path))
    s.set_param(0, "shininess", 64.0)
    assert s.save()
    assert path.read_bytes().startswith(b"<?xml")  # still Collada, not TOML text under a .dae name
    again = softrender.load_scene(path)
    assert again.objects[0].params["shininess"] == 64.0
    assert without_path(again) == without_path(s.scene)


def test_the_viewer_shows_a_dae(tmp_path, viewer_runner):
    path = exported(tmp_path)
    shot = tmp_path / "v.png"
    proc = viewer_runner(path, frames=2, screenshot=shot)
    assert proc.returncode == 0, proc.stderr
    assert "error" not in proc.stderr, proc.stderr
    scene = softrender.load_scene(path)
    assert load_png(tmp_path / "v-soft.png").tobytes() == softrender.render(scene).tobytes()
    shown = softrender.load_scene(tmp_path / "v-scene.toml")
    assert shown.camera == scene.camera and shown.lights == scene.lights
