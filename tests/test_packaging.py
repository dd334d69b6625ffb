"""The package that ``pip install .`` makes: the wheel holds the code, every GLSL twin and every
built-in scene with its images; installed on its own, it renders and compares from another folder;
and each declared dependency is imported by the package or says why it is needed."""

from __future__ import annotations

import ast
import importlib.util
import os
import re
import shutil
import subprocess
import sys
import tomllib
import zipfile
from importlib import metadata
from pathlib import Path

import pytest
from support import ROOT, early, result

PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())
CODE = ("softrender", "glref", "viewer", "softrender_tools")   # the packages of code
DATA = ("shaders_glsl", "scenes")                            # the packages of data
# a distribution's module where the two names differ
MODULE_OF = {"pillow": "PIL", "pycollada": "collada", "imgui-bundle": "imgui_bundle"}
# declared and not imported, each for the reason its comment in pyproject.toml gives
NOT_IMPORTED = {"dependencies": set(), "test": {"setuptools", "ruff"}}


def _dist(requirement: str) -> str:
    return re.match(r"[A-Za-z0-9._-]+", requirement).group(0).lower()


def _imports(folders) -> set[str]:
    """The top-level names that the ``.py`` files under ``folders`` import, function-local imports too."""
    names = set()
    for folder in folders:
        for path in (ROOT / folder).rglob("*.py"):
            for node in ast.walk(ast.parse(path.read_text(), str(path))):
                if isinstance(node, ast.Import):
                    names |= {a.name.split(".")[0] for a in node.names}
                elif isinstance(node, ast.ImportFrom) and node.level == 0:
                    names.add(node.module.split(".")[0])
    return names


def _repo_files(package: str) -> set[str]:
    """The files of a package folder as the wheel names them (``scenes/textures/checker.png``), caches aside."""
    return {p.relative_to(ROOT).as_posix() for p in (ROOT / package).rglob("*")
            if p.is_file() and "__pycache__" not in p.parts and p.suffix not in (".pyc", ".nbi", ".nbc")}


# ---------------------------------------------------------------------------------------------------
# dependencies


def test_each_dependency_is_imported_or_explained():
    project = PYPROJECT["project"]
    extras = project["optional-dependencies"]
    package_imports, test_imports = _imports(CODE), _imports(["tests"])

    def modules(group):
        return {MODULE_OF.get(d, d.replace("-", "_")): d for d in map(_dist, group) if not d.startswith("softrender")}

    runtime = modules(project["dependencies"])
    unused = {d for m, d in runtime.items() if m not in package_imports}
    assert unused == NOT_IMPORTED["dependencies"], "declared, never imported and not explained in pyproject.toml"
    for extra in ("gl", "viewer"):
        assert all(m in package_imports for m in modules(extras[extra])), extra
    test = modules(extras["test"])
    assert {d for m, d in test.items() if m not in test_imports} == NOT_IMPORTED["test"]
    assert "pyrr" in test.values() and "pyrr" not in runtime.values(), "pyrr is a reference of the tests only"

    # and the other way round: whatever the package imports from outside is declared
    declared = set(runtime) | {m for group in extras.values() for m in modules(group)}
    outside = package_imports - set(sys.stdlib_module_names) - set(CODE) - set(DATA) - {"__future__"}
    assert outside <= declared, f"imported and not declared: {sorted(outside - declared)}"


# ---------------------------------------------------------------------------------------------------
# the built-in scenes, wherever the command runs


def test_a_scene_argument_that_is_no_file_names_a_built_in_scene(tmp_path, monkeypatch):
    from softrender_tools.cli import SCENES_DIR, scene_file

    monkeypatch.chdir(tmp_path)
    assert SCENES_DIR == (ROOT / "scenes").resolve()
    assert scene_file("scenes/default.toml") == str(SCENES_DIR / "default.toml")
    assert scene_file("torus") == str(SCENES_DIR / "torus.toml")
    for other in ("scenes/no_such.toml", "no_such", "x/torus.toml", "torus.toml", "scenes/torus"):
        assert scene_file(other) == other  # loading it then fails with the usual message
    (tmp_path / "scenes").mkdir()
    (tmp_path / "scenes" / "default.toml").write_text("")
    (tmp_path / "torus").write_text("")
    assert scene_file("scenes/default.toml") == "scenes/default.toml"  # a file that exists is itself
    assert scene_file("torus") == "torus"


# ---------------------------------------------------------------------------------------------------
# the wheel


def _ran(r: subprocess.CompletedProcess) -> dict:
    return {"returncode": r.returncode, "stdout": r.stdout, "stderr": r.stderr}


def _build_wheel(tmp: Path) -> Path | str:
    """The wheel of this working tree, built offline from a copy of it (the tree stays as it is) in ``tmp``; or
    why it cannot be built here (the tests are skipped with it)."""
    try:
        version = tuple(int(v) for v in metadata.version("setuptools").split(".")[:2])
    except metadata.PackageNotFoundError:
        version = (0, 0)
    if version < (70, 1) and importlib.util.find_spec("wheel") is None:
        return (f"setuptools {'.'.join(map(str, version))} cannot build a wheel without the 'wheel' "
                "package: install the test extra (pip install -e '.[test]')")
    src = tmp / "src"
    src.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(ROOT / name, src / name)
    caches = shutil.ignore_patterns("__pycache__", "*.pyc", "*.nbi", "*.nbc")
    for package in CODE + DATA:
        shutil.copytree(ROOT / package, src / package, ignore=caches)
    done = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "--no-index",
                           "-q", "-w", str(tmp / "dist"), str(src)], capture_output=True, text=True, cwd=tmp)
    assert done.returncode == 0, f"pip wheel failed:\n{done.stdout[-2000:]}\n{done.stderr[-2000:]}"
    (found,) = (tmp / "dist").glob("softrender-*.whl")
    return found


