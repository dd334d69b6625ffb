"""Transparency: the methods, one module each, and their registry of facts.

``registry`` holds the :class:`~softrender.transparency.registry.Method` record and the lookup;
``methods`` registers every method in order; ``common`` holds what they share (the simple orders,
the transparent fragment stream, the draws' blend states). One module per method: ``ordered``
(``none`` and ``ordered``), ``sorting`` (``sorted``), ``abuffer``, ``bsp`` (with the BSP trees that
order triangles back to front), ``depth_peeling``, ``dual_depth_peeling``, ``linked_list`` and
``weighted``.
"""
