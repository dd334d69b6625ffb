"""Bad input: broken scene files, disappearing files, out-of-range values; the last good scene stays."""

from __future__ import annotations

import os

import softrender
from viewer.state import Session, builtin_scene, validate


def _bump_mtime(path, by=5):
    st = os.stat(path)
    os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns + by * 1_000_000_000))


def test_broken_file_keeps_the_last_good_scene_and_says_why(small_scene):
    s = Session.open_initial(str(small_scene))
    good = s.snapshot()
    gen = s.generation
    small_scene.write_text("[render]\nsize = [160, 120\n")  # malformed TOML
    _bump_mtime(small_scene)
    assert s.poll_file(now=1e9) is False
    assert s.scene == good and s.generation == gen
    assert s.error is not None and "malformed TOML" in s.error and str(small_scene) in s.error
    # Reported once, not on every poll.
    n = len(s.messages)
    assert s.poll_file(now=2e9) is False and len(s.messages) == n


def test_a_bad_key_is_reported_with_its_name(small_scene):
    s = Session.open_initial(str(small_scene))
    small_scene.write_text(small_scene.read_text().replace('shader = "lambert_phong"', 'shader = "nope"'))
    _bump_mtime(small_scene)
    s.poll_file(now=1e9)
    assert "objects[0].shader" in s.error and "nope" in s.error
    assert s.scene.objects[0].shader == "lambert_phong"


def test_file_that_disappears_and_comes_back(small_scene):
    s = Session.open_initial(str(small_scene))
    text = small_scene.read_text()
    small_scene.unlink()
    assert s.poll_file(now=1e9) is False
    assert "disappeared" in s.error
    assert s.scene.objects[0].shape == "torus"
    small_scene.write_text(text.replace("0.85, 0.55, 0.3", "0.1, 0.2, 0.3"))
    assert s.poll_file(now=2e9) is True
    assert s.scene.objects[0].color == (0.1, 0.2, 0.3)
    assert s.error is None


def test_file_change_reloads(small_scene):
    s = Session.open_initial(str(small_scene))
    gen = s.generation
    small_scene.write_text(small_scene.read_text().replace('cull = "none"', "").replace(
        "[camera]", '[camera]\nfov_y = 30.0'))
    _bump_mtime(small_scene)
    assert s.poll_file(now=1e9) is True
    assert s.scene.camera.fov_y == 30.0 and s.generation > gen


def test_opening_a_broken_or_missing_file_keeps_the_scene(small_scene, tmp_path):
    s = Session.open_initial(str(small_scene))
    good = s.snapshot()
    broken = tmp_path / "broken.toml"
    broken.write_text("[camera]\nfov_y = 200.0\n")
    assert s.open(str(broken)) is False
    assert "camera.fov_y" in s.error and "(0, 180)" in s.error
    assert s.scene == good and s.path == str(small_scene)
    assert s.open(str(tmp_path / "missing.toml")) is False
    assert "no such scene file" in s.error


