"""The ``softrender`` command line.

::

    softrender render SCENE [-o OUT.png] [--backend soft|gl] [--size WxH]
    softrender compare SCENE [--out DIR] [--size WxH]
    softrender bench [--scenes cube,torus,helix,bunny] [--size 800x600,1920x1080] [--seconds S] [--rounds N] [--json]
    softrender warmup
    softrender export SCENE OUT.(dae|gltf|glb)
    softrender view [SCENE] [--frames N] [--screenshot OUT.png] [--bench SECONDS]
    softrender pack --task N [--variant POINT=NAME ...] -o DIR  |  softrender pack --check DIR

``render``, ``compare`` and ``view`` take ``--shader-module FILE.py`` (repeatable):
a Python file that registers shaders (``examples/cel_shading.py``), imported
before the scene is read. Scene files only name shaders; no other path runs code.

Bad input (a scene that does not parse, a missing mesh, a bad option) is one
line on stderr and exit status 2, with nothing written.
"""

from __future__ import annotations

import argparse
import math
import sys
from importlib import resources
from pathlib import Path

from softrender.errors import SceneError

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
    from softrender.resolve import load_scene

    scene = load_scene(scene_file(args.scene))
    if getattr(args, "size", None):
        scene = scene.with_size(*args.size)
    for choice in getattr(args, "variant", None) or ():
        scene = with_variant(scene, choice)
    return scene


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

    scene = _load(args)
    if args.backend == "gl":
        import glref

        glref.context.choose(args.gl_context)
        image = glref.render(scene)
    else:
        from softrender.pipeline.draw import render

        image = render(scene)
    out = args.output or f"{Path(args.scene).stem}-{args.backend}.png"
    save_png(out, image)
    print(f"wrote {out} ({image.shape[1]}x{image.shape[0]}, {args.backend})")
    return 0


def cmd_compare(args) -> int:
    import glref

    from softrender.compare import compare_images, diff_image, side_by_side
    from softrender.pipeline.framebuffer import to_unorm8
    from softrender.image_io import save_png
    from softrender.pipeline.draw import render

    scene = _load(args)
    glref.context.choose(args.gl_context)
    soft = render(scene)
    gl = glref.render(scene)
    result = compare_images(soft, gl, scene)
    out = Path(args.out)
    save_png(out / "soft.png", soft)
    save_png(out / "gl.png", gl)
    save_png(out / "diff.png", diff_image(soft, gl, to_unorm8(scene.render.clear_color)))
    if args.side_by_side:
        save_png(out / "side_by_side.png", side_by_side(soft, gl))
    print(f"{Path(args.scene).name}: {result.summary()}  [{out}/]")
    return 0 if result.passed else 1


def cmd_bench(args) -> int:
    from softrender_tools.bench import run_bench, scene_path
    from softrender.resolve import load_scene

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

    from softrender_tools.warmup import warmup

    start = time.perf_counter()
    print("softrender warmup: compiling the kernels every scene, method and variant needs (once, into the cache)")
    n = warmup(progress=print if args.verbose else None)
    import numba

    print(f"softrender warmup: {n} frames drawn in {time.perf_counter() - start:.1f} s; "
          f"kernel cache: {numba.config.CACHE_DIR or 'beside the sources'}")
    return 0


def cmd_blendgrid(args) -> int:
    from softrender_tools.blendgrid import blend_grid
    from softrender.image_io import save_png

    scene = _load(args)
    grid, differing = blend_grid(scene, args.equation, args.cell)
    save_png(args.output, grid)
    print(f"wrote {args.output}: 15 x 15 factor pairs, equation {args.equation}; "
          f"{differing} cell(s) where software and GL differ by more than 1/255")
    return 0


def cmd_export(args) -> int:
    from softrender.scene.export import EXPORT_EXTENSIONS
    from softrender.scene.export_scene import export_scene

    ext = Path(args.out).suffix.lower()
    if ext not in EXPORT_EXTENSIONS:  # before loading anything
        raise SceneError(f"unknown extension {ext or '(none)'!r} (allowed: {', '.join(EXPORT_EXTENSIONS)})",
                         args.out)
    scene = _load(args)
    n = export_scene(scene, args.out)
    print(f"wrote {args.out} ({n} mesh{'es' if n != 1 else ''})")
    return 0


def cmd_pack(args) -> int:
    from softrender_tools.pack import PackError, build_handout, check_handout

    if args.check:
        if args.task is not None or args.variant or args.output:
            raise PackError("--check DIR grades a handout; it takes no --task, --variant or -o")
        scenes = [s.strip() for s in args.scenes.split(",") if s.strip()] if args.scenes else None
        return check_handout(args.check, scenes)
    if args.task is None or not args.output:
        raise PackError("building a handout needs --task N and -o DIR (or --check DIR to grade one)")
    info = build_handout(args.task, args.variant, args.output)
    print(f"wrote {args.output}: task {info['task']} ({info['title']}), "
          + ", ".join(f"{p}={n}" for p, n in info["variants"].items())
          + f"; to write: {', '.join(info['todo']) or 'nothing'}")
    return 0


def cmd_view(args) -> int:
    try:
        from viewer.app import run
    except ImportError as e:
        print(f"softrender: error: the viewer needs its extras (pip install -e '.[viewer]'): {e}", file=sys.stderr)
        return 2
    scene = scene_file(args.scene) if args.scene else None
    return run(scene, frames=args.frames, screenshot=args.screenshot, size=args.size, bench=args.bench)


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


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="softrender", description="A software rasterizer beside OpenGL.")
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

    e = sub.add_parser("export", help="export the scene's geometry to Collada or glTF")
    e.add_argument("scene")
    e.add_argument("out", help="OUT.dae, OUT.gltf or OUT.glb")
    e.set_defaults(func=cmd_export)

    k = sub.add_parser("pack", help="build a course handout (--task N -o DIR) or grade one (--check DIR)")
    k.add_argument("--task", type=int, help="the task number (tasks.toml)")
    k.add_argument("--variant", action="append", metavar="POINT=NAME",
                   help="the algorithm the handout keeps for a variation point (repeatable; default: the default)")
    k.add_argument("-o", "--output", help="the handout's folder (must not exist yet)")
    k.add_argument("--check", metavar="DIR", help="grade the handout in DIR: its task tests and its images")
    k.add_argument("--scenes", help="with --check: comma-separated scene names to compare (default: all)")
    k.set_defaults(func=cmd_pack)

    v = sub.add_parser("view", help="open the interactive side-by-side viewer")
    v.add_argument("scene", nargs="?")
    v.add_argument("--frames", type=int, help="render this many frames, then exit")
    v.add_argument("--screenshot", help="with --frames: write the window to this PNG before exiting")
    v.add_argument("--size", type=_size, help="WIDTHxHEIGHT of the renders, overrides the scene's size")
    v.add_argument("--bench", type=_seconds, metavar="SECONDS",
                   help="measure the viewer: a scripted orbit drag of SECONDS and a slider change in the real "
                        "window, then one JSON line (software_fps, max_edits_behind, slider_latency_ms, "
                        "interface_fps, idle_cpu, first_frame_s)")
    _shader_module_option(v)
    v.set_defaults(func=cmd_view)
    return p


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        load_shader_modules(args)
        return args.func(args)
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


if __name__ == "__main__":
    sys.exit(main())
