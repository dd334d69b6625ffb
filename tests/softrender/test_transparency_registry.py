"""The transparency registry: every method's facts hold together, and a new method is one registration.

What the facts claim about images (exact methods equal the A-buffer, approximate ones do not) is checked
against renders in ``tests/test_transparency.py``; that glref has a pass for every ``gl`` fact, in
``tests/glref/test_oit.py``.
"""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace

import numpy as np
import pytest
from support import SCENES

import softrender
from softrender.transparency import registry
from softrender.transparency.methods import METHODS
from softrender.transparency.registry import BLEND_STATES, IN_ORDER, gl_of, register_method, software_of

ORDER = ["none", "ordered", "sorted", "abuffer", "bsp", "depth_peeling", "dual_depth_peeling", "linked_list",
         "weighted"]


def test_the_methods_are_listed_in_their_registration_order():
    """The order messages and menus list them in (``methods.py``), whatever module was imported first."""
    assert list(METHODS) == ORDER
    assert registry.methods() is METHODS


@pytest.mark.parametrize("name", ORDER)
def test_each_path_draws_a_method_itself_or_through_a_stand_in_that_does(name):
    m = METHODS[name]
    assert m.blend_states in BLEND_STATES and m.summary.endswith(".")
    if m.software is None or m.gl is None:
        stand_in = METHODS[m.stand_in]
        # the stand-in draws the missing path itself (no chains), and is exact where the method is
        assert (stand_in.software if m.software is None else stand_in.gl) is not None
        assert stand_in.exact >= m.exact and stand_in.order_independent == m.order_independent
    else:
        assert m.stand_in is None
    assert callable(software_of(m)) and isinstance(gl_of(m), str)
    # an order-independent method is drawn by a pass of its own on GL, the others by GL blending in order
    assert (gl_of(m) != IN_ORDER) == m.order_independent
    assert not m.exact or m.order_independent, "an order of whole draws cannot be exact on every scene"
    assert m.blends == (name != "none")


def fake_draws(opaque_flags):
    mesh = SimpleNamespace(positions=np.zeros((3, 3), np.float32))
    return [SimpleNamespace(opaque=o, object_index=i, mesh=mesh, model=np.eye(4, dtype=np.float32))
            for i, o in enumerate(opaque_flags)]


@pytest.mark.parametrize("name", ORDER)
def test_an_order_independent_method_draws_the_opaque_draws_first(name):
    m = METHODS[name]
    flags = [False, True, False, True, True, False]
    scene = softrender.Scene(objects=[softrender.Object(shape="cube") for _ in flags])
    order = m.order(scene, fake_draws(flags))
    assert sorted(order) == list(range(len(flags)))
    if m.order_independent:
        assert [flags[i] for i in order] == [True, True, True, False, False, False]
        assert [i for i in order if flags[i]] == [1, 3, 4]  # the opaque ones in submission order


def test_a_second_method_of_the_same_name_and_bad_facts_are_refused():
    with pytest.raises(ValueError, match="already registered"):
        register_method(METHODS["ordered"])
    with pytest.raises(ValueError, match="blend_states must be one of any, over, none"):
        dataclasses.replace(METHODS["ordered"], name="x", blend_states="additive")
    with pytest.raises(ValueError, match="needs a stand_in"):
        dataclasses.replace(METHODS["ordered"], name="x", software=None)
    with pytest.raises(KeyError, match="unknown transparency method 'x'; valid: none, ordered, sorted"):
        registry.get_method("x")


def reversed_order(scene, draws):
    """Opaque draws in submission order, then the transparent ones last to first."""
    opaque = [i for i, d in enumerate(draws) if d.opaque]
    return opaque + [i for i, d in reversed(list(enumerate(draws))) if not d.opaque]


@pytest.fixture()
def reversed_method():
    """A method that no module of the project knows: registered for the test, then taken out again."""
    ordered = METHODS["ordered"]
    method = dataclasses.replace(ordered, name="reversed", summary="The transparent draws last to first.",
                                 order=reversed_order)
    register_method(method)
    try:
        yield method
    finally:
        del registry._METHODS["reversed"]


def scene_pair():
    """transparency_intersecting with the method ``reversed``, and the same picture as ``ordered``: its
    transparent objects written in the file last to first."""
    text = (SCENES / "transparency_intersecting.toml").read_text().replace('"abuffer"', '"reversed"')
    scene = softrender.loads_scene(text)
    scene = scene.with_size(96, 72)
    opaque = [o for o in scene.objects if o.alpha == 1.0]
    clear = [o for o in scene.objects if o.alpha < 1.0]
    assert len(opaque) == 1 and len(clear) == 4
    same = dataclasses.replace(scene, render=dataclasses.replace(scene.render, transparency="ordered"),
                               objects=opaque + clear[::-1])
    return scene, same


def test_a_new_method_is_one_registration(reversed_method):
    """The scene reader accepts it and the software path draws it by its facts alone."""
    scene, same = scene_pair()
    image = softrender.render(scene)
    assert np.array_equal(image, softrender.render(same))
    assert not np.array_equal(image, softrender.render(dataclasses.replace(same, objects=scene.objects)))


@pytest.mark.gl
def test_a_new_method_is_one_registration_on_gl_too(reversed_method, gl):
    scene, same = scene_pair()
    assert np.array_equal(gl.render(scene), gl.render(same))


def test_the_viewer_tooltip_states_the_facts():
    text = METHODS["dual_depth_peeling"].describe().splitlines()
    assert text == [METHODS["dual_depth_peeling"].summary, "order-independent: yes", "exact: yes",
                    "blend states: any", "software: as abuffer", "OpenGL: dual_depth_peeling pass"]
