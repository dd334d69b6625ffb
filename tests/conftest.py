"""Shared fixtures: one headless GL context per session. The helpers tests import are in ``support.py``
(importing them from a conftest would pick whichever conftest module was loaded last)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from support import (  # noqa: F401
    COSTS,
    MODELS,
    OUTPUT,
    ROOT,
    SCENES,
    assert_matches_gl,
    dump_images,
    start_early_jobs,
    start_kernel_warmer,
    stop_early_jobs,
    stop_kernel_warmer,
    uses_early_jobs,
)


def pytest_sessionstart(session):
    """Warm the kernel cache beside a run of the whole suite (``make test``: no paths, or ``tests``) on an empty
    cache (a clean clone); see support.py. A run of some files or tests (a handout's grading) is not worth it."""
    config = session.config
    if [Path(config.invocation_params.dir, a).resolve() for a in config.args] == [ROOT / "tests"]:
        start_kernel_warmer()


def pytest_collection_finish(session):
    """Start the long child-process work of the collected tests' module fixtures beside the suite (support.py)."""
    if not session.config.option.collectonly:
        start_early_jobs(session.items)


def pytest_terminal_summary(terminalreporter):
    for name, (wall, cpu, children) in COSTS.items():
        terminalreporter.write_line(f"early job {name}: {wall:.1f} s, CPU {cpu:.1f} s + children {children:.1f} s")


def pytest_sessionfinish(session):
    stop_kernel_warmer()
    stop_early_jobs()


def pytest_collection_modifyitems(config, items):
    """The viewer under Xvfb is a fresh Python (imports, kernels, a window) per test or module fixture (some of these
    run as early jobs): labelled slow (they still run).
    Test modules that use early jobs (support.py) come after the others, so that the suite runs its own tests
    while the jobs run; tests marked ``last`` (they watch the kernel cache, which the warming process and the jobs'
    command lines write) move to the very end, where those processes are done and waiting for them holds nothing
    up."""
    for item in items:
        if "viewer_runner" in getattr(item, "fixturenames", ()) or (
                uses_early_jobs(item) and Path(str(item.path)).parent.name == "viewer"):  # the same, run early
            item.add_marker(pytest.mark.slow)
    later = {item.path for item in items if uses_early_jobs(item)}  # whole modules: their module fixtures stay one
    # stable: the rest keep their order
    items.sort(key=lambda item: 2 if item.get_closest_marker("last") else 1 if item.path in later else 0)


def _gl_problem() -> str | None:
    try:
        from glref.context import get_context

        get_context()
    except Exception as e:  # noqa: BLE001 - reported as the skip reason
        return str(e)
    return None


@pytest.fixture(scope="session")
def gl_context():
    """The session's headless context; tests that need it are skipped, with the reason, when there is none."""
    problem = _gl_problem()
    if problem:
        pytest.skip(f"no headless OpenGL: {problem}")
    from glref.context import get_context

    ctx = get_context()
    yield ctx


@pytest.fixture()
def gl(gl_context):
    """glref's renderer; checks that no GL error is left pending after the test."""
    import glref

    yield glref
    assert gl_context.error == "GL_NO_ERROR"


@pytest.fixture()
def models():
    if not MODELS.is_dir():
        pytest.skip(f"the shared test models are not at {MODELS}")
    return MODELS


def pytest_report_header(config):
    problem = _gl_problem()
    if problem:
        return f"headless OpenGL: NOT AVAILABLE ({problem}); GL tests will be skipped"
    from glref.context import renderer_info

    return f"headless OpenGL: {renderer_info()}; numba threads: {os.environ.get('NUMBA_NUM_THREADS', 'default')}"
