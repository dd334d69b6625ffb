"""``course init`` and ``course build``: the course folder, then one handout per student for a task.

Every check (roster, course file, overrides, task) runs before anything is
written; a build writes into a hidden staging folder and moves the handouts
into place only when all of them are built.
"""

from __future__ import annotations

import hashlib
import os
import secrets
import shutil
import tempfile
from pathlib import Path

from softrender.image_io import umask_mode
from softrender_tools import pack
from softrender_tools.course.roster import (
    ASSIGNMENTS_FILE,
    COURSE_FILE,
    MANIFEST_FILE,
    ROSTER_FILE,
    CourseError,
    assign,
    assignments_csv,
    manifest_csv,
    read_assignments,
    read_course,
    read_manifest,
    read_roster,
    variants_text,
)


def _empty_or_new(folder: Path) -> None:
    if folder.exists() and (not folder.is_dir() or any(folder.iterdir())):
        raise CourseError("the course folder must not exist yet (or be empty)", folder)


def init_course(folder, roster, salt: str | None = None) -> dict:
    """Make the course folder: ``course.toml``, a copy of the roster, the students' assignments."""
    folder = Path(folder).resolve()
    _empty_or_new(folder)
    students = read_roster(roster)
    if salt is not None and not salt.strip():
        raise CourseError("must not be empty", key="--salt")
    salt = salt if salt is not None else secrets.token_hex(8)
    assigned = assign(students, salt, {}, {})
    folder.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=".course-", dir=folder.parent))
    try:
        (staging / "staff").mkdir()
        q = salt.replace("\\", "\\\\").replace('"', '\\"')
        (staging / COURSE_FILE).write_text(
            "# The course (softrender course): the salt of the assignment of algorithms, grading limits, overrides.\n"
            f'salt = "{q}"\n\n[grading]\nseconds = 120      # wall-clock limit per submission\n'
            "memory_mb = 4096   # address-space limit per submission\n"
            "similarity = 0.6   # pairs of submissions of one algorithm at or above this are listed\n\n"
            "# [overrides.ID]    one student's algorithm for a point, e.g.  line = \"dda\"\n")
        shutil.copyfile(roster, staging / ROSTER_FILE)
        (staging / ASSIGNMENTS_FILE).write_text(assignments_csv(assigned))
        (staging / MANIFEST_FILE).write_text(manifest_csv([]))
        os.chmod(staging, umask_mode(0o777))  # mkdtemp's folder is private (0700); the course is a plain folder
        if folder.exists():
            folder.rmdir()
        staging.rename(folder)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    return assigned


def handout_checksum(folder: Path) -> str:
    """sha256 of a handout: of the list of its files' sha256 and paths."""
    listing = "".join(f"{h}  {rel}\n" for rel, h in pack.file_sums(folder).items())
    return hashlib.sha256(listing.encode()).hexdigest()


def build_task(folder, task: int, root: Path = pack.REPO_ROOT, log=print) -> list[dict]:
    """Write ``handouts/task-N/ID/`` for every student who has none yet; returns the manifest rows added."""
    folder = Path(folder).resolve()
    cfg = read_course(folder)
    students = read_roster(folder / ROSTER_FILE)
    course = pack.load_course(root)
    if task not in course.tasks:
        raise CourseError(f"there is no task {task} (tasks: {', '.join(map(str, sorted(course.tasks)))})",
                          key="--task")
    assigned = assign(students, cfg["salt"], read_assignments(folder), cfg["overrides"])
    dest = folder / "handouts" / f"task-{task}"
    todo = [s for s in students if not (dest / s.id).exists()]
    kept = len(students) - len(todo)
    files = pack.project_files(root)
    made = [d for d in (folder / "handouts", dest) if not d.exists()]
    dest.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".task-{task}-", dir=dest))
    rows = []
    try:
        for i, s in enumerate(todo, 1):
            choice = assigned[s.id]
            pack.build_handout(task, [f"{p}={n}" for p, n in choice.items()], staging / s.id, root, student=s.id,
                               course=course, files=files)
            rows.append({"student": s.id, "task": task, "variants": variants_text(choice),
                         "handout_sha256": handout_checksum(staging / s.id)})
            log(f"  [{i}/{len(todo)}] {s.id}: {variants_text(choice)}")
        for s in todo:
            (staging / s.id).rename(dest / s.id)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        for d in reversed(made):  # a failed build leaves the folder as it was
            shutil.rmtree(d, ignore_errors=True)
        raise
    shutil.rmtree(staging, ignore_errors=True)
    _write_atomic(folder / ASSIGNMENTS_FILE, assignments_csv(assigned))
    rebuilt = {(r["student"], str(r["task"])) for r in rows}
    old = [r for r in read_manifest(folder) if (r["student"], r["task"]) not in rebuilt]
    _write_atomic(folder / MANIFEST_FILE, manifest_csv(old + rows))
    log(f"wrote {len(rows)} handout(s) of task {task} into {dest}" + (f"; kept {kept} built before" if kept else ""))
    return rows


def _write_atomic(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".part")
    tmp.write_text(text)
    tmp.replace(path)
