"""``softrender bench``: frames per second of the software path and of OpenGL, each in its own process.

Each back end renders the scene repeatedly for the given time after one
warm-up frame (which loads the compiled kernels and makes the GL objects).
Three figures per row, each measured in a process of its own:

``soft``
    ``softrender.render(scene) -> (H, W, 4) uint8``, the whole frame.
``gl``
    OpenGL the way a fast OpenGL program uses it: programs, vertex and index
    buffers, vertex arrays, uniforms and the framebuffer are made once; a
    frame is the clear, the draws and the read-back of the RGBA8 image into
    a buffer made once (:func:`gl_frames`). This is the figure the ratio
    ``soft/gl`` is taken against.
``glref``
    ``glref.render(scene)`` per call, which also rebuilds the draw list and
    the uniforms and flips the image, as the comparisons use it.

Rows: each scene at each size (default cube, torus and helix at 800 x 600
and at 1920 x 1080, and the Stanford bunny, 69,451 triangles from
``../shared/models/``, built in code as ``bunny``). ``--rounds N`` measures
every row N times, the back ends interleaved, and reports the medians
(the ratio: the median of the rounds' ratios). ``--json`` prints one JSON
document instead of the table. Machines here are shared and noisy: compare
only figures measured in the same run.

``--transparent`` renders the same scenes with every object at alpha 0.5:
the software A-buffer against OpenGL depth peeling with 8 layers (the GL
figure: the renderer's passes on objects made once, and the read-back), and
reports how long the BSP trees of the helix and of the Stanford bunny take
to build. Then the original's table 6.1 (:func:`run_method_table`): one row
per scene, the frames per second of every transparency method on each path
that has it (:data:`TRANSPARENT_METHODS`, every layer peeled, each figure in
a process of its own; BSP frames reuse the trees the warm-up frame built, so
the build times stay in their own table), and the error of the approximate
``weighted`` against the exact A-buffer as figures: the fraction of covered
pixels within 2/255 and the largest difference.
"""

from __future__ import annotations

import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

from softrender.errors import SceneError

BACKENDS = ("soft", "gl", "glref")
DEFAULT_SCENES = "cube,torus,helix,bunny"
DEFAULT_SIZES = ((800, 600), (1920, 1080))


def _shared_model(name: str) -> Path:
    """``shared/models/NAME`` beside the checkout or beside a folder above it (a worktree's checkout)."""
    root = Path(__file__).resolve().parent.parent
    for parent in root.parents:
        candidate = parent / "shared" / "models" / name
        if candidate.exists():
            return candidate
    return root.parent / "shared" / "models" / name


BUNNY = _shared_model("stanford-bunny.obj")
BUILT_IN = ("bunny",)  # scenes built in code (a mesh outside the project); and ``sphere-SxR`` (:func:`sphere_name`)

# ``--scaling``: time per frame against pixels (one mesh, three sizes) and against triangles (UV spheres of
# 12 to about a million triangles, the same on screen, at 800 x 600); SEGMENTS x RINGS make
# 2 * SEGMENTS * (RINGS - 1) triangles
SCALING_SIZES = ((320, 240), (800, 600), (1920, 1080))
SCALING_PIXELS_MESH = (64, 32)
SCALING_SPHERES = ((6, 2), (64, 32), (256, 136), (1024, 512))
SCALING_SIZE = (800, 600)


def sphere_name(segments: int, rings: int) -> str:
    """The built-in scene name of a UV sphere with ``segments`` x ``rings`` under the bunny scene's lights."""
    return f"sphere-{segments}x{rings}"


def _sphere_params(name: str):
    """``(segments, rings)`` of a :func:`sphere_name`, or None."""
    if not name.startswith("sphere-"):
        return None
    try:
        segments, rings = (int(v) for v in name[len("sphere-"):].split("x"))
    except ValueError:
        return None
    return segments, rings


def scene_path(name: str) -> Path:
    """A built-in scene's name (``torus``) or a path to a scene file (``cli.scene_file``); ``bunny`` as is."""
    from softrender_tools.cli import SCENES_DIR, scene_file

    if _sphere_params(name) is not None:
        return Path(name)
    if name in BUILT_IN:
        if not BUNNY.exists():
            raise SceneError(f"the bunny scene needs {BUNNY}, which is missing", key="--scenes")
        return Path(name)
    p = Path(scene_file(name))
    if p.suffix == ".toml" or p.exists():
        return p
    known = sorted(q.stem for q in SCENES_DIR.glob("*.toml"))
    raise SceneError(f"no scene named {name!r} in {SCENES_DIR} (known: {', '.join(known + list(BUILT_IN))})",
                     key="--scenes")


