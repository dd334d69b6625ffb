"""``course grade``: every submission of a task run in its own limited process, the class's report written.

For each ``submission-ID-taskN.zip`` (``make submit`` in a handout):

1. it is unpacked into ``reports/task-N/submissions/ID/`` (no absolute or
   ``..`` paths); its ``handout.toml`` must be the student's and the task's;
2. its ``given.sha256`` is checked against the staff's copy of the handout:
   a file the student was not to edit that differs is reported (it does not
   count: grading uses the staff's copy of every such file);
3. the staff's handout of that student is copied into one run folder, the
   student's edited files put in, and one child process (its own process
   group, ``RLIMIT_AS`` set to the memory limit, killed with its group at the
   wall-clock limit) runs the task's tests (pytest, JUnit XML out) and renders
   the task's scenes with the student's algorithms;
4. this process renders the same scenes with OpenGL (the oracle; never the
   student's code) and compares them (``softrender.compare``), writing the
   student's image, the reference and the difference as PNG thumbnails.

The verdict is ``timeout`` (killed at the limit), ``error`` (the submission
could not be graded: a bad zip, a crash, the memory limit), ``pass`` (every
test passed and every image is within tolerance) or ``fail``.

Submissions are graded one after the other, in one run folder per set of
algorithms (the given files of two handouts with the same algorithms are the
same), with one numba cache: the handouts' files carry content-derived times
(:func:`softrender_tools.pack.stamp_files`), so compiled kernels of the given
files are reused from one submission, and one grading, to the next; the
student's files, and every module that names one of them, get a fresh time so
that nothing compiled against another student's code is reused. The first
submission of each set of algorithms is preceded by a run of its handout with
the reference code in place of its stubs, without limits, so that compiling
the shared kernels is not charged to a student's time limit. A child is
isolated by process and limits, not sandboxed: the staff run students' code.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import os
import re
import resource
import shutil
import signal
import subprocess
import sys
import time
import tomllib
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

from softrender_tools import pack
from softrender_tools.course import similarity
from softrender_tools.course.roster import ROSTER_FILE, CourseError, read_course, read_roster, variants_text

VERDICTS = ("pass", "fail", "timeout", "error")
COLUMNS = ["student", "name", "variants", "tests_passed", "tests_failed", "images_ok", "images", "verdict",
           "seconds", "touched", "message"]
ZIP_NAME = re.compile(r"submission-(?P<id>[A-Za-z0-9][A-Za-z0-9._-]*)-task(?P<task>\d+)\.zip")

# The child: the task's tests, then the scenes rendered with the student's code (argv: out, variants, tests, scenes).
CHILD = r"""
import json, os, sys
from dataclasses import replace
out, variants, tests, scenes = sys.argv[1], json.loads(sys.argv[2]), json.loads(sys.argv[3]), json.loads(sys.argv[4])
import pytest
pytest.main(["-q", "-p", "no:cacheprovider", "-o", "addopts=", "--tb=line", "--junitxml=" + out + "/junit.xml", *tests])
import numpy as np
import softrender
for path in scenes:
    name = os.path.basename(path)[:-5]
    try:
        s = softrender.load_scene(path)
        s = replace(s, render=replace(s.render, variants={**s.render.variants, **variants}))
        np.save(out + "/" + name + ".npy", softrender.render(s))
    except BaseException as e:
        with open(out + "/" + name + ".err", "w") as f:
            f.write(type(e).__name__ + ": " + str(e))
