"""The ``softrender`` command line.

::

    softrender render SCENE [-o OUT.png] [--backend soft|gl] [--size WxH]     (SCENE: a .toml or .dae file, or a name;
                                               a model .obj .ply .stl .gltf .glb: the default scene around it)
    softrender compare SCENE [--out DIR] [--size WxH]
    softrender bench [--scenes cube,torus,helix,bunny] [--size 800x600,1920x1080] [--seconds S] [--rounds N] [--json]
    softrender bench --scaling [--seconds S] [--rounds N] [--json]
    softrender warmup
    softrender export SCENE OUT.(dae|gltf|glb)
    softrender view [SCENE|MODEL] [--frames N] [--screenshot OUT.png] [--script ACTIONS.json] [--bench SECONDS]
    softrender pack --task N [--variant POINT=NAME ...] -o DIR  |  softrender pack --check DIR
    softrender course init|build|grade COURSE_DIR ...   (the staff's; see softrender_tools/course/)

``render``, ``compare`` and ``view`` take ``--shader-module FILE.py`` (repeatable):
a Python file that registers shaders (``examples/cel_shading.py``), imported
before the scene is read. Scene files only name shaders; no other path runs code.

Bad input (a scene that does not parse, a missing mesh, a bad option) is one
line on stderr and exit status 2, with nothing written.
"""

from __future__ import annotations

import _signal  # built in (no search of sys.path); os and sys are loaded already when the interpreter starts:
import os  # the signal handlers go in below, before anything that takes time is imported (``signal`` itself
import sys  # searches sys.path: a SIGINT during that search would print Python's traceback)


def _exit_on_signal(signum, frame):  # noqa: ARG001 - a signal handler's signature
    """SIGINT or SIGTERM: delete the temporary files being written, say so in one line, exit 128 + the signal.

    It exits at once (``os._exit``) rather than raising ``KeyboardInterrupt``: an exception can be swallowed
    (trimesh catches ``BaseException`` while importing its optional parts) and would print a traceback during
    the imports; the only state to undo is the registry of ``softrender.image_io``'s temporary files.
    """
    try:
        # the module may be half imported (the signal came during its import): then nothing is pending
        remove_pending = getattr(sys.modules.get("softrender.image_io"), "remove_pending", None)
        if remove_pending is not None:
            remove_pending()
        what, name = ("interrupted", "SIGINT") if signum == _signal.SIGINT else ("terminated", "SIGTERM")
        os.write(2, f"softrender: {what} ({name}); nothing written\n".encode())
    finally:
        os._exit(128 + signum)


def _install_signal_handlers() -> dict:
    """Install :func:`_exit_on_signal` for SIGINT and SIGTERM; the handlers it replaced (to restore)."""
    try:
        return {s: _signal.signal(s, _exit_on_signal) for s in (_signal.SIGINT, _signal.SIGTERM)}
    except ValueError:  # not the main thread (cli.main called from a thread): leave the handlers alone
        return {}


def _restore_signal_handlers(saved: dict) -> None:
    for s, handler in saved.items():
        _signal.signal(s, handler)


# From the first line on: a signal during the imports below ends the run in one line too.
_SAVED_HANDLERS = _install_signal_handlers()

import argparse  # noqa: E402
import math  # noqa: E402
from importlib import resources  # noqa: E402
from pathlib import Path  # noqa: E402

from softrender.errors import SceneError  # noqa: E402

# The built-in scenes: the package data of ``scenes`` (a clone's folder or the installed one; a
# wheel installs package data as plain files, so a texture path relative to a scene resolves).
SCENES_DIR = Path(resources.files("scenes")).resolve()


def scene_file(text: str) -> str:
    """The scene file that a SCENE argument names.

    A file that exists is itself. Otherwise a built-in scene stands in for a
    bare name (``torus``) or for ``scenes/NAME.toml``, the path in a clone, so
    that ``softrender compare scenes/default.toml`` works from any folder once
    the package is installed. Anything else comes back as given and fails to
    load with the usual message.
    """
    p = Path(text)
    if p.exists():
        return text
    if len(p.parts) == 1 and not p.suffix:
        name = f"{text}.toml"
    elif p.parent == Path("scenes") and p.suffix == ".toml":
        name = p.name
    else:
        return text
    builtin = SCENES_DIR / name
    return str(builtin) if builtin.is_file() else text


