"""Key and mouse bindings: one table that the app dispatches on and the help panel and README show.

Keyboard movement follows the original teaching framework: the same keys move
the camera, the selected object or the selected light, whichever is the
current *target* (``Tab`` cycles camera -> object -> light; ``C``, ``O``, ``L``
pick one). Directions are the camera's own axes, so ``D`` always moves the
target to the right on screen; with ``Shift`` the keys rotate instead.
"""

from __future__ import annotations

TARGETS = ("camera", "object", "light")

# key -> (axis, sign): translation along the camera's axes
MOVE_KEYS = {"W": ("forward", 1), "S": ("forward", -1), "D": ("right", 1), "A": ("right", -1),
             "E": ("up", 1), "Q": ("up", -1)}
# Shift + key -> (axis, sign): rotation about the camera's axes (camera target: look around)
ROTATE_KEYS = {"W": ("pitch", 1), "S": ("pitch", -1), "A": ("yaw", 1), "D": ("yaw", -1),
               "Q": ("roll", 1), "E": ("roll", -1)}
# the image view (viewer.zoom): zoom in / out, one image pixel per window pixel, fit
ZOOM_KEYS = {"EQUAL": "in", "KP_ADD": "in", "MINUS": "out", "KP_SUBTRACT": "out", "0": "1:1", "F": "fit"}
LAYOUT_KEYS = {"1": "side_by_side", "2": "software", "3": "opengl", "4": "wipe", "5": "flip", "6": "difference"}

# (keys, what they do): shown by the help panel, copied into viewer/README.md
HELP = (
    ("left drag", "orbit the camera around its target (on the wipe line: drag the line)"),
    ("right drag", "pan: camera and target slide together"),
    ("wheel", "zoom towards / away from the target"),
    ("middle drag", "pan the images themselves (both halves together; the camera stays)"),
    ("Space + left drag", "pan the images themselves, as the middle drag does"),
    ("Ctrl + wheel", "zoom the images in / out at the cursor (nearest pixels when magnified)"),
    ("+  -", "zoom the images in / out about their centre"),
    ("0", "images at 1:1 (one image pixel per screen pixel)"),
    ("F", "fit: the whole image in its pane, aspect kept"),
    ("left click", "select the object under the cursor (either image)"),
    ("Ctrl + left drag", "move the selected object in the image's plane (it follows the cursor)"),
    ("Ctrl + right drag", "turn the selected object (about the camera's up and right axes)"),
    ("Shift + wheel", "scale the selected object"),
    ("R", "reset the camera to the scene's"),
    ("W A S D", "move the target forward / left / back / right (camera axes)"),
    ("Q E", "move the target down / up"),
    ("Shift + W S / A D / Q E", "rotate the target: pitch / yaw / roll (the camera looks around)"),
    ("Tab", "cycle the target: camera -> object -> light"),
    ("C  O  L", "target the camera / the selected object / the selected light"),
    ("[  ]", "select the previous / next object (or light, when lights are the target)"),
    ("1 .. 6", "layout: side by side, software, OpenGL, wipe, flip, difference"),
    ("Space", "flip layout: show the other image (stops the automatic flip; held, it is the pan modifier)"),
    ("P or F12", "screenshot: window and both images to out/screenshot-*.png"),
    ("Ctrl + D", "duplicate the selected object"),
    ("Delete", "remove the selected object"),
    ("G", "show / hide the overlay: the selected object's outline, the axes, the lights"),
    ("Ctrl + S", "save the scene to its file"),
    ("Ctrl + Z", "undo the last edit (200 steps; a slider or mouse drag is one step)"),
    ("Ctrl + Shift + Z or Ctrl + Y", "redo"),
    ("F5", "reload the scene file (it also reloads by itself when the file changes and has no unsaved edits)"),
    ("F1", "show / hide this help"),
    ("F2", "show / hide the side panel"),
    ("Esc", "quit (with unsaved edits it asks first: Save / Discard / Cancel)"),
)

ALL_KEY_NAMES = tuple(MOVE_KEYS) + tuple(LAYOUT_KEYS) + (
    "TAB", "C", "O", "L", "R", "P", "LEFT_BRACKET", "RIGHT_BRACKET", "SPACE", "F1", "F2", "F5", "F12", "ESCAPE",
    "DELETE", "G") + tuple(ZOOM_KEYS)
