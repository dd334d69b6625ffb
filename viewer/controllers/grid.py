"""The blend grid seen from the interface: start it in a child process, follow it, a click on a cell.

See :mod:`viewer.grid` for the child process and the cells <-> factor pairs.
"""

from __future__ import annotations

from .. import grid as bgrid


class GridController:
    """Fills ``view.grid`` for one session; the grid image goes to the compositor's "grid" texture."""

    def __init__(self, session, view, compositor):
        self.session, self.view, self.compositor = session, view, compositor
        self._progress = None

    @property
    def running(self) -> bool:
        job = self.view.grid.job
        return job is not None and job.state == "running"

    def start(self, equation: str | None = None, cell=None) -> None:
        """Compute the blend grid of the current scene in a child process (cancelling one still running)."""
        g, s = self.view.grid, self.session
        if g.job is not None:
            g.job.cancel()
        g.equation = equation or g.equation
        g.cell = tuple(cell) if cell else g.cell
        try:
            g.job = bgrid.GridJob(s.snapshot(), g.equation, g.cell, s.generation)
        except (OSError, ValueError, TypeError) as e:
            g.job = None
            s.report("error", f"blend grid: {e}")
            return
        g.show = True
        s.report("info", f"blend grid: computing 225 cells of {g.cell[0]} x {g.cell[1]} ({g.equation}) on both paths")

    def cancel(self) -> None:
        if self.running:
            self.view.grid.job.cancel()
            self.session.report("info", "blend grid cancelled")

    def progress(self):
        """What the grid's panels show of the running job (changes when a cell finishes)."""
        job = self.view.grid.job
        return None if job is None else (job.state, job.done)

    def update(self) -> None:
        g = self.view.grid
        job = g.job
        if job is None or not job.poll():
            return
        if job.state == "done":
            g.done = job
            g.texture = self.compositor.upload("grid", job.image)
            self.session.report("info", f"blend grid: {job.differing} of 225 cells differ between software and "
                                        f"OpenGL by more than 1/255 ({job.seconds:.1f} s)")
        else:
            self.session.report("error", f"blend grid failed: {job.error}")

    def click(self, x: float, y: float) -> bool:
        """A click at grid-image pixel ``(x, y)``: set the scene's blend state to that cell's factor pair."""
        g, s = self.view.grid.done, self.session
        if g is None:
            s.report("warning", "no blend grid yet: compute one first")
            return False
        ij = bgrid.cell_at(x, y, g.cell)
        if ij is None:
            return False
        src, dst = bgrid.pair(*ij)
        notes = []

        def change(sc):
            notes[:] = bgrid.select_cell(sc, src, dst, g.equation)
        ok = s.edit(change, f"blend grid cell {src} / {dst}")
        if ok:
            s.report("info", f"blend: src {src}, dst {dst}, {g.equation}" + "".join(f"; {n}" for n in notes))
        return ok
