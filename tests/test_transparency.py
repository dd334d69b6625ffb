"""The transparency methods against each other, on both paths, on the three transparency scenes.

The exact methods (software ``abuffer`` and ``depth_peeling``; OpenGL
``depth_peeling``, ``dual_depth_peeling`` and ``linked_list``) must give the
software A-buffer's image within ``TOLERANCE`` = 2/255 per channel on at
least ``WITHIN`` = 99.9 % of the covered pixels (covered: different from the
clear colour in either image). The scenes blend with the over operator and
premultiplied alpha (``src_alpha = "one"``), so that the four channels are
comparable for the over-only methods too. ``weighted`` is approximate: its
two paths must agree within the same figures, and its error against the
A-buffer is reported (``record_property`` and stdout), not asserted.

On a failure the soft/gl/diff PNGs go to ``test-output/<test name>/``.
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
import pytest
from support import SCENES, assert_matches_gl, dump_images

from softrender.transparency.methods import METHODS

TOLERANCE = 2      # per channel, in 1/255
WITHIN = 0.999     # of the covered pixels

SCENE_NAMES = ["helix", "intersecting", "layers"]

# The registry's facts decide what is checked: each path's own implementation of an exact method against the
# software A-buffer, a method drawn through a stand-in against the stand-in, an approximate one shown to differ.
SOFT_EXACT = [m.name for m in METHODS.values() if m.exact and m.software is not None and m.name != "abuffer"]
GL_EXACT = [m.name for m in METHODS.values() if m.exact and m.gl is not None]
SOFT_STAND_INS = [(m.name, m.stand_in) for m in METHODS.values() if m.software is None]
GL_STAND_INS = [(m.name, m.stand_in) for m in METHODS.values() if m.gl is None]
APPROXIMATE = [m.name for m in METHODS.values() if not m.exact]


def with_render(scene, **changes):
    return dataclasses.replace(scene, render=dataclasses.replace(scene.render, **changes))


@functools.lru_cache(maxsize=None)
def load(name: str):
    import softrender

    return softrender.load_scene(SCENES / f"transparency_{name}.toml")


@functools.lru_cache(maxsize=None)
def soft_image(name: str, method: str, peel_layers: int = 0) -> np.ndarray:
    import softrender

    img = softrender.render(with_render(load(name), transparency=method, peel_layers=peel_layers))
    img.setflags(write=False)
    return img


def gl_image(name: str, method: str, peel_layers: int = 0) -> np.ndarray:
    import glref

    return glref.render(with_render(load(name), transparency=method, peel_layers=peel_layers))


def agreement(a: np.ndarray, b: np.ndarray, scene) -> tuple[float, int, int]:
    """(fraction of covered pixels within TOLERANCE, max channel difference, covered pixels)."""
    from softrender.compare import coverage
    from softrender.pipeline.framebuffer import to_unorm8

    clear = to_unorm8(scene.render.clear_color)
    covered = coverage(a, clear) | coverage(b, clear)
    diff = np.abs(a.astype(np.int16) - b.astype(np.int16)).max(axis=2)
    n = int(covered.sum())
    return float((diff[covered] <= TOLERANCE).sum() / max(n, 1)), int(diff.max()), n


def assert_agree(test: str, a, b, scene, what: str):
    within, max_diff, covered = agreement(a, b, scene)
    assert covered > 1000, f"{what}: only {covered} covered pixels; the scene proves nothing"
    if within < WITHIN:
        folder = dump_images(test, a, b, scene)
        pytest.fail(f"{what}: {100 * within:.3f}% of {covered} covered pixels within {TOLERANCE}/255 "
                    f"(need {100 * WITHIN:.1f}%), max diff {max_diff}/255; images in {folder}", pytrace=False)
    return within, max_diff


# ---------------------------------------------------------------------------
# The exact methods


def test_the_registry_facts_give_the_methods_checked_here():
    assert SOFT_EXACT == ["depth_peeling"]
    assert GL_EXACT == ["depth_peeling", "dual_depth_peeling", "linked_list"]
    assert SOFT_STAND_INS == [("dual_depth_peeling", "abuffer"), ("linked_list", "abuffer")]
    assert GL_STAND_INS == [("abuffer", "linked_list")]


@pytest.mark.parametrize("method", SOFT_EXACT)
@pytest.mark.parametrize("name", SCENE_NAMES)
def test_soft_exact_method_equals_abuffer(name, method, record_property):
    within, max_diff = assert_agree(f"transparency-{name}-soft-{method}", soft_image(name, "abuffer"),
                                    soft_image(name, method), load(name), f"software {method}")
    record_property("within", within)
    record_property("max_diff", max_diff)


@pytest.mark.parametrize("method, stand_in", SOFT_STAND_INS)
def test_soft_draws_a_gl_only_method_as_its_stand_in(method, stand_in):
    assert np.array_equal(soft_image("intersecting", method), soft_image("intersecting", stand_in))


@pytest.mark.parametrize("method", APPROXIMATE)
def test_an_approximate_method_is_not_the_exact_image(method):
    """On intersecting objects no order of whole objects is right, and weighted is an average: each method the
    registry calls approximate differs from the A-buffer beyond the tolerance the exact methods keep."""
    within, max_diff, _ = agreement(soft_image("intersecting", "abuffer"), soft_image("intersecting", method),
                                    load("intersecting"))
    assert within < WITHIN and max_diff > TOLERANCE


@pytest.mark.gl
@pytest.mark.parametrize("method", GL_EXACT)
@pytest.mark.parametrize("name", SCENE_NAMES)
def test_gl_exact_method_equals_soft_abuffer(name, method, gl, record_property):
    within, max_diff = assert_agree(f"transparency-{name}-gl-{method}", soft_image(name, "abuffer"),
                                    gl_image(name, method), load(name), f"GL {method} against software abuffer")
    record_property("within", within)
    record_property("max_diff", max_diff)


@pytest.mark.gl
@pytest.mark.parametrize("method, stand_in", GL_STAND_INS)
@pytest.mark.parametrize("name", SCENE_NAMES)
def test_gl_draws_a_soft_only_method_as_its_stand_in(name, method, stand_in, gl):
    assert np.array_equal(gl_image(name, method), gl_image(name, stand_in))


@pytest.mark.gl
def test_gl_peeling_used_many_layers(gl):
    """The helix really is a many-layer scene: depth peeling needed more than 8 layers."""
    from glref.renderer import GLRenderer

    r = GLRenderer()
    r.render(with_render(load("helix"), transparency="depth_peeling"))
    assert r.last_oit.layers >= 8
    assert r.last_oit.passes == r.last_oit.layers + 1  # the last pass found nothing


# ---------------------------------------------------------------------------
# Weighted blended OIT: both paths agree, its error is reported


@pytest.mark.gl
@pytest.mark.parametrize("name", SCENE_NAMES)
def test_weighted_soft_equals_gl_and_reports_its_error(name, gl, record_property, capsys):
    soft = soft_image(name, "weighted")
    assert_agree(f"transparency-{name}-weighted", soft, gl_image(name, "weighted"), load(name), "weighted")
    exact = soft_image(name, "abuffer")
    within, max_diff, covered = agreement(exact, soft, load(name))
    diff = np.abs(exact.astype(np.int16) - soft.astype(np.int16)).max(axis=2)
    mean = float(diff.mean())
    record_property("weighted_within_2_of_exact", within)
    record_property("weighted_max_diff_to_exact", max_diff)
    record_property("weighted_mean_diff_to_exact", mean)
    with capsys.disabled():
        print(f"\n  weighted vs abuffer on {name}: {100 * within:.2f}% of {covered} covered pixels within "
              f"{TOLERANCE}/255, max diff {max_diff}/255, mean {mean:.2f}/255 (approximate, not asserted)")
    # only that it is an approximation of the right image, not a different picture
    assert 0 < max_diff and mean < 16


# ---------------------------------------------------------------------------
# Ordered methods, peel_layers, determinism


@pytest.mark.gl
@pytest.mark.parametrize("method", ["ordered", "sorted"])
@pytest.mark.parametrize("name", SCENE_NAMES)
def test_ordered_methods_match_gl(name, method, gl):
    assert_matches_gl(with_render(load(name), transparency=method), f"transparency-{name}-{method}",
                      soft=soft_image(name, method))


def test_order_dependent_methods_differ_from_abuffer():
    """ordered blends in submission order: on intersecting objects it must not be the A-buffer's image."""
    within, _, _ = agreement(soft_image("intersecting", "ordered"), soft_image("intersecting", "abuffer"),
                             load("intersecting"))
    assert within < 0.9


