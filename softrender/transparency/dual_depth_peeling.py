"""``dual_depth_peeling``: Bavoil and Myers' dual depth peeling (2008), on OpenGL only.

Each pass peels the nearest and the farthest layer left at every pixel
(``glref.oit``), composited with the *over* operator: exact for premultiplied
over. Under any other blend state the front layers cannot be composited
before the layers behind them are in the frame, so glref peels from the back
only, each far layer blended with its object's state (reverse depth
peeling): exact for every state. The software path has no implementation of
its own: it draws the A-buffer, whose image this method must equal.
"""

from __future__ import annotations

from softrender.transparency.common import opaque_first
from softrender.transparency.registry import Method

DUAL_DEPTH_PEELING = Method(
    "dual_depth_peeling", "Bavoil and Myers' dual depth peeling: each pass peels the nearest and the farthest layer "
                          "left; under a state other than premultiplied over it peels from the back only (OpenGL "
                          "only; the software path draws the A-buffer).",
    order=opaque_first, software=None, gl="dual_depth_peeling", stand_in="abuffer",
    order_independent=True, exact=True, blend_states="any")
