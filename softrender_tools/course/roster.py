"""The course folder: its file, its roster, and who gets which algorithm.

Assignment
----------
Each student gets one algorithm per variation point for the whole course
(task N's handout asks for the algorithms of task N's points, and ships the
chosen ones of the other points as given or compiled code). Students are
taken in the order of ``sha256(salt + ":" + id)``; each takes, per point, the
algorithm fewest students have so far, ties broken by
``sha256(salt:id:point:name)``. So

- the assignment depends only on the salt and the ids (deterministic);
- at every step the counts of a point's algorithms differ by at most one
  (balanced, as long as no override skews them);
- a student's assignment, once recorded in ``staff/assignments.csv``, never
  changes: students added later are assigned against the recorded counts
  (stable). Only an override (``[overrides.ID]`` in ``course.toml``) changes
  a recorded assignment, and it is counted like any other.
"""

from __future__ import annotations

import csv
import hashlib
import io
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path

from softrender.errors import SceneError

COURSE_FILE = "course.toml"
ROSTER_FILE = "roster.csv"
ASSIGNMENTS_FILE = "staff/assignments.csv"
MANIFEST_FILE = "staff/manifest.csv"
ROSTER_HEADER = ["id", "name", "email"]
ID_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,63}")
GRADING_DEFAULTS = {"seconds": 120.0, "memory_mb": 4096, "similarity": 0.6}


class CourseError(SceneError):
    """Bad course input (roster, course file, task, submissions): one line, exit status 2, nothing written."""


@dataclass(frozen=True)
class Student:
    id: str
    name: str
    email: str