def visibly_different(a, b) -> float:
    """Fraction of pixels more than 8/255 apart."""
    return float((np.abs(a.astype(np.int16) - b.astype(np.int16)).max(axis=2) > 8).mean())


def test_soft_one_peel_layer_differs_from_all():
    assert visibly_different(soft_image("helix", "depth_peeling", 1), soft_image("helix", "depth_peeling")) > 0.05


@pytest.mark.gl
@pytest.mark.parametrize("method", ["depth_peeling", "dual_depth_peeling"])
def test_gl_one_peel_layer_differs_from_all(method, gl):
    assert visibly_different(gl_image("helix", method, 1), gl_image("helix", method)) > 0.05


@pytest.mark.gl
def test_gl_one_peel_layer_is_the_softwares(gl):
    """peel_layers = 1 is the same truncated image on both paths (the farthest layer only: peeling runs from
    the back)."""
    assert_agree("transparency-helix-peel1", soft_image("helix", "depth_peeling", 1),
                 gl_image("helix", "depth_peeling", 1), load("helix"), "depth_peeling with one layer")


@pytest.mark.gl
@pytest.mark.parametrize("method", ["depth_peeling", "dual_depth_peeling", "linked_list", "weighted"])
def test_gl_deterministic(method, gl):
    """The same frame twice, bit for bit (the linked lists fill in whatever order the atomics give)."""
    first = gl_image("intersecting", method)
    assert np.array_equal(first, gl_image("intersecting", method))


