"""Hostile input on the command line: one line on stderr and exit 2 (or 0 where the input is valid), no traceback,
nothing half written, only regular files read, memory within the budget, signals ending the run cleanly.

The cases are those of issue 15 ("Robust under any input"). The quick ones call ``main`` in process; what
needs its own process (signals, the umask, a memory limit, files that would block a reader) runs in one.
"""

from __future__ import annotations

import os
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from support import ROOT, early, result

from softrender_tools.cli import main

BASE = """[render]
size = [64, 48]
[camera]
eye = [0, -4, 0]
"""
CUBE = "[[objects]]\nshape = 'cube'\n"


def run_cli(args, capsys):
    """(exit status, stderr lines) of ``softrender ARGS`` in process."""
    rc = main([str(a) for a in args])
    err = capsys.readouterr().err
    return rc, err.splitlines()


def assert_one_line_error(rc, lines, *fragments):
    assert rc == 2, lines
    assert len(lines) == 1, lines
    assert lines[0].startswith("softrender: error: ") and "Traceback" not in lines[0], lines
    for f in fragments:
        assert f in lines[0], (f, lines[0])


def scene(tmp_path, text, name="s.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


# --- no traceback (issue item 6) -----------------------------------------------------------------------------

HOSTILE = {
    "array nested 500 deep": ("x = " + "[" * 500 + "]" * 500 + "\n", "nest"),
    "inline table nested 500 deep": ("x = " + "{a = " * 500 + "1" + "}" * 500 + "\n", "nest"),
    "subnormal fov_y": (BASE.replace("eye", "fov_y = 5e-324\neye") + CUBE, "camera.fov_y"),
    "tiny fov_y": (BASE.replace("eye", "fov_y = 1e-9\neye") + CUBE, "1e-06"),
    "NUL in a mesh path": (BASE + "[[objects]]\nmesh = 'a\\u0000b.obj'\n", "objects[0].mesh"),
    "NUL in a texture path": (BASE + CUBE + "shader = 'texture'\ntextures = { base = 'a\\u0000b.png' }\n",
                              "objects[0].textures.base"),
    "scale 1e300": (BASE + CUBE + "scale = 1e300\n", "objects[0].scale"),
    "far 1e308": (BASE.replace("eye", "far = 1e308\neye") + CUBE, "camera.far"),
    "eye 1e-300 from target": (BASE.replace("[0, -4, 0]", "[0, -1e-300, 0]") + CUBE, "camera.target"),
    "eye beyond float32": (BASE.replace("[0, -4, 0]", "[0, -1e30, 0]") + CUBE, "camera.eye"),
    "translate beyond float32": (BASE + CUBE + "translate = [1e39, 0, 0]\n", "objects[0].translate"),
    "up beyond float32": (BASE.replace("eye", "up = [0, 0, 1e300]\neye") + CUBE, "camera.up"),
    "light radiance beyond float32": (BASE + CUBE + "[[lights]]\nkind = 'ambient'\ncolor = [1e300, 1, 1]\n"
                                      "intensity = 1e300\n", "lights[0].intensity"),
}


@pytest.mark.parametrize("case", HOSTILE)
def test_hostile_scene_is_one_line(tmp_path, capsys, case):
    text, fragment = HOSTILE[case]
    rc, lines = run_cli(["render", scene(tmp_path, text), "-o", tmp_path / "o.png"], capsys)
    assert_one_line_error(rc, lines, fragment)
    assert not (tmp_path / "o.png").exists()


def test_decompression_bomb_is_an_error(tmp_path, capsys, monkeypatch):
    """13000 x 13000 texels in a 160 kB PNG: Pillow's decompression-bomb warning is the one-line error (under a
    budget large enough not to refuse it first: at the default one, the budget's error names the same key)."""
    monkeypatch.setenv("SOFTRENDER_MEMORY_BUDGET", "64G")
    _png_of_size(tmp_path / "bomb.png", 13000, 13000)
    s = scene(tmp_path, BASE + CUBE + "shader = 'texture'\ntextures = { base = 'bomb.png' }\n")
    rc, lines = run_cli(["render", s, "-o", tmp_path / "o.png"], capsys)
    assert_one_line_error(rc, lines, "objects[0].textures.base", "bomb.png", "decompression bomb")


def test_mesh_coordinates_beyond_float32(tmp_path, capsys):
    (tmp_path / "big.obj").write_text("v 0 0 0\nv 1e39 0 0\nv 0 1e39 1\nf 1 2 3\n")
    rc, lines = run_cli(["render", scene(tmp_path, BASE + "[[objects]]\nmesh = 'big.obj'\n"), "-o",
                         tmp_path / "o.png"], capsys)
    assert_one_line_error(rc, lines, "float32 range")


@pytest.mark.parametrize("name", ["junk.obj", "junk.stl"])
def test_junk_obj_names_no_missing_module(tmp_path, capsys, name):
    """trimesh guesses the text encoding of junk with an optional package (charset_normalizer): the error is the
    file's, not the missing module's."""
    (tmp_path / name).write_bytes(bytes(range(256)) * 20)
    rc, lines = run_cli(["render", scene(tmp_path, BASE + f"[[objects]]\nmesh = '{name}'\n"), "-o",
                         tmp_path / "o.png"], capsys)
    assert_one_line_error(rc, lines, name, "cannot be read")
    assert "charset_normalizer" not in lines[0]


def test_shader_module_raising_system_exit(tmp_path, capsys):
    (tmp_path / "bye.py").write_text("raise SystemExit(0)\n")
    rc, lines = run_cli(["render", scene(tmp_path, BASE + CUBE), "--shader-module", tmp_path / "bye.py", "-o",
                         tmp_path / "o.png"], capsys)
    assert_one_line_error(rc, lines, "SystemExit")
    assert not (tmp_path / "o.png").exists()


@pytest.mark.parametrize("args, key", [(["blendgrid", "--cell", "16384x16384"], "--cell"),
                                       (["render", "--size", "16384x16384"], "--size")])
def test_sizes_beyond_the_budget(tmp_path, capsys, args, key):
    rc, lines = run_cli([args[0], scene(tmp_path, BASE + CUBE), *args[1:], "-o", tmp_path / "o.png"], capsys)
    assert_one_line_error(rc, lines, key, "memory budget of 4.0 GB")


def test_tiny_light_direction_lights_like_a_unit_one(tmp_path):
    """[1e-320, 0, 0] is the direction [1, 0, 0]: normalising it must not underflow to a black image."""
    from softrender.pipeline.draw import render
    from softrender.resolve import loads_scene

    light = "\n[[lights]]\nkind = 'directional'\ndirection = [{}, 0, 0.5e{}]\n"
    text = BASE + CUBE + "shader = 'lambert_phong'\n"
    tiny = render(loads_scene(text + light.format("1e-320", "-320")))
    unit = render(loads_scene(text + light.format("1", "0")))
    assert np.array_equal(tiny, unit)
    assert tiny[..., :3].max() > 0


# --- compare on empty images (issue item 7) ------------------------------------------------------------------

def test_identical_empty_images_pass():
    from softrender.compare import compare_images
    from softrender.pipeline.framebuffer import to_unorm8
    from softrender.resolve import loads_scene

    s = loads_scene(BASE)
    clear = np.broadcast_to(to_unorm8(s.render.clear_color), (48, 64, 4)).copy()
    result = compare_images(clear, clear.copy(), s)
    assert result.passed and result.covered == 0
    assert "nothing is covered" in result.summary()
    other = clear.copy()
    other[3, 4] = (255, 0, 0, 255)  # one covered pixel on one side: still compared as before
    assert not compare_images(clear, other, s).passed


# --- outputs (issue items 4, 8, 11) --------------------------------------------------------------------------

def test_bad_outputs_are_refused_and_left_alone(tmp_path, capsys):
    s = scene(tmp_path, BASE + CUBE)
    (tmp_path / "dir").mkdir()
    os.mkfifo(tmp_path / "fifo")
    (tmp_path / "to-null").symlink_to("/dev/null")
    cases = {"dir": "a directory", "fifo": "a FIFO", "to-null": "a character device", "/dev/null": "character",
             "": "empty", str(s): "the scene file itself"}
    for out, fragment in cases.items():
        target = out if out in ("", "/dev/null", str(s)) else tmp_path / out
        rc, lines = run_cli(["render", s, "-o", target], capsys)
        assert_one_line_error(rc, lines, fragment)
    assert stat.S_ISFIFO(os.stat(tmp_path / "fifo").st_mode) and (tmp_path / "dir").is_dir()
    assert os.path.islink(tmp_path / "to-null") and stat.S_ISCHR(os.stat("/dev/null").st_mode)
    assert s.read_text() == BASE + CUBE
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dir", "fifo", "s.toml", "to-null"]


def test_compare_checks_every_destination_first(tmp_path, capsys):
    out = tmp_path / "out"
    (out / "gl.png").mkdir(parents=True)
    rc, lines = run_cli(["compare", scene(tmp_path, BASE + CUBE), "--out", out], capsys)
    assert_one_line_error(rc, lines, "gl.png")
    assert sorted(p.name for p in out.iterdir()) == ["gl.png"]


def test_written_files_follow_the_umask_and_errors_name_the_path(tmp_path):
    from softrender.image_io import atomic_write_bytes

    old = os.umask(0o022)
    try:
        atomic_write_bytes(tmp_path / "a.bin", b"x")
        assert stat.S_IMODE(os.stat(tmp_path / "a.bin").st_mode) == 0o644
        os.umask(0o077)
        atomic_write_bytes(tmp_path / "b.bin", b"x")
        assert stat.S_IMODE(os.stat(tmp_path / "b.bin").st_mode) == 0o600
    finally:
        os.umask(old)
    (tmp_path / "d").mkdir()
    with pytest.raises(OSError) as e:
        atomic_write_bytes(tmp_path / "d", b"x")
    assert e.value.filename == str(tmp_path / "d")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.bin", "b.bin", "d"]


def _python(code, **kwargs):
    return subprocess.Popen([sys.executable, "-c", code], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env={**os.environ, "PYTHONPATH": str(ROOT)}, **kwargs)


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT])
def test_signal_between_write_and_rename_leaves_no_temporary_file(tmp_path, signum):
    code = f"""
import os, sys, time
from softrender_tools import cli
from softrender import image_io
cli._install_signal_handlers()
def slow_replace(a, b):
    print("ready", flush=True)
    time.sleep(60)
os.replace = slow_replace
image_io.atomic_write_bytes({str(tmp_path / "out.png")!r}, b"data")
"""
    p = _python(code)
    assert p.stdout.readline().strip() == "ready"
    p.send_signal(signum)
    out, err = p.communicate(timeout=60)
    assert p.returncode == 128 + signum
    assert len(err.splitlines()) == 1 and "softrender: " in err
    assert list(tmp_path.iterdir()) == []


