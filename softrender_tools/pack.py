"""Course handouts: a copy of the project with one task's reference code taken out, and grading them.

::

    softrender pack --task N [--variant POINT=NAME ...] -o DIR
    softrender pack --check DIR [--scenes a,b,...]

The course's tasks are in ``tasks.toml`` (task number, variation points,
files, tests). Reference code sits between ``### BEGIN SOLUTION`` and
``### END SOLUTION`` comment lines; a block belongs to

- the algorithm whose module it is in, or the one its tag names
  (``### BEGIN SOLUTION (point=name)``, for code in a shared file);
- else the task its tag names (``(task 6)``), or the one task listing its file.

Building the handout of task N, with one algorithm chosen per variation
point (``--variant``, else the point's default):

1. The project's files (git's: tracked, and untracked but not ignored; no
   ``.venv``, caches or test output) are copied.
2. The blocks of task N, and those of the chosen algorithms of task N's
   points, become ``raise NotImplementedError("TODO task N: ...")`` (the
   marker lines stay, to show where the code goes).
3. Every algorithm not chosen is left out with nothing pointing to it: its
   module and its import line in ``softrender/algorithms/__init__.py`` go,
   and so do its blocks in shared files (a plain ``NotImplementedError``),
   the tests about it alone (files in ``tasks.toml``, and test functions
   decorated ``@algorithm(point, name)``), and its rows in the Markdown
   docs. A last pass checks that its name is nowhere (as ``"name"``,
   ``'name'``, `` `name` ``, ``point=name`` or ``point_name``).
4. Earlier tasks keep their reference code, and so do later ones: a
   handout is a working renderer with one stage missing, so that every test
   not about that stage still passes. (With one algorithm per point, what a
   later task's handout will ask for is only ever the chosen one, and staff
   pick the variants per student.) ``tasks.toml`` and the pack's own test
   stay out; ``handout.toml`` records the task, the algorithms and the tests.

Every check (task number, variant names, paired markers, the destination)
runs before anything is written; a failed build leaves nothing behind.

``--check DIR`` runs the handout's task tests, lists what is still a TODO,
and renders the scenes with the handout's code and with this project's
(the same algorithms), comparing them pixel by pixel.
"""

from __future__ import annotations

import ast
import os
import re
import shutil
import subprocess
import sys
import tempfile
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from softrender.errors import SceneError

REPO_ROOT = Path(__file__).resolve().parent.parent
TASKS_FILE = REPO_ROOT / "tasks.toml"
HANDOUT_FILE = "handout.toml"
ALGORITHMS_INIT = "softrender/algorithms/__init__.py"
SKIP_PARTS = {".venv", ".git", "__pycache__", ".hypothesis", ".pytest_cache", "test-output", "out"}
STAFF_ONLY = ("tasks.toml", "tests/test_pack.py")
BEGIN, END = "### BEGIN SOLUTION", "### END SOLUTION"
_TAG = re.compile(r"^###\s+BEGIN SOLUTION(?:\s+\((?:task\s+(?P<task>\d+)|(?P<point>\w+)=(?P<name>\w+))\))?\s*$")


class PackError(SceneError):
    """A bad task, selection, marker or destination: one line, exit status 2."""

    def __init__(self, message: str):
        super().__init__(message, key="pack")


@dataclass
class Task:
    number: int
    title: str
    points: list[str]
    files: list[str]
    tests: list[str]
    notes: str = ""


@dataclass
class Block:
    """One marked block: lines ``begin`` and ``end`` (0-based, the marker lines) of ``path``."""

    path: str
    begin: int
    end: int
    indent: str
    function: str
    task: int | None = None           # its task, when it is a task's own code
    algorithm: tuple | None = None    # (point, name), when it is an algorithm's


@dataclass
class Course:
    tasks: dict[int, Task]
    algorithms: dict[tuple, dict]     # (point, name) -> {"module": path, "tests": [...]}
    blocks: list[Block] = field(default_factory=list)
    unrelated_mentions: list[str] = field(default_factory=list)


# ---------------------------------------------------------------------------
# Reading the course