@pytest.mark.parametrize("method", ["abuffer", "depth_peeling", "weighted"])
def test_soft_deterministic_for_any_thread_count(method):
    import numba

    import softrender

    scene = with_render(load("intersecting"), transparency=method)
    before = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one = softrender.render(scene)
    finally:
        numba.set_num_threads(before)
    assert np.array_equal(one, softrender.render(scene))
    assert np.array_equal(one, soft_image("intersecting", method))


# ---------------------------------------------------------------------------
# Raster state: culling, polygon mode, depth test


@pytest.mark.gl
@pytest.mark.parametrize("method", GL_EXACT)
@pytest.mark.parametrize("state", [{"cull": "front"}, {"depth_test": False}], ids=["cull_front", "no_depth_test"])
def test_gl_exact_methods_honour_raster_state(state, method, gl):
    """Culled faces are not layers; without the depth test the opaque objects are sorted in with the
    transparent ones, as in software (drawing the cube first, untested, and the transparent objects
    over it would put the torus behind it in front of it)."""
    import softrender

    scene = with_render(load("intersecting"), **state)
    soft = softrender.render(with_render(scene, transparency="abuffer"))
    if "cull" in state:
        plain = soft_image("intersecting", "abuffer")
        assert visibly_different(soft, plain) > 0.01, "culling changes nothing here: the test proves nothing"
    assert_agree(f"transparency-intersecting-{'-'.join(state)}-{method}", soft,
                 gl_image_of(with_render(scene, transparency=method)), scene, f"GL {method} with {state}")


@pytest.mark.gl
@pytest.mark.parametrize("method", GL_EXACT)
def test_gl_exact_methods_draw_lines_in_line_mode(method, gl):
    """mode = "line": the layers are the edges; compared as line scenes are (coverage within one pixel)."""
    import softrender
    from softrender.compare import compare_images

    scene = with_render(load("layers"), mode="line")
    soft = softrender.render(with_render(scene, transparency="abuffer"))
    image = gl_image_of(with_render(scene, transparency=method))
    result = compare_images(soft, image, scene)
    if not result.passed:
        folder = dump_images(f"transparency-layers-line-{method}", soft, image, scene)
        pytest.fail(f"{method} in line mode: {result.summary()}; images in {folder}", pytrace=False)
    assert visibly_different(image, gl_image("layers", method)) > 0.1  # not the filled image