# --- only regular files are read (issue item 3) --------------------------------------------------------------

def test_special_files_are_refused_without_blocking(tmp_path):
    """A FIFO as the scene, the mesh, a texture or a glTF buffer, and /dev/zero as the scene: one error each,
    naming the path, in a few seconds (a reader that opened them would block or fill memory)."""
    import trimesh

    os.mkfifo(tmp_path / "fifo.toml")
    os.mkfifo(tmp_path / "fifo.obj")
    os.mkfifo(tmp_path / "fifo.png")
    trimesh.creation.box().export(tmp_path / "box.gltf")
    buffer = next(tmp_path.glob("*.bin"))
    buffer.unlink()
    os.mkfifo(buffer)
    scene(tmp_path, BASE + "[[objects]]\nmesh = 'fifo.obj'\n", "mesh.toml")
    scene(tmp_path, BASE + CUBE + "shader = 'texture'\ntextures = { base = 'fifo.png' }\n", "tex.toml")
    scene(tmp_path, BASE + "[[objects]]\nmesh = 'box.gltf'\n", "gltf.toml")
    code = f"""
from softrender.resolve import load_scene
from softrender.errors import SceneError
for f in ["fifo.toml", "/dev/zero", "mesh.toml", "tex.toml", "gltf.toml"]:
    try:
        load_scene(f if f.startswith("/") else {str(tmp_path)!r} + "/" + f)
        print("loaded", f)
    except SceneError as e:
        print(e)
"""
    p = _python(code)
    out, err = p.communicate(timeout=120)
    lines = out.splitlines()
    assert p.returncode == 0, err
    assert len(lines) == 5, out
    for line, fragment in zip(lines, ["fifo.toml: is not a regular file (a FIFO", "/dev/zero: is not a regular "
                                      "file (a character device)", "fifo.obj' is not a regular file",
                                      "fifo.png' is not a regular file", buffer.name]):
        assert fragment in line, (fragment, line)


