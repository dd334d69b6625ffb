"""The GLSL twins of the software shaders (package data, no code).

``<name>.glsl`` is the twin of the software shader ``<name>``; ``oit_*.glsl``
are the order-independent transparency passes. ``glref.programs`` reads them
through ``importlib.resources.files("shaders_glsl")``, so they are found in a
clone and in an installed wheel alike.
"""