def gl_image_of(scene):
    import glref

    return glref.render(scene)


# ---------------------------------------------------------------------------
# Every blend state: each exact method against sorted drawing, OpenGL's own

BLEND_SCENE = """
[render]
size = [32, 32]
clear_color = [0.3, 0.55, 0.8, 0.4]
transparency = "sorted"
[camera]
eye = [0.0, 0.0, 4.0]
target = [0.0, 0.0, 0.0]
up = [0.0, 1.0, 0.0]
[[objects]]
shape = "plane"
shader = "color"
color = [0.35, 0.2, 0.6]
translate = [0.6, 0.0, -1.0]
scale = [1.2, 3.0, 1.0]
[[objects]]
shape = "plane"
shader = "color"
color = [0.9, 0.3, 0.15]
alpha = 0.45
translate = [-0.2, -0.2, -0.4]
scale = 0.9
[[objects]]
shape = "plane"
shader = "color"
color = [0.2, 0.8, 0.35]
alpha = 0.7
translate = [0.15, 0.1, 0.0]
scale = 0.9
[[objects]]
shape = "plane"
shader = "color"
color = [0.25, 0.4, 0.95]
alpha = 0.6
translate = [0.0, 0.3, 0.4]
scale = 0.8
[objects.blend]
src = "one_minus_dst_color"
dst = "src_alpha"
equation = "reverse_subtract"
color = [0.7, 0.2, 0.5, 0.35]
"""
OWN_EXACT_SOFT = ["abuffer"] + SOFT_EXACT  # the A-buffer itself too: against sorted drawing


@functools.lru_cache(maxsize=None)
def blend_scene():
    """An opaque quad over a two-toned clear colour and three transparent quads, the nearest with its own blend
    state: where they overlap, three layers deep, each blended in sorted order over what is behind."""
    import softrender

    return softrender.loads_scene(BLEND_SCENE)


def with_scene_blend(**state):
    from softrender.scene.blend import BlendState

    return with_render(blend_scene(), blend=BlendState(color=(0.2, 0.4, 0.6, 0.8), **state))


def exact_method_differences(scene) -> list[str]:
    """Each exact method on each path against that path's sorted drawing of ``scene`` (the same fragments, blended
    in sorted order): those beyond 1/255. Across the paths the fragments themselves may be 1/255 apart, which
    factors such as ``dst_color`` amplify: that is ``compare``'s business, not the methods'."""
    import glref
    import softrender

    bad = []
    for path, render, names in (("soft", softrender.render, OWN_EXACT_SOFT), ("gl", glref.render, GL_EXACT)):
        reference = render(with_render(scene, transparency="sorted")).astype(int)
        for method in names:
            d = int(np.abs(render(with_render(scene, transparency=method)).astype(int) - reference).max())
            if d > 1:
                bad.append(f"{path} {method}: {d}/255")
    return bad


def test_blend_scene_has_three_layers_and_its_own_state():
    """The check can fail: three transparent layers overlap and the per-object state changes the image."""
    import softrender
    from softrender.pipeline.drawlist import draw_list as draw_items

    scene = with_scene_blend(src="one", dst="one")
    assert sum(not d.opaque for d in draw_items(scene)) >= 3  # under one/one the alpha-1 quad blends too
    img = softrender.render(with_render(scene, transparency="abuffer"))
    alike = dataclasses.replace(scene, objects=scene.objects[:3] + [dataclasses.replace(scene.objects[3], blend=None)])
    assert np.abs(img.astype(int) - softrender.render(with_render(alike, transparency="abuffer")).astype(int)).max() > 20
    # additive is not over: an exact method that composited "over" would show
    over = softrender.render(with_render(with_scene_blend(), transparency="abuffer"))
    assert np.abs(img.astype(int) - over.astype(int)).max() > 20


@pytest.mark.gl
@pytest.mark.parametrize("src", ["zero", "one", "src_color", "one_minus_src_color", "dst_color", "one_minus_dst_color",
                                 "src_alpha", "one_minus_src_alpha", "dst_alpha", "one_minus_dst_alpha",
                                 "constant_color", "one_minus_constant_color", "constant_alpha",
                                 "one_minus_constant_alpha", "src_alpha_saturate"])
