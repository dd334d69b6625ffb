"""The scene model: plain dataclasses, read from and written to TOML; meshes, shapes and their loading; export.

Nothing here renders. ``model`` holds the dataclasses and the TOML reader and writer, ``mesh`` the triangle
record every stage reads, ``shapes`` and ``loaders`` where triangles come from, ``geometry`` resolves an
object to its meshes, ``blend`` declares the blend state, ``export`` writes Collada and glTF.
"""
