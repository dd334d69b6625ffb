"""``softrender bench``: frames per second of the software path and of OpenGL, each in its own process.

Each back end renders the scene repeatedly for the given time after one
warm-up frame (which loads the compiled kernels); a frame is a complete
``render(scene) -> (H, W, 4) uint8`` on both sides, so OpenGL's figure
includes reading the image back, as the software one includes producing it.
The ratio soft / gl is the figure to read: machines here are shared and noisy,
so compare only figures measured in the same run.

``--transparent`` renders the same scenes with every object at alpha 0.5 and
prints one row per scene with the frames per second of every transparency
method on each path that has it (:data:`TRANSPARENT_METHODS`, the original's
table 6.1), each in its own process; BSP frames reuse the trees built in the
warm-up frame, and the build times of the helix's and the Stanford bunny's
trees (in ``../shared/models/`` when present) are a table of their own. The
approximate method, ``weighted``, gets its error against the exact A-buffer
as figures: the fraction of covered pixels within 2/255 and the largest
difference.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

from softrender.errors import SceneError


def scene_path(name: str) -> Path:
    """A scene name in ``scenes/`` (``torus``) or a path to a scene file."""
    from softrender_tools.cli import SCENES_DIR

    p = Path(name)
    if p.suffix == ".toml" or p.exists():
        return p
    candidate = SCENES_DIR / f"{name}.toml"
    if not candidate.exists():
        known = sorted(q.stem for q in SCENES_DIR.glob("*.toml"))
        raise SceneError(f"no scene named {name!r} in {SCENES_DIR} (known: {', '.join(known)})", key="--scenes")
    return candidate


# (path, method) columns of the --transparent table: every method each path has
TRANSPARENT_METHODS = [("soft", m) for m in ("ordered", "sorted", "abuffer", "bsp", "depth_peeling", "weighted")] + [
    ("gl", m) for m in ("depth_peeling", "dual_depth_peeling", "linked_list", "weighted")]


def transparent(scene, method: str):
    """The scene with every object at alpha 0.5, drawn with ``method`` (all layers peeled)."""
    from dataclasses import replace

    return replace(scene, render=replace(scene.render, transparency=method, peel_layers=0),
                   objects=[replace(o, alpha=0.5) for o in scene.objects])


def measure(backend: str, path: str, size: tuple[int, int], seconds: float, method: str | None = None) -> dict:
    """Render in this process for ``seconds`` (with ``method``: the see-through scene drawn with that
    transparency method); returns ``{"fps": ..., "frames": ...}``."""
    from softrender.scene.model import load_scene

    scene = load_scene(path).with_size(*size)
    if method is not None:
        scene = transparent(scene, method)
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


def _in_subprocess(backend: str, path: Path, size, seconds: float, method: str | None = None) -> dict:
    cmd = [sys.executable, "-m", "softrender_tools.bench", backend, str(path), str(size[0]), str(size[1]), str(seconds),
           method or "opaque"]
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


def weighted_error(path: Path, size) -> str:
    """``weighted`` against the exact A-buffer on the see-through scene, both paths: the figures, not a pass."""
    from softrender.compare import approximation_error
    from softrender.pipeline.draw import render
    from softrender.scene.model import load_scene

    scene = load_scene(path).with_size(*size)
    exact = render(transparent(scene, "abuffer"))
    parts = []
    for backend in ("soft", "gl"):
        try:
            if backend == "gl":
                import glref

                image = glref.render(transparent(scene, "weighted"))
            else:
                image = render(transparent(scene, "weighted"))
        except Exception as e:  # noqa: BLE001 - reported: the other figures still stand
            parts.append(f"{backend} unavailable ({str(e).splitlines()[0]})")
            continue
        within, largest = approximation_error(image, exact, scene)
        parts.append(f"{backend} {100 * within:.1f}% within 2/255, largest {largest}/255")
    return "; ".join(parts)


def run_transparent_bench(names: list[str], paths: list[Path], size, seconds: float) -> int:
    """The --transparent table: one row per scene, the fps of every method on each path, then BSP build times."""
    print("transparent: every object at alpha 0.5, every layer; fps of each method, each in its own process")
    heads = [f"{backend}:{m}".replace("depth_peeling", "peel").replace("linked_list", "list") for backend, m in
             TRANSPARENT_METHODS]
    print(f"{'scene':<12} " + " ".join(f"{h:>{max(len(h), 7)}}" for h in heads))
    for name, path in zip(names, paths):
        cells = []
        for (backend, method), head in zip(TRANSPARENT_METHODS, heads):
            try:
                cells.append(f"{_in_subprocess(backend, path, size, seconds, method)['fps']:>{max(len(head), 7)}.1f}")
            except RuntimeError as e:
                cells.append(f"{'-':>{max(len(head), 7)}}")
                print(f"  ({backend} {method} failed: {str(e).splitlines()[-1]})", file=sys.stderr)
        print(f"{Path(name).stem:<12} " + " ".join(cells), flush=True)
    print("weighted (approximate) against the exact A-buffer, covered pixels:")
    for name, path in zip(names, paths):
        print(f"  {Path(name).stem:<10} {weighted_error(path, size)}", flush=True)
    print(f"{'BSP build':<16} {'triangles':>10} {'after splits':>13} {'seconds':>8}")
    for name, n, split, secs in bsp_build_times():
        print(f"{name:<16} {n:>10} {split:>13} {secs:8.2f}", flush=True)
    return 0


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
        return run_transparent_bench(names, paths, size, seconds)
    print(f"{'scene':<12} {'soft fps':>10} {'gl fps':>10} {'soft/gl':>8}")
    for name, path in zip(names, paths):
        soft = _in_subprocess("soft", path, size, seconds)["fps"]
        try:
            gl = _in_subprocess("gl", path, size, seconds)["fps"]
            ratio = f"{soft / gl:8.2f}"
            gl_text = f"{gl:10.1f}"
        except RuntimeError as e:
            gl_text, ratio = f"{'-':>10}", f"{'-':>8}"
            print(f"  (GL failed: {str(e).splitlines()[-1]})", file=sys.stderr)
        print(f"{Path(name).stem:<12} {soft:10.1f} {gl_text} {ratio}", flush=True)
    return 0


if __name__ == "__main__":  # worker: python -m softrender_tools.bench BACKEND SCENE W H SECONDS opaque|METHOD
    backend, path, w, h, secs, kind = sys.argv[1:7]
    print(json.dumps(measure(backend, path, (int(w), int(h)), float(secs), None if kind == "opaque" else kind)))
