"""The ``softrender`` command line: render, compare, export, bench, and bad input (exit 2, one line, nothing written).

Most checks call :func:`softrender_tools.cli.main` in this process (quick); a few run
``python -m softrender_tools.cli`` as a subprocess to see the real exit status and
that no traceback reaches stderr. The benchmark of every transparency method (a
process per method and path: half a minute) runs beside the suite from its start
(``early`` in tests/support.py).
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from support import early, result

from softrender.image_io import load_png
from softrender_tools import cli

ROOT = Path(__file__).resolve().parent.parent
TORUS = ROOT / "scenes" / "torus.toml"

SMALL_LIT = """\
# a small lit scene for the command line tests
[render]
size = [96, 72]

[camera]
eye = [0.0, -1.2, 3.4]
target = [0.0, 0.0, 0.0]
up = [0.0, 0.0, 1.0]

[[objects]]
shape = "torus"
shader = "blinn_phong"
color = [0.85, 0.55, 0.3]
[objects.shape_params]
segments = 24
sides = 12
"""


def run_cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    return subprocess.run([sys.executable, "-m", "softrender_tools.cli", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, env=env, timeout=300)


def main(capsys, *args) -> tuple[int, str, str]:
    """``softrender_tools.cli.main(args)`` in this process: (exit status, stdout, stderr)."""
    try:
        rc = cli.main([str(a) for a in args])
    except SystemExit as e:  # argparse errors
        rc = e.code
    out, err = capsys.readouterr()
    return rc, out, err


@pytest.fixture()
def small_scene(tmp_path) -> Path:
    path = tmp_path / "small.toml"
    path.write_text(SMALL_LIT)
    return path


def test_module_runs_as_a_script():
    assert 'if __name__ == "__main__":' in Path(cli.__file__).read_text()


# --------------------------------------------------------------------------- render

def test_render_soft_subprocess_with_size_override(tmp_path):
    out = tmp_path / "t.png"
    done = run_cli("render", TORUS, "-o", out, "--size", "64x48")
    assert done.returncode == 0, done.stderr
    assert load_png(out).shape == (48, 64, 4)
    assert "Traceback" not in done.stderr
    assert str(out) in done.stdout


def test_render_soft_takes_the_scene_size(capsys, tmp_path, small_scene):
    out = tmp_path / "soft.png"
    rc, stdout, _ = main(capsys, "render", small_scene, "-o", out, "--backend", "soft")
    assert rc == 0
    image = load_png(out)
    assert image.shape == (72, 96, 4)
    # something was drawn: the torus covers pixels that are not the clear colour
    assert (image[..., :3] != image[0, 0, :3]).any(axis=2).sum() > 100


def test_render_default_output_name(capsys, tmp_path, monkeypatch, small_scene):
    monkeypatch.chdir(tmp_path)
    rc, _, _ = main(capsys, "render", small_scene, "--size", "20x10")
    assert rc == 0
    assert load_png(tmp_path / "small-soft.png").shape == (10, 20, 4)


@pytest.mark.gl
def test_render_gl(capsys, tmp_path, small_scene, gl_context):
    out = tmp_path / "gl.png"
    rc, stdout, _ = main(capsys, "render", small_scene, "-o", out, "--backend", "gl", "--size", "64x48")
    assert rc == 0
    image = load_png(out)
    assert image.shape == (48, 64, 4)
    assert (image[..., :3] != image[0, 0, :3]).any(axis=2).sum() > 50
    assert "gl" in stdout


# --------------------------------------------------------------------------- compare

SUMMARY = re.compile(r"^small\.toml: (PASS|FAIL) ")


@pytest.mark.gl
def test_compare_passes_and_writes_three_pngs(tmp_path, small_scene, gl_context):
    out = tmp_path / "cmp"
    done = run_cli("compare", small_scene, "--out", out)
    assert done.returncode == 0, done.stdout + done.stderr
    lines = done.stdout.strip().splitlines()
    assert len(lines) == 1 and SUMMARY.match(lines[0]) and "PASS" in lines[0], done.stdout
    assert sorted(p.name for p in out.iterdir()) == ["diff.png", "gl.png", "soft.png"]
    for name in ("soft.png", "gl.png", "diff.png"):
        assert load_png(out / name).shape == (72, 96, 4)


@pytest.mark.gl
@pytest.mark.parametrize("kind", ["egl", "osmesa"])
def test_gl_context_option(tmp_path, small_scene, kind):
    # in a fresh process per context: the option picks the context compare and render --backend gl draw with
    code = ("import sys; from softrender_tools import cli; from glref.context import context_kind; "
            "rc = cli.main(sys.argv[1:]); print('context', context_kind()); sys.exit(rc)")
    env = dict(os.environ, PYTHONPATH=str(ROOT), SOFTRENDER_GL_CONTEXT="")
    for args in (["compare", small_scene, "--out", tmp_path / kind],
                 ["render", small_scene, "--backend", "gl", "-o", tmp_path / f"{kind}.png"]):
        done = subprocess.run([sys.executable, "-c", code, *map(str, args), "--gl-context", kind],
                              capture_output=True, text=True, env=env, timeout=300)
        if done.returncode == 2 and "libOSMesa" in done.stderr:
            pytest.skip(done.stderr.strip())
        assert done.returncode == 0, done.stdout + done.stderr
        assert done.stdout.strip().splitlines()[-1] == f"context {kind}"
    assert load_png(tmp_path / f"{kind}.png").shape == (72, 96, 4)


def test_gl_context_option_rejects_other_names(capsys, small_scene):
    rc, _, err = main(capsys, "compare", small_scene, "--gl-context", "wgl")
    assert rc == 2 and "invalid choice: 'wgl'" in err


@pytest.mark.gl
def test_compare_fails_outside_a_strict_tolerance(capsys, tmp_path, gl_context):
    scene = tmp_path / "small.toml"
    scene.write_text(SMALL_LIT + "\n[tolerance]\ncolor = 0\nwithin = 1.0\noutlier = 0\noutlier_fraction = 0.0\n")
    out = tmp_path / "cmp"
    rc, stdout, _ = main(capsys, "compare", scene, "--out", out)
    soft, gl = load_png(out / "soft.png"), load_png(out / "gl.png")
    if np.array_equal(soft, gl):
        pytest.skip("the two images are bit-identical, so no tolerance can fail")
    assert rc == 1
    lines = stdout.strip().splitlines()
    assert len(lines) == 1 and SUMMARY.match(lines[0]) and "FAIL" in lines[0], stdout
    assert (out / "diff.png").is_file()


@pytest.mark.gl
def test_compare_gives_an_approximate_method_s_figures_against_the_exact_abuffer(capsys, tmp_path, gl_context):
    """``weighted`` is approximate: besides the two paths' agreement, compare prints both images' figures against
    the exact A-buffer, computed here again from the PNGs it wrote."""
    from softrender.compare import approximation_error, exact_reference
    from softrender.resolve import load_scene

    scene = tmp_path / "w.toml"
    scene.write_text((ROOT / "scenes" / "transparency_intersecting.toml").read_text()
                     .replace('transparency = "abuffer"', 'transparency = "weighted"'))
    loaded = load_scene(scene)
    assert loaded.render.transparency == "weighted"
    rc, stdout, _ = main(capsys, "compare", scene, "--out", tmp_path / "cmp")
    lines = stdout.strip().splitlines()
    assert len(lines) == 2 and lines[1].startswith("  weighted is approximate; against the exact abuffer: "), stdout
    exact = exact_reference(loaded)
    for name in ("soft", "gl"):
        within, largest = approximation_error(load_png(tmp_path / "cmp" / f"{name}.png"), exact, loaded)
        assert f"{name} {100 * within:.2f}% of covered pixels within 2/255, largest difference {largest}/255" \
            in lines[1]
    assert "largest difference 0/255" not in lines[1]  # weighted is not the exact image here


# --------------------------------------------------------------------------- bad input

BAD_SCENES = {
    "malformed": ("[render\nsize = [1, 2]\n", None, "malformed TOML"),
    "unknown key": ("[camera]\nfov = 30.0\n", "camera.fov", "fov_y"),
    "out of range": ("[camera]\nfov_y = 180.0\n", "camera.fov_y", "(0, 180)"),
    "missing mesh": ("[[objects]]\nmesh = 'nosuch.obj'\n", "objects[0].mesh", "does not exist"),
}


def assert_one_line_error(rc, stdout, stderr, *fragments):
    assert rc == 2
    assert "Traceback" not in stdout + stderr
    lines = stderr.strip().splitlines()
    assert len(lines) == 1, stderr
    for fragment in fragments:
        assert fragment in lines[0], (fragment, lines[0])


@pytest.mark.parametrize("case", BAD_SCENES, ids=list(BAD_SCENES))
def test_bad_scene_render_writes_nothing(capsys, tmp_path, case):
    text, key, what = BAD_SCENES[case]
    scene = tmp_path / "bad.toml"
    scene.write_text(text)
    out = tmp_path / "out.png"
    rc, stdout, stderr = main(capsys, "render", scene, "-o", out)
    assert_one_line_error(rc, stdout, stderr, str(scene), what, *([key] if key else []))
    assert not out.exists()


@pytest.mark.parametrize("case", BAD_SCENES, ids=list(BAD_SCENES))
def test_bad_scene_compare_and_export_write_nothing(capsys, tmp_path, case):
    text, key, what = BAD_SCENES[case]
    scene = tmp_path / "bad.toml"
    scene.write_text(text)
    folder = tmp_path / "cmp"
    rc, stdout, stderr = main(capsys, "compare", scene, "--out", folder)
    assert_one_line_error(rc, stdout, stderr, str(scene), *([key] if key else []))
    assert not folder.exists() or not any(folder.iterdir())
    glb = tmp_path / "out.glb"
    rc, stdout, stderr = main(capsys, "export", scene, glb)
    assert_one_line_error(rc, stdout, stderr, str(scene), *([key] if key else []))
    assert not glb.exists()


def test_bad_scene_subprocess_exit_status_and_no_traceback(tmp_path):
    scene = tmp_path / "bad.toml"
    scene.write_text("[[objects]]\nshape = 'cube'\nshader = 'toon'\n")
    out = tmp_path / "out.png"
    done = run_cli("render", scene, "-o", out)
    assert_one_line_error(done.returncode, done.stdout, done.stderr, str(scene), "objects[0].shader",
                          "lambert_phong")
    assert not out.exists()


@pytest.mark.parametrize("size", ["0x10", "10x0", "-5x10", "abc", "10x", "1x2x3", "20000x10"])
def test_bad_size(capsys, tmp_path, size):
    out = tmp_path / "out.png"
    rc, stdout, stderr = main(capsys, "render", TORUS, "-o", out, f"--size={size}")  # "=": -5x10 is no option
    assert_one_line_error(rc, stdout, stderr, "--size", repr(size))
    assert not out.exists()


def test_bad_size_subprocess(tmp_path):
    done = run_cli("compare", TORUS, "--out", tmp_path / "cmp", "--size", "0x10")
    assert_one_line_error(done.returncode, done.stdout, done.stderr, "--size", "[1, 16384]")
    assert not (tmp_path / "cmp").exists()


def test_missing_scene_file(capsys, tmp_path):
    rc, stdout, stderr = main(capsys, "render", tmp_path / "nosuch.toml", "-o", tmp_path / "o.png")
    assert_one_line_error(rc, stdout, stderr, "nosuch.toml", "no such scene file")
    assert list(tmp_path.iterdir()) == []


def test_unwritable_output_is_one_line(capsys, tmp_path, small_scene):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    rc, stdout, stderr = main(capsys, "render", small_scene, "-o", blocker / "out.png", "--size", "8x8")
    assert_one_line_error(rc, stdout, stderr, str(blocker))


def test_no_command(capsys):
    rc, stdout, stderr = main(capsys)
    assert_one_line_error(rc, stdout, stderr, "command")


# --------------------------------------------------------------------------- export

def make_export_scene(tmp_path) -> Path:
    path = tmp_path / "ex.toml"
    path.write_text("""\
