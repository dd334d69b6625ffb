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
   ``'name'``, `` `name` ``, ``point=name`` or ``point_name``, and as the
   words that name it in prose, its ``aliases`` in ``tasks.toml``).
4. Earlier tasks' reference code stays readable (the course hands it out
   after each task), without its markers. Later tasks' reference code is
   shipped as bytecode only, so that the renderer works and none of it is
   readable (:func:`_hide_later`): a module holding such code becomes
   ``NAME.pyc`` (``compile()`` of the handout's source, this Python's
   version) beside a ``NAME.py`` shim that keeps the docstring and runs it
   through ``softrender/_compiled.py``, which points the code's file name at
   the shim so that numba can still cache its kernels (numba's cache needs an
   existing file to key on; a bare sourceless ``.pyc`` makes ``cache=True``
   fail). In a file the student edits, the top-level functions holding a
   later task's code are imported from a compiled ``_NAME_compiled``
   companion instead.
5. The course tools and their tests, ``tasks.toml`` and this file stay out
   (:data:`STAFF_ONLY`). The handout gets its own ``README.md`` (the task,
   the stubs, what is compiled, what the GLSL twins are), ``handout.toml``
   (task, student, algorithms, tests, the files to edit), ``submit.py`` and
   a ``make submit`` target, and ``handout.sha256``, the checksums of the
   files the student is not to edit. Every file's time is derived from its
   content (:func:`stamp_files`).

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
from softrender.image_io import forget_temporary, register_temporary, umask_mode

REPO_ROOT = Path(__file__).resolve().parent.parent
TASKS_FILE = REPO_ROOT / "tasks.toml"
HANDOUT_FILE = "handout.toml"
ALGORITHMS_INIT = "softrender/algorithms/__init__.py"
SKIP_PARTS = {".venv", ".git", "__pycache__", ".hypothesis", ".pytest_cache", "test-output", "out"}
# The staff's side of the course: never in a handout (the course tools, their tests, the tasks' map).
STAFF_ONLY = ("tasks.toml", "softrender_tools/pack.py", "softrender_tools/course/", "tests/test_pack.py",
              "tests/test_course")
SUMS_FILE = "handout.sha256"
SUBMIT_SCRIPT = "submit.py"
HANDOUT_MTIME = 946684800  # 2000-01-01: every file of a handout gets it, so that equal handouts are equal files


def staff_only(rel: str) -> bool:
    """Whether the project file ``rel`` (posix, relative) is the staff's alone."""
    return rel.startswith(STAFF_ONLY)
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
        algorithms[(point, name)] = {"module": spec["module"], "tests": list(spec.get("tests", [])),
                                     "aliases": list(spec.get("aliases", []))}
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
        if not rel.endswith(".py") or staff_only(rel):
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


def build_handout(task: int, choices, out, root: Path = REPO_ROOT, student: str = "", course=None,
                  files=None) -> dict:
    """Write the handout of ``task`` to the new folder ``out``; returns its ``handout.toml`` content.

    ``student`` (an id) names the submission that ``make submit`` writes; ``course`` and ``files``
    (:func:`load_course`, :func:`project_files`) save reading the project again for a class's handouts.
    """
    course = course or load_course(root)
    chosen = selection(course, task, choices)
    out = Path(out).resolve()
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise PackError(f"{out}: the handout's folder must not exist yet (or be empty)")
    if out == root or root in out.parents:
        raise PackError(f"{out}: the handout cannot go inside the project it is made from")
    gone = left_out(course, chosen)
    t = course.tasks[task]
    out.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=".handout-", dir=out.parent))
    register_temporary(staging)  # a SIGINT or SIGTERM on the command line removes it too
    try:
        files = [f for f in (files or project_files(root)) if not staff_only(f)]
        for f in files:
            (staging / f).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(root / f, staging / f)
        stubs, later = _stub_blocks(staging, course, task, chosen, gone)
        _remove_algorithms(staging, course, gone)
        _clean_docs(staging, course, chosen, gone)
        edit = sorted({x.split(":")[0] for x in stubs})
        compiled = _hide_later(staging, later, set(edit), task)
        tests = [x for x in t.tests if (staging / x.split("::")[0]).exists()]
        tests += [x for p in t.points for x in course.algorithms[(p, chosen[p])]["tests"]]
        info = {"task": task, "title": t.title, "student": student, "variants": chosen, "tests": tests,
                "todo": stubs, "edit": edit, "compiled": compiled}
        _student_files(staging, course, info)
        problems = find_mentions(staging, gone, skip=course.unrelated_mentions,
                                 aliases={k: course.algorithms[k].get("aliases", []) for k in gone})
        if problems:
            raise PackError("left-out algorithms are still named in the handout: " + "; ".join(problems[:8]))
        stamp_files(staging)
        os.chmod(staging, umask_mode(0o777))  # mkdtemp's folder is private (0700); the handout is a plain folder
        if out.exists():
            out.rmdir()
        staging.rename(out)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    finally:
        forget_temporary(staging)
    return info