def load_course(root: Path = REPO_ROOT) -> Course:
    """``tasks.toml`` checked against the registry and the tree, with every marked block attributed."""
    from softrender.algorithms import variants

    path = root / "tasks.toml"
    try:
        data = tomllib.loads(path.read_text())
    except (OSError, tomllib.TOMLDecodeError) as e:
        raise PackError(f"{path}: cannot read the course's tasks: {e}") from None
    tasks = {}
    for t in data.get("task", []):
        task = Task(int(t["number"]), t["title"], list(t.get("points", [])), list(t.get("files", [])),
                    list(t.get("tests", [])), t.get("notes", ""))
        for p in task.points:
            if p not in variants.POINTS:
                raise PackError(f"tasks.toml: task {task.number} names an unknown variation point {p!r}")
        tasks[task.number] = task
    algorithms = {}
    for key, spec in data.get("algorithms", {}).items():
        point, _, name = key.partition(".")
        algorithms[(point, name)] = {"module": spec["module"], "tests": list(spec.get("tests", []))}
    registered = {(p, n) for p in variants.POINTS for n in variants.names(p)}
    if set(algorithms) != registered:
        missing, extra = registered - set(algorithms), set(algorithms) - registered
        raise PackError("tasks.toml and the registry disagree: "
                        + "; ".join(filter(None, [f"not in tasks.toml: {_names(missing)}" if missing else "",
                                                  f"not registered: {_names(extra)}" if extra else ""])))
    for (p, n), spec in algorithms.items():
        if not (root / spec["module"]).is_file():
            raise PackError(f"tasks.toml: the module of {p}={n}, {spec['module']}, does not exist")
    course = Course(tasks, algorithms, unrelated_mentions=list(data.get("pack", {}).get("unrelated_mentions", [])))
    course.blocks = find_blocks(root, course)
    return course


def _names(pairs) -> str:
    return ", ".join(f"{p}={n}" for p, n in sorted(pairs))


def project_files(root: Path) -> list[str]:
    """The project's files as git knows them (tracked, and untracked but not ignored), less caches."""
    try:
        out = subprocess.run(["git", "ls-files", "--cached", "--others", "--exclude-standard", "-z"], cwd=root,
                             capture_output=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError) as e:
        raise PackError(f"{root}: cannot list the project's files with git: {e}") from None
    files = sorted({f for f in out.decode().split("\0") if f})
    return [f for f in files if not (set(Path(f).parts) & SKIP_PARTS) and (root / f).is_file()]


def find_blocks(root: Path, course: Course) -> list[Block]:
    """Every marked block of the project's Python files, paired and attributed; a lone marker is an error."""
    module_of = {spec["module"]: key for key, spec in course.algorithms.items()}
    tasks_of: dict[str, list[int]] = {}
    for t in course.tasks.values():
        for f in t.files:
            tasks_of.setdefault(f, []).append(t.number)
    blocks = []
    for rel in project_files(root):
        if not rel.endswith(".py") or rel == "softrender_tools/pack.py":
            continue
        lines = (root / rel).read_text().split("\n")
        open_at = None
        for i, line in enumerate(lines):
            s = line.strip()
            if s.startswith(BEGIN):
                if open_at is not None:
                    raise PackError(f"{rel}:{i + 1}: {BEGIN} inside the block opened at line {open_at + 1}")
                if not _TAG.match(s):
                    raise PackError(f"{rel}:{i + 1}: a marker is '{BEGIN}', optionally '(task N)' or '(point=name)'")
                open_at = i
            elif s.startswith(END):
                if open_at is None:
                    raise PackError(f"{rel}:{i + 1}: {END} without its {BEGIN}")
                blocks.append(_attribute(rel, lines, open_at, i, module_of, tasks_of, course))
                open_at = None
        if open_at is not None:
            raise PackError(f"{rel}:{open_at + 1}: {BEGIN} without its {END}")
    return blocks


def _attribute(rel, lines, begin, end, module_of, tasks_of, course) -> Block:
    m = _TAG.match(lines[begin].strip())
    indent = lines[begin][: len(lines[begin]) - len(lines[begin].lstrip())]
    b = Block(rel, begin, end, indent, _enclosing_function(lines, begin))
    if m.group("point"):
        b.algorithm = (m.group("point"), m.group("name"))
        if b.algorithm not in course.algorithms:
            raise PackError(f"{rel}:{begin + 1}: the marker names {b.algorithm[0]}={b.algorithm[1]}, "
                            f"which is not an algorithm in tasks.toml")
    elif m.group("task"):
        b.task = int(m.group("task"))
    elif rel in module_of:
        b.algorithm = module_of[rel]
    elif len(tasks_of.get(rel, [])) == 1:
        b.task = tasks_of[rel][0]
    else:
        which = "no task lists" if rel not in tasks_of else f"tasks {tasks_of[rel]} all list"
        raise PackError(f"{rel}:{begin + 1}: a marked block whose task is unknown ({which} this file; "
                        f"tag it '(task N)')")
    if b.task is not None and b.task not in course.tasks:
        raise PackError(f"{rel}:{begin + 1}: the marker names task {b.task}, which tasks.toml does not have")
    return b