@early("wheel_runs")
def build_and_run_the_wheel(folder) -> dict:
    """The wheel built (:func:`_build_wheel`), installed alone (no checkout on the path) and run from a folder
    without scenes: the README's commands. A pip wheel, a pip install and four fresh Pythons that depend on
    nothing else the suite does, so they run beside it from its start (``early`` in tests/support.py); the tests
    assert on what they printed.

    The kernels run uncompiled (``NUMBA_DISABLE_JIT``) on small images: compiling them again for the
    installed copy takes a minute, and what this is about is what the wheel holds and where the
    installed code reads it from.
    """
    tmp = Path(folder)
    wheel = _build_wheel(tmp)
    if isinstance(wheel, str):
        return {"skip": wheel}
    target, elsewhere = tmp / "site", tmp / "elsewhere"
    elsewhere.mkdir()
    done = subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "--no-index", "-q", "--target",
                           str(target), str(wheel)], capture_output=True, text=True)
    runs = {"wheel": str(wheel), "target": str(target), "install": _ran(done)}
    if done.returncode != 0:
        return runs
    env = {**os.environ, "PYTHONPATH": str(target), "NUMBA_DISABLE_JIT": "1", "PYTHONNOUSERSITE": "1"}

    def run(*args):
        return _ran(subprocess.run([sys.executable, *args], cwd=elsewhere, env=env, capture_output=True, text=True))

    runs["where"] = run("-c", "import softrender, glref.programs as g, softrender_tools.cli as c, viewer.state as v; "
                              "print(softrender.__file__, g.GLSL_DIR, c.SCENES_DIR, v.SCENES_DIR, sep='\\n')")
    runs["compare"] = run("-m", "softrender_tools.cli", "compare", "scenes/default.toml", "--out", "out",
                          "--size", "64x48")
    runs["compare_wrote"] = sorted(p.name for p in (elsewhere / "out").iterdir()) if (elsewhere / "out").is_dir() \
        else []
    # by name; its texture path is relative to the installed scene file
    runs["render"] = run("-m", "softrender_tools.cli", "render", "texture_nearest", "--size", "48x36", "-o", "t.png")
    runs["render_wrote"] = (elsewhere / "t.png").is_file()
    # a scene that is neither a file nor built in keeps its one-line error
    runs["missing"] = run("-m", "softrender_tools.cli", "render", "scenes/no_such_scene.toml")
    return runs


@pytest.fixture(scope="module")
def wheel_runs():
    return result("wheel_runs")


@pytest.mark.slow
def test_wheel_holds_the_code_the_glsl_twins_and_the_scenes(wheel_runs):
    wheel = Path(wheel_runs["wheel"])
    names = set(zipfile.ZipFile(wheel).namelist())
    for package in CODE:
        code = {f for f in _repo_files(package) if f.endswith(".py")}
        assert code <= names, f"{package}: not in the wheel: {sorted(code - names)}"
    assert {f for f in names if f.startswith("softrender/algorithms/")} >= {
        "softrender/algorithms/__init__.py", "softrender/algorithms/variants.py"}
    for package in DATA:  # every file, the images included, and nothing else
        assert {f for f in names if f.startswith(f"{package}/")} == _repo_files(package), package
    assert any(f.endswith(".glsl") for f in names) and "scenes/textures/checker.png" in names
    info = next(f for f in names if f.endswith(".dist-info/entry_points.txt"))
    assert "softrender = softrender_tools.cli:run" in zipfile.ZipFile(wheel).read(info).decode()


@pytest.mark.slow
def test_installed_wheel_renders_and_compares_from_another_folder(wheel_runs, gl_context):
    """Installed alone (no checkout on the path), from a folder without scenes: the README's commands work
    (run beside the suite: :func:`build_and_run_the_wheel`)."""
    done = wheel_runs["install"]
    assert done["returncode"] == 0, done["stderr"][-2000:]
    target = Path(wheel_runs["target"])

    where = wheel_runs["where"]
    assert where["returncode"] == 0, where["stderr"][-2000:]
    for line in where["stdout"].split():
        assert Path(line).resolve().is_relative_to(target.resolve()), f"not the installed copy: {line}"

    compare = wheel_runs["compare"]
    assert compare["returncode"] == 0, compare["stdout"] + compare["stderr"][-2000:]
    assert compare["stdout"].startswith("default.toml: PASS"), compare["stdout"]
    assert wheel_runs["compare_wrote"] == ["diff.png", "gl.png", "soft.png"]

    # by name; its texture path is relative to the installed scene file
    render = wheel_runs["render"]
    assert render["returncode"] == 0, render["stderr"][-2000:]
    assert wheel_runs["render_wrote"]
    # a scene that is neither a file nor built in keeps its one-line error
    missing = wheel_runs["missing"]
    assert missing["returncode"] == 2 and "no_such_scene.toml" in missing["stderr"]
    assert "Traceback" not in missing["stderr"]
