"""The image view: zoom and pan of the images themselves (not of the camera), one view for every pane.

The view is two values of :class:`viewer.view.ViewState`: ``zoom`` (window
pixels per image pixel; None: *fit*, the whole image in its pane, aspect
kept) and ``center`` (the image point, in image pixels, at the pane's centre;
None: the image's centre). :func:`viewer.compositor.place` turns them into
placements; every pane uses the same two values, so side by side both halves
always show the same part of the image at the same size.

Zoom steps go along :data:`ZOOM_STEPS` (whole zooms above 1, so that the
pixels are exact k x k blocks); zooming at a window point keeps the image
point under it where it is (the mouse wheel), zooming from the keys keeps
the pane's centre. Panning moves the image with the mouse: ``center`` moves
by the drag over the scale. Changing any of these is a change of the view
state only: no scene edit, no undo step, no new render.
"""

from __future__ import annotations

import bisect

ZOOM_STEPS = (1 / 16, 1 / 8, 1 / 4, 1 / 3, 1 / 2, 2 / 3, 1.0, 2.0, 3.0, 4.0, 6.0, 8.0, 12.0, 16.0, 24.0, 32.0, 48.0,
              64.0)


def step_zoom(scale: float, steps: int) -> float:
    """The zoom ``steps`` places up (positive) or down the ladder from ``scale`` (which may lie between rungs)."""
    if steps > 0:
        i = bisect.bisect_right(ZOOM_STEPS, scale * (1 + 1e-9)) - 1 + steps
    else:
        i = bisect.bisect_left(ZOOM_STEPS, scale * (1 - 1e-9)) + steps
    return ZOOM_STEPS[min(max(i, 0), len(ZOOM_STEPS) - 1)]


def _first(view):
    return view.placements[0] if view.placements else None


def current(view) -> tuple[float, tuple[float, float]] | None:
    """``(scale, center)`` the images are shown at now (fit resolved), or None before the first frame.

    A set zoom and centre are the view's own (exact, and current between two frames: several drag motions
    in one frame add up); fit's come from the last frame's placement.
    """
    p = _first(view)
    if p is None or p.pane is None:
        return None
    if view.zoom is not None:
        return float(view.zoom), tuple(view.center) if view.center is not None else (p.size[0] / 2, p.size[1] / 2)
    cx = (p.pane.x + p.pane.w / 2 - p.origin[0]) / p.scale
    cy = (p.pane.y + p.pane.h / 2 - p.origin[1]) / p.scale
    return p.scale, (cx, cy)


def set_zoom(view, scale: float, at: tuple[float, float] | None = None) -> None:
    """Show the images at ``scale``, keeping the image point under window point ``at`` (default: the pane's
    centre) where it is."""
    now = current(view)
    scale = float(scale)
    if now is None:
        view.zoom, view.center = scale, None
        return
    s, (cx, cy) = now
    p = next((q for q in view.placements if at is not None and q.pane.contains(*at)), view.placements[0])
    mx, my = p.pane.x + p.pane.w / 2, p.pane.y + p.pane.h / 2
    ax, ay = at if at is not None and p.pane.contains(*at) else (mx, my)
    # the image point under (ax, ay): q = c + (a - m) / s; it stays there: c' = q - (a - m) / s'
    qx, qy = cx + (ax - mx) / s, cy + (ay - my) / s
    view.zoom = scale
    view.center = (qx - (ax - mx) / scale, qy - (ay - my) / scale)


def zoom_by(view, steps: int, at: tuple[float, float] | None = None) -> None:
    """Zoom ``steps`` rungs of :data:`ZOOM_STEPS` in (positive) or out, about window point ``at``."""
    now = current(view)
    s = now[0] if now is not None else (view.zoom or 1.0)
    set_zoom(view, step_zoom(s, int(steps)), at)


def fit(view) -> None:
    """The whole image in its pane, centred."""
    view.zoom, view.center = None, None


def one_to_one(view) -> None:
    """One image pixel per window pixel, about the pane's centre."""
    set_zoom(view, 1.0)


def pan(view, dx: float, dy: float) -> None:
    """Move the images by ``(dx, dy)`` window pixels (a drag); from fit this fixes the zoom at the fit scale."""
    now = current(view)
    if now is None:
        return
    s, (cx, cy) = now
    view.zoom = s
    view.center = (cx - dx / s, cy - dy / s)