def _enclosing_function(lines, at) -> str:
    for i in range(at, -1, -1):
        m = re.match(r"\s*def\s+(\w+)", lines[i])
        if m:
            return m.group(1)
    return "?"


def task_of_point(course: Course, point: str) -> int | None:
    for t in course.tasks.values():
        if point in t.points:
            return t.number
    return None


# ---------------------------------------------------------------------------
# Building a handout


def selection(course: Course, task: int, choices) -> dict[str, str]:
    """One algorithm per point: ``choices`` (``POINT=NAME`` strings) over the defaults; errors before anything."""
    from softrender.algorithms import variants

    if task not in course.tasks:
        raise PackError(f"--task: there is no task {task} (tasks: {', '.join(map(str, sorted(course.tasks)))})")
    chosen = {p: variants.default(p) for p in variants.POINTS}
    for choice in choices or ():
        point, eq, name = choice.partition("=")
        if not eq or point not in variants.POINTS:
            raise PackError(f"--variant {choice!r}: the form is POINT=NAME, points: {', '.join(variants.POINTS)}")
        if name not in variants.names(point):
            raise PackError(f"--variant {choice!r}: unknown {point} algorithm {name!r}; "
                            f"valid: {', '.join(variants.names(point))}")
        chosen[point] = name
    return chosen


def left_out(course: Course, chosen: dict[str, str]) -> list[tuple]:
    return sorted(k for k in course.algorithms if chosen[k[0]] != k[1])


def build_handout(task: int, choices, out, root: Path = REPO_ROOT) -> dict:
    """Write the handout of ``task`` to the new folder ``out``; returns its ``handout.toml`` content."""
    course = load_course(root)
    chosen = selection(course, task, choices)
    out = Path(out).resolve()
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise PackError(f"{out}: the handout's folder must not exist yet (or be empty)")
    if out == root or root in out.parents:
        raise PackError(f"{out}: the handout cannot go inside the project it is made from")
    gone = left_out(course, chosen)
    t = course.tasks[task]
    staging = Path(tempfile.mkdtemp(prefix=".handout-", dir=out.parent if out.parent.is_dir() else None))
    try:
        files = [f for f in project_files(root) if f not in STAFF_ONLY]
        for f in files:
            (staging / f).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(root / f, staging / f)
        stubs = _stub_blocks(staging, course, task, chosen, gone)
        _remove_algorithms(staging, course, gone)
        _clean_docs(staging, course, chosen, gone)
        tests = [x for x in t.tests if (staging / x.split("::")[0]).exists()]
        tests += [x for p in t.points for x in course.algorithms[(p, chosen[p])]["tests"]]
        info = {"task": task, "title": t.title, "variants": chosen, "tests": tests, "todo": stubs}
        (staging / HANDOUT_FILE).write_text(_handout_toml(info))
        problems = find_mentions(staging, gone, skip=course.unrelated_mentions)
        if problems:
            raise PackError("left-out algorithms are still named in the handout: " + "; ".join(problems[:8]))
        if out.exists():
            out.rmdir()
        staging.rename(out)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    return info


def _stub_blocks(staging: Path, course: Course, task: int, chosen, gone) -> list[str]:
    """Replace the blocks the student writes, and those of left-out algorithms; returns 'file:function' stubs."""
    t = course.tasks[task]
    by_file: dict[str, list[Block]] = {}
    for b in course.blocks:
        by_file.setdefault(b.path, []).append(b)
    todo = []
    for rel, blocks in by_file.items():
        if not (staging / rel).exists():
            continue
        lines = (staging / rel).read_text().split("\n")
        for b in sorted(blocks, key=lambda b: -b.begin):
            mine = b.task == task or (b.algorithm is not None and b.algorithm[0] in t.points
                                      and chosen[b.algorithm[0]] == b.algorithm[1])
            if mine:
                what = f" ({b.algorithm[0]}={b.algorithm[1]})" if b.algorithm else ""
                message = f"TODO task {task}: {b.function}{what}"
                todo.append(f"{rel}:{b.function}")
            elif b.algorithm in gone:
                message = "not part of this handout"
            else:
                continue
            lines[b.begin:b.end + 1] = [b.indent + BEGIN, f'{b.indent}raise NotImplementedError("{message}")',
                                        b.indent + END]
        (staging / rel).write_text("\n".join(lines))
    return sorted(todo)


