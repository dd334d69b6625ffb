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
    assert done.stdout.strip() == str(tmp_path / "softrender" / "numba")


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
