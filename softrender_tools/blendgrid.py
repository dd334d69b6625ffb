"""``softrender blendgrid``: every source/destination factor pair on a 3D scene, both paths, one picture.

The scene is rendered 15 x 15 times (rows: source factor, columns:
destination factor, for the chosen equation) in software and with OpenGL.
Each cell shows the software image; its frame is green where the two agree
within the tolerance ``softrender compare`` applies to the scene and red
where they do not, with the pixels beyond it painted magenta. The grid itself is ``softrender.transparency.blendgrid``'s (which
takes the two render functions); this module hands it ``softrender.render``
and ``glref.render``. :func:`describe` (``softrender.scene.blend``) writes
the blend equation out per channel, for the viewer's selected cell.
"""

from __future__ import annotations

import glref
from softrender.pipeline import draw
from softrender.scene.blend import EQUATIONS, describe
from softrender.transparency.blendgrid import BORDER, HEADER, LABEL, cell_scene, compose_grid

__all__ = ["BORDER", "EQUATION_NAMES", "HEADER", "LABEL", "blend_grid", "cell_scene", "describe"]


def blend_grid(scene, equation: str = "add", cell: tuple[int, int] = (96, 72)):
    """The grid image ``(H, W, 4) uint8`` and the number of cells where software and GL differ beyond the
    scene's comparison tolerance."""
    # looked up at call time, so that a caller (the viewer's progress counter, a test) may wrap either
    return compose_grid(scene, draw.render, glref.render, equation, cell)


EQUATION_NAMES = tuple(EQUATIONS)
