"""softrender course: a roster, balanced and stable assignments, handouts that leak nothing, a class graded.

The class (12 students, task 1's handouts) is built once for the module with
the command line; grading runs a quick pass (one of the task's tests, one
scene) of three submissions: a correct one, the untouched stub and an
infinite loop, of three students with the same algorithms, so that grading
compiles one set of kernels (one run folder) and the loop costs the time
limit only. The report is opened in headless Chromium where it is
installed (``make system-deps``), else that test is skipped with the reason.

Grading (a class of its own, built, submitted and graded) and the task-3
handout's renders are minutes of child processes: they start with the
session, beside the suite (``early`` in tests/support.py), and their tests
assert on what they returned.
"""

from __future__ import annotations

import csv
import hashlib
import os
import re
import shutil
import subprocess
import sys
import tempfile
import tomllib
import zipfile
from collections import Counter
from pathlib import Path

import pytest
from support import early, result

from softrender.algorithms import variants
from softrender_tools import pack
from softrender_tools.course import roster, similarity

ROOT = Path(__file__).resolve().parent.parent
QUICK_TEST = "tests/softrender/test_variants.py::test_each_line_algorithm_draws_only_flagged_edges"
# Seconds per submission, and the loop's wall-clock time: the quick pass of a correct submission takes about 7 s
# on a quiet 2-core machine and 15 to 25 s at a load average of 10.
LIMIT = 30
# A fixed place (outside the project: handouts cannot go inside it) for grading's run folders and numba
# cache, so that a second run of this file reuses the compiled kernels; one per checkout.
WORK = Path(tempfile.gettempdir()) / f"softrender-course-tests-{hashlib.sha256(str(ROOT).encode()).hexdigest()[:8]}"
IDS = [f"s{i:02d}" for i in range(1, 13)]


def cli(*args, env=None):
    # under umask 022, whatever the caller's: the modes of what is written are tested against it
    return subprocess.run([sys.executable, "-m", "softrender_tools.cli", *args], capture_output=True, text=True,
                          cwd=ROOT, env={**os.environ, **(env or {})}, umask=0o022)


def cli_here(capsys, *args) -> tuple[int, str]:
    """``softrender_tools.cli.main(args)`` in this process (no interpreter start): (exit status, stderr)."""
    from softrender_tools.cli import main

    capsys.readouterr()
    rc = main([str(a) for a in args])
    return rc, capsys.readouterr().err


def write_roster(path: Path, ids) -> Path:
    path.write_text("id,name,email\n" + "".join(f"{i},Student {i},{i}@example.edu\n" for i in ids))
    return path


def graded_students(folder: Path) -> list[str]:
    """The three students graded below: the first three (in roster order) assigned the same line algorithm."""
    assigned = roster.read_assignments(folder)
    by_line = {}
    for s in IDS:
        by_line.setdefault(assigned[s]["line"], []).append(s)
    return next(ids[:3] for ids in by_line.values() if len(ids) >= 3)


def make_class(base: Path) -> Path:
    """A course of 12 students in ``base/class`` with task 1's handouts built, with the command line."""
    folder = base / "class"
    r = cli("course", "init", str(folder), "--roster", str(write_roster(base / "roster.csv", IDS)), "--salt", "t")
    assert r.returncode == 0, r.stderr
    # The three students graded below share their line algorithm (as assigned: 12 students, 4 line algorithms)
    # and get the same other algorithms (an override each), so that grading compiles one set of kernels.
    same = "".join(f'[overrides.{s}]\nfill = "{variants.default("fill")}"\nclip = "{variants.default("clip")}"\n'
                   f'cull = "{variants.default("cull")}"\n' for s in graded_students(folder))
    with (folder / roster.COURSE_FILE).open("a") as f:
        f.write(same)
    r = cli("course", "build", str(folder), "--task", "1")
    assert r.returncode == 0, r.stderr
    return folder


@pytest.fixture(scope="module")
def klass(tmp_path_factory):
    return make_class(tmp_path_factory.mktemp("course"))


# ---------------------------------------------------------------------------
# Assignment