def bench_scene(path: str):
    """The scene of a row: a scene file, or ``bunny`` (the Stanford bunny under the benchmark scenes' lights)."""
    from softrender.resolve import load_scene

    sphere = _sphere_params(str(path))
    if str(path) != "bunny" and sphere is None:
        return load_scene(path)
    from softrender.scene.model import Camera, Light, Object, RenderState, Scene

    if sphere is not None:  # the bunny scene's lights and colour; the unit sphere about half the window's height
        return Scene(render=RenderState(size=(800, 600), clear_color=(0.95, 0.95, 0.95, 1.0), cull="none"),
                     camera=Camera(eye=(0.0, -1.2, 4.0), target=(0.0, 0.0, 0.0), up=(0.0, 1.0, 0.0),
                                   near=0.1, far=20.0),
                     lights=[Light("ambient", (0.15, 0.15, 0.15)),
                             Light("directional", (0.85, 0.85, 0.85), 1.0, (-0.3, -0.5, -0.8))],
                     objects=[Object(shape="sphere", shape_params={"segments": sphere[0], "rings": sphere[1]},
                                     shader="lambert_phong", color=(0.85, 0.55, 0.3))])

    # the cube scene's lights and colour, the camera of tests/test_models.py; culling off, as in the others
    return Scene(render=RenderState(size=(800, 600), clear_color=(0.95, 0.95, 0.95, 1.0), cull="none"),
                 camera=Camera(eye=(-0.05, 0.2, 0.35), target=(-0.02, 0.1, 0.0), up=(0.0, 1.0, 0.0),
                               near=0.01, far=5.0),
                 lights=[Light("ambient", (0.15, 0.15, 0.15)),
                         Light("directional", (0.85, 0.85, 0.85), 1.0, (-0.3, -0.5, -0.8))],
                 objects=[Object(shape=None, mesh=str(BUNNY), shader="lambert_phong", color=(0.85, 0.55, 0.3))])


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

    method = transparent_methods()["soft" if backend == "soft" else "gl"]
    return replace(scene, render=replace(scene.render, transparency=method, peel_layers=8),
                   objects=[replace(o, alpha=0.5) for o in scene.objects])


# (path, method) columns of the method table: every transparency method each path has
TRANSPARENT_METHODS = [("soft", m) for m in ("ordered", "sorted", "abuffer", "bsp", "depth_peeling", "weighted")] + [
    ("gl", m) for m in ("depth_peeling", "dual_depth_peeling", "linked_list", "weighted")]


def with_method(scene, method: str):
    """The scene with every object at alpha 0.5, drawn with the transparency ``method``, every layer peeled."""
    from dataclasses import replace

    return replace(scene, render=replace(scene.render, transparency=method, peel_layers=0),
                   objects=[replace(o, alpha=0.5) for o in scene.objects])


def gl_frames(scene):
    """A frame function drawing ``scene`` the way a fast OpenGL program does: everything made once.

    The programs, buffers and vertex arrays are ``glref``'s (the same GLSL
    twins, uniforms and meshes); the uniforms are written once, since they do
    not change between frames; a frame clears, draws each item and reads the
    RGBA8 image back into a buffer made once. Transparent scenes draw
    through the renderer's passes (``GLRenderer.draw``) on the same objects.
    """
    import numpy as np

    from glref.renderer import GLRenderer, set_uniforms
    from softrender.pipeline.drawlist import draw_list, drawing_order

    renderer = GLRenderer()
    width, height = scene.render.size
    fbo = renderer.framebuffer(width, height)
    pixels = np.empty(width * height * 4, np.uint8)
    items = draw_list(scene)
    if any(not item.opaque for item in items):
        def frame():
            renderer.draw(scene, fbo)
            fbo.read_into(pixels, components=4, alignment=1)
        return frame
    import moderngl

    order = drawing_order(scene, items)
    draws = []
    for i in order:
        item = items[i]
        vao = renderer.vertex_array(item.shader, item.mesh)
        draws.append((renderer.program(item.shader), item.uniforms, vao))
    single = len({id(p) for p, _, _ in draws}) == len(draws)  # each program draws once: set its uniforms once
    if single:
        for prog, u, _ in draws:
            set_uniforms(prog, u)
    ctx = renderer.ctx

    def frame():
        fbo.use()
        ctx.viewport = (0, 0, width, height)
        fbo.clear(*scene.render.clear_color, depth=1.0)
        renderer.set_raster_state(scene)
        for prog, u, vao in draws:
            if not single:
                set_uniforms(prog, u)
            vao.render(moderngl.TRIANGLES)
        fbo.read_into(pixels, components=4, alignment=1)
    return frame