"""


@dataclass
class Grade:
    student: str
    name: str = ""
    variants: str = ""
    tests_passed: int = 0
    tests_failed: int = 0
    images_ok: int = 0
    images: int = 0
    verdict: str = "error"
    seconds: float = 0.0
    touched: list = field(default_factory=list)
    messages: list = field(default_factory=list)
    scenes: list = field(default_factory=list)   # (scene, ok, summary, {kind: png path relative to the report})

    def row(self) -> dict:
        return {"student": self.student, "name": self.name, "variants": self.variants,
                "tests_passed": self.tests_passed, "tests_failed": self.tests_failed, "images_ok": self.images_ok,
                "images": self.images, "verdict": self.verdict, "seconds": f"{self.seconds:.1f}",
                "touched": " ".join(self.touched), "message": self.messages[0][:200] if self.messages else ""}


def _limits(memory_mb: int | None):
    prctl = None
    if sys.platform.startswith("linux"):  # looked up here: the child only calls it (no import after fork)
        import ctypes

        prctl = ctypes.CDLL(None).prctl

    def apply():  # in the child, before exec: its own address-space limit (the process group is its own)
        if memory_mb:
            limit = int(memory_mb) * 1024 * 1024
            resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
        if prctl is not None:  # killed when the grader dies (a signal ends it at once): no submission runs on alone
            prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    return apply


def run_limited(cmd, cwd, env, seconds: float | None, memory_mb: int | None) -> tuple[str, int | None, str, float]:
    """Run ``cmd`` in its own process group with the limits: ('ok' | 'timeout', exit status, output tail, seconds)."""
    t0 = time.monotonic()
    p = subprocess.Popen(cmd, cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                         start_new_session=True, preexec_fn=_limits(memory_mb))
    try:
        out, _ = p.communicate(timeout=seconds)
        status = "ok"
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)  # the whole group: pytest's and numba's threads, any child it started
        out, _ = p.communicate()
        status = "timeout"
    try:
        os.killpg(p.pid, signal.SIGKILL)  # anything the student left running
    except ProcessLookupError:
        pass
    return status, p.returncode, out.decode(errors="replace")[-4000:], time.monotonic() - t0


def _task_scenes(root: Path, task: int, names=None) -> list[str]:
    data = tomllib.loads((root / "tasks.toml").read_text())
    t = next(t for t in data["task"] if t["number"] == task)
    wanted = names if names is not None else t.get("scenes", [])
    return list(wanted)


def _unpack(zpath: Path, dest: Path) -> None:
    """Extract a submission safely (no absolute paths, no '..', no links), into a new ``dest``."""
    if dest.exists():
        shutil.rmtree(dest)
    dest.mkdir(parents=True)
    try:
        with zipfile.ZipFile(zpath) as z:
            for info in z.infolist():
                name = info.filename
                if name.startswith("/") or ".." in Path(name).parts or "\\" in name:
                    raise CourseError(f"unsafe path {name!r} in the zip", zpath)
                if info.is_dir():
                    continue
                if info.file_size > 16 * 1024 * 1024:
                    raise CourseError(f"{name} is over 16 MB", zpath)
                (dest / name).parent.mkdir(parents=True, exist_ok=True)
                (dest / name).write_bytes(z.read(info))
    except zipfile.BadZipFile as e:
        raise CourseError(f"not a zip file ({e})", zpath) from None


def _read_sums(text: str) -> dict[str, str]:
    sums = {}
    for line in text.splitlines():
        h, sep, rel = line.partition("  ")
        if sep:
            sums[rel] = h
    return sums


def _freshen(run: Path, edited: list[str]) -> None:
    """A fresh time for the edited files and every Python file that names one of their modules (or its .pyc)."""
    now = time.time()
    stems = {Path(f).stem for f in edited}
    for f in list(run.rglob("*.py")) + list(run.rglob("*.pyc")):
        rel = f.relative_to(run).as_posix()
        data = f.read_bytes()
        if rel in edited or any(s.encode() in data for s in stems):
            os.utime(f, (now, now))
            shim = f.with_suffix(".py")  # numba stamps a compiled module by its shim
            if f.suffix == ".pyc" and shim.exists():
                os.utime(shim, (now, now))


def _junit(path: Path) -> tuple[int, int, list[str]]:
    """(passed, failed, failure messages) of a JUnit XML report."""
    root = ET.parse(path).getroot()
    passed = failed = 0
    messages = []
    for case in root.iter("testcase"):
        bad = case.find("failure") if case.find("failure") is not None else case.find("error")
        if bad is not None:
            failed += 1
            messages.append(f"{case.get('classname', '')}::{case.get('name', '')}: {bad.get('message', '')}"[:600])
        elif case.find("skipped") is None:
            passed += 1
    return passed, failed, messages


class _References:
    """OpenGL renders of the task's scenes with a student's algorithms, made once per (scene, algorithms)."""

    def __init__(self):
        self.cache = {}

    def get(self, path: Path, variants: dict):
        from dataclasses import replace

        import glref
        from softrender import load_scene

        key = (str(path), tuple(sorted(variants.items())))
        if key not in self.cache:
            s = load_scene(path)
            s = replace(s, render=replace(s.render, variants={**s.render.variants, **variants}))
            self.cache[key] = (s, glref.render(s))
        return self.cache[key]


def grade_task(folder, task: int, submissions, seconds=None, memory_mb=None, tests=None, scenes=None,
               root: Path = pack.REPO_ROOT, log=print) -> str:
    """Grade every submission of ``task`` in ``submissions``; writes ``reports/task-N/``; returns a summary line."""
    folder = Path(folder).resolve()
    cfg = read_course(folder)
    students = {s.id: s for s in read_roster(folder / ROSTER_FILE)}
    course = pack.load_course(root)
    if task not in course.tasks:
        raise CourseError(f"there is no task {task} (tasks: {', '.join(map(str, sorted(course.tasks)))})",
                          key="--task")
    handouts = folder / "handouts" / f"task-{task}"
    if not handouts.is_dir():
        raise CourseError(f"no handouts of task {task} (softrender course build COURSE_DIR --task {task})", folder)
    submissions = Path(submissions)
    if not submissions.is_dir():
        raise CourseError("not a folder of submissions", submissions)
    seconds = float(seconds if seconds is not None else cfg["grading"]["seconds"])
    memory_mb = int(memory_mb if memory_mb is not None else cfg["grading"]["memory_mb"])
    if not (0 < seconds <= 3600):
        raise CourseError(f"must be in (0, 3600], got {seconds}", key="--seconds")
    if not (256 <= memory_mb <= 262144):
        raise CourseError(f"must be in [256, 262144], got {memory_mb}", key="--memory-mb")
    zips = sorted(p for p in submissions.iterdir() if p.suffix == ".zip")
    zips.sort(key=lambda z: _group_of(z, handouts))  # one run folder per set of algorithms, each warmed once
    if not zips:
        raise CourseError("no submission-ID-taskN.zip files", submissions)
    scene_names = _task_scenes(root, task, scenes)
    for n in scene_names:
        if not (root / "scenes" / f"{n}.toml").is_file():
            raise CourseError(f"no scene {n!r} in scenes/", key="--scenes")

    report = folder / "reports" / f"task-{task}"
    for sub in ("submissions", "img"):
        shutil.rmtree(report / sub, ignore_errors=True)
    report.mkdir(parents=True, exist_ok=True)
    work = Path(os.environ.get("SOFTRENDER_COURSE_WORK") or folder / "staff" / "grading")
    references = _References()
    grades, prints, groups = [], {}, {}
    warmed = set()
    for zpath in zips:
        m = ZIP_NAME.fullmatch(zpath.name)
        sid = m.group("id") if m else zpath.stem
        g = Grade(sid, students[sid].name if sid in students else "")
        grades.append(g)
        try:
            if not m or int(m.group("task")) != task:
                raise CourseError(f"not a submission of task {task} (submission-ID-task{task}.zip)", zpath.name)
            if sid not in students:
                raise CourseError("the student is not in the roster", zpath.name)
            staff = handouts / sid
            if not staff.is_dir():
                raise CourseError(f"no handout of task {task} was built for this student", zpath.name)
            info = tomllib.loads((staff / pack.HANDOUT_FILE).read_text())
            g.variants = variants_text(info["variants"])
            mine = report / "submissions" / sid
            _unpack(zpath, mine)
            theirs = tomllib.loads((mine / pack.HANDOUT_FILE).read_text()) if (mine / pack.HANDOUT_FILE).exists() \
                else None
            if not theirs or theirs.get("student") != sid or theirs.get("task") != task:
                raise CourseError("its handout.toml is missing or is not this student's and task's", zpath.name)
            edit = list(info["grading"]["edit"])
            missing = [f for f in edit if not (mine / "files" / f).is_file()]
            if missing:
                raise CourseError(f"missing {', '.join(missing)}", zpath.name)
            given = _read_sums((staff / pack.SUMS_FILE).read_text())
            sent = _read_sums((mine / "given.sha256").read_text()) if (mine / "given.sha256").exists() else {}
            g.touched = sorted(f for f in given if sent.get(f) != given[f])
            # The run folder of the student's algorithms: the staff's handout, the student's files in it.
            key = hashlib.sha256(g.variants.encode()).hexdigest()[:12]
            run = work / f"run-task-{task}" / key
            env = {**os.environ, "PYTHONPATH": str(run), "NUMBA_CACHE_DIR": str(work / "numba-cache"),
                   "PYTHONDONTWRITEBYTECODE": "1"}
            if key not in warmed:  # the reference code in place of the stubs: every kernel of the scenes compiles
                _prepare(run, staff, root, edit)
                log(f"compiling the kernels of {g.variants} (the reference code in {sid}'s handout, no limits)...")
                _child(run, env, work, info, tests, scene_names, None, None)
                warmed.add(key)
            _prepare(run, staff, mine / "files", edit)
            status, code, output, g.seconds = _child(run, env, work, info, tests, scene_names, seconds, memory_mb)
            _score(g, status, code, output, run, work / "out", info, scene_names, references, report, seconds,
                   memory_mb)
            base = similarity.fingerprints("\n".join((staff / f).read_text() for f in edit))
            prints[sid] = similarity.fingerprints("\n".join((mine / "files" / f).read_text(errors="replace")
                                                             for f in edit)) - base
            groups[sid] = " ".join(f"{p}={info['variants'][p]}" for p in course.tasks[task].points) or "all"
        except CourseError as e:
            g.verdict = "error"
            g.messages.insert(0, str(e))
        log(f"  {g.student}: {g.verdict} ({g.tests_passed} passed, {g.tests_failed} failed, "
            f"{g.images_ok}/{g.images} images, {g.seconds:.1f} s)")
    grades.sort(key=lambda g: g.student)  # graded in groups of algorithms, reported by student
    pairs = similarity.similar_pairs(prints, groups, cfg["grading"]["similarity"])
    buf = io.StringIO()
    w = csv.DictWriter(buf, COLUMNS, lineterminator="\n")
    w.writeheader()
    w.writerows(g.row() for g in grades)
    (report / "grades.csv").write_text(buf.getvalue())
    from softrender_tools.course.report import html_report

    (report / "index.html").write_text(html_report(task, course.tasks[task].title, grades, pairs, seconds, memory_mb,
                                                   cfg["grading"]["similarity"]))
    counts = {v: sum(g.verdict == v for g in grades) for v in VERDICTS}
    return (f"wrote {report}/grades.csv and index.html: {len(grades)} submission(s), "
            + ", ".join(f"{n} {v}" for v, n in counts.items()) + f"; {len(pairs)} similar pair(s)")


def _group_of(zpath: Path, handouts: Path) -> str:
    m = ZIP_NAME.fullmatch(zpath.name)
    try:
        return str(tomllib.loads((handouts / m.group("id") / pack.HANDOUT_FILE).read_text())["variants"])
    except (AttributeError, OSError, tomllib.TOMLDecodeError, KeyError):
        return ""


def _prepare(run: Path, staff: Path, files: Path | None, edit: list[str]) -> None:
    if run.exists():
        shutil.rmtree(run)
    shutil.copytree(staff, run, ignore=shutil.ignore_patterns("submission-*.zip", "__pycache__", ".numba-cache"))
    if files is not None:
        for f in edit:
            shutil.copyfile(files / f, run / f)
    _freshen(run, edit)


def _child(run, env, work, info, tests, scene_names, seconds, memory_mb):
    out = work / "out"
    shutil.rmtree(out, ignore_errors=True)
    out.mkdir(parents=True)
    tests = tests or list(info["grading"]["tests"])
    paths = [str(run / "scenes" / f"{n}.toml") for n in scene_names]
    cmd = [sys.executable, "-c", CHILD, str(out), json.dumps(dict(info["variants"])), json.dumps(tests),
           json.dumps(paths)]
    return run_limited(cmd, run, env, seconds, memory_mb)


def _score(g: Grade, status, code, output, run, out, info, scene_names, references, report, seconds, memory_mb):
    """The verdict of one child's run, its tests, and its images against OpenGL (thumbnails written)."""
    import numpy as np

    from softrender.compare import compare_images, diff_image
    from softrender.image_io import save_png
    from softrender.pipeline.framebuffer import to_unorm8

    g.images = len(scene_names)
    if status == "timeout":
        g.verdict = "timeout"
        g.messages.insert(0, f"stopped at the time limit ({seconds:g} s)")
        return
    if (out / "junit.xml").exists():
        g.tests_passed, g.tests_failed, msgs = _junit(out / "junit.xml")
        g.messages += msgs
    for n in scene_names:
        scene, gl = references.get(run / "scenes" / f"{n}.toml", dict(info["variants"]))
        (report / "img" / g.student).mkdir(parents=True, exist_ok=True)
        names = {k: f"img/{g.student}/{n}-{k}.png" for k in ("student", "reference", "difference")}
        save_png(report / names["reference"], gl)
        err = out / f"{n}.err"
        if err.exists() or not (out / f"{n}.npy").exists():
            why = err.read_text()[:300] if err.exists() else "no image"
            g.scenes.append((n, False, why, {"reference": names["reference"]}))
            g.messages.append(f"{n}: {why}")
            continue
        soft = np.load(out / f"{n}.npy")
        if soft.shape != gl.shape or soft.dtype != np.uint8:
            g.scenes.append((n, False, f"image of shape {soft.shape} {soft.dtype}, expected {gl.shape} uint8",
                             {"reference": names["reference"]}))
            continue
        result = compare_images(soft, gl, scene)
        save_png(report / names["student"], soft)
        save_png(report / names["difference"], diff_image(soft, gl, to_unorm8(scene.render.clear_color)))
        g.images_ok += bool(result.passed)
        g.scenes.append((n, bool(result.passed), result.summary(), names))
    crashed = code != 0 and not (out / "junit.xml").exists()
    if crashed or "MemoryError" in output and not (out / "junit.xml").exists():
        g.verdict = "error"
        why = "the memory limit" if "MemoryError" in output or code in (-9, 137) else f"exit status {code}"
        g.messages.insert(0, f"the run stopped ({why}, {memory_mb} MB): {output.strip()[-300:]}")
        return
    ok = g.tests_failed == 0 and g.tests_passed > 0 and g.images_ok == g.images
    g.verdict = "pass" if ok else "fail"