def read_roster(path) -> list[Student]:
    """The students of a CSV roster (header ``id,name,email``); duplicate, empty or unsafe ids are errors."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except OSError as e:
        raise CourseError(f"cannot read the roster: {e.strerror or e}", path) from None
    rows = list(csv.reader(io.StringIO(text)))
    if not rows or [c.strip().lower() for c in rows[0]] != ROSTER_HEADER:
        raise CourseError(f"the header must be {','.join(ROSTER_HEADER)}, got {','.join(rows[0]) if rows else '(empty file)'}",
                          path, "line 1")
    students, seen = [], {}
    for i, row in enumerate(rows[1:], start=2):
        if not any(c.strip() for c in row):
            continue  # a blank line
        if len(row) != 3:
            raise CourseError(f"{len(row)} fields, the roster has 3 (id,name,email)", path, f"line {i}")
        sid, name, email = (c.strip() for c in row)
        if not sid:
            raise CourseError("empty student id", path, f"line {i}")
        if not ID_PATTERN.fullmatch(sid):
            raise CourseError(f"student id {sid!r} must be letters, digits, '.', '_' or '-' (a folder name), "
                              "starting with a letter or digit, at most 64 characters", path, f"line {i}")
        if sid in seen:
            raise CourseError(f"duplicate student id {sid!r} (also on line {seen[sid]})", path, f"line {i}")
        seen[sid] = i
        students.append(Student(sid, name, email))
    if not students:
        raise CourseError("no students", path)
    return students


def read_course(folder) -> dict:
    """``course.toml`` checked: salt, grading limits, overrides (points and algorithms known)."""
    from softrender.algorithms import variants

    path = Path(folder) / COURSE_FILE
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise CourseError(f"not a course folder (no {COURSE_FILE}; make one with softrender course init)",
                          Path(folder)) from None
    except (OSError, tomllib.TOMLDecodeError) as e:
        raise CourseError(f"cannot read: {e}", path) from None
    unknown = set(data) - {"salt", "grading", "overrides"}
    if unknown:
        raise CourseError(f"unknown key(s) {', '.join(sorted(unknown))} (allowed: salt, grading, overrides)", path)
    if not isinstance(data.get("salt"), str) or not data["salt"]:
        raise CourseError("must be a non-empty string", path, "salt")
    grading = dict(GRADING_DEFAULTS)
    for key, value in data.get("grading", {}).items():
        if key not in GRADING_DEFAULTS:
            raise CourseError(f"unknown key (allowed: {', '.join(GRADING_DEFAULTS)})", path, f"grading.{key}")
        limits = {"seconds": (1, 3600), "memory_mb": (256, 262144), "similarity": (0.0, 1.0)}[key]
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not limits[0] <= value <= limits[1]:
            raise CourseError(f"must be a number in [{limits[0]}, {limits[1]}], got {value!r}", path, f"grading.{key}")
        grading[key] = value
    overrides = {}
    for sid, choice in data.get("overrides", {}).items():
        if not isinstance(choice, dict):
            raise CourseError("must be a table of POINT = \"NAME\"", path, f"overrides.{sid}")
        for point, name in choice.items():
            if point not in variants.POINTS:
                raise CourseError(f"unknown variation point (points: {', '.join(variants.POINTS)})", path,
                                  f"overrides.{sid}.{point}")
            if name not in variants.names(point):
                raise CourseError(f"unknown {point} algorithm {name!r} (valid: {', '.join(variants.names(point))})",
                                  path, f"overrides.{sid}.{point}")
        overrides[sid] = dict(choice)
    return {"salt": data["salt"], "grading": grading, "overrides": overrides, "path": path}


def _rank(*parts: str) -> str:
    return hashlib.sha256(":".join(parts).encode()).hexdigest()


def assign(students, salt: str, recorded: dict, overrides: dict) -> dict[str, dict[str, str]]:
    """Every student's algorithm per point: the recorded ones kept, overrides applied, new students balanced.

    Parameters
    ----------
    students : list of Student
    salt : str, the course's salt
    recorded : {id: {point: name}}, from ``staff/assignments.csv``
    overrides : {id: {point: name}}, from ``course.toml`` (checked by :func:`read_course`)
    """
    from softrender.algorithms import variants

    ids = {s.id for s in students}
    stray = sorted(set(overrides) - ids)
    if stray:
        raise CourseError(f"overrides for students not in the roster: {', '.join(stray)}", COURSE_FILE)
    result = {}
    for s in students:  # recorded (with overrides on top); a recorded algorithm that no longer exists is redone
        mine = {p: n for p, n in recorded.get(s.id, {}).items() if p in variants.POINTS and n in variants.names(p)}
        mine.update(overrides.get(s.id, {}))
        result[s.id] = mine
    counts = {p: {n: 0 for n in variants.names(p)} for p in variants.POINTS}
    for mine in result.values():
        for p, n in mine.items():
            counts[p][n] += 1
    for s in sorted(students, key=lambda s: _rank(salt, s.id)):
        for p in variants.POINTS:
            if p in result[s.id]:
                continue
            fewest = min(counts[p].values())
            name = min((n for n, c in counts[p].items() if c == fewest), key=lambda n: _rank(salt, s.id, p, n))
            result[s.id][p] = name
            counts[p][name] += 1
    return {s.id: {p: result[s.id][p] for p in variants.POINTS} for s in students}


def read_assignments(folder) -> dict[str, dict[str, str]]:
    path = Path(folder) / ASSIGNMENTS_FILE
    if not path.exists():
        return {}
    with path.open(newline="") as f:
        return {row["student"]: {k: v for k, v in row.items() if k != "student" and v} for row in csv.DictReader(f)}


def assignments_csv(assigned: dict[str, dict[str, str]]) -> str:
    from softrender.algorithms import variants

    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    w.writerow(["student", *variants.POINTS])
    for sid, choice in assigned.items():
        w.writerow([sid, *(choice[p] for p in variants.POINTS)])
    return out.getvalue()


def variants_text(choice: dict[str, str]) -> str:
    """``line=dda fill=barycentric ...``: how the manifest and the grades write a selection."""
    return " ".join(f"{p}={n}" for p, n in choice.items())


def read_manifest(folder) -> list[dict]:
    path = Path(folder) / MANIFEST_FILE
    if not path.exists():
        return []
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def manifest_csv(rows: list[dict]) -> str:
    out = io.StringIO()
    w = csv.DictWriter(out, ["student", "task", "variants", "handout_sha256"], lineterminator="\n")
    w.writeheader()
    w.writerows(rows)
    return out.getvalue()