[[objects]]
shape = "cube"
color = [1.0, 0.0, 0.0]
translate = [2.0, 0.0, 0.0]

[[objects]]
shape = "sphere"
[objects.shape_params]
segments = 8
rings = 4

[[objects]]
shape = "torus"
visible = false
""")
    return path


@pytest.mark.parametrize("ext", [".glb", ".dae", ".gltf"])
def test_export(capsys, tmp_path, ext):
    trimesh = pytest.importorskip("trimesh")
    out = tmp_path / f"out{ext}"
    rc, stdout, _ = main(capsys, "export", make_export_scene(tmp_path), out)
    assert rc == 0
    assert "2 meshes" in stdout  # the invisible torus is left out
    loaded = trimesh.load(out, force="scene")
    assert len(loaded.graph.nodes_geometry) == 2
    counts = sorted(len(loaded.geometry[loaded.graph[node][1]].faces) for node in loaded.graph.nodes_geometry)
    assert counts == [12, 8 * 2 + 8 * 2 * (4 - 2)]  # cube; sphere: two pole fans plus (rings - 2) bands
    # the cube's node carries its translation: the scene reaches x = 2 + 0.5
    assert loaded.bounds[1][0] == pytest.approx(2.5, abs=1e-4)


def test_export_unknown_extension_writes_nothing(capsys, tmp_path):
    scene = make_export_scene(tmp_path)
    out = tmp_path / "out.xyz"
    rc, stdout, stderr = main(capsys, "export", scene, out)
    assert_one_line_error(rc, stdout, stderr, str(out), ".glb", ".dae")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ex.toml"]


# --------------------------------------------------------------------------- bench

@pytest.mark.gl
def test_bench_prints_a_table_with_the_ratio(capsys, gl_context):
    rc, stdout, stderr = main(capsys, "bench", "--scenes", "torus", "--size", "64x48", "--seconds", "0.2")
    assert rc == 0, stderr
    lines = stdout.strip().splitlines()
    header = next(line for line in lines if "soft/gl" in line)
    assert header.split() == ["scene", "size", "soft", "fps", "gl", "fps", "soft/gl", "glref", "fps", "soft/glref"]
    row = next(line for line in lines if line.startswith("torus"))
    name, size, soft, gl, ratio, glref, ratio_glref = row.split()
    assert size == "64x48"
    assert float(soft) > 0 and float(gl) > 0 and float(glref) > 0
    assert float(ratio) == pytest.approx(float(soft) / float(gl), rel=0.02, abs=0.01)
    assert float(ratio_glref) == pytest.approx(float(soft) / float(glref), rel=0.02, abs=0.01)
    assert "64x48" in lines[0]


def measure_here(monkeypatch):
    """Each measurement in this process (what the worker process prints, through JSON), not a fresh Python per
    back end, scene and size: the JSON and scaling tests are about the rows. The table test and the benchmark of
    every transparency method keep the worker processes."""
    from softrender_tools import bench

    def here(backend, path, size, seconds, see_through=False, method=None):
        return json.loads(json.dumps(bench.measure(backend, str(path), size, seconds, see_through, method)))

    monkeypatch.setattr(bench, "_in_subprocess", here)


@pytest.mark.gl
def test_bench_json_has_a_row_per_scene_and_size(capsys, gl_context, monkeypatch):
    measure_here(monkeypatch)
    rc, stdout, stderr = main(capsys, "bench", "--scenes", "cube", "--size", "64x48,32x24", "--seconds", "0",
                              "--json")
    assert rc == 0, stderr
    doc = json.loads(stdout)
    assert [(r["scene"], r["size"]) for r in doc["rows"]] == [("cube", "64x48"), ("cube", "32x24")]
    for r in doc["rows"]:
        assert r["soft_fps"] > 0 and r["gl_fps"] > 0 and r["soft/gl"] == pytest.approx(r["soft_fps"] / r["gl_fps"])


@pytest.mark.gl
def test_bench_scaling_times_frames_against_pixels_and_triangles(capsys, gl_context, monkeypatch):
    from softrender_tools import bench

    monkeypatch.setattr(bench, "SCALING_SIZES", ((32, 24), (64, 48)))
    monkeypatch.setattr(bench, "SCALING_SPHERES", ((6, 2), (16, 8)))
    monkeypatch.setattr(bench, "SCALING_SIZE", (64, 48))
    measure_here(monkeypatch)
    rc, stdout, stderr = main(capsys, "bench", "--scaling", "--seconds", "0", "--json")
    assert rc == 0, stderr
    rows = json.loads(stdout)["rows"]
    assert [(r["axis"], r["size"]) for r in rows] == [("pixels", "32x24"), ("pixels", "64x48")] + [
        ("triangles", "64x48")] * 2
    assert [r["pixels"] for r in rows] == [768, 3072, 3072, 3072]
    assert [r["triangles"] for r in rows[2:]] == [12, 2 * 16 * 7]  # 2 * segments * (rings - 1)
    for r in rows:
        assert r["soft_ms"] == pytest.approx(1e3 / r["soft_fps"]) and r["gl_ms"] > 0


def test_bench_transparent_draws_each_path_with_its_own_exact_method():
    """``--transparent``: the registry's first exact order-independent method that each path implements itself."""
    from softrender.transparency.methods import METHODS
    from softrender_tools.bench import transparent, transparent_methods

    chosen = transparent_methods()
    assert chosen == {"soft": "abuffer", "gl": "depth_peeling"}
    assert METHODS[chosen["soft"]].software is not None and METHODS[chosen["gl"]].gl is not None
    from softrender import load_scene

    scene = transparent(load_scene(TORUS), "gl")
    assert scene.render.transparency == "depth_peeling" and scene.render.peel_layers == 8
    assert {o.alpha for o in scene.objects} == {0.5}