def stamp_files(folder: Path) -> None:
    """Give every file a modification time that is a function of its content.

    numba stamps a cached kernel with its file's time and size: equal files then share a cache wherever
    they are built (a class's handouts, graded one after the other in one folder), and a changed file
    does not reuse a stale one.
    """
    import hashlib

    for f in folder.rglob("*"):
        if f.is_file():
            t = HANDOUT_MTIME + int(hashlib.sha256(f.read_bytes()).hexdigest()[:6], 16)
            os.utime(f, (t, t))


def file_sums(folder: Path, skip=()) -> dict[str, str]:
    """sha256 of every file under ``folder`` (posix relative paths), caches and ``skip`` aside."""
    import hashlib

    sums = {}
    for f in sorted(folder.rglob("*")):
        rel = f.relative_to(folder).as_posix()
        if f.is_file() and not (set(f.relative_to(folder).parts) & SKIP_PARTS) and rel not in skip \
                and not rel.startswith(".numba-cache/") and not rel.startswith("submission-"):
            sums[rel] = hashlib.sha256(f.read_bytes()).hexdigest()
    return sums


def _student_files(staging: Path, course: Course, info: dict) -> None:
    """The handout's own files: README.md, handout.toml, submit.py, the Makefile's submit target, checksums."""
    (staging / "README.md").write_text(_handout_readme(course, info))
    (staging / HANDOUT_FILE).write_text(_handout_toml(info))
    (staging / SUBMIT_SCRIPT).write_text(SUBMIT_PY)
    make = staging / "Makefile"
    make.write_text(make.read_text().replace(".PHONY: demo test", ".PHONY: submit task-tests demo test", 1)
                    + MAKE_SUBMIT.format(tests=" ".join(info["tests"])))
    given = file_sums(staging, skip=set(info["edit"]) | {SUMS_FILE})
    (staging / SUMS_FILE).write_text("".join(f"{h}  {rel}\n" for rel, h in given.items()))


MAKE_SUBMIT = """
# The course: this task's tests, and the submission for the staff (submission-ID-taskN.zip, here).
COURSE_PY := $(if $(wildcard $(PY)),$(PY),$(PYTHON))

task-tests:
\t$(COURSE_PY) -m pytest -q {tests}

submit:
\t$(COURSE_PY) submit.py
"""

# The student's side of a submission (written into every handout as submit.py; the standard library only).
SUBMIT_PY = '''"""Make this handout's submission: ``make submit`` (or ``python3 submit.py``).

Writes ``submission-<student>-task<N>.zip`` here, holding the files this task asks you to edit (listed
in handout.toml under ``edit``), handout.toml itself and ``given.sha256``: the checksums of every other
file as it is now, so that the staff see whether a file you were not to edit was changed (the staff grade
with their own copy of those files).
"""

import hashlib
import sys
import tomllib
import zipfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
SKIP = {".venv", ".git", "__pycache__", ".hypothesis", ".pytest_cache", "test-output", "out", ".numba-cache"}


def main() -> int:
    info = tomllib.loads((HERE / "handout.toml").read_text())
    edit = info["grading"]["edit"]
    missing = [f for f in edit if not (HERE / f).is_file()]
    if missing:
        print(f"submit: error: missing {', '.join(missing)} (the files this task asks you to edit)",
              file=sys.stderr)
        return 2
    student = info.get("student") or "student"
    name = f"submission-{student}-task{info['task']}.zip"
    sums = []
    for f in sorted(HERE.rglob("*")):
        rel = f.relative_to(HERE).as_posix()
        if (f.is_file() and not set(f.relative_to(HERE).parts) & SKIP and rel not in edit
                and rel != "handout.sha256" and not rel.startswith("submission-")):
            sums.append(f"{hashlib.sha256(f.read_bytes()).hexdigest()}  {rel}\\n")
    tmp = HERE / (name + ".part")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
        z.write(HERE / "handout.toml", "handout.toml")
        z.writestr("given.sha256", "".join(sums))
        for f in edit:
            z.write(HERE / f, "files/" + f)
    tmp.replace(HERE / name)
    print(f"wrote {name}: {', '.join(edit)}; hand it in")
    return 0


if __name__ == "__main__":
    sys.exit(main())
'''


