"""glref on both headless contexts, EGL and OSMesa: a handful of conformance scenes pass the same comparison
against the software path on each, and the two contexts' images agree. Each context runs in its own process
(two GL libraries in one process may clash, and a process holds one context): OSMesa in a fresh one, EGL in the
suite's own when that is how the session's context was made (one interpreter start, imports and GL set-up saved),
else in a fresh one too."""

from __future__ import annotations

import ctypes.util
import json
import os
import subprocess
import sys

import numpy as np
import pytest
from support import ROOT

# (scene file, transparency method or None): plain, a mesh, lines, peeled transparency, a texture
SCENES = [("default", None), ("cube", None), ("lines", None), ("transparency_layers", "depth_peeling"),
          ("shader_texture", None)]

# each scene drawn both ways on this process's context: (report, {scene: the GL image})
DRAW = r"""
import dataclasses
import glref, softrender
from glref.context import context_kind
from softrender.compare import compare_images

def draw(scenes, folder="scenes"):
    report, images = {"kind": context_kind(), "scenes": {}}, {}
    for name, method in scenes:
        scene = softrender.load_scene(f"{folder}/{name}.toml")
        if method:
            scene = dataclasses.replace(scene, render=dataclasses.replace(scene.render, transparency=method))
        soft, gl = softrender.render(scene), glref.render(scene)
        result = compare_images(soft, gl, scene)
        report["scenes"][name] = {"passed": bool(result.passed), "summary": result.summary(),
                                  "covered": int(result.covered)}
        images[name] = gl
    return report, images
"""

SCRIPT = DRAW + r"""
import json, sys
import numpy as np
out, scenes = sys.argv[1], json.loads(sys.argv[2])
report, images = draw([tuple(s) for s in scenes])
np.savez(out + ".npz", **images)
print(json.dumps(report))
"""


def _osmesa_missing() -> str | None:
    try:
        ctypes.CDLL("libOSMesa.so.8")
    except OSError as e:
        return f"libOSMesa.so.8 cannot be loaded ({e}); apt-get install libosmesa6"
    return None


def _run(kind: str, tmp_path):
    env = dict(os.environ, SOFTRENDER_GL_CONTEXT=kind, PYTHONPATH=str(ROOT))
    proc = subprocess.run([sys.executable, "-c", SCRIPT, str(tmp_path / kind), json.dumps(SCENES)], cwd=ROOT,
                          env=env, capture_output=True, text=True, timeout=900)
    if proc.returncode != 0 and "GLUnavailable" in proc.stderr:
        pytest.skip(f"no {kind} context: {proc.stderr.strip().splitlines()[-1]}")
    assert proc.returncode == 0, proc.stderr[-2000:]
    return json.loads(proc.stdout.strip().splitlines()[-1]), np.load(tmp_path / f"{kind}.npz")


def _run_here():
    """The EGL run in the suite's own process, on the session's context (made as SOFTRENDER_GL_CONTEXT says: EGL
    unless asked otherwise or unavailable); None where that context is not EGL."""
    from glref.context import context_kind

    if context_kind() != "egl":
        return None
    scope = {}
    exec(DRAW, scope)
    report, images = scope["draw"](SCENES, str(ROOT / "scenes"))
    return json.loads(json.dumps(report)), images


@pytest.fixture(scope="module")
def runs(tmp_path_factory, gl_context):
    missing = _osmesa_missing()
    if missing:
        pytest.skip(missing)
    tmp = tmp_path_factory.mktemp("contexts")
    return {"egl": _run_here() or _run("egl", tmp), "osmesa": _run("osmesa", tmp)}


@pytest.mark.gl
@pytest.mark.parametrize("kind", ["egl", "osmesa"])
def test_conformance_scenes_pass_on_context(runs, kind):
    report, _ = runs[kind]
    assert report["kind"] == kind, "SOFTRENDER_GL_CONTEXT was not honoured"
    failed = {n: r["summary"] for n, r in report["scenes"].items() if not r["passed"]}
    assert not failed, f"{kind}: {failed}"
    assert all(r["covered"] > 0 for r in report["scenes"].values())


@pytest.mark.gl
def test_contexts_agree(runs):
    # Both are Mesa's llvmpipe here, so the images should be identical; a loader that resolved a wrong entry
    # point, or a context without depth or stencil, would show up as a difference.
    egl, osmesa = runs["egl"][1], runs["osmesa"][1]
    for name, _ in SCENES:
        diff = np.abs(egl[name].astype(int) - osmesa[name].astype(int)).max()
        assert diff <= 1, f"{name}: EGL and OSMesa differ by up to {diff}/255"


def test_unknown_context_is_one_line():
    env = dict(os.environ, SOFTRENDER_GL_CONTEXT="wgl", PYTHONPATH=str(ROOT))
    proc = subprocess.run([sys.executable, "-c", "import glref.context as c; c.get_context()"], cwd=ROOT,
                          env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode != 0
    assert "SOFTRENDER_GL_CONTEXT='wgl': allowed values are egl, osmesa" in proc.stderr


def test_choose_rejects_unknown_name():
    from glref import context

    with pytest.raises(ValueError, match="allowed: egl, osmesa"):
        context.choose("vulkan")
