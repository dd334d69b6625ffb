"""Every scene in scenes/ rendered in software and with OpenGL in this run, compared with its tolerance."""

from __future__ import annotations

import pytest
from support import SCENES, assert_matches_gl

SCENE_FILES = sorted(SCENES.glob("*.toml"))


def test_scenes_exist():
    names = {p.stem for p in SCENE_FILES}
    assert {"default", "cube", "torus", "helix"} <= names
    assert len(SCENE_FILES) >= 15


@pytest.mark.gl
@pytest.mark.parametrize("path", SCENE_FILES, ids=[p.stem for p in SCENE_FILES])
def test_scene_matches_gl(path, gl):
    import softrender

    scene = softrender.load_scene(path)
    result = assert_matches_gl(scene, f"scene-{path.stem}")
    assert result.covered > 0, "the scene draws nothing: a comparison of two empty images proves nothing"
