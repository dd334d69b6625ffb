"""The compiled-kernel cache: a process that renders what an earlier one rendered adds nothing to it.

A kernel whose cache entries never match in a later process (numba keys a
kernel that takes a compiled function as an argument by that function's
object) grows its index by one entry per process, and once those entries'
functions are gone, saving the index fails and the kernel with it (this
happened to ``algorithms.lines._edge_fragments``, now not cached).
"""

from __future__ import annotations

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


def cache_entries() -> set[str]:
    return {os.path.join(d, f) for d, _, files in os.walk(ROOT / "softrender") for f in files if f.endswith(".nbc")}


@pytest.mark.skipif("NUMBA_CACHE_DIR" in os.environ, reason="the cache is not beside the sources")
@pytest.mark.slow  # two processes, each compiling the (uncached) line kernel once per line algorithm
@pytest.mark.last
def test_a_second_process_adds_nothing_to_the_kernel_cache():
    wait_for_kernel_warmer()  # no other process writes the cache while this test counts its entries
    run = lambda: subprocess.run([sys.executable, "-c", RENDER], cwd=ROOT, check=True, capture_output=True)
    run()  # compiles (or loads) whatever these frames need
    before = cache_entries()
    run()
    assert cache_entries() - before == set()