def _stub_blocks(staging: Path, course: Course, task: int, chosen, gone) -> tuple[list[str], dict]:
    """Stub the student's blocks and those of left-out algorithms; unmark the reference code that stays.

    Returns the stubs ('file:function') and the blocks of later tasks by file (their code must not stay
    readable: :func:`_hide_later`). The markers stay only around a TODO, to show where the code goes.
    """
    t = course.tasks[task]
    by_file: dict[str, list[Block]] = {}
    for b in course.blocks:
        by_file.setdefault(b.path, []).append(b)
    todo, later = [], {}
    for rel, blocks in by_file.items():
        if not (staging / rel).exists():
            continue
        lines = (staging / rel).read_text().split("\n")
        for b in sorted(blocks, key=lambda b: -b.begin):
            mine = b.task == task or (b.algorithm is not None and b.algorithm[0] in t.points
                                      and chosen[b.algorithm[0]] == b.algorithm[1])
            if mine:
                what = f" ({b.algorithm[0]}={b.algorithm[1]})" if b.algorithm else ""
                lines[b.begin:b.end + 1] = [b.indent + BEGIN,
                                            f'{b.indent}raise NotImplementedError("TODO task {task}: {b.function}{what}")',
                                            b.indent + END]
                todo.append(f"{rel}:{b.function}")
            elif b.algorithm in gone:
                lines[b.begin:b.end + 1] = [f'{b.indent}raise NotImplementedError("not part of this handout")']
            else:
                owner = b.task if b.task is not None else task_of_point(course, b.algorithm[0])
                if owner > task:
                    later.setdefault(rel, []).append(b)
                del lines[b.end], lines[b.begin]  # given (or compiled below): the code without its markers
        (staging / rel).write_text("\n".join(lines))
    return sorted(todo), later


# Run by the shim that stands for a module shipped compiled (written into the handout as softrender/_compiled.py).
COMPILED_HELPER = '''"""The modules this course handout ships compiled: the reference code of later tasks.

A module whose code a later task asks for is shipped as ``NAME.pyc`` (Python {version} bytecode, made with
``compile()`` from the reference source) beside a short ``NAME.py`` that keeps the module's docstring and runs
the bytecode through :func:`run`. The code object's file name is set to that ``NAME.py``, which exists, so
numba can cache the module's kernels (its cache needs the file it is keyed by; the index is keyed by each
function's bytecode). ``inspect.getsource`` has nothing to show for these functions: that is the point.
"""

import _imp
import importlib.util
import marshal
from pathlib import Path

PYTHON = "{version}"


def run(namespace: dict) -> None:
    """Execute ``NAME.pyc`` in the namespace of the module ``NAME.py`` that stands for it."""
    path = Path(namespace["__file__"]).with_suffix(".pyc")
    data = path.read_bytes()
    if data[:4] != importlib.util.MAGIC_NUMBER:
        raise ImportError(f"{{path}}: compiled for another Python; this handout runs on Python {{PYTHON}}",
                          path=str(path))
    code = marshal.loads(data[16:])
    _imp._fix_co_filename(code, namespace["__file__"])  # numba locates (and caches) kernels by this file
    exec(code, namespace)
'''


