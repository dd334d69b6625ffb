"""The interactive viewer: the software render and the OpenGL render of one scene, side by side, live.

``softrender view [SCENE] [--frames N] [--screenshot OUT.png]`` calls
:func:`viewer.app.run`. The modules, each small:

- ``app``: the GLFW window (EGL context, GL 3.3 core), the event loop and the frame, callbacks -> controllers
- ``view``: the view's state as data (``ViewState``)
- ``controllers``: camera, keyboard, renderers, screenshot, inspector, grid, script (one per concern)
- ``state``: the scene under edit, validation, file watching, messages (no GL)
- ``bench``: ``--bench``, the viewer measuring itself
- ``worker``: the software path on a background thread
- ``compositor``: the layouts and the textured quads that show them
- ``camera`` / ``motion``: orbit, pan, zoom, keyboard moves (pure maths)
- ``panels`` / ``fields``: the Dear ImGui panels, the render-state panel generic over ``RenderState``
- ``inspector``: the pixel under the cursor, both ways; the fragments at a pixel and each blend step
- ``blending``: blend-state edits (the scene's, an object's override, presets) for the panel and scripts
- ``grid``: the blend grid in a child process, and its cells <-> factor pairs
- ``keys``: the key table the help panel shows

Importing this package does not import glfw, moderngl or imgui.
"""


def run(scene_path=None, frames=None, screenshot=None, size=None, **kwargs) -> int:
    """Open the viewer; see :func:`viewer.app.run`."""
    from .app import run as _run

    return _run(scene_path, frames=frames, screenshot=screenshot, size=size, **kwargs)
