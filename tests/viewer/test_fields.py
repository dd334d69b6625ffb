"""The render-state panel is generic: widgets follow the fields of RenderState and the module's tuples."""

from __future__ import annotations

import sys
import types
from dataclasses import dataclass, field

import softrender
from softrender.scene.model import CULL_MODES, RENDER_MODES
from viewer.fields import specs


def test_render_state_fields():
    by_name = {s.name: s for s in specs(softrender.RenderState())}
    assert by_name["cull"].widget == "choice" and by_name["cull"].choices == CULL_MODES
    assert by_name["mode"].widget == "choice" and by_name["mode"].choices == RENDER_MODES
    assert by_name["size"].widget == "ints" and by_name["size"].length == 2
    assert by_name["clear_color"].widget == "color" and by_name["clear_color"].length == 4


def test_a_new_field_appears_without_viewer_code():
    # A later issue adds fields; the viewer finds their allowed values by naming convention or metadata.
    mod = types.ModuleType("fake_render_state")
    mod.BLEND_EQUATIONS = ("add", "subtract", "max")
    mod.TRANSPARENCY_METHODS = {"none": object(), "depth_peeling": object()}  # a registry: its keys

    @dataclass
    class RenderState:
        blend_equation: str = "add"
        transparency: str = "none"
        line_style: str = field(default="solid", metadata={"choices": ("solid", "dashed")})
        blend_func: tuple = ("one", "zero")
        layers: int = 4
        sorted_: bool = False
        gamma: float = 2.2
        note: str = "free text"

    RenderState.__module__ = mod.__name__
    mod.BLEND_FUNCS = ("one", "zero", "src_alpha")
    sys.modules[mod.__name__] = mod
    try:
        by = {s.name: s for s in specs(RenderState())}
    finally:
        del sys.modules[mod.__name__]
    assert by["blend_equation"].choices == ("add", "subtract", "max")
    assert by["transparency"].choices == ("none", "depth_peeling")
    assert by["line_style"].choices == ("solid", "dashed")
    assert by["blend_func"].widget == "choices" and by["blend_func"].choices == ("one", "zero", "src_alpha")
    assert by["layers"].widget == "int" and by["sorted_"].widget == "bool" and by["gamma"].widget == "float"
    assert by["note"].widget == "text"