def _size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"size must be WIDTHxHEIGHT, e.g. 800x600, got {text!r}") from None
    if not (0 < w <= 16384 and 0 < h <= 16384):
        raise argparse.ArgumentTypeError(f"width and height must be in [1, 16384], got {text!r}")
    return w, h


def _sizes(text: str) -> list[tuple[int, int]]:
    sizes = [_size(t) for t in text.split(",") if t.strip()]
    if not sizes:
        raise argparse.ArgumentTypeError(f"size must be WIDTHxHEIGHT[,WIDTHxHEIGHT...], got {text!r}")
    return sizes


def _rounds(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a whole number of rounds, got {text!r}") from None
    if not 1 <= v <= 100:
        raise argparse.ArgumentTypeError(f"must be in [1, 100], got {text!r}")
    return v


def _seconds(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number of seconds, got {text!r}") from None
    if not (math.isfinite(v) and 0.0 <= v <= 3600.0):
        raise argparse.ArgumentTypeError(f"must be in [0, 3600] seconds, got {text!r}")
    return v


class _Parser(argparse.ArgumentParser):
    """argparse with the one-line error of the rest of the command line (no usage block)."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _load(args):
    from softrender import budget
    from softrender.resolve import load_scene

    scene = load_scene(scene_file(args.scene))
    if getattr(args, "size", None):
        scene = scene.with_size(*args.size)
        w, h = args.size
        budget.check(budget.frame_bytes(w, h), f"a {w} x {h} frame", key="--size")
    budget.check_frame(scene)  # both back ends: GL's frame is as large
    for choice in getattr(args, "variant", None) or ():
        scene = with_variant(scene, choice)
    return scene


def check_output(path: str, option: str, scene: str | None = None) -> Path:
    """The file to write for the output ``path`` (given as ``option``): a regular file or a new one.

    A directory, a device, a FIFO or a socket (or a symlink to one), the scene
    file itself, or an empty path is a :class:`SceneError`: writing by rename
    would replace a special file with a regular one. A symlink to a regular
    file is written through (the link stays). Checked before anything is
    rendered or written.
    """
    from softrender.scene.files import special_kind

    if not str(path).strip():
        raise SceneError("must name a file, got an empty path", key=option)
    if "\0" in str(path):
        raise SceneError("is not a valid path (it holds a NUL character)", key=option)
    target = Path(os.path.realpath(path))  # a symlink: the file it points to
    try:
        info = os.stat(target)
    except FileNotFoundError:
        info = None
    except OSError as e:
        raise SceneError(f"cannot be written ({e.strerror or e})", str(path), option) from None
    if info is not None:
        kind = special_kind(info.st_mode)
        if kind is not None:
            raise SceneError(f"is {kind}, not a file that can be written", str(path), option)
        if scene is not None:
            try:
                same = os.path.samefile(target, scene)
            except OSError:
                same = False
            if same:
                raise SceneError("is the scene file itself; choose another output file", str(path), option)
    parent = target.parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir():
        raise SceneError(f"cannot be written ({parent} is not a folder)", str(path), option)
    return target


def with_variant(scene, choice: str):
    """The scene with one ``POINT=NAME`` algorithm choice applied (``--variant``)."""
    from dataclasses import replace

    from softrender.algorithms import variants

    point, _, name = choice.partition("=")
    try:
        variants.get(point, name or "?")
    except KeyError as e:
        raise SceneError(f"{e.args[0]} (the form is POINT=NAME, points: {', '.join(variants.POINTS)})",
                         key="--variant") from None
    return replace(scene, render=replace(scene.render, variants={**scene.render.variants, point: name}))


def cmd_render(args) -> int:
    from softrender.image_io import save_png

    if args.output is not None:
        target = check_output(args.output, "-o", scene_file(args.scene))
    scene = _load(args)
    if args.backend == "gl":
        import glref

        glref.context.choose(args.gl_context)
        image = glref.render(scene)
    else:
        from softrender.pipeline.draw import render

        image = render(scene)
    out = args.output if args.output is not None else f"{Path(args.scene).stem}-{args.backend}.png"
    save_png(target if args.output is not None else check_output(out, "-o", scene_file(args.scene)), image)
    print(f"wrote {out} ({image.shape[1]}x{image.shape[0]}, {args.backend})")
    return 0


def cmd_compare(args) -> int:
    import glref
    from softrender.compare import compare_images, diff_image, side_by_side
    from softrender.image_io import save_png
    from softrender.pipeline.draw import render
    from softrender.pipeline.framebuffer import to_unorm8

    out = Path(args.out)
    if not str(args.out).strip():
        raise SceneError("must name a folder, got an empty path", key="--out")
    if out.exists() and not out.is_dir():
        raise SceneError("is not a folder", str(out), "--out")
    names = ["soft.png", "gl.png", "diff.png"] + (["side_by_side.png"] if args.side_by_side else [])
    # every destination checked before anything is written: a bad one leaves none of the others
    targets = {name: check_output(str(out / name), "--out", scene_file(args.scene)) for name in names}
    scene = _load(args)
    glref.context.choose(args.gl_context)
    soft = render(scene)
    gl = glref.render(scene)
    result = compare_images(soft, gl, scene)
    images = {"soft.png": soft, "gl.png": gl,
              "diff.png": diff_image(soft, gl, to_unorm8(scene.render.clear_color))}
    if args.side_by_side:
        images["side_by_side.png"] = side_by_side(soft, gl)
    for name in names:
        save_png(targets[name], images[name])
    print(f"{Path(args.scene).name}: {result.summary()}  [{out}/]")
    print_approximation(scene, soft, gl)
    return 0 if result.passed else 1


def print_approximation(scene, soft, gl) -> None:
    """For an approximate transparency method (``exact = False`` in its registry entry): its error on both paths
    against the exact software A-buffer, as figures; the two paths agreeing is not the method being right."""
    from softrender.compare import approximation_summary, exact_reference, is_approximate

    if is_approximate(scene):
        print(f"  {approximation_summary(scene, {'soft': soft, 'gl': gl}, exact_reference(scene))}")


def cmd_bench(args) -> int:
    from softrender.resolve import load_scene
    from softrender_tools.bench import run_bench, run_scaling, scene_path

    if args.scaling:
        return run_scaling(args.seconds, args.rounds, args.json)
    names = [s.strip() for s in args.scenes.split(",") if s.strip()]
    if not names:
        raise SceneError("must name at least one scene, e.g. cube,torus,helix", key="--scenes")
    for name in names:  # a bad scene is one line and exit 2 here, not a failure inside a worker process
        path = scene_path(name)
        if path.suffix == ".toml":
            load_scene(path)
    return run_bench(names, args.size, args.seconds, args.transparent, args.rounds, args.json)


def cmd_warmup(args) -> int:
    import time

    from softrender_tools.warmup import specializations, warmup

    start = time.perf_counter()
    print("softrender warmup: compiling the kernels every scene, method and variant needs (once, into the cache)")
    n = warmup(progress=print if args.verbose else None)
    import numba

    from softrender_tools.warmup import mark_warm

    mark_warm()
    counts = specializations()
    print(f"softrender warmup: {n} frames drawn in {time.perf_counter() - start:.1f} s; "
          f"{len(counts)} kernels, {sum(counts.values())} specializations; "
          f"kernel cache: {numba.config.CACHE_DIR or 'beside the sources'}")
    if args.verbose:
        for name, k in sorted(counts.items(), key=lambda kv: (-kv[1], kv[0])):
            if k > 1:
                print(f"  {k} specializations: {name}")
    return 0


def cmd_blendgrid(args) -> int:
    from softrender import budget
    from softrender.image_io import save_png
    from softrender.transparency.blendgrid import BORDER, HEADER, LABEL
    from softrender_tools.blendgrid import blend_grid

    target = check_output(args.output, "-o", scene_file(args.scene))
    w, h = args.cell
    gw, gh = LABEL + 15 * (w + 2 * BORDER), HEADER + 15 * (h + 2 * BORDER)
    # the grid, its PNG (at most about the image again) and one cell's frame on each path
    budget.check(2 * gw * gh * 4 + 2 * budget.frame_bytes(w, h), f"a {gw} x {gh} grid of {w} x {h} cells",
                 key="--cell")
    scene = _load(args)
    grid, differing = blend_grid(scene, args.equation, args.cell)
    save_png(target, grid)
    print(f"wrote {args.output}: 15 x 15 factor pairs, equation {args.equation}; "
          f"{differing} cell(s) where software and GL differ beyond the scene's comparison tolerance")
    return 0


def cmd_export(args) -> int:
    from softrender.scene.export import EXPORT_EXTENSIONS
    from softrender.scene.export_scene import export_scene

    ext = Path(args.out).suffix.lower()
    if ext not in EXPORT_EXTENSIONS:  # before loading anything
        raise SceneError(f"unknown extension {ext or '(none)'!r} (allowed: {', '.join(EXPORT_EXTENSIONS)})",
                         args.out)
    check_output(args.out, "OUT", scene_file(args.scene))
    scene = _load(args)
    n = export_scene(scene, args.out)
    print(f"wrote {args.out} ({n} mesh{'es' if n != 1 else ''})")
    return 0


def cmd_view(args) -> int:
    try:
        from viewer.app import run
    except ImportError as e:
        print(f"softrender: error: the viewer needs its extras (pip install -e '.[viewer]'): {e}", file=sys.stderr)
        return 2
    scene = scene_file(args.scene) if args.scene else None
    if scene is not None and scene.lower().endswith(".dae"):
        from softrender.resolve import load_scene

        load_scene(scene)  # a bad Collada file: one line and exit 2 here, before any window opens
    script = read_script(args.script) if args.script else None
    if script is not None and args.frames is None and not args.screenshot:
        raise SceneError("needs --frames N or --screenshot (a script runs in a scripted session)", key="--script")
    return run(scene, frames=args.frames, screenshot=args.screenshot, size=args.size, bench=args.bench,
               script=script)


def read_script(path: str) -> list:
    """The viewer actions in the JSON file ``path`` (``--script``): a list of lists, each naming an action of
    ``viewer.controllers.script.ACTIONS`` first; anything else is a :class:`SceneError` naming the file."""
    import json

    from viewer.controllers.script import ACTIONS

    try:
        with open(path, encoding="utf-8") as f:
            actions = json.load(f)
    except FileNotFoundError:
        raise SceneError("no such file", path, "--script") from None
    except (OSError, UnicodeDecodeError) as e:
        raise SceneError(f"cannot be read ({getattr(e, 'strerror', None) or e})", path, "--script") from None
    except json.JSONDecodeError as e:
        raise SceneError(f"is not JSON: {e}", path, "--script") from None
    if not isinstance(actions, list):
        raise SceneError(f"must be a JSON list of actions, got {type(actions).__name__}", path, "--script")
    for i, action in enumerate(actions):
        if not (isinstance(action, list) and action and isinstance(action[0], str)):
            raise SceneError(f"action {i} must be a list that starts with the action's name, got {action!r}",
                             path, "--script")
        if action[0] not in ACTIONS:
            raise SceneError(f"action {i}: unknown action {action[0]!r} (valid: {', '.join(ACTIONS)})", path,
                             "--script")
    return actions


def _shader_module_option(parser) -> None:
    parser.add_argument("--shader-module", action="append", metavar="FILE.py", default=[],
                        help="a Python file that registers custom shaders (repeatable); scenes only name shaders")


def _gl_context_option(parser) -> None:
    parser.add_argument("--gl-context", choices=("egl", "osmesa"),
                        help="headless OpenGL through EGL or OSMesa (default: $SOFTRENDER_GL_CONTEXT, "
                             "else EGL, else OSMesa)")


def load_shader_modules(args) -> None:
    """Import the ``--shader-module`` files (each once per process)."""
    from softrender.shading.shaders import load_shader_module

    for path in getattr(args, "shader_module", None) or ():
        load_shader_module(path)


def _staff_commands(sub) -> None:
    """``pack`` and ``course`` (softrender_tools/course/commands.py); a course handout has no staff tools."""
    try:
        from softrender_tools.course.commands import add_parsers
    except ModuleNotFoundError as e:
        if e.name not in ("softrender_tools.course", "softrender_tools.course.commands"):
            raise
        return
    add_parsers(sub)


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="softrender", description="A software rasterizer beside OpenGL.")
    p.add_argument("--memory-budget", type=_memory_budget, metavar="BYTES",
                   help="the most memory a frame may take, e.g. 2G (default: $SOFTRENDER_MEMORY_BUDGET or 4G)")
    sub = p.add_subparsers(dest="command", required=True)

    r = sub.add_parser("render", help="render a scene to PNG")
    r.add_argument("scene")
    r.add_argument("-o", "--output", help="output PNG (default: SCENE-BACKEND.png)")
    r.add_argument("--backend", choices=("soft", "gl"), default="soft")
    _gl_context_option(r)
    r.add_argument("--size", type=_size, help="WIDTHxHEIGHT, overrides the scene's size")
    r.add_argument("--variant", action="append", metavar="POINT=NAME",
                   help="choose an algorithm per variation point (repeatable; see scenes/README.md)")
    _shader_module_option(r)
    r.set_defaults(func=cmd_render)

    c = sub.add_parser("compare", help="render both ways and compare (exit 1 outside the tolerance)")
    c.add_argument("scene")
    c.add_argument("--out", default="out/compare", help="folder for soft.png, gl.png and diff.png")
    c.add_argument("--size", type=_size)
    c.add_argument("--side-by-side", action="store_true", help="also write side_by_side.png")
    _gl_context_option(c)
    c.add_argument("--variant", action="append", metavar="POINT=NAME",
                   help="choose an algorithm per variation point (repeatable; see scenes/README.md)")
    _shader_module_option(c)
    c.set_defaults(func=cmd_compare)

    b = sub.add_parser("bench", help="frames per second, software against OpenGL")
    b.add_argument("--scenes", default="cube,torus,helix,bunny",
                   help="comma-separated scene names in scenes/ or paths to scene files; bunny: the Stanford bunny")
    b.add_argument("--size", type=_sizes, default=[(800, 600), (1920, 1080)],
                   help="comma-separated WIDTHxHEIGHT, each a row per scene")
    b.add_argument("--seconds", type=_seconds, default=3.0, help="measuring time per scene and back end")
    b.add_argument("--rounds", type=_rounds, default=1, help="measure each row N times, interleaved; medians")
    b.add_argument("--json", action="store_true", help="print one JSON document instead of the table")
    b.add_argument("--transparent", action="store_true",
                   help="alpha 0.5 everywhere: software abuffer against GL depth peeling (8 layers); BSP build times")
    b.add_argument("--scaling", action="store_true",
                   help="time per frame against pixels (320x240 to 1920x1080) and triangles (12 to 1M), both back ends")
    b.set_defaults(func=cmd_bench)

    w = sub.add_parser("warmup", help="compile every kernel into the cache (the install step runs it)")
    w.add_argument("-v", "--verbose", action="store_true", help="list each frame drawn")
    w.set_defaults(func=cmd_warmup)

    g = sub.add_parser("blendgrid", help="a 15 x 15 grid of blend factor pairs on both paths, differences marked")
    g.add_argument("scene")
    g.add_argument("--equation", choices=("add", "subtract", "reverse_subtract", "min", "max"), default="add")
    g.add_argument("-o", "--output", default="blendgrid.png")
    g.add_argument("--cell", type=_size, default=(96, 72), help="WIDTHxHEIGHT of each cell")
    g.set_defaults(func=cmd_blendgrid)

    e = sub.add_parser("export", help="export the scene to Collada (all of it: camera, lights, materials, render "
                                       "state) or glTF (its geometry)")
    e.add_argument("scene")
    e.add_argument("out", help="OUT.dae, OUT.gltf or OUT.glb")
    e.set_defaults(func=cmd_export)

    _staff_commands(sub)

    v = sub.add_parser("view", help="open the interactive side-by-side viewer")
    v.add_argument("scene", nargs="?")
    v.add_argument("--frames", type=int, help="render this many frames, then exit")
    v.add_argument("--screenshot", help="with --frames: write the window to this PNG before exiting")
    v.add_argument("--size", type=_size, help="WIDTHxHEIGHT of the renders, overrides the scene's size")
    v.add_argument("--script", metavar="ACTIONS.json",
                   help="with --frames: run these scripted actions first, one per frame (a JSON list of lists, "
                        "e.g. [[\"add_shape\", \"cube\"], [\"screenshot\", \"out/a.png\"]]; "
                        "see viewer/controllers/script.py)")
    v.add_argument("--bench", type=_seconds, metavar="SECONDS",
                   help="measure the viewer: a scripted orbit drag of SECONDS and a slider change in the real "
                        "window, then one JSON line (software_fps, max_edits_behind, slider_latency_ms, "
                        "interface_fps, idle_cpu, first_frame_s)")
    _shader_module_option(v)
    v.set_defaults(func=cmd_view)
    return p


def _memory_budget(text: str) -> str:
    from softrender.budget import parse_budget

    try:
        parse_budget(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None
    return text


def main(argv=None, *, exiting: bool = False) -> int:
    """Run the command line; ``exiting``: the process ends when it returns (``python -m softrender_tools.cli``,
    the ``softrender`` script), so its signal handlers are not restored but replaced by ``SIG_IGN``: once the
    command's files are whole, a signal during the interpreter's shutdown (which can take a second: numba's and
    llvmpipe's teardown) would otherwise be Python's ``KeyboardInterrupt`` traceback and exit status -2 beside
    a finished image."""
    saved = _install_signal_handlers()
    try:
        return _main(argv)
    finally:
        if exiting and saved:
            _restore_signal_handlers({s: _signal.SIG_IGN for s in saved})
        else:
            _restore_signal_handlers(saved)


def run() -> None:
    """The ``softrender`` program: :func:`main` on ``sys.argv``, its result the exit status."""
    sys.exit(main(exiting=True))


def _main(argv=None) -> int:
    import warnings

    args = build_parser().parse_args(argv)
    budget_before = os.environ.get("SOFTRENDER_MEMORY_BUDGET")
    try:
        if args.memory_budget is not None:
            os.environ["SOFTRENDER_MEMORY_BUDGET"] = args.memory_budget
        with warnings.catch_warnings():
            # numbers the reader accepts stay finite, so numpy's RuntimeWarnings (overflow, invalid value) would
            # only be noise of a corner case: never printed in the middle of the one-line output
            warnings.simplefilter("ignore", RuntimeWarning)
            load_shader_modules(args)
            return args.func(args)
    except MemoryError:
        print("softrender: error: out of memory (lower the size, or the memory budget: --memory-budget)",
              file=sys.stderr)
        return 2
    except SceneError as e:
        print(f"softrender: error: {e}", file=sys.stderr)
        return 2
    except OSError as e:  # an output that cannot be written, a folder that is a file...
        where = f"{e.filename}: " if e.filename else ""
        print(f"softrender: error: {where}{e.strerror or e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    except Exception as e:  # GL unavailable: one clear line, no traceback; anything else is a bug
        if type(e).__name__ == "GLUnavailable" and type(e).__module__ == "glref.context":
            print(f"softrender: error: {e}", file=sys.stderr)
            return 2
        raise
    finally:
        if args.memory_budget is not None:  # main may run in a process that goes on: leave it as it was
            if budget_before is None:
                os.environ.pop("SOFTRENDER_MEMORY_BUDGET", None)
            else:
                os.environ["SOFTRENDER_MEMORY_BUDGET"] = budget_before


_restore_signal_handlers(_SAVED_HANDLERS)  # importing the module is done: main installs them again

if __name__ == "__main__":
    run()
