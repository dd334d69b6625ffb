"""One controller per concern of the viewer; each changes the session and the view state, none draws.

- ``camera``: mouse drags, the wheel and the movement keys -> camera, object and light edits
- ``keyboard``: the key table (:mod:`viewer.keys`) -> the other controllers
- ``renderers``: hands the scene to the software worker and to glref, takes in finished frames, compares them
- ``screenshot``: the window and both images to PNG, the scene they show to TOML
- ``inspector``: the pixel under the cursor, the fragments at the inspected pixel (a worker job)
- ``grid``: the blend grid in a child process, a click on a cell
- ``script``: scripted actions (tests, ``--frames``, the panels' intents) as a table of handlers
"""