def test_assignment_is_deterministic_balanced_and_stable():
    students = [roster.Student(i, i, "") for i in IDS]
    first = roster.assign(students, "salt", {}, {})
    assert first == roster.assign(students, "salt", {}, {})
    assert first != roster.assign(students, "other salt", {}, {})
    for p in variants.POINTS:
        counts = Counter(c[p] for c in first.values())
        assert set(counts) == set(variants.names(p)) and max(counts.values()) - min(counts.values()) <= 1, counts
    more = students + [roster.Student(f"n{i}", "", "") for i in range(7)]
    later = roster.assign(more, "salt", first, {})
    assert all(later[s] == first[s] for s in first)  # nobody's algorithms change when students are added
    for p in variants.POINTS:
        counts = Counter(c[p] for c in later.values())
        assert max(counts.values()) - min(counts.values()) <= 1, counts
    other = next(n for n in variants.names("line") if n != first["s01"]["line"])
    assert roster.assign(students, "salt", first, {"s01": {"line": other}})["s01"]["line"] == other


def test_the_course_folder_s_modes_follow_the_umask(klass):
    from support import wrong_modes

    assert wrong_modes(klass) == []


def test_the_class_gets_balanced_handouts_and_a_manifest(klass):
    rows = roster.read_manifest(klass)
    assert [r["student"] for r in rows] == IDS and {r["task"] for r in rows} == {"1"}
    assert all(re.fullmatch(r"[0-9a-f]{64}", r["handout_sha256"]) for r in rows)
    lines = Counter()
    for r in rows:
        h = klass / "handouts" / "task-1" / r["student"]
        info = tomllib.loads((h / pack.HANDOUT_FILE).read_text())
        choice = dict(x.split("=") for x in r["variants"].split())
        assert info["student"] == r["student"] and info["variants"] == choice
        lines[choice["line"]] += 1
    assert sorted(lines.values()) == [3, 3, 3, 3]
    # a student added later: one more handout; nobody else's assignment, handout or manifest row changes
    before = roster.read_assignments(klass)
    write_roster(klass / roster.ROSTER_FILE, IDS + ["late"])
    r = cli("course", "build", str(klass), "--task", "1")
    assert r.returncode == 0 and "kept 12" in r.stdout, r.stdout + r.stderr
    after = roster.read_assignments(klass)
    assert all(after[s] == before[s] for s in IDS) and "late" in after
    assert roster.read_manifest(klass)[:12] == rows
    shutil.rmtree(klass / "handouts" / "task-1" / "late")
    write_roster(klass / roster.ROSTER_FILE, IDS)


@pytest.mark.parametrize("ids,override,message", [
    (["s1", "s1"], "", "duplicate student id 's1'"),
    (["s1", ""], "", "empty student id"),
    (["s1", "../x"], "", "must be letters, digits"),
    (["s1"], '[overrides.s1]\nline = "nope"\n', "unknown line algorithm 'nope'"),
    (["s1"], '[overrides.s1]\nshading = "x"\n', "unknown variation point"),
    (["s1"], '[overrides.s9]\nline = "dda"\n', "overrides for students not in the roster: s9"),
    (["s1"], "task 9", "there is no task 9"),
])
def test_bad_input_is_one_line_exit_2_and_writes_nothing(ids, override, message, tmp_path, capsys):
    """In this process (seven interpreter starts saved); test_a_bad_roster_header_is_an_error sees a real
    process's exit status and stderr."""
    folder = tmp_path / "c"
    (tmp_path / "r.csv").write_text("id,name,email\n" + "".join(f"{i},x,y\n" for i in ids))
    if not override:
        rc, err = cli_here(capsys, "course", "init", folder, "--roster", tmp_path / "r.csv")
        assert rc == 2 and message in err and "Traceback" not in err, err
        assert len(err.strip().split("\n")) == 1 and not folder.exists()
        assert [p.name for p in tmp_path.iterdir()] == ["r.csv"]
        return
    assert cli_here(capsys, "course", "init", folder, "--roster", tmp_path / "r.csv")[0] == 0
    if override != "task 9":
        with (folder / roster.COURSE_FILE).open("a") as f:
            f.write(override)
    before = sorted(p.relative_to(folder) for p in folder.rglob("*"))
    rc, err = cli_here(capsys, "course", "build", folder, "--task", "9" if override == "task 9" else "1")
    assert rc == 2 and message in err and "Traceback" not in err, err
    assert len(err.strip().split("\n")) == 1
    assert sorted(p.relative_to(folder) for p in folder.rglob("*")) == before


