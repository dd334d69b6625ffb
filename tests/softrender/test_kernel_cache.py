"""The compiled-kernel cache: a process that renders what an earlier one rendered adds nothing to it.

A kernel whose cache entries never match in a later process (numba keys a
kernel that takes a compiled function as an argument by that function's
object) grows its index by one entry per process, and once those entries'
functions are gone, saving the index fails and the kernel with it (this
happened to ``algorithms.lines._edge_fragments`` while it took each line
algorithm's compiled function by its object; it now takes it as a
first-class function of one declared signature, and is cached).
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
from pathlib import Path

import pytest
from support import ROOT, wait_for_kernel_warmer

RENDER = """
from dataclasses import replace
from softrender import load_scene, render
from softrender.algorithms import variants
scene = load_scene("scenes/lines.toml").with_size(64, 48)
for name in variants.names("line"):  # the line kernel takes each algorithm's compiled function
    render(replace(scene, render=replace(scene.render, variants={"line": name})))
render(load_scene("scenes/transparency_layers.toml").with_size(64, 48))
"""


def cache_folders() -> list[str]:
    """The kernel cache's folders for this checkout's sources (numba names them by the source folder's path)."""
    from softrender import kernel_cache_dir

    out = []
    for d, _, _ in os.walk(ROOT / "softrender"):
        d = os.path.abspath(d)
        out.append(os.path.join(kernel_cache_dir(), f"{os.path.basename(d)}_{hashlib.sha1(d.encode()).hexdigest()}"))
    return out


def cache_entries() -> set[str]:
    return {os.path.join(d, f) for root in cache_folders() for d, _, files in os.walk(root)
            for f in files if f.endswith(".nbc")}


def test_kernels_are_cached_in_a_user_cache_folder(tmp_path):
    """Not beside the sources, which a non-editable install cannot write: under $XDG_CACHE_HOME."""
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["XDG_CACHE_HOME"] = str(tmp_path)
    done = subprocess.run([sys.executable, "-c", "import softrender, numba; print(numba.config.CACHE_DIR)"],
                          cwd=ROOT, env=env, check=True, capture_output=True, text=True)
    from softrender import sources_key

    assert done.stdout.strip() == str(tmp_path / "softrender" / "numba" / sources_key())


def test_the_cache_is_kept_per_state_of_the_sources(tmp_path):
    """numba checks only the stamp of a kernel's own file: a kernel that inlines a helper from another module
    would keep the old helper's code after an update. Any edited, added or removed module names a new cache."""
    from softrender import sources_key

    (tmp_path / "pipeline").mkdir()
    helper, kernel = tmp_path / "pipeline" / "helper.py", tmp_path / "kernel.py"
    helper.write_text("def f():\n    return 1\n")
    kernel.write_text("from pipeline.helper import f\n")
    keys = [sources_key(tmp_path)]
    helper.write_text("def f():\n    return 2\n")  # the same size: the modification time tells
    os.utime(helper, ns=(helper.stat().st_atime_ns, helper.stat().st_mtime_ns + 1_000_000))
    keys.append(sources_key(tmp_path))
    (tmp_path / "pipeline" / "new.py").write_text("")
    keys.append(sources_key(tmp_path))
    kernel.unlink()
    keys.append(sources_key(tmp_path))
    assert len(set(keys)) == 4, keys
    assert sources_key(tmp_path) == keys[-1]  # nothing changed: the same cache


def test_a_warm_up_marks_its_cache_and_removes_stale_ones(tmp_path, monkeypatch):
    import time

    import softrender
    from softrender_tools import warmup

    monkeypatch.delenv("NUMBA_CACHE_DIR")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    root = softrender.kernel_cache_root()
    old, recent, legacy = root / "0123456789abcdef", root / "fedcba9876543210", root / "pipeline_0123abcd"
    for d in (old, recent, legacy):
        d.mkdir(parents=True)
    month_ago = time.time() - 30 * 86400
    os.utime(old, (month_ago, month_ago))
    warmup.mark_warm()
    here = Path(softrender.kernel_cache_dir())
    assert (here / warmup.WARM_MARK).exists()
    assert sorted(p.name for p in root.iterdir()) == sorted([here.name, recent.name])


@pytest.mark.slow  # a fresh process that draws with every line algorithm, after the session's other processes
@pytest.mark.last
def test_a_second_process_adds_nothing_to_the_kernel_cache(monkeypatch):
    wait_for_kernel_warmer()  # no other process writes the cache while this test counts its entries
    monkeypatch.chdir(ROOT)
    exec(RENDER, {})  # this process compiles (or loads) whatever these frames need: the first process
    before = cache_entries()
    assert before, "no kernel in the cache folder"
    subprocess.run([sys.executable, "-c", RENDER], cwd=ROOT, check=True, capture_output=True)
    assert cache_entries() - before == set()
