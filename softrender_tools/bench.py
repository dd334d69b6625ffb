"""``softrender bench``: frames per second of the software path and of OpenGL, each in its own process.

Each back end renders the scene repeatedly for the given time after one
warm-up frame (which loads the compiled kernels); a frame is a complete
``render(scene) -> (H, W, 4) uint8`` on both sides, so OpenGL's figure
includes reading the image back, as the software one includes producing it.
The ratio soft / gl is the figure to read: machines here are shared and noisy,
so compare only figures measured in the same run.

``--transparent`` renders the same scenes with every object at alpha 0.5:
the software A-buffer against OpenGL depth peeling with 8 layers, and reports
how long the BSP trees of the helix and of the Stanford bunny (in
``../shared/models/`` when present) take to build.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

from softrender.errors import SceneError


def scene_path(name: str) -> Path:
    """A built-in scene's name (``torus``) or a path to a scene file (``cli.scene_file``)."""
    from softrender_tools.cli import SCENES_DIR, scene_file

    p = Path(scene_file(name))
    if p.suffix == ".toml" or p.exists():
        return p
    known = sorted(q.stem for q in SCENES_DIR.glob("*.toml"))
    raise SceneError(f"no scene named {name!r} in {SCENES_DIR} (known: {', '.join(known)})", key="--scenes")


def transparent_methods() -> dict[str, str]:
    """The method each back end draws ``--transparent`` with, by back end (``soft``, ``gl``).

    From the registry's facts: the first registered exact order-independent
    method that the back end implements itself (not through a stand-in):
    software ``abuffer``, OpenGL ``depth_peeling``.
    """
    from softrender.transparency.registry import methods

    exact = [m for m in methods().values() if m.order_independent and m.exact]
    return {"soft": next(m.name for m in exact if m.software is not None),
            "gl": next(m.name for m in exact if m.gl is not None)}


def transparent(scene, backend: str):
    """The scene with every object at alpha 0.5, drawn with the back end's method of ``--transparent``."""
    from dataclasses import replace

    method = transparent_methods()[backend]
    return replace(scene, render=replace(scene.render, transparency=method, peel_layers=8),
                   objects=[replace(o, alpha=0.5) for o in scene.objects])


def measure(backend: str, path: str, size: tuple[int, int], seconds: float, see_through: bool = False) -> dict:
    """Render in this process for ``seconds``; returns ``{"fps": ..., "frames": ...}``."""
    from softrender.resolve import load_scene

    scene = load_scene(path).with_size(*size)
    if see_through:
        scene = transparent(scene, backend)
    if backend == "gl":
        import glref

        render = glref.render
    else:
        from softrender.pipeline.draw import render
    render(scene)  # warm-up: compiled kernels, GL programs and buffers
    frames, start = 0, time.perf_counter()
    while True:
        render(scene)
        frames += 1
        elapsed = time.perf_counter() - start
        if elapsed >= seconds and frames >= 3:
            break
    return {"fps": frames / elapsed, "frames": frames}


def _in_subprocess(backend: str, path: Path, size, seconds: float, see_through: bool = False) -> dict:
    cmd = [sys.executable, "-m", "softrender_tools.bench", backend, str(path), str(size[0]), str(size[1]), str(seconds),
           "transparent" if see_through else "opaque"]
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"{backend} benchmark of {path} failed:\n{done.stderr.strip()}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def bsp_build_times() -> list[tuple[str, int, int, float]]:
    """(name, triangles, triangles after splitting, seconds) for the helix and, when present, the bunny."""
    from softrender.transparency.bsp import build
    from softrender.scene.shapes import make_shape

    meshes = [("helix", make_shape("helix", {}))]
    bunny = Path(__file__).resolve().parent.parent.parent / "shared" / "models" / "stanford-bunny.obj"
    if bunny.exists():
        from softrender.scene.loaders import load_mesh_file

        meshes.append(("stanford-bunny", load_mesh_file(bunny)[0]))
    build(make_shape("cube", {}), progress=False)  # loads the compiled build: not part of a build's time
    out = []
    for name, mesh in meshes:
        tree = build(mesh)
        out.append((name, len(mesh.indices), len(tree.node_tris), tree.build_seconds))
    return out


def run_bench(names: list[str], size: tuple[int, int], seconds: float, see_through: bool = False) -> int:
    paths = [scene_path(n) for n in names]
    try:
        from glref.context import renderer_info

        gl_name = renderer_info()
    except Exception as e:  # noqa: BLE001 - reported, not fatal: the software figures still stand
        gl_name = f"unavailable ({e})"
    import numba

    print(f"softrender bench: {size[0]}x{size[1]}, {seconds:g} s per measurement, "
          f"software threads {numba.config.NUMBA_NUM_THREADS}, GL: {gl_name}")
    if see_through:
        chosen = transparent_methods()
        print(f"transparent: every object at alpha 0.5; software {chosen['soft']}, GL {chosen['gl']} with 8 layers")
    print(f"{'scene':<12} {'soft fps':>10} {'gl fps':>10} {'soft/gl':>8}")
    for name, path in zip(names, paths):
        soft = _in_subprocess("soft", path, size, seconds, see_through)["fps"]
        try:
            gl = _in_subprocess("gl", path, size, seconds, see_through)["fps"]
            ratio = f"{soft / gl:8.2f}"
            gl_text = f"{gl:10.1f}"
        except RuntimeError as e:
            gl_text, ratio = f"{'-':>10}", f"{'-':>8}"
            print(f"  (GL failed: {str(e).splitlines()[-1]})", file=sys.stderr)
        print(f"{Path(name).stem:<12} {soft:10.1f} {gl_text} {ratio}", flush=True)
    if see_through:
        print(f"{'BSP build':<16} {'triangles':>10} {'after splits':>13} {'seconds':>8}")
        for name, n, split, secs in bsp_build_times():
            print(f"{name:<16} {n:>10} {split:>13} {secs:8.2f}", flush=True)
    return 0


if __name__ == "__main__":  # worker: python -m softrender_tools.bench BACKEND SCENE W H SECONDS opaque|transparent
    backend, path, w, h, secs, kind = sys.argv[1:7]
    print(json.dumps(measure(backend, path, (int(w), int(h)), float(secs), kind == "transparent")))