def _remove_algorithms(staging: Path, course: Course, gone) -> None:
    """Left-out algorithms: their modules, import lines, tests and test functions."""
    init = staging / ALGORITHMS_INIT
    lines = init.read_text().split("\n")
    for point, name in gone:
        module = course.algorithms[(point, name)]["module"]
        (staging / module).unlink(missing_ok=True)
        stem = Path(module).stem
        lines = [ln for ln in lines if not re.match(rf"\s*from \. import {stem}\b", ln)]
        for test in course.algorithms[(point, name)]["tests"]:
            (staging / test).unlink(missing_ok=True)
    init.write_text("\n".join(lines))
    for path in sorted((staging / "tests").rglob("*.py")):
        _drop_decorated_tests(path, set(gone))


def _drop_decorated_tests(path: Path, gone: set) -> None:
    """Remove the top-level tests decorated ``@algorithm("point", "name")`` of a left-out algorithm."""
    text = path.read_text()
    if "@algorithm(" not in text:
        return
    tree = ast.parse(text)
    lines = text.split("\n")
    spans = []
    for node in tree.body:
        if not isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            continue
        for d in node.decorator_list:
            if (isinstance(d, ast.Call) and isinstance(d.func, ast.Name) and d.func.id == "algorithm"
                    and len(d.args) == 2 and all(isinstance(a, ast.Constant) for a in d.args)
                    and (d.args[0].value, d.args[1].value) in gone):
                spans.append((min(x.lineno for x in node.decorator_list) - 1, node.end_lineno))
                break
    for a, b in sorted(spans, reverse=True):
        while b < len(lines) and not lines[b].strip():
            b += 1  # and the blank lines after it
        del lines[a:b]
    path.write_text("\n".join(lines))


def _clean_docs(staging: Path, course: Course, chosen, gone) -> None:
    """Markdown: drop the table rows and list items of left-out algorithms; defaults follow the registry order."""
    for md in staging.rglob("*.md"):
        if set(md.relative_to(staging).parts) & SKIP_PARTS:
            continue
        lines = md.read_text().split("\n")
        out = []
        for ln in lines:
            s = ln.lstrip()
            if (s.startswith("|") or s.startswith("- ")) and any(f"`{n}`" in ln for _, n in gone):
                continue
            for point, name in gone:  # the defaults table names the default as `"name"`
                if s.startswith(f"| `{point}` |") and f'`"{name}"`' in ln:
                    ln = ln.replace(f'`"{name}"`', f'`"{chosen[point]}"`')
            out.append(ln)
        md.write_text("\n".join(out))


def mention_patterns(point: str, name: str) -> list[re.Pattern]:
    n, p = re.escape(name), re.escape(point)
    return [re.compile(x) for x in (rf"[\"'`]{n}[\"'`]", rf"\b{p}\s*=\s*{n}\b", rf"\b{p}_{n}\b")]


def find_mentions(root: Path, gone, skip=()) -> list[str]:
    """Where the names of left-out algorithms still appear: 'file:line: name' (files in ``skip`` aside)."""
    found = []
    pats = [(p, n, mention_patterns(p, n)) for p, n in gone]
    for f in sorted(root.rglob("*")):
        if not f.is_file() or set(f.relative_to(root).parts) & SKIP_PARTS or f.suffix not in (
                ".py", ".md", ".toml", ".txt", ".cfg", ".glsl") or str(f.relative_to(root)) in skip:
            continue
        for i, line in enumerate(f.read_text(errors="replace").split("\n")):
            for p, n, regs in pats:
                if any(r.search(line) for r in regs):
                    found.append(f"{f.relative_to(root)}:{i + 1}: {p}={n}")
    return found


def _handout_toml(info: dict) -> str:
    q = lambda s: '"' + str(s).replace("\\", "\\\\").replace('"', '\\"') + '"'
    lines = ["# A course handout made by `softrender pack`; `softrender pack --check` grades it.",
             f"task = {info['task']}", f"title = {q(info['title'])}", "", "[variants]"]
    lines += [f"{p} = {q(n)}" for p, n in info["variants"].items()]
    lines += ["", "[grading]", "tests = [" + ", ".join(q(x) for x in info["tests"]) + "]",
              "todo = [" + ", ".join(q(x) for x in info["todo"]) + "]", ""]
    return "\n".join(lines)