def test_a_bad_roster_header_is_an_error(tmp_path):
    (tmp_path / "r.csv").write_text("student,name\ns1,x\n")
    r = cli("course", "init", str(tmp_path / "c"), "--roster", str(tmp_path / "r.csv"))
    assert r.returncode == 2 and "the header must be id,name,email" in r.stderr and "Traceback" not in r.stderr
    assert len(r.stderr.strip().split("\n")) == 1 and not (tmp_path / "c").exists()


# ---------------------------------------------------------------------------
# Nothing leaks


def solution_lines(course, later_than: int) -> dict[str, str]:
    """The lines of the reference code of tasks after ``later_than`` that show nowhere else in the project.

    Lines of 16 characters or more, comments aside; a line that also stands outside those blocks (the
    code a handout gives) cannot tell a leak. Maps the line to 'file:function'.
    """
    ref, elsewhere = {}, set()
    for rel in pack.project_files(ROOT):
        if not rel.endswith(".py") or pack.staff_only(rel):
            continue
        lines = (ROOT / rel).read_text().split("\n")
        inside = [False] * len(lines)
        for b in course.blocks:
            owner = b.task if b.task is not None else pack.task_of_point(course, b.algorithm[0])
            if b.path == rel and owner > later_than:
                for i in range(b.begin, b.end + 1):
                    inside[i] = True
                    s = lines[i].strip()
                    if len(s) >= 16 and not s.startswith("#"):
                        ref.setdefault(s, f"{rel}:{b.function}")
        elsewhere |= {ln.strip() for ln, x in zip(lines, inside) if not x}
    return {s: w for s, w in ref.items() if s not in elsewhere}


def scan(handout: Path, needles) -> list[str]:
    """Every readable file of the handout that holds one of ``needles`` ((text, where) pairs)."""
    hits = []
    for f in sorted(handout.rglob("*")):
        if f.is_file() and f.suffix not in (".pyc", ".png", ".npy", ".zip") and ".numba-cache" not in f.parts:
            text = f.read_text(errors="replace")
            hits += [f"{f.relative_to(handout)}: {n!r} ({w})" for n, w in needles if n in text]
    return hits


def test_no_handout_holds_a_later_task_s_solution_or_another_algorithm(klass, tmp_path):
    course = pack.load_course(ROOT)
    handouts = sorted((klass / "handouts" / "task-1").iterdir())
    # and a task-3 handout per clip algorithm: fragment.py, which the student edits, holds task 6's code
    for clip in variants.names("clip"):
        pack.build_handout(3, [f"clip={clip}"], tmp_path / clip, ROOT, student="x", course=course)
        handouts.append(tmp_path / clip)
    needles = {t: list(solution_lines(course, t).items()) for t in (1, 3)}
    assert len(needles[1]) > 100 and len(needles[3]) > 50  # the scan looks for something
    assert any("quad_barycentrics" in w for _, w in needles[3])
    for h in handouts:
        info = tomllib.loads((h / pack.HANDOUT_FILE).read_text())
        task = info["task"]
        assert scan(h, needles[task]) == [], h.name
        gone = [(p, n) for p in variants.POINTS for n in variants.names(p) if info["variants"][p] != n]
        assert pack.find_mentions(h, gone, aliases={k: course.algorithms[k]["aliases"] for k in gone}) == [], h.name
        for p, n in gone:
            assert not (h / "softrender" / "algorithms" / f"{p}_{n}.py").exists()
        for staff in ("tasks.toml", "softrender_tools/pack.py", "softrender_tools/course", "tests/test_pack.py"):
            assert not (h / staff).exists(), staff
        assert not list((h / "tests").glob("test_course*"))
        # the stubs are this task's; earlier tasks' code is readable
        stubs = [f for f in h.rglob("*.py") if 'NotImplementedError("TODO task' in f.read_text()]
        assert stubs and all(f"TODO task {task}:" in f.read_text() for f in stubs)
        if task == 3:
            own = (h / "softrender" / "algorithms" / f"line_{info['variants']['line']}.py").read_text()
            assert "NotImplementedError" not in own and "_pixels(" in own  # task 1's code, given
            frag = (h / "softrender" / "pipeline" / "fragment.py").read_text()
            assert "TODO task 3: interpolate" in frag and "import quad_barycentrics" in frag
        readme = (h / "README.md").read_text()
        assert "GLSL twins" in readme and "bytecode" in readme


