"""``linked_list``: per-pixel linked lists in shader storage, on OpenGL only.

Every transparent fragment is appended to its pixel's list; a resolve sorts
each list back to front and blends it over the opaque colour with each draw's
blend state (``glref.oit``): the A-buffer on the GPU, exact, every fragment
kept (no per-pixel limit) under the software A-buffer's cap, past which both
paths stop with the same error. The
software path has no implementation of its own: it draws the A-buffer, whose
image this method must equal.
"""

from __future__ import annotations

from softrender.transparency.common import opaque_first
from softrender.transparency.registry import Method

LINKED_LIST = Method(
    "linked_list", "Per-pixel linked lists in shader storage, sorted and blended in a resolve pass that keeps "
                   "every fragment, under the A-buffer's cap (OpenGL only; the software path draws the A-buffer).",
    order=opaque_first, software=None, gl="linked_list", stand_in="abuffer",
    order_independent=True, exact=True, blend_states="any")
