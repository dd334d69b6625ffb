"""The ``softrender`` command line.

::

    softrender render SCENE [-o OUT.png] [--backend soft|gl] [--size WxH]
    softrender compare SCENE [--out DIR] [--size WxH]
    softrender bench [--scenes cube,torus,helix] [--size 800x600] [--seconds S]
    softrender export SCENE OUT.(dae|gltf|glb)
    softrender view [SCENE] [--frames N] [--screenshot OUT.png]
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
from pathlib import Path

from softrender.errors import SceneError

REPO_ROOT = Path(__file__).resolve().parent.parent
SCENES_DIR = REPO_ROOT / "scenes"


def _size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"size must be WIDTHxHEIGHT, e.g. 800x600, got {text!r}") from None
    if not (0 < w <= 16384 and 0 < h <= 16384):
        raise argparse.ArgumentTypeError(f"width and height must be in [1, 16384], got {text!r}")
    return w, h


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
    from softrender.scene.model import load_scene

    scene = load_scene(args.scene)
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
    print_approximation(scene, soft, gl)
    return 0 if result.passed else 1


def print_approximation(scene, soft, gl) -> None:
    """For an approximate transparency method (``exact = False`` in its registry entry): its error on both paths
    against the exact software A-buffer, as figures; the two paths agreeing is not the method being right."""
    from dataclasses import replace

    from softrender.compare import approximation_error
    from softrender.pipeline.draw import render
    from softrender.transparency.methods import get_method

    method = scene.render.transparency
    if method in ("none", "ordered") or get_method(method).exact:
        return
    exact = render(replace(scene, render=replace(scene.render, transparency="abuffer")))
    figures = []
    for name, image in (("soft", soft), ("gl", gl)):
        within, largest = approximation_error(image, exact, scene)
        figures.append(f"{name} {100 * within:.2f}% of covered pixels within 2/255, largest difference {largest}/255")
    print(f"  {method} is approximate; against the exact abuffer: {'; '.join(figures)}")


def cmd_bench(args) -> int:
    from softrender_tools.bench import run_bench, scene_path
    from softrender.scene.model import load_scene

    names = [s.strip() for s in args.scenes.split(",") if s.strip()]
    if not names:
        raise SceneError("must name at least one scene, e.g. cube,torus,helix", key="--scenes")
    for name in names:  # a bad scene is one line and exit 2 here, not a failure inside a worker process
        load_scene(scene_path(name))
    return run_bench(names, args.size, args.seconds, args.transparent)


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
    return run(args.scene, frames=args.frames, screenshot=args.screenshot, size=args.size)


def _shader_module_option(parser) -> None:
    parser.add_argument("--shader-module", action="append", metavar="FILE.py", default=[],
                        help="a Python file that registers custom shaders (repeatable); scenes only name shaders")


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
    c.add_argument("--variant", action="append", metavar="POINT=NAME",
                   help="choose an algorithm per variation point (repeatable; see scenes/README.md)")
    _shader_module_option(c)
    c.set_defaults(func=cmd_compare)

    b = sub.add_parser("bench", help="frames per second, software against OpenGL")
    b.add_argument("--scenes", default="cube,torus,helix",
                   help="comma-separated scene names in scenes/ or paths to scene files")
    b.add_argument("--size", type=_size, default=(800, 600))
    b.add_argument("--seconds", type=_seconds, default=3.0, help="measuring time per scene and back end")
    b.add_argument("--transparent", action="store_true",
                   help="alpha 0.5 everywhere: software abuffer against GL depth peeling (8 layers); BSP build times")
    b.set_defaults(func=cmd_bench)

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
