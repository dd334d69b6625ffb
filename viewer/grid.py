"""The blend grid in the viewer: ``softrender.transparency.blendgrid.compose_grid`` off the interface, and its cells.

The grid (15 x 15 source/destination factor pairs, 225 renders on each path)
takes tens of seconds, so it runs in a child process, ``python -m viewer.grid
SCENE.toml --equation EQ --cell WxH -o GRID.png``: its software renders do not
compete with the software worker for numba's thread pool, its OpenGL renders
get the child's own headless context (the window's context belongs to the
interface thread), and the interface only reads progress lines from its
output (``progress K 225``, one per cell, then ``done N`` with the number of
differing cells) and loads the PNG at the end. :class:`GridJob` is that
process seen from the interface: poll it once per frame, never wait on it.

The grid's layout is ``softrender.transparency.blendgrid``'s: rows are source factors and
columns destination factors in the order of ``softrender.scene.blend.FACTORS``,
after a label column of ``LABEL`` pixels and a header of ``HEADER`` pixels,
each cell ``cell + 2 * BORDER`` pixels wide and high (a green frame where
software and OpenGL agree within 1/255, red where they differ, differing
pixels magenta). :func:`cell_at` and :func:`cell_box` map between grid-image
pixels and ``(row, column)``; :func:`pair` and :func:`cell_of` between those
and factor names; :func:`select_cell` sets the scene's blend state to a cell.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import replace
from pathlib import Path

import glref
import softrender
from softrender import save_scene
from softrender.image_io import load_png, save_png
from softrender.scene.blend import EQUATIONS, FACTORS
from softrender.scene.toml_io import dumps_scene
from softrender.transparency.blendgrid import BORDER, HEADER, LABEL, cell_scene, compose_grid

from .state import scene_for_file

FACTOR_NAMES = tuple(FACTORS)
N = len(FACTOR_NAMES)
TOTAL = N * N
DEFAULT_CELL = (32, 24)
CELL_SIZES = ((16, 12), (32, 24), (48, 36), (64, 48))
REPO_ROOT = Path(__file__).resolve().parent.parent


# -- cells <-> pixels <-> factor pairs ----------------------------------------------------------------


def grid_size(cell: tuple[int, int]) -> tuple[int, int]:
    """``(width, height)`` of the grid image for cells of ``cell = (w, h)`` pixels."""
    w, h = cell
    return LABEL + N * (w + 2 * BORDER), HEADER + N * (h + 2 * BORDER)


def cell_box(i: int, j: int, cell: tuple[int, int]) -> tuple[int, int, int, int]:
    """``(x, y, w, h)`` of cell ``(i, j)`` (row ``i``: source factor, column ``j``: destination factor) in
    grid-image pixels, its frame included; the rendered image lies ``BORDER`` pixels inside."""
    w, h = cell
    return LABEL + j * (w + 2 * BORDER), HEADER + i * (h + 2 * BORDER), w + 2 * BORDER, h + 2 * BORDER


def cell_at(x: float, y: float, cell: tuple[int, int]) -> tuple[int, int] | None:
    """The cell ``(i, j)`` under grid-image pixel ``(x, y)`` (frames count as their cell); None on the labels."""
    w, h = cell
    if x < LABEL or y < HEADER:
        return None
    j, i = int((x - LABEL) // (w + 2 * BORDER)), int((y - HEADER) // (h + 2 * BORDER))
    return (i, j) if 0 <= i < N and 0 <= j < N else None


def pair(i: int, j: int) -> tuple[str, str]:
    """``(src, dst)`` factor names of cell ``(i, j)``."""
    return FACTOR_NAMES[i], FACTOR_NAMES[j]


def cell_of(src: str, dst: str) -> tuple[int, int]:
    """The cell ``(i, j)`` of the factor pair ``(src, dst)``."""
    return FACTOR_NAMES.index(src), FACTOR_NAMES.index(dst)


def current_cell(blend, equation: str) -> tuple[int, int] | None:
    """The cell of a grid of ``equation`` that shows ``blend``: None unless alpha blends like the colour."""
    s, d, sa, da, e, ea = blend.resolved()
    if (sa, da, ea) != (s, d, e) or e != equation:
        return None
    return cell_of(s, d)


def select_cell(scene, src: str, dst: str, equation: str) -> list[str]:
    """Make ``scene`` (in place) blend the way grid cell ``(src, dst)`` of ``equation`` shows.

    The cell was rendered with ``softrender.transparency.blendgrid.cell_scene``: the scene's
    blend state with ``src``, ``dst`` and ``equation`` for colour *and* alpha
    (the separate alpha factors and equation unset), the blend colour kept, and
    ``ordered`` in place of ``transparency = "none"``. The same here. Object
    overrides are kept (the cell ignored them); the returned notes say so.
    """
    if src not in FACTORS or dst not in FACTORS:
        raise ValueError(f"unknown blend factor in ({src!r}, {dst!r})")
    if equation not in EQUATIONS:
        raise ValueError(f"unknown blend equation {equation!r}")
    notes = []
    scene.render.blend = replace(scene.render.blend, src=src, dst=dst, src_alpha=None, dst_alpha=None,
                                 equation=equation, equation_alpha=None)
    if scene.render.transparency == "none":
        scene.render.transparency = "ordered"
        notes.append('transparency "none" does not blend: set to "ordered", as the grid rendered it')
    overriding = [str(k) for k, o in enumerate(scene.objects) if o.blend is not None]
    if overriding:
        notes.append(f"object(s) {', '.join(overriding)} keep their own blend override (the grid ignored it)")
    return notes


def scene_key(scene) -> str | None:
    """What a grid of ``scene`` depends on: the scene as TOML with the blend state and overrides taken out
    (``cell_scene``'s), so that selecting a cell does not make the grid look out of date."""
    try:
        return dumps_scene(replace(cell_scene(scene, "one", "zero", "add", (1, 1)), path=None))
    except (TypeError, ValueError):
        return None


# -- the child process, seen from the interface --------------------------------------------------------


class GridJob:
    """One blend grid computing in a child process.

    Parameters
    ----------
    scene : Scene, a snapshot (written to a temporary scene file for the child)
    equation : str, one of ``softrender.scene.blend.EQUATIONS``
    cell : (int, int), each cell's size in pixels
    generation : int, the session generation of ``scene``

    Attributes
    ----------
    done : int, cells finished (of :data:`TOTAL`)
    state : str, ``running``, ``done``, ``failed`` or ``cancelled``
    image : (H, W, 4) uint8 or None, the grid, once done
    differing : int or None, cells where software and OpenGL differ by more than 1/255
    error : str or None
    seconds : float, wall time so far (or in all, once finished)
    """

    def __init__(self, scene, equation: str, cell: tuple[int, int], generation: int, python: str | None = None):
        if equation not in EQUATIONS:
            raise ValueError(f"unknown blend equation {equation!r}; valid: {', '.join(EQUATIONS)}")
        self.scene, self.equation, self.cell, self.generation = scene, equation, tuple(cell), generation
        self.key = scene_key(scene)
        self.done, self.state, self.image, self.differing, self.error = 0, "running", None, None, None
        self._t0 = time.monotonic()
        self._t1 = None
        self._dir = Path(tempfile.mkdtemp(prefix="softrender-grid-"))
        scene_path = self._dir / "scene.toml"
        save_scene(scene_for_file(scene, scene_path), scene_path)  # mesh and image paths stay valid
        self.output = self._dir / "grid.png"
        self._stderr = open(self._dir / "stderr.txt", "w+")
        env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, (str(REPO_ROOT),
                                                                          os.environ.get("PYTHONPATH"))))}
        self.proc = subprocess.Popen(
            [python or sys.executable, "-m", "viewer.grid", str(scene_path), "--equation", equation,
             "--cell", f"{self.cell[0]}x{self.cell[1]}", "-o", str(self.output)],
            cwd=REPO_ROOT, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=self._stderr, text=True,
            env=env)
        try:  # below the interface (and its threads inherit it): the window stays responsive
            os.setpriority(os.PRIO_PROCESS, self.proc.pid, 10)
        except (OSError, AttributeError):
            pass
        self._reader = threading.Thread(target=self._read, name="softrender-grid-progress", daemon=True)
        self._reader.start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            words = line.split()
            if len(words) == 3 and words[0] == "progress":
                self.done = int(words[1])
            elif len(words) == 2 and words[0] == "done":
                self.differing = int(words[1])

    @property
    def seconds(self) -> float:
        return (self._t1 or time.monotonic()) - self._t0

    @property
    def fraction(self) -> float:
        return self.done / TOTAL

    def poll(self) -> bool:
        """Take in a finished child (load its PNG, or its error); True on the call that finishes the job."""
        if self.state != "running" or self.proc.poll() is None:
            return False
        self._reader.join(2.0)
        self._t1 = time.monotonic()
        if self.proc.returncode == 0 and self.output.is_file():
            try:
                self.image = load_png(self.output)
                self.state = "done"
                self.done = TOTAL
            except OSError as e:
                self.state, self.error = "failed", f"cannot read {self.output}: {e}"
        else:
            self._stderr.seek(0)
            tail = [ln for ln in self._stderr.read().splitlines() if ln.strip()]
            self.state = "failed"
            self.error = tail[-1] if tail else f"the grid process exited with status {self.proc.returncode}"
        self._cleanup()
        return True

    def cancel(self) -> None:
        """Stop the child (if still running) and forget its files."""
        if self.state == "running":
            self.proc.terminate()
            try:
                self.proc.wait(5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
            self._t1 = time.monotonic()
            self.state = "cancelled"
            self._cleanup()

    def _cleanup(self) -> None:
        try:
            self.proc.stdout.close()
        except OSError:
            pass
        self._stderr.close()
        shutil.rmtree(self._dir, ignore_errors=True)


# -- the child process ------------------------------------------------------------------------------------


def main(argv=None) -> int:
    """``python -m viewer.grid SCENE --equation EQ --cell WxH -o OUT.png``: ``compose_grid`` with progress lines."""
    ap = argparse.ArgumentParser(prog="python -m viewer.grid", description=main.__doc__)
    ap.add_argument("scene")
    ap.add_argument("--equation", choices=tuple(EQUATIONS), default="add")
    ap.add_argument("--cell", default="32x24")
    ap.add_argument("-o", "--output", required=True)
    args = ap.parse_args(argv)
    w, h = (int(v) for v in args.cell.lower().split("x"))

    scene = softrender.load_scene(args.scene)
    count = [0]

    def counted(s):
        # compose_grid renders each cell in software, then with this: one GL render is one cell done
        out = glref.render(s)
        count[0] += 1
        print(f"progress {count[0]} {TOTAL}", flush=True)
        return out

    grid, differing = compose_grid(scene, softrender.render, counted, args.equation, (w, h))
    save_png(args.output, grid)
    print(f"done {differing}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
