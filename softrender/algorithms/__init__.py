"""The registered algorithms of every variation point (see ``softrender.algorithms.variants``).

One import per algorithm module; each module registers itself. Within a
point, the first imported is the default.
"""

from . import line_bresenham  # noqa: F401  (line: the default)
from . import line_dda  # noqa: F401
from . import line_wu  # noqa: F401
from . import line_diamond  # noqa: F401
from . import fill_barycentric  # noqa: F401  (fill: the default)
from . import fill_scanline  # noqa: F401
from . import clip_sutherland_hodgman  # noqa: F401  (clip: the default)
from . import clip_sutherland_hodgman_recursive  # noqa: F401
from . import clip_weiler_atherton  # noqa: F401
from . import cull_signed_area  # noqa: F401  (cull: the default)
from . import cull_normal_dot_eye  # noqa: F401