@early("task_3_renders")
def render_in_a_task_3_handout(folder) -> dict:
    """A task-3 handout with task 3's code put back renders a textured scene; the project renders it too.

    The handout is built in a fixed place, so that its kernels stay cached from one run to the next.
    """
    out = WORK / "task-3-handout"
    shutil.rmtree(out, ignore_errors=True)
    info = pack.build_handout(3, [], out, ROOT)
    for rel in info["edit"]:
        shutil.copy(ROOT / rel, out / rel)
    render = ("import softrender; img = softrender.render(softrender.load_scene('scenes/texture_linear.toml')); "
              "print(img.shape, int(img.astype('int64').sum()))")
    probe = ("import inspect; from softrender.pipeline import merge\n"
             "try:\n    inspect.getsource(merge.resolve_abuffer); print('source')\n"
             "except (OSError, TypeError):\n    print('no source')\n")
    env = {**os.environ, "PYTHONPATH": str(out), "NUMBA_CACHE_DIR": str(WORK / "numba-cache-task3")}
    r = subprocess.run([sys.executable, "-c", render + "\n" + probe], cwd=out, capture_output=True, text=True, env=env)
    expected = subprocess.run([sys.executable, "-c", render], cwd=ROOT, capture_output=True, text=True)
    return {"returncode": r.returncode, "stdout": r.stdout, "stderr": r.stderr[-2000:],
            "expected": expected.stdout.strip()}


@pytest.fixture(scope="module")
def task_3_renders():
    return result("task_3_renders")


@pytest.mark.slow
def test_a_task_3_handout_renders_with_its_compiled_modules(task_3_renders):
    """The later tasks' compiled code works: task 3's code put back, a textured scene renders as the project's."""
    r = task_3_renders
    assert r["returncode"] == 0, r["stderr"]
    assert r["stdout"].split("\n")[:2] == [r["expected"], "no source"]


# ---------------------------------------------------------------------------
# Submissions and grading


def _student_copy(klass: Path, sid: str, desk: Path) -> Path:
    shutil.copytree(klass / "handouts" / "task-1" / sid, desk / sid)
    return desk / sid


