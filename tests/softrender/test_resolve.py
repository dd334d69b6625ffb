"""Reading a scene (the file alone) and resolving it (the registries and files) are two steps.

``tests/softrender/test_scene.py`` checks every message through ``load_scene``,
both steps together; here, what each step alone does.
"""

from __future__ import annotations

import pytest

from softrender.algorithms import variants
from softrender.errors import SceneError
from softrender.resolve import loads_scene, resolve_scene
from softrender.scene.model import TextureSpec
from softrender.scene.toml_io import dumps_scene, read_scene_text

NAMES_ONLY_REGISTRIES_KNOW = """\
[render]
transparency = "no_such_method"
[render.variants]
line = "no_such_line"
[[objects]]
shape = "no_such_shape"
shader = "no_such_shader"
alpha_mode = "no_such_mode"
[objects.params]
no_such_param = [1, 2]
[objects.textures]
no_such_slot = 3
"""


def test_reading_checks_the_file_alone():
    """Names that only the registries know pass the read step as the file gave them; a type error does not."""
    scene = read_scene_text(NAMES_ONLY_REGISTRIES_KNOW, "x.toml")
    assert scene.render.transparency == "no_such_method"
    assert scene.render.variants == {"line": "no_such_line"}
    obj = scene.objects[0]
    assert (obj.shape, obj.shader, obj.alpha_mode) == ("no_such_shape", "no_such_shader", "no_such_mode")
    assert obj.params == {"no_such_param": [1, 2]} and obj.textures == {"no_such_slot": 3}
    with pytest.raises(SceneError, match=r"^x.toml: objects\[0\].alpha: must be in \[0, 1\], got 2$"):
        read_scene_text('[[objects]]\nshape = "cube"\nalpha = 2\n', "x.toml")


@pytest.mark.parametrize("fix, message, ending", [
    ({}, "render.transparency: must be one of 'none', 'ordered'", ", got 'no_such_method'"),
    # line names from the registry: a course handout keeps one line algorithm, whichever it is
    ({"transparency": "ordered"}, f"render.variants.line: must be one of '{variants.names('line')[0]}'",
     ", got 'no_such_line'"),
    ({"transparency": "ordered", "line": variants.default("line")}, "objects[0].shape: unknown shape 'no_such_shape' (valid shapes:",
     ")"),
])
def test_resolving_names_the_key_the_registries_reject(fix, message, ending):
    text = NAMES_ONLY_REGISTRIES_KNOW
    for old, new in (("no_such_method", fix.get("transparency")), ("no_such_line", fix.get("line"))):
        text = text.replace(old, new) if new else text
    scene = read_scene_text(text, "x.toml")
    with pytest.raises(SceneError) as e:
        resolve_scene(scene)
    assert str(e.value).startswith(f"x.toml: {message}") and str(e.value).endswith(ending), str(e.value)
    with pytest.raises(SceneError) as again:  # load = read + resolve: the same message
        loads_scene(text, "x.toml")
    assert str(again.value) == str(e.value)


def test_resolving_types_the_shader_values_and_is_idempotent():
    text = """\
[[objects]]
shape = "plane"
shader = "blinn_phong"
alpha_mode = "view_angle"
[objects.params]
shininess = 8
"""
    scene = read_scene_text(text)
    assert scene.objects[0].params == {"shininess": 8}  # as the file gave it, an integer
    resolved = resolve_scene(scene)
    assert isinstance(resolved.objects[0].params["shininess"], float)  # resolved: the declared parameter's float
    assert dumps_scene(resolve_scene(resolved)) == dumps_scene(resolved) == dumps_scene(loads_scene(text))


def test_texture_slots_resolve_to_specs(tmp_path):
    from PIL import Image

    Image.new("RGB", (2, 2)).save(tmp_path / "t.png")
    text = '[[objects]]\nshape = "plane"\nshader = "texture"\n[objects.textures]\nbase = "t.png"\n'
    (tmp_path / "s.toml").write_text(text)
    scene = resolve_scene(read_scene_text(text, str(tmp_path / "s.toml")))
    assert scene.objects[0].textures == {"base": TextureSpec(path="t.png")}
    assert resolve_scene(scene).objects[0].textures == {"base": TextureSpec(path="t.png")}
