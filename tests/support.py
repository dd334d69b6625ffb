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
    from softrender.image_io import save_png
    from softrender.pipeline.framebuffer import to_unorm8

    out = OUTPUT / re.sub(r"[^A-Za-z0-9_.-]+", "_", name)
    save_png(out / "soft.png", soft)
    save_png(out / "gl.png", gl_image)
    save_png(out / "diff.png", diff_image(soft, gl_image, to_unorm8(scene.render.clear_color)))
    return out


def wrong_modes(folder: Path) -> list[str]:
    """The folders not 0755 and the files not 0644 (or 0755, executable) in ``folder``, itself included, as
    made under umask 022: what ``mkdir`` and ``open`` give, not ``mkdtemp``'s 0700 or ``mkstemp``'s 0600."""
    wrong = []
    for p in [folder, *folder.rglob("*")]:
        mode = p.stat().st_mode & 0o777
        if mode not in ((0o755,) if p.is_dir() else (0o644, 0o755)):
            wrong.append(f"{p.relative_to(folder.parent)}: {mode:o}")
    return wrong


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


# -- the compiled-kernel cache, warmed beside the suite ------------------------------------------------------------
#
# numba compiles each kernel on first use, single-threaded, and caches it beside the sources (``cache=True``), so a
# clean clone spends minutes of the run compiling, on one core. When the cache is empty, the session starts one
# more Python that renders every scene in ``scenes/`` at 64 x 48 (kernel signatures depend on types, not sizes),
# and one scene with each algorithm that is not a default: it compiles on the second core, ahead of the suite, and
# the suite then loads those kernels from the cache instead of compiling them. The suite starts with the opaque
# pipeline and the lines (glref's tests), so the warmer starts with what comes after: the transparency scenes (the
# BSP and the A-buffer are the longest compiles), the algorithm variants, then the other scenes, the suite's order
# reversed. It only writes the cache the suite writes anyway: numba writes each cache file whole (a finished
# temporary file renamed), and two processes that compile the same signature of a kernel store the same code under
# the same name. (numba takes no lock: two processes saving *different* new signatures of one kernel within the
# same few milliseconds could pair an index entry with the other's file; the warmer draws the suite's own scenes,
# so it mostly compiles the same signatures.) ``SOFTRENDER_TEST_WARMUP=0`` switches it off.

WARM = """
import sys
from dataclasses import replace
from softrender import load_scene, render
from softrender.algorithms import variants

SCENE_OF = {"clip": "clip_near", "fill": "overlap", "cull": "cull_back", "line": "lines"}  # each point's scene

def draw(path, **chosen):
    scene = load_scene(path).with_size(64, 48)
    render(replace(scene, render=replace(scene.render, variants={**scene.render.variants, **chosen})))

folder, paths = sys.argv[1], sys.argv[2:]
first = [p for p in paths if "transparency" in p]
for path in first:
    draw(path)
for point, stem in SCENE_OF.items():
    for name in variants.names(point)[1:]:  # the first is the default, drawn with every scene
        draw(f"{folder}/{stem}.toml", **{point: name})
for path in paths:
    if path not in first:
        draw(path)
"""

_warmer = None


def kernel_cache_is_empty() -> bool:
    """No numba index file where this checkout's kernels are cached (a clean clone)."""
    import hashlib
    import os

    from softrender import kernel_cache_dir

    # numba names a source folder's cache folder by that folder's path (see softrender.kernel_cache_dir)
    for d, _, _ in os.walk(ROOT / "softrender"):
        d = os.path.abspath(d)
        where = Path(kernel_cache_dir()) / f"{os.path.basename(d)}_{hashlib.sha1(d.encode()).hexdigest()}"
        if where.is_dir() and any(where.glob("*.nbi")):
            return False
    return True


def start_kernel_warmer() -> None:
    """Start the warming process (once, in the main process, and only on an empty cache)."""
    import os
    import subprocess
    import sys

    global _warmer
    if _warmer is not None or os.environ.get("SOFTRENDER_TEST_WARMUP") == "0" or not kernel_cache_is_empty():
        return
    scenes = sorted(SCENES.glob("*.toml"), reverse=True)
    _warmer = subprocess.Popen([sys.executable, "-c", WARM, str(SCENES), *map(str, scenes)], cwd=ROOT,
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def wait_for_kernel_warmer() -> None:
    """Let the warming process finish: for tests that watch the cache."""
    global _warmer
    if _warmer is not None:
        _warmer.wait()
        _warmer = None


def stop_kernel_warmer() -> None:
    """End the warming process at the end of the session (a short run does not wait for it; numba writes each cache
    file whole, by renaming a finished temporary file, so stopping it leaves no broken entry)."""
    global _warmer
    if _warmer is not None:
        _warmer.terminate()
        _warmer.wait()
        _warmer = None