# --- signals at any moment (issue item 5) --------------------------------------------------------------------

@early("signalled_runs")
def signal_runs_at_several_moments(folder) -> list:
    """Five runs of ``softrender render``, each sent SIGINT or SIGTERM after a delay: what each exited with and
    left behind. Fresh processes that depend on nothing else the suite does, so they run beside it from its start
    (``early`` in tests/support.py); a run's outcome depends on where the signal lands, and the test accepts
    each moment's outcome, so the load beside it changes which, not whether it passes."""
    tmp_path = Path(folder)
    s = scene(tmp_path, BASE + CUBE)
    runs = []
    for signum, delay in [(signal.SIGINT, 0.05), (signal.SIGTERM, 0.3), (signal.SIGINT, 1.0), (signal.SIGINT, 2.5),
                          (signal.SIGTERM, 4.0)]:
        out = tmp_path / "o.png"
        p = subprocess.Popen([sys.executable, "-m", "softrender_tools.cli", "render", str(s), "-o", str(out)],
                             cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                             env={**os.environ, "PYTHONPATH": str(ROOT)})
        time.sleep(delay)
        p.send_signal(signum)
        _, err = p.communicate(timeout=120)
        wrote = out.exists()
        if p.returncode == 0 and wrote:  # too late: finished before the signal (the test checks the image was there)
            out.unlink()
        runs.append({"signum": int(signum), "delay": delay, "returncode": p.returncode, "stderr": err,
                     "wrote": wrote, "left": sorted(x.name for x in tmp_path.iterdir())})
    return runs