def _submit(folder: Path) -> Path:
    r = subprocess.run(["make", "-s", "submit"], cwd=folder, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return next(folder.glob("submission-*-task1.zip"))


@early("graded")
def grade_a_class(folder) -> dict:
    """A class built, three of its students' submissions made (``make submit``) and graded, with the command line."""
    klass = make_class(Path(folder))
    subs, desk = Path(folder) / "subs", Path(folder) / "desk"
    subs.mkdir()
    desk.mkdir()
    good, stub, loop = graded_students(klass)
    g = _student_copy(klass, good, desk)
    mine = [f for f in (g / "softrender" / "algorithms").glob("line_*.py") if "TODO task 1" in f.read_text()][0]
    shutil.copy(ROOT / "softrender" / "algorithms" / mine.name, mine)  # the reference: a correct submission
    s = _student_copy(klass, stub, desk)
    with (s / "tests" / "softrender" / "test_variants.py").open("a") as f:
        f.write("\n# made to pass\n")  # a file the student must not touch
    lp = _student_copy(klass, loop, desk)
    mine = [f for f in (lp / "softrender" / "algorithms").glob("line_*.py") if "TODO task 1" in f.read_text()][0]
    # A loop that never ends where the algorithm is drawn with (its stub is never reached). It sleeps: the limit
    # is one of wall-clock time and the kill is SIGKILL to the group, whatever the child does (a spinning child:
    # test_a_child_past_its_time_is_killed_with_its_whole_group), and a spinning one took a core for the whole
    # limit, beside the suite.
    text = mine.read_text()
    assert text.count("    return line_stream(") == 1
    mine.write_text(text.replace("    return line_stream(", "    import time\n\n    while True:  # never ends\n"
                                 "        time.sleep(0.5)\n    return line_stream("))
    for folder in (g, s, lp):
        z = _submit(folder)
        shutil.move(z, subs / z.name)
    with zipfile.ZipFile(subs / f"submission-{good}-task1.zip") as z:
        names = sorted(z.namelist())
    r = cli("course", "grade", str(klass), "--task", "1", str(subs), "--seconds", str(LIMIT),
            "--tests", QUICK_TEST, "--scenes", "lines_grid", env={"SOFTRENDER_COURSE_WORK": str(WORK)})
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    report = klass / "reports" / "task-1"
    with (report / "grades.csv").open() as f:
        rows = {row["student"]: row for row in csv.DictReader(f)}
    return {"good": good, "stub": stub, "loop": loop, "rows": rows, "report": str(report), "zip_names": names}


@pytest.fixture(scope="module")
def graded():
    data = result("graded")
    return {**data, "report": Path(data["report"])}


def test_a_submission_holds_the_edited_files_the_manifest_and_checksums(graded):
    names = graded["zip_names"]
    files = [n for n in names if n.startswith("files/")]
    assert names == sorted(["given.sha256", "handout.toml", *files])
    assert len(files) == 1 and re.fullmatch(r"files/softrender/algorithms/line_\w+\.py", files[0])


def test_grading_gives_each_submission_its_verdict(graded):
    rows = graded["rows"]
    assert set(rows) == {graded["good"], graded["stub"], graded["loop"]}
    for row in rows.values():
        assert {"student", "variants", "tests_passed", "tests_failed", "images_ok", "verdict", "seconds"} <= set(row)
    good, stub, loop = rows[graded["good"]], rows[graded["stub"]], rows[graded["loop"]]
    assert good["verdict"] == "pass" and int(good["tests_passed"]) > 0 and good["tests_failed"] == "0", good
    assert good["images_ok"] == good["images"] == "1" and good["touched"] == ""
    assert stub["verdict"] == "fail" and int(stub["tests_failed"]) > 0 and stub["images_ok"] == "0", stub
    assert stub["touched"] == "tests/softrender/test_variants.py"  # the file it was not to edit
    assert loop["verdict"] == "timeout" and float(loop["seconds"]) < LIMIT + 15, loop
    assert good["variants"].startswith("line=") and len({r["variants"] for r in rows.values()}) == 1  # one run folder


def test_the_report_opens_in_headless_chromium(graded):
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    driver = shutil.which("chromedriver")
    try:
        from selenium import webdriver
        from selenium.webdriver.common.by import By
    except ImportError:
        webdriver = None
    if not (chromium and driver and webdriver):
        pytest.skip("headless Chromium needs chromium and chromium-driver (apt: make system-deps) and selenium "
                    "(pip: the test extra)")
    options = webdriver.ChromeOptions()
    options.binary_location = chromium
    for a in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage"):
        options.add_argument(a)
    browser = webdriver.Chrome(service=webdriver.ChromeService(executable_path=driver), options=options)
    try:
        browser.get((graded["report"] / "index.html").as_uri())
        rows = browser.find_elements(By.CSS_SELECTOR, "tr.student")
        verdicts = {r.get_attribute("data-student"): r.find_element(By.CSS_SELECTOR, "td.verdict").text for r in rows}
        assert verdicts == {graded["good"]: "pass", graded["stub"]: "fail", graded["loop"]: "timeout"}
        good = browser.find_element(By.ID, f"s-{graded['good']}")
        assert sorted(i.get_attribute("class") for i in good.find_elements(By.TAG_NAME, "img")) == [
            "difference", "reference", "student"]
        loaded = browser.execute_script(
            "return Array.from(document.querySelectorAll('img')).map(i => i.complete ? i.naturalWidth : 0)")
        assert loaded and all(w > 0 for w in loaded), loaded  # every thumbnail is a picture the browser decoded
        assert "TODO task 1" in browser.find_element(By.ID, f"s-{graded['stub']}").text  # the failures' messages
        assert "time limit" in browser.find_element(By.ID, f"s-{graded['loop']}").text
    finally:
        browser.quit()


# ---------------------------------------------------------------------------
# Similarity


def test_fingerprints_see_through_renaming_and_not_across_algorithms():
    dda = (ROOT / "softrender" / "algorithms" / "line_dda.py").read_text()
    renamed = dda.replace("# pixel centres on integers", "# my own comment")
    for a, b in (("u0", "start_u"), ("v0", "start_v"), ("steep", "mostly_vertical"), ("x_end", "last"), ("n", "k")):
        renamed = re.sub(rf"\b{a}\b", b, renamed)
    bresenham = (ROOT / "softrender" / "algorithms" / "line_bresenham.py").read_text()
    a, b, c = (similarity.fingerprints(x) for x in (dda, renamed, bresenham))
    assert similarity.similarity(a, b) > 0.95
    assert similarity.similarity(a, c) < 0.5
    pairs = similarity.similar_pairs({"x": a, "y": b, "z": c}, {"x": "g", "y": "g", "z": "g"}, 0.6)
    assert [(p[1], p[2]) for p in pairs] == [("x", "y")]
    assert similarity.similar_pairs({"x": a, "y": b}, {"x": "g", "y": "h"}, 0.6) == []  # other algorithms
    assert similarity.similarity(set(), a) == 0.0


# ---------------------------------------------------------------------------
# Limits


def test_a_child_past_its_time_is_killed_with_its_whole_group(tmp_path):
    from softrender_tools.course.grade import run_limited

    pidfile = tmp_path / "grandchild"
    code = ("import subprocess, sys, time\n"
            "p = subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(600)'])\n"
            f"open({str(pidfile)!r}, 'w').write(str(p.pid))\n"
            "while True:\n    pass\n")
    status, _, _, seconds = run_limited([sys.executable, "-c", code], tmp_path, dict(os.environ), 3, None)
    assert status == "timeout" and 3 <= seconds < 20
    pid = int(pidfile.read_text())
    for _ in range(50):  # the grandchild went with the group (a zombie until init reaps it at most)
        try:
            state = Path(f"/proc/{pid}/stat").read_text().split()[2]
        except FileNotFoundError:
            break
        if state == "Z":
            break
        import time

        time.sleep(0.1)
    else:
        raise AssertionError(f"process {pid} still runs")


def test_a_child_over_its_memory_limit_stops_with_an_error(tmp_path):
    from softrender_tools.course.grade import run_limited

    status, code, output, _ = run_limited([sys.executable, "-c", "x = bytearray(3 << 30)"], tmp_path,
                                          dict(os.environ), 60, 512)
    assert status == "ok" and code != 0 and "MemoryError" in output


def test_a_child_dies_with_its_grader(tmp_path):
    """A grader ended by a signal (the command line exits at once) leaves no submission running."""
    import signal
    import time

    pidfile = tmp_path / "child"
    child = f"import os, time; open({str(pidfile)!r}, 'w').write(str(os.getpid())); time.sleep(600)"
    grader = ("import os, sys\nfrom softrender_tools.course.grade import run_limited\n"
              f"run_limited([sys.executable, '-c', {child!r}], '.', dict(os.environ), 600, None)\n")
    p = subprocess.Popen([sys.executable, "-c", grader], cwd=ROOT)
    for _ in range(600):
        if pidfile.exists() and pidfile.read_text():
            break
        time.sleep(0.1)
    pid = int(pidfile.read_text())
    p.kill()
    p.wait()
    try:
        for _ in range(100):
            try:
                if Path(f"/proc/{pid}/stat").read_text().split()[2] == "Z":
                    break
            except FileNotFoundError:
                break
            time.sleep(0.1)
        else:
            raise AssertionError(f"the submission's process {pid} still runs")
    finally:
        try:
            os.kill(pid, signal.SIGKILL)  # when the test fails: not left behind
        except ProcessLookupError:
            pass
