"""The viewer's controllers and panels without a window: the script table, the keys, a drag, the ranges."""

from __future__ import annotations

import dataclasses
import types

import pytest

import softrender
from softrender.scene.model import CAMERA_RANGES
from viewer.compositor import Rect, place
from viewer.controllers import keyboard, script
from viewer.controllers.camera import CameraController
from viewer.fields import specs, widget_range
from viewer.keys import ALL_KEY_NAMES
from viewer.state import Session
from viewer.view import ViewState


def _app(scene=None):
    """The parts of an App that the controllers use, without a window."""
    s = Session(scene or softrender.Scene(objects=[softrender.Object(shape="torus")]).with_size(64, 48))
    v = ViewState()
    v.placements = place("side_by_side", Rect(0, 0, 400, 300), s.scene.render.size, False)
    app = types.SimpleNamespace(session=s, view=v, camera=CameraController(s, v))
    app.set_layout = lambda name: setattr(v, "layout", name)
    return app


def test_every_action_has_a_handler():
    assert script.ACTIONS == tuple(script.HANDLERS)
    for name in ("drag", "key", "layout", "shader", "param", "set", "screenshot", "blend", "grid", "dump",
                 "wait_fragments", "scroll_sidebar"):
        assert callable(script.HANDLERS[name])
    app = _app()
    script.run_action(app, ["no_such_action", 1])
    assert "unknown script action 'no_such_action'" in app.session.messages[-1].text


def test_every_key_has_a_handler():
    assert set(ALL_KEY_NAMES) == set(keyboard.KEY_HANDLERS)


def test_a_drag_is_one_camera_edit_however_many_motion_events():
    from viewer import camera as cam

    app = _app()
    before = app.session.scene.camera
    gen = app.session.generation
    script.run_action(app, ["drag", "left", 40, -20, 8])  # eight motion events
    assert app.session.generation == gen  # collected, not yet applied
    app.camera.apply_drag()
    assert app.session.generation == gen + 1
    expected = cam.orbit_drag(before, 40, -20)
    assert app.session.scene.camera.eye == pytest.approx(expected.eye)


def test_keys_and_view_state():
    app = _app()
    keyboard.press(app, "4")
    assert app.view.layout == "wipe"
    keyboard.press(app, "TAB")
    assert app.view.target == "object"
    keyboard.press(app, "F2")
    assert app.view.show_sidebar is False
    script.run_action(app, ["split", 0.3])
    assert app.view.split == 0.3


def test_camera_widget_ranges_are_the_readers():
    cam_specs = {s.name: s for s in specs(softrender.Scene().camera)}
    fov = cam_specs["fov_y"]
    lo, hi, lo_open, hi_open = CAMERA_RANGES["fov_y"]
    assert (fov.min, fov.max, fov.lo_open, fov.hi_open) == (lo, hi, lo_open, hi_open)
    wlo, whi = widget_range(fov, 1e-4)
    for v in (wlo, whi):  # the widget's extremes are values the reader accepts ...
        softrender.loads_scene(f"[camera]\nfov_y = {v!r}\n")
    for v in (lo, hi):  # ... and the declared open bounds are not
        with pytest.raises(softrender.SceneError, match="camera.fov_y"):
            softrender.loads_scene(f"[camera]\nfov_y = {v!r}\n")
    near = cam_specs["near"]
    assert widget_range(near, 1e-4) == (1e-4, None)


def test_panels_keep_no_module_level_state():
    import viewer.panels as panels

    # the only containers at module level are constant tables (the panels' state lives in view.panel)
    mutable = {n for n, v in vars(panels).items() if not n.startswith("__") and isinstance(v, (dict, list, set))}
    assert mutable <= {"LEVEL_COLORS", "LAYOUT_LABELS"}, mutable
    assert all(not dataclasses.is_dataclass(v) or isinstance(v, type) for v in vars(panels).values())