def _hide_later(staging: Path, later: dict, edited: set, task: int) -> list[str]:
    """Ship the modules holding later tasks' reference code as bytecode only; returns the modules compiled.

    A module the student does not edit is compiled whole (``NAME.pyc``) and its source replaced by a shim
    (docstring and two lines) that runs it. In a module the student edits, each top-level function holding
    a later task's block is replaced by an import of it from a compiled companion, ``_NAME_compiled``: the
    module itself as handed out (this task's code stubbed), compiled.
    """
    compiled = []
    for rel, blocks in sorted(later.items()):
        path = staging / rel
        if not rel.endswith(".py") or not rel.startswith("softrender/"):
            raise PackError(f"{rel}: reference code of a later task outside the softrender package")
        source = path.read_text()
        if rel in edited:
            tree = ast.parse(source)
            names = {b.function for b in blocks}
            spans = {}
            for node in tree.body:
                if isinstance(node, (ast.FunctionDef, ast.ClassDef)) and node.name in names:
                    start = min([d.lineno for d in node.decorator_list] + [node.lineno]) - 1
                    spans[node.name] = (start, node.end_lineno)
            if set(spans) != names:
                raise PackError(f"{rel}: a later task's block outside a top-level function "
                                f"({', '.join(sorted(names - set(spans)))})")
            companion = f"_{Path(rel).stem}_compiled"
            module = ".".join(Path(rel).with_name(companion).with_suffix("").parts)
            _compile_to(path.with_name(companion + ".pyc"), source, rel)
            path.with_name(companion + ".py").write_text(_shim(
                f'"""{Path(rel).stem}: {", ".join(sorted(names))} (reference code of a later task), compiled."""',
                path.with_name(companion + ".pyc")))
            lines = source.split("\n")
            for name, (a, b) in sorted(spans.items(), key=lambda kv: -kv[1][0]):
                lines[a:b] = [f"from {module} import {name}  # noqa: E402  (a later task's reference: compiled)"]
            path.write_text("\n".join(lines))
            compiled.append(Path(rel).with_name(companion + ".py").as_posix())
        else:
            _compile_to(path.with_suffix(".pyc"), source, rel)
            tree = ast.parse(source)
            first = tree.body[0] if tree.body else None  # the docstring's own lines (a docstring starts a line)
            doc = ("\n".join(source.split("\n")[first.lineno - 1:first.end_lineno]).strip()
                   if ast.get_docstring(tree) is not None else '""""""')
            path.write_text(_shim(doc[:-3].rstrip() + "\n\n(A later task's reference code: this module ships "
                                  f"compiled, {path.stem}.pyc; see README.md.)\n" + doc[-3:], path.with_suffix(".pyc")))
            compiled.append(rel)
    if compiled:
        version = f"{sys.version_info.major}.{sys.version_info.minor}"
        (staging / "softrender" / "_compiled.py").write_text(COMPILED_HELPER.format(version=version))
    return compiled


def _shim(docstring: str, pyc: Path) -> str:
    """The source that stands for a compiled module; it names its bytecode's checksum, so that a module
    compiled differently is a different file to numba's cache too."""
    import hashlib

    digest = hashlib.sha256(pyc.read_bytes()).hexdigest()
    return f"{docstring}\n\nfrom softrender._compiled import run\n\nrun(globals())  # {pyc.name} sha256 {digest}\n"


def _compile_to(pyc: Path, source: str, rel: str) -> None:
    """``source`` as a .pyc: the magic number, no flags, a zero timestamp and size, the marshalled code."""
    import importlib.util
    import marshal

    code = compile(source, rel, "exec", dont_inherit=True)
    pyc.write_bytes(importlib.util.MAGIC_NUMBER + bytes(12) + marshal.dumps(code))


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


def mention_patterns(point: str, name: str, aliases=()) -> list[re.Pattern]:
    """How a name shows: quoted, ``point=name``, ``point_name``, and its aliases (words, any case) in prose."""
    n, p = re.escape(name), re.escape(point)
    pats = [re.compile(x) for x in (rf"[\"'`]{n}[\"'`]", rf"\b{p}\s*=\s*{n}\b", rf"\b{p}_{n}\b")]
    return pats + [re.compile(rf"\b{re.escape(a)}\b", re.IGNORECASE) for a in aliases]


def find_mentions(root: Path, gone, skip=(), aliases=None) -> list[str]:
    """Where the names of left-out algorithms still appear: 'file:line: name' (files in ``skip`` aside).

    ``aliases`` maps (point, name) to the words that name the algorithm in prose (tasks.toml).
    """
    found = []
    pats = [(p, n, mention_patterns(p, n, (aliases or {}).get((p, n), ()))) for p, n in gone]
    # Every pattern holds the name or an alias: a file without any of them (in any case) is passed over.
    words = {w.lower() for p, n in gone for w in [n, *(aliases or {}).get((p, n), ())]}
    for f in sorted(root.rglob("*")):
        if not f.is_file() or set(f.relative_to(root).parts) & SKIP_PARTS or f.suffix not in (
                ".py", ".md", ".toml", ".txt", ".cfg", ".glsl", ".sha256") or str(f.relative_to(root)) in skip:
            continue
        text = f.read_text(errors="replace")
        low = text.lower()
        if not any(w in low for w in words):
            continue
        for i, line in enumerate(text.split("\n")):
            for p, n, regs in pats:
                if any(r.search(line) for r in regs):
                    found.append(f"{f.relative_to(root)}:{i + 1}: {p}={n}")
    return found


