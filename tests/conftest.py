"""Shared fixtures: one headless GL context per session, and image comparison that writes PNGs on failure."""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SCENES = ROOT / "scenes"
MODELS = ROOT.parent / "shared" / "models"
OUTPUT = ROOT / "test-output"


def _gl_problem() -> str | None:
    try:
        from glref.context import get_context

        get_context()
    except Exception as e:  # noqa: BLE001 - reported as the skip reason
        return str(e)
    return None


@pytest.fixture(scope="session")
def gl_context():
    """The session's headless context; tests that need it are skipped, with the reason, when there is none."""
    problem = _gl_problem()
    if problem:
        pytest.skip(f"no headless OpenGL: {problem}")
    from glref.context import get_context

    ctx = get_context()
    yield ctx


@pytest.fixture()
def gl(gl_context):
    """glref's renderer; checks that no GL error is left pending after the test."""
    import glref

    yield glref
    assert gl_context.error == "GL_NO_ERROR"


@pytest.fixture()
def models():
    if not MODELS.is_dir():
        pytest.skip(f"the shared test models are not at {MODELS}")
    return MODELS


def dump_images(name: str, soft, gl_image, scene) -> Path:
    """Write soft.png, gl.png and diff.png for a failed comparison; returns the folder."""
    from softrender.compare import diff_image
    from softrender.framebuffer import to_unorm8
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


def pytest_report_header(config):
    problem = _gl_problem()
    if problem:
        return f"headless OpenGL: NOT AVAILABLE ({problem}); GL tests will be skipped"
    from glref.context import renderer_info

    return f"headless OpenGL: {renderer_info()}; numba threads: {os.environ.get('NUMBA_NUM_THREADS', 'default')}"
