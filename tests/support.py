"""Helpers the tests import: paths, and image comparison against OpenGL that writes PNGs on failure."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SCENES = ROOT / "scenes"
MODELS = ROOT.parent / "shared" / "models"
OUTPUT = ROOT / "test-output"


def dump_images(name: str, soft, gl_image, scene) -> Path:
    """Write soft.png, gl.png and diff.png for a failed comparison; returns the folder."""
    from softrender.compare import diff_image
    from softrender.image_io import save_png
    from softrender.pipeline.framebuffer import to_unorm8

    out = OUTPUT / re.sub(r"[^A-Za-z0-9_.-]+", "_", name)
    save_png(out / "soft.png", soft)
    save_png(out / "gl.png", gl_image)
    save_png(out / "diff.png", diff_image(soft, gl_image, to_unorm8(scene.render.clear_color)))
    return out


def wrong_modes(folder: Path) -> list[str]:
    """The folders not 0755 and the files not 0644 (or 0755, executable) in ``folder``, itself included, as
    made under umask 022: what ``mkdir`` and ``open`` give, not ``mkdtemp``'s 0700 or ``mkstemp``'s 0600."""
    wrong = []
    for p in [folder, *folder.rglob("*")]:
        mode = p.stat().st_mode & 0o777
        if mode not in ((0o755,) if p.is_dir() else (0o644, 0o755)):
            wrong.append(f"{p.relative_to(folder.parent)}: {mode:o}")
    return wrong


def assert_matches_gl(scene, name: str, soft=None):
    """Render ``scene`` both ways and assert the comparison passes its tolerance; returns the Comparison."""
    import glref
    import softrender
    from softrender.compare import compare_images

    soft = softrender.render(scene) if soft is None else soft
    ref = glref.render(scene)
    result = compare_images(soft, ref, scene)
    if not result.passed:
        folder = dump_images(name, soft, ref, scene)
        pytest.fail(f"{name}: {result.summary()}; images in {folder}", pytrace=False)
    return result


# -- the compiled-kernel cache, warmed beside the suite ------------------------------------------------------------
#
# numba compiles each kernel on first use, single-threaded, and caches it beside the sources (``cache=True``), so a
# clean clone spends minutes of the run compiling, on one core. When the cache is empty, the session starts one
# more Python that renders every scene in ``scenes/`` at 64 x 48 (kernel signatures depend on types, not sizes),
# and one scene with each algorithm that is not a default: it compiles on the second core, ahead of the suite, and
# the suite then loads those kernels from the cache instead of compiling them. The suite starts with the opaque
# pipeline and the lines (glref's tests), so the warmer starts with what comes after: the transparency scenes (the
# BSP and the A-buffer are the longest compiles), the algorithm variants, then the other scenes, the suite's order
# reversed. It only writes the cache the suite writes anyway: numba writes each cache file whole (a finished
# temporary file renamed), and two processes that compile the same signature of a kernel store the same code under
# the same name. (numba takes no lock: two processes saving *different* new signatures of one kernel within the
# same few milliseconds could pair an index entry with the other's file; the warmer draws the suite's own scenes,
# so it mostly compiles the same signatures.) ``SOFTRENDER_TEST_WARMUP=0`` switches it off.

WARM = """
import sys
from dataclasses import replace
from softrender import load_scene, render
from softrender.algorithms import variants

SCENE_OF = {"clip": "clip_near", "fill": "overlap", "cull": "cull_back", "line": "lines"}  # each point's scene

def draw(path, **chosen):
    scene = load_scene(path).with_size(64, 48)
    render(replace(scene, render=replace(scene.render, variants={**scene.render.variants, **chosen})))

folder, paths = sys.argv[1], sys.argv[2:]
first = [p for p in paths if "transparency" in p]
for path in first:
    draw(path)
for point, stem in SCENE_OF.items():
    for name in variants.names(point)[1:]:  # the first is the default, drawn with every scene
        draw(f"{folder}/{stem}.toml", **{point: name})
for path in paths:
    if path not in first:
        draw(path)
"""

_warmer = None


def kernel_cache_is_empty() -> bool:
    """No numba index file where this checkout's kernels are cached (a clean clone)."""
    import hashlib
    import os

    from softrender import kernel_cache_dir

    # numba names a source folder's cache folder by that folder's path (see softrender.kernel_cache_dir)
    for d, _, _ in os.walk(ROOT / "softrender"):
        d = os.path.abspath(d)
        where = Path(kernel_cache_dir()) / f"{os.path.basename(d)}_{hashlib.sha1(d.encode()).hexdigest()}"
        if where.is_dir() and any(where.glob("*.nbi")):
            return False
    return True


