"""``softrender warmup``: compile every kernel a user can need into the kernel cache, once, at install.

numba compiles a kernel the first time it is called with a new combination
of argument types and keeps the machine code in its cache
(``NUMBA_CACHE_DIR``, which ``softrender`` points at a user cache folder,
see ``softrender/__init__.py``). A user who meets a compile waits seconds to
minutes; so the install step (the Makefile's ``$(STAMP)`` target, run by
``make demo`` and ``make test``) runs this command, which draws, at a small
size:

- every scene in ``scenes/``, fill and line mode, with the fused fragment
  path and with the array path it stands for;
- a scene with each algorithm of each variation point (fill, line, clip,
  cull);
- a transparent scene with each transparency method;
- the viewer's fragment inspector on one pixel.

Each of these reaches the kernels it needs with the argument types a real
frame gives them; the size does not change those types, so a frame of any
size then loads its kernels from the cache instead of compiling them.
"""

from __future__ import annotations

import os
import time
from dataclasses import replace

SIZE = (64, 48)


def frames():
    """``(what, scene)`` for every frame the warm-up draws (see the module docstring)."""
    from softrender.algorithms import variants
    from softrender.resolve import load_scene
    from softrender.transparency.registry import methods
    from softrender_tools.cli import SCENES_DIR

    scenes = {p.stem: load_scene(p).with_size(*SIZE) for p in sorted(SCENES_DIR.glob("*.toml"))}
    for name, scene in scenes.items():
        yield name, scene
        mode = "line" if scene.render.mode == "fill" else "fill"
        yield f"{name} ({mode})", replace(scene, render=replace(scene.render, mode=mode))
    examples = {"fill": "cube", "line": "lines", "clip": "clip_sides", "cull": "cull_back"}
    for point, scene_name in examples.items():
        for algorithm in variants.names(point):
            scene = scenes[scene_name]
            yield f"{point}={algorithm}", replace(scene, render=replace(scene.render, variants={point: algorithm}))
    layers = scenes["transparency_layers"]
    for method in methods():
        yield f"transparency={method}", replace(layers, render=replace(layers.render, transparency=method))


def warmup(progress=print) -> int:
    """Draw every frame of :func:`frames` both ways (fused and array path); returns how many were drawn."""
    from softrender.pipeline.draw import render
    from softrender.pipeline.inspect import pixel_fragments

    start = time.perf_counter()
    count = 0
    saved = os.environ.get("SOFTRENDER_FUSED")
    try:
        for what, scene in frames():
            for fused in ("1", "0"):
                os.environ["SOFTRENDER_FUSED"] = fused
                render(scene)
                count += 1
            if progress:
                progress(f"  {what}  ({time.perf_counter() - start:.0f} s)")
        for name in ("default", "transparency_layers"):
            scene = next(s for w, s in frames() if w == name)
            pixel_fragments(scene, SIZE[0] // 2, SIZE[1] // 2)
    finally:
        if saved is None:
            os.environ.pop("SOFTRENDER_FUSED", None)
        else:
            os.environ["SOFTRENDER_FUSED"] = saved
    return count


WARM_MARK = "warm"  # written into the kernel cache once a warm-up has drawn every frame
STALE_DAYS = 14


def mark_warm() -> None:
    """Record in the kernel cache that it holds every kernel (the Makefile warms a cache without the mark), and
    remove the caches of other states of the sources (``softrender.kernel_cache_dir``) unused for
    ``STALE_DAYS`` days, and the entries of the layout before caches were kept per state of the sources."""
    import re
    import shutil
    from pathlib import Path

    from softrender import kernel_cache_dir, kernel_cache_root

    here = Path(kernel_cache_dir())
    here.mkdir(parents=True, exist_ok=True)
    (here / WARM_MARK).write_text(f"{time.strftime('%Y-%m-%d %H:%M:%S')}\n")
    root = kernel_cache_root()
    if here.parent != root:  # NUMBA_CACHE_DIR set by the user: theirs to manage
        return
    for entry in root.iterdir():
        if entry == here:
            continue
        keyed = re.fullmatch(r"[0-9a-f]{16}", entry.name) is not None
        if not keyed or time.time() - entry.stat().st_mtime > STALE_DAYS * 86400:
            shutil.rmtree(entry, ignore_errors=True) if entry.is_dir() else entry.unlink(missing_ok=True)


def specializations() -> dict[str, int]:
    """How many specializations (compiled argument-type combinations) each kernel of ``softrender`` has in this
    process, by ``module.name``: after :func:`warmup`, what the cache holds.

    A kernel compiled for argument types that differ only in layout or
    read-only-ness is compiled (and waited for) once per variant: callers
    hand the kernels contiguous arrays of one dtype (``fragment.frozen`` for
    mesh arrays) so that each kernel needs one. Only the kernels that take a
    compiled function as an argument (``algorithms.lines``) have one per
    function, by design.
    """
    import importlib
    import pkgutil

    from numba.core.registry import CPUDispatcher

    import softrender

    out = {}
    for info in pkgutil.walk_packages(softrender.__path__, "softrender."):
        try:
            module = importlib.import_module(info.name)
        except ImportError:  # an optional dependency (the others are imported by the frames drawn)
            continue
        for name, value in vars(module).items():
            if isinstance(value, CPUDispatcher) and value.__module__ == module.__name__ and value.signatures:
                out[f"{module.__name__}.{name}"] = len(value.signatures)
    return out