@pytest.fixture(scope="module")
def signalled_runs():
    return result("signalled_runs")


@pytest.mark.slow
def test_signals_at_several_moments_end_the_run_cleanly(signalled_runs):
    """SIGINT or SIGTERM during the imports, the scene's loading or the render: exit 130 or 143, one line, no
    file and no temporary file; a run the signal reaches too late has written its whole image and exits 0, and one
    it reaches while Python itself is starting is killed by it, silently (the runs: :func:`signal_runs_at_several_moments`)."""
    results = []
    for run in signalled_runs:
        signum, delay, rc, err = run["signum"], run["delay"], run["returncode"], run["stderr"]
        results.append((signum, delay, rc))
        if rc == 0:  # too late: finished before the signal
            assert run["wrote"]
        elif rc in (1, -signal.SIGINT) and signum == signal.SIGINT and "KeyboardInterrupt" in err:
            # SIGINT while the interpreter starts (site import, runpy finding the module): Python's own report,
            # raised before the first line of the project's code runs, so nothing of the project is in it
            # (site's import of the editable install's finder, __editable___softrender_*_finder.py, is Python's
            # too; Python ends such a run with status 1 during site's imports and as killed by SIGINT, -2, later)
            assert "/softrender" not in err and "softrender_tools" not in err and not run["wrote"], err
        elif rc == -signum:  # too early: Python was still starting, before any of the project's code
            assert err == ""  # (killed by the signal: a shell reports 128 + signal too)
        else:
            assert rc == 128 + signum, (signum, delay, rc, err)
            assert len(err.splitlines()) == 1 and "Traceback" not in err, err
        assert run["left"] == ["s.toml"], results
    assert len(results) == 5 and any(rc != 0 for _, _, rc in results), results


# --- the memory budget (issue items 1, 2) --------------------------------------------------------------------

def _png_of_size(path: Path, w: int, h: int) -> None:
    """A small PNG file that decodes to w x h texels (one colour compresses to almost nothing)."""
    from PIL import Image

    Image.new("L", (w, h)).save(path)


@pytest.mark.slow
def test_budget_cases_under_a_memory_limit(tmp_path):
    """Under an address-space limit: a texture too large for the budget, 300 full-frame transparent quads in the default
    transparency path and a frame beyond the budget each end in the budget's one-line error, not in a crash."""
    _png_of_size(tmp_path / "big.png", 7000, 7000)  # 49M texels: under Pillow's bomb limit, over the budget
    scene(tmp_path, BASE + CUBE + "shader = 'texture'\ntextures = { base = 'big.png' }\n", "tex.toml")
    quads = "".join(f"[[objects]]\nshape = 'plane'\nalpha = 0.5\nscale = 3\ntranslate = [0, {i * 1e-3}, 0]\n"
                    "rotate = [90, 0, 0]\n" for i in range(300))
    scene(tmp_path, BASE.replace("[64, 48]", "[320, 240]") + quads, "quads.toml")
    scene(tmp_path, BASE.replace("[64, 48]", "[16384, 16384]") + CUBE, "frame.toml")
    code = f"""
import resource, sys
resource.setrlimit(resource.RLIMIT_AS, (6 << 30, 6 << 30))
from softrender_tools.cli import main
for f in ["tex.toml", "quads.toml", "frame.toml"]:
    print(f, main(["render", {str(tmp_path)!r} + "/" + f, "-o", {str(tmp_path / "o.png")!r}]), flush=True)
"""
    env = {**os.environ, "PYTHONPATH": str(ROOT), "SOFTRENDER_MEMORY_BUDGET": "1G"}
    done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, env=env,
                          timeout=600)
    assert done.stdout.split() == ["tex.toml", "2", "quads.toml", "2", "frame.toml", "2"], (done.stdout, done.stderr)
    lines = done.stderr.splitlines()
    assert len(lines) == 3 and all("memory budget of 1.0 GB" in x for x in lines), lines
    assert "objects[0].textures.base" in lines[0] and "render.transparency" in lines[1] and "render.size" in lines[2]
    assert not (tmp_path / "o.png").exists()


