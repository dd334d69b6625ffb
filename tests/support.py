"""Helpers the tests import: paths, and image comparison against OpenGL that writes PNGs on failure."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SCENES = ROOT / "scenes"
MODELS = ROOT.parent / "shared" / "models"
OUTPUT = ROOT / "test-output"


def dump_images(name: str, soft, gl_image, scene) -> Path:
    """Write soft.png, gl.png and diff.png for a failed comparison; returns the folder."""
    from softrender.compare import diff_image
    from softrender.pipeline.framebuffer import to_unorm8
    from softrender.image_io import save_png

    out = OUTPUT / re.sub(r"[^A-Za-z0-9_.-]+", "_", name)
    save_png(out / "soft.png", soft)
    save_png(out / "gl.png", gl_image)
    save_png(out / "diff.png", diff_image(soft, gl_image, to_unorm8(scene.render.clear_color)))
    return out


def assert_matches_gl(scene, name: str, soft=None):
    """Render ``scene`` both ways and assert the comparison passes its tolerance; returns the Comparison."""
    import glref
    import softrender
    from softrender.compare import compare_images

    soft = softrender.render(scene) if soft is None else soft
    ref = glref.render(scene)
    result = compare_images(soft, ref, scene)
    if not result.passed:
        folder = dump_images(name, soft, ref, scene)
        pytest.fail(f"{name}: {result.summary()}; images in {folder}", pytrace=False)
    return result