def _handout_toml(info: dict) -> str:
    q = lambda s: '"' + str(s).replace("\\", "\\\\").replace('"', '\\"') + '"'
    arr = lambda xs: "[" + ", ".join(q(x) for x in xs) + "]"
    lines = ["# This handout: its task, its algorithms, its tests and the files you edit (read by submit.py).",
             f"task = {info['task']}", f"title = {q(info['title'])}", f"student = {q(info.get('student', ''))}",
             "", "[variants]"]
    lines += [f"{p} = {q(n)}" for p, n in info["variants"].items()]
    lines += ["", "[grading]", f"tests = {arr(info['tests'])}", f"todo = {arr(info['todo'])}",
              f"edit = {arr(info.get('edit', []))}", f"compiled = {arr(info.get('compiled', []))}", ""]
    return "\n".join(lines)


def _handout_readme(course: Course, info: dict) -> str:
    """The handout's README: the task, what to write, how to test and submit, what is compiled and why."""
    task = info["task"]
    t = course.tasks[task]
    who = f" for {info['student']}" if info.get("student") else ""
    algos = ", ".join(f"`{p}` = `{n}`" for p, n in info["variants"].items())
    earlier = ", ".join(f"{n} ({course.tasks[n].title.lower()})" for n in sorted(course.tasks) if n < task)
    later = [n for n in sorted(course.tasks) if n > task]
    version = f"{sys.version_info.major}.{sys.version_info.minor}"
    out = [f"# softrender, task {task}: {t.title}{who}", "",
           "softrender is a software rasterization pipeline (`softrender/`, numba kernels) beside OpenGL (`glref/`,",
           "moderngl on headless EGL): both render the same TOML scene (`scenes/`) into an (H, W, 4) uint8 image, and",
           "the tests compare the two. This folder is your copy for this task.", "",
           "## Your task", "", t.notes.strip(), "",
           f"Your algorithms (one per variation point, yours for the whole course): {algos}.", "",
           "Write the code in place of each `raise NotImplementedError(\"TODO task " + str(task) + ": ...\")`, "
           "between the `### BEGIN SOLUTION` and `### END SOLUTION` lines:", ""]
    out += [f"- `{x.replace(':', '`: `')}`" for x in info["todo"]]
    out += ["", "## Testing and submitting", "", "```sh",
            "make venv          # once: the Python packages into .venv (make system-deps for the system's)",
            "make task-tests    # this task's tests: " + ", ".join(f"`{x}`" for x in info["tests"][:2])
            + (" ..." if len(info["tests"]) > 2 else ""),
            "make submit        # writes submission-<id>-task<N>.zip here: hand it in",
            "```", "",
            "`make submit` puts in the zip the files you edit (" + ", ".join(f"`{f}`" for f in info["edit"])
            + "), `handout.toml` and the checksums of every other file: edit nothing else (the staff grade with",
            "their own copy of the other files and see which ones changed). Grading runs this task's tests and "
            "renders the scenes with your code against OpenGL.", "",
            "## What is in this folder", "",
            f"- The reference code of the earlier tasks{': ' + earlier if earlier else ''}: readable, "
            "to build on." if earlier else "- No earlier task's code is asked of you yet.",
            ]
    if later:
        out += [f"- The later tasks' reference code ({', '.join(map(str, later))}) ships as Python {version} "
                "bytecode only, so that the renderer works in full: each module that holds it is a `NAME.pyc` beside "
                "a short `NAME.py` that keeps its docstring and runs it (`softrender/_compiled.py`); in a file you "
                "edit, such a function is imported from a compiled `_NAME_compiled` companion. "
                "Run this folder with Python " + version + "."]
        out += ["  " + ", ".join(f"`{c}`" for c in info["compiled"])] if info["compiled"] else []
    out += ["- `shaders_glsl/` and `glref/`: the GLSL twins of the software shaders and the OpenGL renderer: the "
            "oracle your images are compared with (OpenGL computes them its own way; they are not the Python "
            "code you write).",
            "- `tests/`: the project's tests; `tests/conftest.py` and `tests/support.py` are their helpers.",
            "- `scenes/README.md`: the scene format.", ""]
    return "\n".join(out)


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
    from dataclasses import replace

    import softrender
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