def test_textures_together_within_the_budget(tmp_path, monkeypatch):
    """Three 4000 x 4000 images, 488 MB each decoded: two fit a 1 GB budget, the third is the error, before any
    is decoded."""
    from softrender.errors import SceneError
    from softrender.resolve import load_scene

    monkeypatch.setenv("SOFTRENDER_MEMORY_BUDGET", "1G")
    text = BASE
    for i in range(3):
        _png_of_size(tmp_path / f"t{i}.png", 4000, 4000)
        text += CUBE + f"shader = 'texture'\ntextures = {{ base = 't{i}.png' }}\n"
    with pytest.raises(SceneError, match=r"objects\[2\]\.textures\.base: decoding the scene's first 3 texture "
                                         r"file\(s\) needs about 1\.4 GB, more than the memory budget of 1\.0 GB"):
        load_scene(scene(tmp_path, text))
    load_scene(scene(tmp_path, text.replace("t2.png", "t0.png")))  # the same file twice counts once


def test_signal_removes_a_registered_staging_folder(tmp_path):
    """What ``pack`` registers (its ``.handout-XXXX`` staging folder) is removed when a signal ends the run."""
    code = f"""
import tempfile, time
from softrender_tools import cli
from softrender.image_io import register_temporary
cli._install_signal_handlers()
d = tempfile.mkdtemp(prefix=".handout-", dir={str(tmp_path)!r})
open(d + "/f", "w").write("x")
register_temporary(d)
print("ready", flush=True)
time.sleep(60)
"""
    p = _python(code)
    assert p.stdout.readline().strip() == "ready"
    p.send_signal(signal.SIGTERM)
    p.communicate(timeout=60)
    assert p.returncode == 143 and list(tmp_path.iterdir()) == []


def test_junk_gltf_names_the_users_file(tmp_path, capsys):
    """A .gltf that is not JSON made trimesh look for a file it invented and report "FileNotFoundError:
    model.gltf"; the error is the file's own."""
    (tmp_path / "junk.gltf").write_bytes(bytes(range(256)) * 4)
    rc, lines = run_cli(["render", scene(tmp_path, BASE + "[[objects]]\nmesh = 'junk.gltf'\n"), "-o",
                         tmp_path / "o.png"], capsys)
    assert_one_line_error(rc, lines, "junk.gltf' cannot be read: it is not a glTF file")
    assert "model.gltf" not in lines[0]


def test_export_error_names_the_users_path_not_the_temporary_file(tmp_path, monkeypatch):
    """A failed rename's OSError names both the temporary file and the target; the error names the target only."""
    import errno

    from softrender.errors import SceneError
    from softrender.scene import export
    from softrender.scene.shapes import make_shape

    def failing_replace(src, dst):
        raise OSError(errno.ENOSPC, "No space left on device", src, None, dst)

    monkeypatch.setattr(export.os, "replace", failing_replace)
    with pytest.raises(SceneError) as e:
        export.export_meshes([(make_shape("cube", {}), np.eye(4), (1, 1, 1, 1), "cube")], tmp_path / "out.glb")
    assert "out.glb" in str(e.value) and "No space left" in str(e.value)
    assert ".tmp" not in str(e.value), e.value
    assert list(tmp_path.iterdir()) == []


def test_every_output_follows_the_umask(tmp_path, capsys):
    """render, compare (its three PNGs) and export under umask 022: 0644 each (not mkstemp's 0600). (blendgrid and
    the viewer's screenshots write through the same ``save_png``.)"""
    s = scene(tmp_path, BASE + CUBE)
    old = os.umask(0o022)
    try:
        for args in (["render", s, "-o", tmp_path / "r.png"], ["compare", s, "--out", tmp_path / "cmp"],
                     ["export", s, tmp_path / "e.glb"]):
            rc, lines = run_cli(args, capsys)
            assert rc in (0, 1), (args, lines)  # compare may fail its tolerance: its images are written all the same
    finally:
        os.umask(old)
    outputs = [tmp_path / "r.png", tmp_path / "e.glb", *sorted((tmp_path / "cmp").iterdir())]
    assert {p.name for p in outputs} >= {"r.png", "e.glb", "soft.png", "gl.png", "diff.png"}
    assert {p.name: stat.S_IMODE(p.stat().st_mode) for p in outputs} == {p.name: 0o644 for p in outputs}