def measure(backend: str, path: str, size: tuple[int, int], seconds: float, see_through: bool = False,
            method: str | None = None) -> dict:
    """Render in this process for ``seconds`` (with ``method``: :func:`with_method`); returns
    ``{"fps": ..., "frames": ...}``."""
    scene = bench_scene(path).with_size(*size)
    if method is not None:
        scene = with_method(scene, method)
    elif see_through:
        scene = transparent(scene, backend)
    if backend == "gl":
        frame = gl_frames(scene)
    elif backend == "glref":
        import glref

        frame = lambda: glref.render(scene)
    else:
        from softrender.pipeline.draw import render

        frame = lambda: render(scene)
    frame()  # warm-up: compiled kernels, GL programs and buffers
    frames, start = 0, time.perf_counter()
    while True:
        frame()
        frames += 1
        elapsed = time.perf_counter() - start
        if elapsed >= seconds and frames >= 3:
            break
    return {"fps": frames / elapsed, "frames": frames}


def _in_subprocess(backend: str, path: Path, size, seconds: float, see_through: bool = False,
                   method: str | None = None) -> dict:
    kind = f"method:{method}" if method is not None else "transparent" if see_through else "opaque"
    cmd = [sys.executable, "-m", "softrender_tools.bench", backend, str(path), str(size[0]), str(size[1]), str(seconds),
           kind]
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"{backend} benchmark of {path} failed:\n{done.stderr.strip()}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def bsp_build_times() -> list[tuple[str, int, int, float]]:
    """(name, triangles, triangles after splitting, seconds) for the helix and, when present, the bunny."""
    from softrender.scene.shapes import make_shape
    from softrender.transparency.bsp import build

    meshes = [("helix", make_shape("helix", {}))]
    if BUNNY.exists():
        from softrender.scene.loaders import load_mesh_file

        meshes.append(("stanford-bunny", load_mesh_file(BUNNY)[0]))
    build(make_shape("cube", {}), progress=False)  # loads the compiled build: not part of a build's time
    out = []
    for name, mesh in meshes:
        tree = build(mesh)
        out.append((name, len(mesh.indices), len(tree.node_tris), tree.build_seconds))
    return out


def weighted_error(path, size) -> str:
    """``weighted`` against the exact A-buffer on the see-through scene, both paths: figures, not a pass."""
    import glref
    from softrender.compare import approximation_error
    from softrender.pipeline.draw import render

    scene = bench_scene(path).with_size(*size)
    exact = render(with_method(scene, "abuffer"))
    parts = []
    for backend, draw in (("soft", render), ("gl", glref.render)):
        try:
            image = draw(with_method(scene, "weighted"))
        except Exception as e:  # noqa: BLE001 - reported: the other figures still stand
            parts.append(f"{backend} unavailable ({str(e).splitlines()[0]})")
            continue
        within, largest = approximation_error(image, exact, scene)
        parts.append(f"{backend} {100 * within:.1f}% within 2/255, largest {largest}/255")
    return "; ".join(parts)


def run_method_table(names: list[str], size, seconds: float) -> None:
    """Table 6.1: one row per scene, the fps of every (path, method) of :data:`TRANSPARENT_METHODS`."""
    paths = [scene_path(n) for n in names]
    heads = [f"{b}:{m}".replace("depth_peeling", "peel").replace("linked_list", "list") for b, m in
             TRANSPARENT_METHODS]
    widths = [max(len(h), 7) for h in heads]
    print(f"every transparency method at {size[0]}x{size[1]}, alpha 0.5, every layer (fps):")
    print(f"{'scene':<12} " + " ".join(f"{h:>{w}}" for h, w in zip(heads, widths)))
    for name, path in zip(names, paths):
        cells = []
        for (backend, method), w in zip(TRANSPARENT_METHODS, widths):
            try:
                cells.append(f"{_in_subprocess(backend, path, size, seconds, method=method)['fps']:>{w}.1f}")
            except RuntimeError as e:
                cells.append(f"{'-':>{w}}")
                print(f"  ({backend} {method} failed: {str(e).splitlines()[-1]})", file=sys.stderr)
        print(f"{Path(name).stem:<12} " + " ".join(cells), flush=True)
    print("weighted (approximate) against the exact A-buffer, covered pixels:")
    for name, path in zip(names, paths):
        print(f"  {Path(name).stem:<10} {weighted_error(path, size)}", flush=True)


