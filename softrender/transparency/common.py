"""What the transparency methods share: the orders that need no tree, and the stream of transparent fragments."""

from __future__ import annotations

import numpy as np

from softrender.budget import ENV, FRAGMENT_BYTES, memory_budget, size_text
from softrender.errors import SceneError
from softrender.pipeline.draw import batch, rasterize_stream, shade
from softrender.pipeline.fragment import scatter_rows
from softrender.pipeline.merge import BLEND, WRITE_DEPTH
from softrender.pipeline.rasterize import TooManyFragments
from softrender.transparency.registry import get_method

ABUFFER_CAP = 20_000_000  # fragments: about 1 GB of lists and shaded colours


# ---------------------------------------------------------------------------
# Orders


def submission_order(scene, draws) -> list[int]:
    return list(range(len(draws)))


def opaque_first(scene, draws) -> list[int]:
    """Opaque draws first, then the transparent ones, each in submission order."""
    return [i for i, d in enumerate(draws) if d.opaque] + [i for i, d in enumerate(draws) if not d.opaque]


def eye_distance(scene, draw) -> float:
    """Distance from the eye to the centre of a draw's mesh bounding box, in world space."""
    lo, hi = draw.mesh.positions.min(axis=0), draw.mesh.positions.max(axis=0)
    centre = draw.model.astype(np.float64) @ np.append((lo + hi) / 2.0, 1.0)
    return float(np.linalg.norm(centre[:3] - np.asarray(scene.camera.eye, np.float64)))


# ---------------------------------------------------------------------------
# The transparent fragments and the draws' blend states


def transparent_fragments(scene, draws, order, fb, bound=None, cap=None, budgeted=False):
    """Rasterize and shade the draws ``order``: the batch, the fragment stream and its float RGBA.

    More than ``cap`` fragments (default :data:`ABUFFER_CAP`) is a :class:`SceneError` saying how many;
    ``budgeted``: the cap is the memory budget's (``softrender.budget.fragment_cap``), and the message says so.
    """
    b = batch(draws, order, scene.render.mode == "line")
    cap = ABUFFER_CAP if cap is None else cap
    if bound is None:
        bound = fb.depth
    try:
        frags = rasterize_stream(scene, b, bound, cap)
    except TooManyFragments as e:
        if budgeted:
            raise SceneError(f"{scene.render.transparency}: the scene makes {e.count} transparent fragments, about "
                             f"{size_text(e.count * FRAGMENT_BYTES)}; the memory budget of "
                             f"{size_text(memory_budget())} holds {cap} beside the frame (set {ENV} or "
                             f"--memory-budget to change it)", scene.path, "render.transparency") from None
        raise SceneError(f"{scene.render.transparency}: the scene makes {e.count} transparent fragments, more than "
                         f"the A-buffer's cap of {cap}", scene.path, "render.transparency") from None
    rgba = None
    for rows, colors in shade(draws, b, None, frags.tri, frags.b1, frags.b2, frags.pixel, fb.depth.shape[1],
                              coverage=frags.coverage, lines=scene.render.mode == "line"):
        if len(rows) == len(frags):  # one draw has them all, in order
            rgba = np.ascontiguousarray(colors, np.float32)
        else:
            if rgba is None:
                rgba = np.empty((len(frags), 4), np.float32)
            scatter_rows(rgba, rows, colors)
    if rgba is None:
        rgba = np.empty((0, 4), np.float32)
    return b, frags, rgba


def draw_states(scene, draws):
    """codes (D, 6), constant (D, 4) and flags (D,) for every draw of the frame."""
    n = len(draws)
    codes = np.zeros((n, 6), np.int64)
    constant = np.zeros((n, 4), np.float32)
    flags = np.zeros(n, np.int64)
    blending = get_method(scene.render.transparency).blends
    depth_test, depth_write = scene.render.depth_test, scene.render.depth_write
    for i, d in enumerate(draws):
        c, k = d.blend.codes()
        codes[i], constant[i] = c, k
        blended = blending and not d.opaque
        flags[i] = (BLEND if blended else 0) | (WRITE_DEPTH if depth_test and (depth_write or not blended) else 0)
    return codes, constant, flags