@early("bench_transparent")
def bench_every_transparency_method(folder) -> dict:
    r = run_cli("bench", "--transparent", "--scenes", "cube", "--size", "32x24", "--seconds", "0.05", cwd=ROOT)
    return {"returncode": r.returncode, "stdout": r.stdout, "stderr": r.stderr}


@pytest.fixture(scope="module")
def bench_transparent():
    return result("bench_transparent")


@pytest.mark.gl
def test_bench_transparent_prints_every_method_of_each_path(gl_context, bench_transparent):
    """Table 6.1: one row per scene, an fps figure for each (path, method); weighted's error as figures; BSP
    build times apart."""
    from softrender_tools.bench import TRANSPARENT_METHODS

    rc, stdout, stderr = (bench_transparent[k] for k in ("returncode", "stdout", "stderr"))
    assert rc == 0, stderr
    lines = stdout.strip().splitlines()
    lines = lines[next(i for i, line in enumerate(lines) if line.startswith("every transparency method")):]
    header = lines[1]
    assert len(header.split()) == 1 + len(TRANSPARENT_METHODS)
    assert "soft:bsp" in header and "gl:dual_depth_peeling".replace("depth_peeling", "peel") in header
    row = next(line for line in lines if line.startswith("cube"))
    assert len(row.split()) == 1 + len(TRANSPARENT_METHODS) and all(float(v) > 0 for v in row.split()[1:])
    weighted = next(line for line in lines if line.strip().startswith("cube") and "within 2/255" in line)
    assert "soft" in weighted and "gl" in weighted and "largest" in weighted
    assert any(line.startswith("helix") for line in stdout.splitlines())  # the BSP build times, apart