def test_initial_scene_that_fails_to_load_shows_the_builtin_one(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("nonsense = 1\n")
    s = Session.open_initial(str(bad))
    assert s.scene.objects[0].shape == "torus"
    assert "nonsense" in s.error


def test_param_out_of_range_is_clamped_and_reported(small_scene):
    s = Session.open_initial(str(small_scene))
    assert s.set_shader(0, "blinn_phong")
    p = {q.name: q for q in softrender.get_shader("blinn_phong").params}["shininess"]
    assert s.set_param(0, "shininess", p.max * 10)
    assert s.scene.objects[0].params["shininess"] == p.max
    assert "clamped" in s.last_message.text
    assert s.set_param(0, "shininess", -5)
    assert s.scene.objects[0].params["shininess"] == p.min
    assert not s.set_param(0, "shininess", float("nan"))
    assert s.scene.objects[0].params["shininess"] == p.min
    assert not s.set_param(0, "no_such_param", 1.0)


def test_switching_shader_drops_params_it_does_not_declare(small_scene):
    s = Session.open_initial(str(small_scene))
    s.set_shader(0, "blinn_phong")
    s.set_param(0, "specular", 0.25)
    assert s.set_shader(0, "lambert_phong")
    assert s.scene.objects[0].params == {}
    assert not s.set_shader(0, "no_such_shader")
    assert s.scene.objects[0].shader == "lambert_phong"


def test_invalid_edits_are_rejected(small_scene):
    s = Session.open_initial(str(small_scene))
    good = s.snapshot()
    gen = s.generation
    assert not s.edit(lambda sc: setattr(sc.camera, "near", 0.0), "near")
    assert not s.edit(lambda sc: setattr(sc.render, "cull", "sideways"), "cull")
    assert not s.edit(lambda sc: setattr(sc.camera, "target", sc.camera.eye), "target")
    assert not s.edit(lambda sc: setattr(sc.render, "size", (0, 10)), "size")
    assert s.scene == good and s.generation == gen
    assert "render.size" in s.error
    assert s.edit(lambda sc: setattr(sc.render, "cull", "back"), "cull")
    assert s.scene.render.cull == "back" and s.generation == gen + 1


def test_lights_add_remove_and_limit(small_scene):
    s = Session.open_initial(str(small_scene))
    n = len(s.scene.lights)
    assert s.add_light("point")
    assert len(s.scene.lights) == n + 1 and s.scene.lights[-1].kind == "point"
    assert s.selected_light == n
    assert not s.add_light("laser")
    assert s.remove_light(0) and len(s.scene.lights) == n
    for _ in range(40):  # the renderers' limit, found by the strict reader
        if not s.add_light("directional"):
            break
    assert len(s.scene.lights) < 40
    assert "at most" in s.error


def test_save_round_trip(small_scene, tmp_path):
    s = Session.open_initial(str(small_scene))
    s.set_shader(0, "blinn_phong")
    s.set_param(0, "shininess", 64.0)
    out = tmp_path / "sub" / "saved.toml"
    assert s.save(str(out))
    again = softrender.load_scene(out)
    assert again.objects[0].shader == "blinn_phong" and again.objects[0].params["shininess"] == 64.0
    assert s.path == str(out)
    assert s.poll_file(now=1e9) is False  # our own save is not reloaded


def test_builtin_scene_is_valid():
    validate(builtin_scene())


def test_choice_parameters_must_name_an_option(small_scene):
    from viewer.state import declarations

    with_choice = [(name, d) for name in softrender.SHADERS for d in declarations(name) if hasattr(d, "options")]
    if not with_choice:
        import pytest

        pytest.skip("no registered shader declares a choice")
    shader, decl = with_choice[0]
    s = Session.open_initial(str(small_scene))
    assert s.set_shader(0, shader), s.error
    other = [o for o in decl.options if o != decl.default][0]
    assert s.set_param(0, decl.name, other) and s.scene.objects[0].params[decl.name] == other
    assert not s.set_param(0, decl.name, "no such option")
    assert s.scene.objects[0].params[decl.name] == other and "not one of" in s.error


def test_scene_for_another_folder_keeps_file_paths_valid(tmp_path):
    import dataclasses

    from softrender import Object, Scene
    from viewer.state import scene_for_file

    src = tmp_path / "a" / "scene.toml"
    obj = Object(shape=None, mesh="models/m.obj")
    spec_cls = next((f.type for f in dataclasses.fields(Object) if f.name == "textures"), None)
    scene = Scene(objects=[obj], path=str(src))
    out = scene_for_file(scene, tmp_path / "b" / "c" / "copy.toml")
    assert out.objects[0].mesh == "../../a/models/m.obj"
    assert scene.objects[0].mesh == "models/m.obj"  # the original is untouched
    assert scene_for_file(scene, tmp_path / "a" / "other.toml").objects[0].mesh == "models/m.obj"
    if spec_cls is not None and hasattr(softrender.scene.model, "TextureSpec"):
        tex = softrender.scene.model.TextureSpec(path="tex/t.png")
        scene.objects[0].textures = {"base": tex}
        out = scene_for_file(scene, tmp_path / "b" / "copy.toml")
        assert out.objects[0].textures["base"].path == "../a/tex/t.png"


def _without_blocking(call, fifo):
    """``call()`` on a thread; fails (after unblocking it: a reader of a FIFO waits for a writer) if it is still
    running after 20 s."""
    import threading

    result = []
    worker = threading.Thread(target=lambda: result.append(call()), daemon=True)
    worker.start()
    worker.join(20)
    if worker.is_alive():
        os.close(os.open(fifo, os.O_WRONLY | os.O_NONBLOCK))
        worker.join(5)
        raise AssertionError(f"blocked reading the FIFO {fifo}")
    return result[0]


def test_a_symlink_swapped_to_a_fifo_is_an_error_not_a_hang(small_scene, tmp_path):
    link = tmp_path / "link.toml"
    link.symlink_to(small_scene)
    s = Session.open_initial(str(link))
    good = s.snapshot()
    os.mkfifo(tmp_path / "pipe.toml")
    link.unlink()
    link.symlink_to(tmp_path / "pipe.toml")
    assert _without_blocking(lambda: s.poll_file(now=1e9), tmp_path / "pipe.toml") is False
    assert s.scene == good
    assert s.error is not None and str(link) in s.error and "FIFO" in s.error, s.error
    # pointed back at a regular scene: loaded again
    other = tmp_path / "other.toml"
    other.write_text(small_scene.read_text().replace("0.85, 0.55, 0.3", "0.1, 0.2, 0.3"))
    link.unlink()
    link.symlink_to(other)
    assert s.poll_file(now=2e9) is True
    assert s.scene.objects[0].color == (0.1, 0.2, 0.3) and s.error is None


def test_a_symlink_pointed_at_a_file_of_the_same_time_and_size_reloads(small_scene, tmp_path):
    """The watch is on the file the path resolves to, not on the time and size seen through the name."""
    a, b = tmp_path / "a.toml", tmp_path / "b.toml"
    a.write_text(small_scene.read_text())
    b.write_text(small_scene.read_text().replace("0.85, 0.55, 0.3", "0.15, 0.25, 0.3"))  # same length
    assert a.stat().st_size == b.stat().st_size
    st = a.stat()
    os.utime(b, ns=(st.st_atime_ns, st.st_mtime_ns))
    link = tmp_path / "link.toml"
    link.symlink_to(a)
    s = Session.open_initial(str(link))
    link.unlink()
    link.symlink_to(b)
    assert s.poll_file(now=1e9) is True
    assert s.scene.objects[0].color == (0.15, 0.25, 0.3)


def test_the_scene_reader_checks_the_open_file_not_only_its_name(tmp_path, monkeypatch):
    """A name swapped for a FIFO between the check by name and the open: the open file is checked too, and
    the open does not wait for a writer."""
    from softrender.errors import SceneError
    from softrender.scene import files, toml_io

    os.mkfifo(tmp_path / "pipe.toml")
    monkeypatch.setattr(files, "file_problem", lambda path, limit=0: (None, None))  # the check by name missed it

    def read():
        try:
            toml_io.toml_of_file(tmp_path / "pipe.toml")
        except SceneError as e:
            return str(e)
        return "read as a scene"

    message = _without_blocking(read, tmp_path / "pipe.toml")
    assert "is not a regular file (a FIFO" in message and "pipe.toml" in message, message