def test_exact_methods_equal_sorted_for_every_factor_pair(src, gl):
    from softrender.scene.blend import FACTORS

    bad = [f"{src}/{dst}: {b}" for dst in FACTORS for b in exact_method_differences(with_scene_blend(src=src, dst=dst))]
    assert not bad, f"{len(bad)} beyond 1/255: {bad[:8]}"


@pytest.mark.gl
@pytest.mark.parametrize("equation", ["subtract", "reverse_subtract", "min", "max"])
def test_exact_methods_equal_sorted_for_every_equation(equation, gl):
    bad = []
    for src, dst in (("src_alpha", "one"), ("dst_color", "one_minus_src_alpha"), ("one", "one_minus_dst_color"),
                     ("constant_color", "src_alpha_saturate")):
        bad += [f"{src}/{dst}: {b}" for b in exact_method_differences(with_scene_blend(src=src, dst=dst,
                                                                                       equation=equation))]
    assert not bad, bad[:8]


@pytest.mark.gl
def test_exact_methods_equal_sorted_for_separate_states(gl):
    from softrender.scene.blend import EQUATIONS, FACTORS

    rng = np.random.default_rng(4)
    names, equations = list(FACTORS), list(EQUATIONS)
    bad = []
    for _ in range(12):
        s, d, sa, da = (names[i] for i in rng.integers(0, len(names), 4))
        e, ea = (equations[i] for i in rng.integers(0, len(equations), 2))
        bad += [f"{s},{d},{sa},{da},{e},{ea}: {b}" for b in exact_method_differences(
            with_scene_blend(src=s, dst=d, src_alpha=sa, dst_alpha=da, equation=e, equation_alpha=ea))]
    assert not bad, bad[:8]


@pytest.mark.gl
def test_sorted_drawing_agrees_across_the_paths_for_dst_color_factors(gl):
    """Software and OpenGL ``sorted`` drawing of the blend scene within 1/255 for every factor pair with
    ``dst_color`` or ``one_minus_dst_color``. Its clear colour has a channel on an exact unorm8 tie (0.3 * 255 =
    76.5): GL stores 76 (ties to even); a software clear of 77 (half up) was then doubled by ``dst_color`` into
    2-3/255 on 17 of these 56 pairs (55 of all 225 pairs, through the chains of layers)."""
    import glref
    import softrender
    from softrender.scene.blend import FACTORS

    bad = []
    for src in FACTORS:
        for dst in FACTORS:
            if not {"dst_color", "one_minus_dst_color"} & {src, dst}:
                continue
            scene = with_render(with_scene_blend(src=src, dst=dst), transparency="sorted")
            d = int(np.abs(softrender.render(scene).astype(int) - glref.render(scene).astype(int)).max())
            if d > 1:
                bad.append(f"{src}/{dst}: {d}/255")
    assert not bad, f"{len(bad)} beyond 1/255: {bad[:8]}"


@pytest.mark.gl
def test_unorm8_ties_round_to_even_as_opengl_stores_them(gl):
    """A clear colour and an opaque flat colour whose channels fall on ties (0.3 -> 76.5, 0.7 -> 178.5,
    0.5 -> 127.5): the software image equals OpenGL's exactly, clear and fragment alike."""
    import glref
    import softrender
    from softrender.pipeline.framebuffer import to_unorm8

    scene = softrender.loads_scene("""
[render]
size = [16, 16]
clear_color = [0.3, 0.7, 0.5, 0.9]
[camera]
eye = [0.0, 0.0, 4.0]
target = [0.0, 0.0, 0.0]
up = [0.0, 1.0, 0.0]
[[objects]]
shape = "plane"
shader = "color"
color = [0.7, 0.5, 0.3]
scale = 0.8
""")
    soft, ref = softrender.render(scene), glref.render(scene)
    assert ref[0, 0].tolist() == [76, 178, 128, 230] == to_unorm8(scene.render.clear_color).tolist()
    assert ref[8, 8].tolist() == [178, 128, 76, 255]
    assert np.array_equal(soft, ref)