@pytest.mark.parametrize("args, fragments", [
    (["--scenes", "nosuch"], ["--scenes", "nosuch", "torus"]),
    (["--scenes", ","], ["--scenes"]),
    # with a bad scene too, so that a missed option check fails fast instead of benchmarking (nan: forever)
    (["--seconds", "nan", "--scenes", "nosuch"], ["--seconds"]),
    (["--seconds", "-1", "--scenes", "nosuch"], ["--seconds"]),
    (["--size", "0x0", "--scenes", "nosuch"], ["--size"]),
], ids=["unknown scene", "no scene", "nan seconds", "negative seconds", "bad size"])
def test_bench_bad_input(capsys, args, fragments):
    rc, stdout, stderr = main(capsys, "bench", *args)
    assert_one_line_error(rc, stdout, stderr, *fragments)


def test_bench_bad_scene_file(capsys, tmp_path):
    scene = tmp_path / "bad.toml"
    scene.write_text("[camera]\nnear = 0.0\n")
    rc, stdout, stderr = main(capsys, "bench", "--scenes", str(scene), "--seconds", "0")
    assert_one_line_error(rc, stdout, stderr, str(scene), "camera.near")
    missing = tmp_path / "nosuch.toml"
    rc, stdout, stderr = main(capsys, "bench", "--scenes", str(missing), "--seconds", "0")
    assert_one_line_error(rc, stdout, stderr, str(missing), "no such scene file")


