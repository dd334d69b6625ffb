"""Every shader has a GLSL twin with the same uniform names."""

from __future__ import annotations

import pytest

from glref.programs import GLSL_DIR, build_program
from softrender.shading.shaders import SHADERS

pytestmark = pytest.mark.gl


@pytest.mark.parametrize("name", sorted(SHADERS))
def test_twin_exists_and_declares_the_params(name, gl_context):
    shader = SHADERS[name]
    assert (GLSL_DIR / f"{name}.glsl").exists()
    prog = build_program(gl_context, shader)
    members = set(prog)
    for p in shader.params:
        assert p.name in members, f"{name}.glsl lacks the uniform {p.name}"
    assert {"model", "view_proj", "base_color", "alpha"} <= members
    lit = name != "color"
    assert ("light_count" in members) == lit
    prog.release()