def bench_rows(names: list[str], sizes, seconds: float, see_through: bool = False, rounds: int = 1,
               backends=BACKENDS) -> list[dict]:
    """Measure every (scene, size): ``rounds`` times, the back ends one after the other in each round.

    Each row: ``scene``, ``size``, ``{backend}_fps`` (median over the rounds;
    None where it failed) and ``soft/{backend}``, the median of the rounds'
    ratios.
    """
    paths = [scene_path(n) for n in names]
    rows = []
    for size in sizes:
        for name, path in zip(names, paths):
            fps = {b: [] for b in backends}
            for _ in range(rounds):
                for b in backends:
                    try:
                        fps[b].append(_in_subprocess(b, path, size, seconds, see_through)["fps"])
                    except RuntimeError as e:
                        if b == "soft":
                            raise
                        fps[b].append(None)
                        print(f"  ({b} failed: {str(e).splitlines()[-1]})", file=sys.stderr)
            row = {"scene": Path(name).stem, "size": f"{size[0]}x{size[1]}"}
            for b in backends:
                got = [f for f in fps[b] if f is not None]
                row[f"{b}_fps"] = statistics.median(got) if got else None
            for b in backends[1:]:
                ratios = [s / g for s, g in zip(fps["soft"], fps[b]) if g]
                row[f"soft/{b}"] = statistics.median(ratios) if ratios else None
            rows.append(row)
            yield row


def run_bench(names: list[str], sizes, seconds: float, see_through: bool = False, rounds: int = 1,
              as_json: bool = False) -> int:
    if isinstance(sizes, tuple) and len(sizes) == 2 and isinstance(sizes[0], int):
        sizes = [sizes]
    try:
        from glref.context import renderer_info

        gl_name = renderer_info()
    except Exception as e:  # noqa: BLE001 - reported, not fatal: the software figures still stand
        gl_name = f"unavailable ({e})"
    import numba

    header = {"sizes": [f"{w}x{h}" for w, h in sizes], "seconds": seconds, "rounds": rounds,
              "software_threads": numba.config.NUMBA_NUM_THREADS, "gl": gl_name}
    if see_through:
        chosen = transparent_methods()
        header["transparent"] = {"soft": chosen["soft"], "gl": chosen["gl"], "peel_layers": 8}
    if not as_json:
        print(f"softrender bench: {', '.join(header['sizes'])}, {seconds:g} s per measurement, {rounds} round(s), "
              f"software threads {header['software_threads']}, GL: {gl_name}")
        print("gl: objects made once, per frame clear + draw + read-back; glref: glref.render() per call")
        if see_through:
            print(f"transparent: every object at alpha 0.5; software {chosen['soft']}, GL {chosen['gl']} "
                  "with 8 layers")
        print(f"{'scene':<12} {'size':>9} {'soft fps':>10} {'gl fps':>10} {'soft/gl':>8} {'glref fps':>10} "
              f"{'soft/glref':>10}")
    show = lambda v, w, f: f"{v:{w}.{f}f}" if v is not None else f"{'-':>{w}}"
    rows = []
    for row in bench_rows(names, sizes, seconds, see_through, rounds):
        rows.append(row)
        if not as_json:
            print(f"{row['scene']:<12} {row['size']:>9} {show(row['soft_fps'], 10, 1)} {show(row['gl_fps'], 10, 1)} "
                  f"{show(row['soft/gl'], 8, 2)} {show(row['glref_fps'], 10, 1)} {show(row['soft/glref'], 10, 2)}",
                  flush=True)
    bsp = bsp_build_times() if see_through else []
    if as_json:
        header["rows"] = rows
        if see_through:
            header["bsp_build"] = [{"mesh": n, "triangles": k, "after_splits": s, "seconds": t}
                                   for n, k, s, t in bsp]
        print(json.dumps(header, indent=1))
    elif see_through:
        print(f"{'BSP build':<16} {'triangles':>10} {'after splits':>13} {'seconds':>8}")
        for name, n, split, secs in bsp:
            print(f"{name:<16} {n:>10} {split:>13} {secs:8.2f}", flush=True)
        for size in sizes:
            run_method_table(names, size, seconds)
    return 0


