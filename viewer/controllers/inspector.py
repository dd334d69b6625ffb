"""The pixel inspector: the pixel under the cursor both ways, and the fragments at the inspected pixel.

The fragment list (:func:`softrender.pipeline.inspect.pixel_fragments`) is
computed as a job on the software worker's thread once the cursor rests on a
pixel for ``INSPECT_REST`` seconds, and again whenever the scene changes;
never while a drag lasts. Nothing here waits: the list shows when the worker
has it.
"""

from __future__ import annotations

import time

from ..compositor import Rect
from ..inspector import fragments_job, probe, read_gl_pixel

INSPECT_REST = 0.25      # seconds the cursor rests on a pixel before its fragments are computed


class Inspector:
    """Fills ``view.inspector`` for one session."""

    def __init__(self, session, view, worker):
        self.session, self.view, self.worker = session, view, worker
        self._rest = None               # ((col, row), since): the pixel the cursor rests on
        self._token = None              # (generation, col, row) last requested
        self._seen = None               # the last JobResult taken in

    def rest_deadline(self) -> float | None:
        """When the cursor will have rested long enough on its pixel (monotonic seconds), if that is still to come."""
        st = self.view.inspector
        if self._rest is None or st.pinned or st.inspect_at == self._rest[0]:
            return None
        return self._rest[1] + INSPECT_REST

    def new_result(self) -> bool:
        r = self.worker.result("fragments")
        return r is not None and r is not self._seen

    def update_pixel(self, gl_fbo, gl_error) -> None:
        v = self.view
        x, y = v.cursor
        p = v.placement_at(x, y)
        if p is None or gl_fbo is None or gl_error:
            v.inspector.pixel = None
            return
        w, h = gl_fbo.size
        at = p.image_pixel(x, y, (w, h))
        if at is None:
            v.inspector.pixel = None
            return
        try:
            gl_px = read_gl_pixel(gl_fbo, at[0], at[1], h)
        except Exception:
            gl_px = None
        soft = v.shown.soft
        if soft is not None and soft.scale != 1.0:
            soft = None  # a reduced frame (while dragging): its pixels are not the image's
        v.inspector.pixel = probe(at[0], at[1], soft, gl_px,
                                  stale=soft is None or soft.generation != v.shown.gl_generation)

    def update_fragments(self, dragging: bool) -> None:
        """Pick the pixel to list (the cursor rested on it), ask the worker for its fragments when it or the
        scene changed, take in a finished list."""
        s, v = self.session, self.view
        st = v.inspector
        now = time.monotonic()
        p = st.pixel
        r = v.grid.window_rect
        if p is not None and r is not None and Rect(*r).contains(*v.cursor):
            p = None  # the cursor is on the grid window, not on the image under it
        if p is not None and not st.pinned:
            at = (p.col, p.row)
            if self._rest is None or self._rest[0] != at:
                self._rest = (at, now)
            elif now - self._rest[1] >= INSPECT_REST and st.inspect_at != at:
                st.inspect_at = at
                st.selected_fragment = 0
        elif p is None:
            self._rest = None
        w, h = v.rendered(s.scene).render.size
        if st.inspect_at is not None and not (0 <= st.inspect_at[0] < w and 0 <= st.inspect_at[1] < h):
            st.inspect_at = None  # the image shrank
        if st.inspect_at is not None and not dragging:  # not while dragging: once it stops
            token = (s.generation, *st.inspect_at)
            if token != self._token:
                self._token = token
                self.worker.submit_job("fragments", token,
                                       lambda sc=v.rendered(s.snapshot()), g=token[0], c=token[1], r=token[2]:
                                       fragments_job(sc, c, r, g))
        r = self.worker.result("fragments")
        if r is not None and r is not self._seen:
            self._seen = r
            if r.error:
                st.fragments_error = f"pixel inspector: {r.error}"
                s.report("error", st.fragments_error)
            else:
                st.fragments, st.fragments_error = r.value, None
                n = len(r.value.steps)
                st.selected_fragment = min(max(st.selected_fragment, 0), max(n - 1, 0))

    def current(self) -> bool:
        """The fragment list (or its error) is that of the pixel under the cursor in the current scene."""
        st = self.view.inspector
        p = st.pixel
        if p is None or st.inspect_at != (p.col, p.row):
            return False
        r = self._seen
        return r is not None and r.token == (self.session.generation, p.col, p.row)
