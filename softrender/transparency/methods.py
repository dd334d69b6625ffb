"""The transparency methods, one module each: importing this module registers them all, in this order.

A method is one module in ``softrender/transparency/`` that builds its
:class:`~softrender.transparency.registry.Method` (its facts and its two
implementations), plus one registration below; the order of the
registrations is the order the names are listed in (messages, menus,
``scenes/README.md``). Each module's docstring states its algorithm:
``ordered`` (``none`` and ``ordered``), ``sorting`` (``sorted``),
``abuffer``, ``bsp``, ``depth_peeling``, ``dual_depth_peeling``,
``linked_list`` and ``weighted``.
"""

from __future__ import annotations

from softrender.transparency import (
    abuffer,
    bsp,
    depth_peeling,
    dual_depth_peeling,
    linked_list,
    ordered,
    registry,
    sorting,
    weighted,
)
from softrender.transparency.registry import get_method, register_method

__all__ = ["METHODS", "get_method", "register_method"]

register_method(ordered.NONE)
register_method(ordered.ORDERED)
register_method(sorting.SORTED)
register_method(abuffer.ABUFFER)
register_method(bsp.BSP)
register_method(depth_peeling.DEPTH_PEELING)
register_method(dual_depth_peeling.DUAL_DEPTH_PEELING)
register_method(linked_list.LINKED_LIST)
register_method(weighted.WEIGHTED)

METHODS = registry._METHODS  # every method by name, in the order above (what the scene reader checks against)
