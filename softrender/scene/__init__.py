"""The scene model: plain dataclasses, read from and written to TOML; meshes, images, shapes and their loading; export.

Nothing here renders, and nothing here imports the pipeline, shading or transparency (``tests/test_architecture.py``
checks it). ``model`` holds the dataclasses and the constants values are checked against, ``toml_io`` the strict
TOML reader and the writer, ``mesh`` the triangle record every stage reads, ``shapes`` and ``loaders`` where
triangles come from, ``images`` texture images and their mip chains, ``geometry`` resolves an object to its
meshes, ``blend`` declares the blend state, ``export`` writes meshes to Collada and glTF, ``collada_scene`` writes
and reads whole scenes as Collada (``collada_xml`` parses the XML safely), ``framing`` frames a box with a camera. Checking a scene's names against
the renderers' registries is the step above: ``softrender.resolve``.
"""