@pytest.mark.parametrize("method", ["abuffer", "depth_peeling", "weighted"])
def test_a_scene_over_the_abuffer_cap_is_a_clear_error(capsys, tmp_path, monkeypatch, method):
    """The software order-independent methods keep every transparent fragment: past ``ABUFFER_CAP`` the scene is
    refused with how many it needs and the cap, before the fragments are stored; nothing is written."""
    import softrender.transparency.common as transparency

    text = (ROOT / "scenes" / "transparency_layers.toml").read_text()
    assert 'transparency = "abuffer"' in text
    scene = tmp_path / "many.toml"
    scene.write_text(text.replace('transparency = "abuffer"', f'transparency = "{method}"'))
    monkeypatch.setattr(transparency, "ABUFFER_CAP", 1000)
    out = tmp_path / "out.png"
    rc, stdout, stderr = main(capsys, "render", scene, "-o", out, "--backend", "soft", "--size", "80x60")
    assert_one_line_error(rc, stdout, stderr, str(scene), "render.transparency", "transparent fragments",
                          "more than the A-buffer's cap of 1000")
    assert not out.exists()
    monkeypatch.setattr(transparency, "ABUFFER_CAP", 10 ** 6)  # the same scene under a cap it fits
    rc, _, stderr = main(capsys, "render", scene, "-o", out, "--backend", "soft", "--size", "80x60")
    assert rc == 0 and out.exists(), stderr
