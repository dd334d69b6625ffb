"""The built-in scenes (package data, no code): demo, conformance and benchmark
scenes, documented in ``README.md``, with the images they use in ``textures/``.

Readers find the folder through ``importlib.resources.files("scenes")``, so the
scenes are found in a clone and in an installed wheel alike; a texture path in
a scene is relative to the scene file and so resolves in either place.
"""