# ---------------------------------------------------------------------------
# Grading a handout

_RENDER = r"""
import sys, numpy as np
from dataclasses import replace
sys.path.insert(0, sys.argv[1])
import softrender
variants = dict(a.split("=", 1) for a in sys.argv[3].split(",") if a)
for path in sys.argv[4:]:
    name = path.rsplit("/", 1)[-1][:-5]
    try:
        s = softrender.load_scene(path)
        s = replace(s, render=replace(s.render, variants={**s.render.variants, **variants}))
        np.save(sys.argv[2] + "/" + name + ".npy", softrender.render(s))
    except Exception as e:
        open(sys.argv[2] + "/" + name + ".err", "w").write(f"{type(e).__name__}: {e}")
"""


def check_handout(folder, scenes=None, out=sys.stdout) -> int:
    """Grade a handout: its task tests, what is still a TODO, and its images against the reference renderer."""
    import numpy as np

    folder = Path(folder).resolve()
    try:
        info = tomllib.loads((folder / HANDOUT_FILE).read_text())
    except (OSError, tomllib.TOMLDecodeError) as e:
        raise PackError(f"{folder}: not a handout ({HANDOUT_FILE}: {e})") from None
    variants_ = dict(info["variants"])
    tests = list(info["grading"]["tests"])
    env = {**os.environ, "PYTHONPATH": str(folder), "NUMBA_CACHE_DIR": str(folder / ".numba-cache")}
    print(f"handout: task {info['task']} ({info['title']}), "
          + ", ".join(f"{p}={n}" for p, n in variants_.items()), file=out)

    run = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *tests], cwd=folder,
                         env=env, capture_output=True, text=True)
    summary = next((ln for ln in reversed(run.stdout.strip().split("\n")) if " in " in ln and (
        "passed" in ln or "failed" in ln or "error" in ln or "skipped" in ln)), run.stdout.strip()[-200:])
    tests_ok = run.returncode == 0
    print(f"task tests: {'PASS' if tests_ok else 'FAIL'}: {summary.strip('= ')}", file=out)
    todo = []
    for f in sorted(folder.rglob("*.py")):
        if set(f.relative_to(folder).parts) & SKIP_PARTS:
            continue
        for i, line in enumerate(f.read_text().split("\n")):
            if f'NotImplementedError("TODO task {info["task"]}' in line:
                todo.append(f"{f.relative_to(folder)}:{i + 1}")
    print(f"still TODO: {', '.join(todo) if todo else 'nothing'}", file=out)

    paths = sorted((folder / "scenes").glob("*.toml"))
    if scenes:
        wanted = set(scenes)
        paths = [p for p in paths if p.stem in wanted]
    import softrender
    from dataclasses import replace

    from softrender.compare import compare_images

    identical = within = 0
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run([sys.executable, "-c", _RENDER, str(folder), tmp,
                        ",".join(f"{p}={n}" for p, n in variants_.items()), *map(str, paths)],
                       cwd=folder, env=env, capture_output=True, text=True)
        rows = []
        for p in paths:
            scene = softrender.load_scene(p)
            scene = replace(scene, render=replace(scene.render, variants={**scene.render.variants, **variants_}))
            err = Path(tmp) / f"{p.stem}.err"
            if err.exists():
                rows.append(f"  {p.name:32s} ERROR {err.read_text()[:100]}")
                continue
            theirs = np.load(Path(tmp) / f"{p.stem}.npy")
            ours = softrender.render(scene)
            if theirs.shape == ours.shape and np.array_equal(theirs, ours):
                identical += 1
                rows.append(f"  {p.name:32s} identical")
                continue
            result = compare_images(theirs, ours, scene)
            within += result.passed
            rows.append(f"  {p.name:32s} {result.summary()}")
    print(f"conformance against the reference renderer (the same algorithms), {len(paths)} scenes: "
          f"{identical} identical, {within} within tolerance, {len(paths) - identical - within} not", file=out)
    for r in rows:
        print(r, file=out)
    passed = tests_ok and not todo and identical + within == len(paths)
    print(f"verdict: {'PASS' if passed else 'FAIL'}", file=out)
    return 0 if passed else 1
