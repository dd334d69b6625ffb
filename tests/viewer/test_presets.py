"""Blend presets say what they do: the active state by name, presets for the transparent objects, and why
"additive" turns an opaque scene white."""

from __future__ import annotations

import json
from dataclasses import replace

import softrender
from softrender.resolve import loads_scene
from softrender.scene.blend import BlendState
from viewer import blending
from viewer.state import Session

SCENE = """
[render]
size = [64, 48]
clear_color = [0.95, 0.95, 0.95, 1.0]
transparency = "ordered"

[camera]
eye = [0.0, -3.4, 1.2]
target = [0.0, 0.0, 0.0]
up = [0.0, 0.0, 1.0]

[[objects]]
name = "solid"
shape = "torus"
shader = "lambert_phong"
color = [0.85, 0.55, 0.3]

[[objects]]
name = "glass"
shape = "sphere"
shader = "lambert_phong"
color = [0.3, 0.5, 0.9]
alpha = 0.4
translate = [0.0, -1.0, 0.0]
scale = [0.5, 0.5, 0.5]
"""


def test_every_preset_is_named_back_and_a_custom_state_is_not():
    for name in blending.PRESETS:
        b = replace(BlendState(color=(0.1, 0.2, 0.3, 0.4)), **blending.preset_values(name))
        assert blending.preset_name(b) == name
    assert blending.preset_name(BlendState()) == "over (non-premultiplied)"  # the default state
    # separate alpha factors equal to the colour's are the same state
    assert blending.preset_name(BlendState(src="src_alpha", dst="one", src_alpha="src_alpha",
                                           dst_alpha="one")) == "additive"
    assert blending.preset_name(BlendState(src="one", dst="zero")) is None
    assert blending.preset_name(BlendState(src="src_alpha", dst="one", equation="subtract")) is None


def test_a_preset_is_the_whole_state():
    s = Session(loads_scene(SCENE))
    assert blending.apply_preset(s, "scene", "darken (min)")
    assert blending.apply_preset(s, "scene", "additive")
    assert s.scene.render.blend.equation == "add"  # not darken's min, left over
    assert blending.preset_name(s.scene.render.blend) == "additive"


def test_presets_for_the_transparent_objects_leave_the_opaque_ones_alone():
    s = Session(loads_scene(SCENE))
    assert blending.transparent_objects(s.scene) == [1]
    assert blending.apply_preset(s, "transparent", "additive")
    solid, glass = s.scene.objects
    assert solid.blend is None and blending.preset_name(glass.blend) == "additive"
    assert blending.preset_name(s.scene.render.blend) == "over (non-premultiplied)"
    assert s.undo_depth == 1 and "1 transparent object" in s.messages[-1].text
    before = softrender.render(loads_scene(SCENE))
    after = softrender.render(s.scene)
    solid_only = loads_scene(SCENE)
    solid_only.objects[1].visible = False
    # pixels where only the torus is: the same as before
    mask = (softrender.render(solid_only)[..., :3] != before[0, 0, :3]).any(axis=2)
    glass_only = loads_scene(SCENE)
    glass_only.objects[0].visible = False
    mask &= ~(softrender.render(glass_only)[..., :3] != before[0, 0, :3]).any(axis=2)
    assert mask.sum() > 50 and (after[mask] == before[mask]).all()
    # with no transparent object, it says so and changes nothing
    s2 = Session(loads_scene(SCENE.replace("alpha = 0.4", "alpha = 1.0")))
    assert not blending.apply_preset(s2, "transparent", "additive") and s2.undo_depth == 0
    assert "no transparent objects" in s2.error


def test_additive_on_opaque_objects_explains_the_white_image():
    s = Session(loads_scene(SCENE.replace("alpha = 0.4", "alpha = 1.0")))
    assert blending.opaque_note(s.scene, "scene") is None  # "over": an opaque object shows its own colour
    before = softrender.render(s.scene)
    assert blending.apply_preset(s, "scene", "additive")
    note = blending.opaque_note(s.scene, "scene")
    assert "every object here is opaque" in note and "white" in note
    after = softrender.render(s.scene)
    covered = (before[..., :3] != before[0, 0, :3]).any(axis=2)
    # what the note says: S + D over a light background clips to white
    assert covered.sum() > 100 and (after[covered][:, :3] >= 250).mean() > 0.9
    assert blending.apply_preset(s, "scene", "lighten (max)")
    assert "max(S, D)" in blending.opaque_note(s.scene, "scene")
    assert blending.apply_preset(s, "scene", "multiply")
    assert "dst_color x S" in blending.opaque_note(s.scene, "scene")
    # an override on a transparent object says nothing about opaque ones
    t = Session(loads_scene(SCENE))
    blending.set_override(t, 1, True)
    blending.apply_preset(t, 1, "additive")
    assert blending.opaque_note(t.scene, 1) is None


def test_the_blend_panel_in_the_window(tmp_path, viewer_runner):
    """The panel's presets by name after each preset, from the panel's functions, in the real window."""
    scene = tmp_path / "p.toml"
    scene.write_text(SCENE)
    d = lambda name: ["dump", str(tmp_path / f"{name}.json")]
    script = [["expand_panels"], d("start"), ["blend_preset", "transparent", "additive"], ["wait", 2], d("transparent"),
              ["blend_preset", "scene", "multiply"], ["wait", 2], d("scene"),
              ["scroll_sidebar", -1], ["wait", 2]]
    out = tmp_path / "shot.png"
    proc = viewer_runner(scene, script=script, frames=2, screenshot=out, timeout=400)
    assert proc.returncode == 0, f"viewer failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}"
    assert "internal error" not in proc.stderr and "Traceback" not in proc.stderr, proc.stderr
    assert "OpenGL render failed" not in proc.stderr, proc.stderr  # glBlendColor in the window's own context
    blend = lambda name: json.loads((tmp_path / f"{name}.json").read_text())["blend"]
    assert blend("start")["presets"] == ["over (non-premultiplied)"] * 2 and blend("start")["scene_note"] is None
    t = blend("transparent")
    assert t["presets"] == ["over (non-premultiplied)", "additive"] and t["scene_note"] is None
    sc = blend("scene")
    assert sc["scene_preset"] == "multiply" and sc["presets"] == ["multiply", "additive"]
    assert "1 opaque object(s) blend with it too" in sc["scene_note"]
