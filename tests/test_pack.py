"""softrender pack: a course handout is built, imports, fails its task's tests only, and is graded.

One handout (task 1, a non-default line algorithm) is built into a temporary
folder for the whole module; the tests run a small subset of its test suite
there, so that this file stays quick. The runs in a handout (its own sources
compile their kernels into its own cache: minutes) are made in a second such
handout, which starts with the session beside the suite (``early`` in
tests/support.py); their tests assert on what they printed.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from support import early, result

from softrender.algorithms import variants
from softrender_tools import pack

ROOT = Path(__file__).resolve().parent.parent
LINE = next(n for n in variants.names("line") if n != variants.default("line"))  # not the default
TASK_TEST = "tests/softrender/test_variants.py::test_lines_are_deterministic_for_any_thread_count"
OTHER_TESTS = ["tests/softrender/test_transform.py", "tests/softrender/test_projection.py",
               "tests/softrender/test_clippers.py::test_every_case_by_hand"]


def cli(*args, cwd=ROOT, umask=-1):
    return subprocess.run([sys.executable, "-m", "softrender_tools.cli", *args], capture_output=True, text=True, cwd=cwd,
                          umask=umask)


def cli_here(capsys, *args) -> tuple[int, str]:
    """``softrender_tools.cli.main(args)`` in this process (no interpreter start): (exit status, stderr)."""
    from softrender_tools.cli import main

    rc = main(list(args))
    return rc, capsys.readouterr().err


def env_for(folder: Path) -> dict:
    return {**os.environ, "PYTHONPATH": str(folder), "NUMBA_CACHE_DIR": str(folder / ".numba-cache")}


@pytest.fixture(scope="module")
def handout(tmp_path_factory):
    out = tmp_path_factory.mktemp("pack") / "handout"
    r = cli("pack", "--task", "1", "--variant", f"line={LINE}", "-o", str(out), umask=0o022)
    assert r.returncode == 0, r.stderr
    return out


def test_the_handout_s_modes_follow_the_umask(handout):
    from support import wrong_modes

    assert wrong_modes(handout) == []


def test_the_task_s_code_is_a_stub_and_later_tasks_ship_compiled(handout):
    module = handout / "softrender" / "algorithms" / f"line_{LINE}.py"
    text = module.read_text()
    assert re.search(rf'raise NotImplementedError\("TODO task 1: {LINE}_pixels', text)
    assert text.count(pack.BEGIN) == text.count(pack.END) == 1
    assert (handout / "softrender" / "algorithms" / "lines.py").exists()  # the driver is given
    # transform.py is task 2's: bytecode beside a shim that keeps the docstring, no reference source
    shim = (handout / "softrender" / "transform.py").read_text()
    assert (handout / "softrender" / "transform.pyc").exists() and "run(globals())" in shim
    assert "def " not in shim and pack.BEGIN not in shim
    marked = [f.relative_to(handout) for f in handout.rglob("*.py") if pack.BEGIN in f.read_text()]
    assert marked == [Path("softrender/algorithms") / f"line_{LINE}.py"]  # markers only around the TODO
    for staff in ("tasks.toml", "softrender_tools/pack.py", "softrender_tools/course", "tests/test_pack.py"):
        assert not (handout / staff).exists(), staff
    assert not list((handout / "tests").glob("test_course*"))


def test_the_algorithms_not_chosen_are_gone_without_a_trace(handout):
    gone = [(p, n) for p in variants.POINTS for n in variants.names(p) if n != (LINE if p == "line" else
                                                                                  variants.default(p))]
    init = (handout / "softrender" / "algorithms" / "__init__.py").read_text()
    for point, name in gone:
        assert not (handout / "softrender" / "algorithms" / f"{point}_{name}.py").exists()
        assert f"{point}_{name}" not in init
    course = pack.load_course(ROOT)
    assert pack.find_mentions(handout, gone, aliases={k: course.algorithms[k]["aliases"] for k in gone}) == []
    readme = (handout / "scenes" / "README.md").read_text()
    assert f'| `line` | `"{LINE}"` |' in readme  # the defaults table names what the handout has
    info = (handout / pack.HANDOUT_FILE).read_text()
    assert f'line = "{LINE}"' in info and "task = 1" in info


def _ran(r: subprocess.CompletedProcess) -> dict:
    return {"returncode": r.returncode, "stdout": r.stdout, "stderr": r.stderr}


@early("handout_runs")
def run_in_a_handout(folder) -> dict:
    """A handout built; Python and its tests run in it; then ``pack --check`` on it, before and after it is written.

    The checks run a quick pass (one task test instead of the task's). The handout compiles its kernels in its
    own cache, once for all these runs.
    """
    out = Path(folder) / "handout"
    r = cli("pack", "--task", "1", "--variant", f"line={LINE}", "-o", str(out))
    assert r.returncode == 0, r.stderr
    runs = {"handout": str(out)}
    runs["import"] = _ran(subprocess.run(
        [sys.executable, "-c", "import softrender; from softrender.algorithms import variants; "
         "print(softrender.__file__, variants.names('line'))"], capture_output=True, text=True, cwd=out,
        env=env_for(out)))
    runs["tests"] = _ran(subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-rA", "--tb=line", "-p", "no:cacheprovider", TASK_TEST, *OTHER_TESTS],
        capture_output=True, text=True, cwd=out, env=env_for(out)))
    info = (out / pack.HANDOUT_FILE).read_text()
    (out / pack.HANDOUT_FILE).write_text(re.sub(r"tests = \[.*\]", f'tests = ["{TASK_TEST}"]', info))  # quick
    runs["check_todo"] = _ran(cli("pack", "--check", str(out), "--scenes", "lines_grid"))
    name = f"line_{LINE}.py"
    shutil.copy(ROOT / "softrender" / "algorithms" / name, out / "softrender" / "algorithms" / name)  # "written"
    runs["check_written"] = _ran(cli("pack", "--check", str(out), "--scenes", "lines_grid,cube"))
    return runs


@pytest.fixture(scope="module")
def handout_runs():
    return result("handout_runs")


@pytest.mark.slow  # the handout compiles its own kernels (its own sources, its own cache)
def test_the_handout_imports_and_fails_only_its_task_s_tests(handout_runs):
    r, handout = handout_runs["import"], handout_runs["handout"]
    assert r["returncode"] == 0, r["stderr"]
    assert handout in r["stdout"] and f"['{LINE}']" in r["stdout"]
    out = handout_runs["tests"]["stdout"]
    assert re.search(rf"FAILED {re.escape(TASK_TEST)}\[{LINE}\]", out), out[-2000:]
    assert "TODO task 1" in out
    assert "PASSED tests/softrender/test_transform.py" in out and "PASSED tests/softrender/test_projection.py" in out
    assert "PASSED tests/softrender/test_clippers.py::test_every_case_by_hand" in out
    assert out.count("FAILED") == 1, out[-2000:]


@pytest.mark.parametrize("args,message", [
    (["--task", "9"], "there is no task 9"),
    (["--task", "0"], "there is no task 0"),
    (["--task", "1", "--variant", "line=no_such_line"], "unknown line algorithm"),
    (["--task", "1", "--variant", "shading=x"], "the form is POINT=NAME"),
    (["--task", "1"], "needs --task N and -o DIR"),
    (["--task", "1", "--variant", "line"], "the form is POINT=NAME"),
])
def test_bad_selections_are_exit_2_and_write_nothing(args, message, tmp_path, capsys):
    """In this process; test_an_existing_folder_is_refused sees a real process's exit status."""
    out = tmp_path / "h"
    rc, err = cli_here(capsys, "pack", *args, *([] if args == ["--task", "1"] else ["-o", str(out)]))
    assert rc == 2 and message in err and "Traceback" not in err, err
    assert not out.exists()
    assert not list(tmp_path.glob(".handout-*"))
    if "no_such_line" in args[-1]:
        for n in variants.names("line"):
            assert n in err


def test_an_existing_folder_is_refused(tmp_path):
    (tmp_path / "h").mkdir()
    (tmp_path / "h" / "x").write_text("mine")
    r = cli("pack", "--task", "2", "-o", str(tmp_path / "h"))
    assert r.returncode == 2 and "must not exist" in r.stderr and "Traceback" not in r.stderr
    assert [p.name for p in (tmp_path / "h").iterdir()] == ["x"]


@pytest.mark.parametrize("text,message", [
    ("def f():\n    ### BEGIN SOLUTION\n    return 1\n", "without its ### END SOLUTION"),
    ("def f():\n    return 1\n    ### END SOLUTION\n", "without its ### BEGIN SOLUTION"),
    ("def f():\n    ### BEGIN SOLUTION\n    ### BEGIN SOLUTION\n    ### END SOLUTION\n", "inside the block"),
    ("def f():\n    ### BEGIN SOLUTION (whatever)\n    ### END SOLUTION\n", "a marker is"),
])
def test_a_marker_without_its_partner_is_an_error(text, message, tmp_path, monkeypatch):
    (tmp_path / "softrender").mkdir()
    (tmp_path / "softrender" / "transform.py").write_text(text)
    monkeypatch.setattr(pack, "project_files", lambda root: ["softrender/transform.py"])
    course = pack.load_course(ROOT)
    with pytest.raises(pack.PackError, match=re.escape(message)):
        pack.find_blocks(tmp_path, course)


def test_every_marker_of_the_project_belongs_to_a_task_and_every_task_has_code_and_tests():
    course = pack.load_course(ROOT)
    owners = {b.task if b.task is not None else pack.task_of_point(course, b.algorithm[0]) for b in course.blocks}
    assert owners == set(course.tasks) == set(range(1, 8))
    for t in course.tasks.values():
        assert t.tests and all((ROOT / x.split("::")[0]).exists() for x in t.tests), t.number
        for f in t.files:
            assert (ROOT / f).exists(), f
    for (point, name), spec in course.algorithms.items():
        assert any(b.algorithm == (point, name) for b in course.blocks), f"{point}={name} has no marked code"


@pytest.mark.slow  # two gradings, each a pytest and a render in the handout
def test_check_grades_the_handout_before_and_after_it_is_written(handout_runs):
    r = handout_runs["check_todo"]
    assert r["returncode"] == 1 and "verdict: FAIL" in r["stdout"], r["stdout"] + r["stderr"]
    assert "still TODO: softrender/algorithms" in r["stdout"]
    r = handout_runs["check_written"]
    assert r["returncode"] == 0, r["stdout"] + r["stderr"]
    out = r["stdout"]
    assert "task tests: PASS" in out and "still TODO: nothing" in out
    assert "lines_grid.toml" in out and "2 identical" in out and "verdict: PASS" in out