def run_scaling(seconds: float, rounds: int = 1, as_json: bool = False) -> int:
    """``--scaling``: time per frame against pixels and against triangles, software and OpenGL.

    Pixels: the sphere of :data:`SCALING_PIXELS_MESH` at each size of
    :data:`SCALING_SIZES`. Triangles: each sphere of :data:`SCALING_SPHERES`
    at :data:`SCALING_SIZE`, the same disc on screen, so only the triangle
    count changes. Each figure as in the other rows (a process of its own,
    medians of the rounds); the last columns are the marginal cost, the time
    added per added unit from the row above (per megapixel, per thousand
    triangles), flat where the cost is linear.
    """
    from softrender.scene.geometry import object_meshes

    def triangles(name):
        scene = bench_scene(Path(name))
        return sum(len(m.indices) for o in scene.objects for m in object_meshes(scene, o))

    rows = []
    pixel_mesh = sphere_name(*SCALING_PIXELS_MESH)
    for row in bench_rows([pixel_mesh], SCALING_SIZES, seconds, rounds=rounds, backends=("soft", "gl")):
        w, h = (int(v) for v in row["size"].split("x"))
        rows.append({"axis": "pixels", **row, "pixels": w * h, "triangles": triangles(pixel_mesh)})
    names = [sphere_name(*s) for s in SCALING_SPHERES]
    for row in bench_rows(names, [SCALING_SIZE], seconds, rounds=rounds, backends=("soft", "gl")):
        rows.append({"axis": "triangles", **row, "pixels": SCALING_SIZE[0] * SCALING_SIZE[1],
                     "triangles": triangles(row["scene"])})
    ms = lambda fps: 1e3 / fps if fps else None
    for r in rows:
        r["soft_ms"], r["gl_ms"] = ms(r["soft_fps"]), ms(r["gl_fps"])
    if as_json:
        print(json.dumps({"seconds": seconds, "rounds": rounds, "rows": rows}, indent=1))
        return 0
    show = lambda v, w, f: f"{v:{w}.{f}f}" if v is not None else f"{'-':>{w}}"
    print(f"time per frame (ms), {seconds:g} s per measurement, {rounds} round(s); each back end in its own process")
    print("marginal: the added time per added unit from the row above (ms per megapixel, ms per 1000 triangles);"
          " linear cost keeps it flat")
    print(f"{'axis':<10} {'scene':<16} {'size':>9} {'triangles':>10} {'soft ms':>9} {'gl ms':>9} {'soft/gl':>8} "
          f"{'soft marginal':>14} {'gl marginal':>12}")
    for i, r in enumerate(rows):
        units = (lambda q: q["pixels"] / 1e6) if r["axis"] == "pixels" else (lambda q: q["triangles"] / 1e3)
        prev = rows[i - 1] if i and rows[i - 1]["axis"] == r["axis"] else None
        slope = lambda k: (None if prev is None or r[k] is None or prev[k] is None
                           else (r[k] - prev[k]) / (units(r) - units(prev)))
        r["soft_marginal"], r["gl_marginal"] = slope("soft_ms"), slope("gl_ms")
        print(f"{r['axis']:<10} {r['scene']:<16} {r['size']:>9} {r['triangles']:>10} {show(r['soft_ms'], 9, 2)} "
              f"{show(r['gl_ms'], 9, 2)} {show(r['soft/gl'], 8, 2)} {show(r['soft_marginal'], 14, 2)} "
              f"{show(r['gl_marginal'], 12, 2)}", flush=True)
    return 0


if __name__ == "__main__":  # worker: python -m softrender_tools.bench BACKEND SCENE W H SECONDS opaque|transparent|method:M
    backend, path, w, h, secs, kind = sys.argv[1:7]
    method = kind.split(":", 1)[1] if kind.startswith("method:") else None
    print(json.dumps(measure(backend, path, (int(w), int(h)), float(secs), kind == "transparent", method)))