def start_kernel_warmer() -> None:
    """Start the warming process (once, in the main process, and only on an empty cache)."""
    import os
    import subprocess
    import sys

    global _warmer
    if _warmer is not None or os.environ.get("SOFTRENDER_TEST_WARMUP") == "0" or not kernel_cache_is_empty():
        return
    scenes = sorted(SCENES.glob("*.toml"), reverse=True)
    _warmer = subprocess.Popen([sys.executable, "-c", WARM, str(SCENES), *map(str, scenes)], cwd=ROOT,
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def wait_for_kernel_warmer() -> None:
    """Let the warming process, and the early jobs (below), finish: for tests that watch the cache."""
    global _warmer
    if _warmer is not None:
        _warmer.wait()
        _warmer = None
    wait_for_early_jobs()


def stop_kernel_warmer() -> None:
    """End the warming process at the end of the session (a short run does not wait for it; numba writes each cache
    file whole, by renaming a finished temporary file, so stopping it leaves no broken entry)."""
    global _warmer
    if _warmer is not None:
        _warmer.terminate()
        _warmer.wait()
        _warmer = None


# -- long subprocess work started early, on the second core --------------------------------------------------------
#
# A few module fixtures are minutes of child processes that depend on nothing else the suite does: the course's
# grading (a class built, submitted and graded, each submission in its own process) and the handouts that compile
# their own kernels (their own sources, their own cache). On a 2-core machine the suite's own process keeps about
# one core busy; these can run on the other from the start. A test module registers such a fixture's work with
# ``@early("FIXTURE")``: a function of a new empty folder that returns what the tests assert on (JSON data), and
# the module fixture FIXTURE returns ``result("FIXTURE")``. Once the session has collected its tests, one more Python
# runs the functions whose fixture a selected test uses, in the order the tests come (each of the WORKERS processes
# takes the next one not yet taken); ``result`` waits for the function's data, or calls it here when it was not
# started (a run of a single test, ``SOFTRENDER_TEST_EARLY=0``).
# An exception in the function fails the fixture with its traceback; a function that finds its test cannot run here
# returns ``{"skip": REASON}``, and ``result`` skips the test with REASON. A fresh process's outcome travels as
# :func:`process_record` (JSON) and comes back as :func:`finished_process`.

JOBS = {}  # fixture name -> (test module's file, function name, function)

RUN_JOBS = """
import importlib.util, json, os, resource, sys, time, traceback
folder, jobs = sys.argv[1], sys.argv[2:]
sys.path[:0] = [os.path.join(os.getcwd(), "tests")]
modules = {}
for job in jobs:
    name, path, function = job.split("|")
    out = os.path.join(folder, name)
    try:  # each worker takes the next job that no other worker has taken
        os.makedirs(out)
    except FileExistsError:
        continue
    wall, cpu = time.monotonic(), [sum(resource.getrusage(w)[:2]) for w in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN)]
    try:
        if path not in modules:
            spec = importlib.util.spec_from_file_location(os.path.basename(path)[:-3], path)
            modules[path] = importlib.util.module_from_spec(spec)
            spec.loader.exec_module(modules[path])
        data = {"result": getattr(modules[path], function)(out)}
    except BaseException:
        data = {"error": traceback.format_exc()}
    # what it cost (seconds): the time it took; the CPU time of this process, and of its children
    data["wall_s"] = time.monotonic() - wall
    data["cpu_s"] = [sum(resource.getrusage(w)[:2]) - c for w, c in zip((resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN), cpu)]
    with open(out + ".tmp", "w") as f:
        json.dump(data, f)
    os.replace(out + ".tmp", out + ".json")  # whole, or not there
"""

_jobs = None  # (folder, {name: the process that runs it}) while the session's early jobs run
_folders = []  # the folders of jobs run in the test's own process
COSTS = {}  # fixture name -> (wall s, CPU s of the jobs' process, CPU s of its children), for the run's summary
WORKERS = 2  # processes that run the jobs: with the suite's own, 3 on 2 cores, as the jobs are most of the CPU time


def early(fixture: str):
    """Register ``function(folder) -> data`` as the work of the module fixture named ``fixture`` (a decorator)."""
    def register(function):
        JOBS[fixture] = (str(Path(function.__code__.co_filename).resolve()), function.__name__, function)
        return function
    return register


def uses_early_jobs(item) -> bool:
    """Whether the test ``item`` uses a fixture whose work is an early job of its module."""
    path = str(Path(str(item.path)).resolve())
    return any(n in JOBS and JOBS[n][0] == path for n in getattr(item, "fixturenames", ()))


def start_early_jobs(items) -> None:
    """Start the registered functions whose fixture one of ``items`` uses: in the order the tests come, each worker
    process taking the next one that no other has taken (a folder made with ``os.makedirs`` is the claim), so
    that a worker that drew short jobs goes on with the next."""
    import os
    import subprocess
    import sys
    import tempfile

    global _jobs
    if _jobs is not None or os.environ.get("SOFTRENDER_TEST_EARLY") == "0":
        return
    wanted = []
    for item in items:
        if uses_early_jobs(item):
            wanted += [n for n in item.fixturenames if n in JOBS and n not in wanted]
    if wanted:
        folder = tempfile.mkdtemp(prefix="softrender-test-jobs-")
        workers = tuple(subprocess.Popen([sys.executable, "-c", RUN_JOBS, folder,
                                          *(f"{n}|{JOBS[n][0]}|{JOBS[n][1]}" for n in wanted)], cwd=ROOT,
                                         start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
                        for _ in range(min(WORKERS, len(wanted))))
        _jobs = (folder, dict.fromkeys(wanted, workers))


def result(name: str):
    """What the function registered for the fixture ``name`` returned: its early job's data, or a call of it here."""
    import json
    import tempfile
    import time

    if _jobs is None or name not in _jobs[1]:
        _folders.append(tempfile.mkdtemp(prefix=f"softrender-test-{name}-"))
        return _unless_skipped(JOBS[name][2](_folders[-1]))
    folder, runs = _jobs
    done = Path(folder) / f"{name}.json"
    while not done.exists():
        if all(p.poll() is not None for p in runs[name]) and not done.exists():
            status = ", ".join(str(p.returncode) for p in runs[name])
            pytest.fail(f"the early jobs' processes ended (status {status}) before {name} did")
        time.sleep(0.2)
    data = json.loads(done.read_text())
    COSTS[name] = (data["wall_s"], *data["cpu_s"])
    if "error" in data:
        pytest.fail(f"{name}, run early in another process, failed:\n{data['error']}", pytrace=False)
    return _unless_skipped(data["result"])


def _unless_skipped(data):
    """``data``, unless it is a job's ``{"skip": REASON}``: then the test is skipped with REASON."""
    if isinstance(data, dict) and set(data) == {"skip"}:
        pytest.skip(data["skip"])
    return data


def process_record(proc) -> dict:
    """A finished process's exit status and output, as JSON data (what an early job returns of a process)."""
    return {"returncode": proc.returncode, "stdout": proc.stdout, "stderr": proc.stderr}


def finished_process(data: dict):
    """:func:`process_record`'s data as an object with ``returncode``, ``stdout`` and ``stderr``."""
    from types import SimpleNamespace

    return SimpleNamespace(**{k: data[k] for k in ("returncode", "stdout", "stderr")})


def stop_early_jobs() -> None:
    """End the early jobs' processes (and what they started) and remove the jobs' folders, at the end of the session."""
    import os
    import shutil
    import signal

    global _jobs
    if _jobs is not None:
        folder, runs = _jobs
        for process in {p for workers in runs.values() for p in workers}:
            if process.poll() is None:
                os.killpg(process.pid, signal.SIGKILL)
            process.wait()
        _folders.append(folder)
        _jobs = None
    while _folders:
        shutil.rmtree(_folders.pop(), ignore_errors=True)


def viewer_helpers():
    """``tests/viewer/conftest.py`` as a module of its own name (``run_viewer``, ``SMALL_SCENE``): for the viewer
    tests' early jobs, which run in a process without pytest's fixtures (a test module cannot import a conftest by
    name: the name would be whichever conftest was loaded last)."""
    import importlib.util
    import sys

    if "viewer_test_helpers" not in sys.modules:
        spec = importlib.util.spec_from_file_location("viewer_test_helpers", ROOT / "tests" / "viewer" / "conftest.py")
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        sys.modules["viewer_test_helpers"] = module
    return sys.modules["viewer_test_helpers"]


def wait_for_early_jobs() -> None:
    """Let the early jobs finish: for tests that watch the kernel cache (the jobs' command lines read it)."""
    if _jobs is not None:
        for process in {p for workers in _jobs[1].values() for p in workers}:
            process.wait()
