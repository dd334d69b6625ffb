"""glref.oit's pieces: the 24-bit depth, the variants, the layer counts, the linked list's limits."""

from __future__ import annotations

import math
import types

import numpy as np
import pytest

pytestmark = pytest.mark.gl

EPILOGUES = ["peel", "dual", "weighted", "list"]

# N transparent squares facing the camera, one behind the other, over an opaque floor: every
# pixel of the nearest square's inside has exactly N layers.
STACK = """
[render]
size = [96, 72]
cull = "none"
transparency = "depth_peeling"
[render.blend]
src_alpha = "one"
dst_alpha = "one_minus_src_alpha"
[camera]
eye = [0.0, 0.0, 5.0]
target = [0.0, 0.0, 0.0]
up = [0.0, 1.0, 0.0]
[[objects]]
shape = "plane"
shader = "color"
color = [0.9, 0.9, 0.9]
translate = [0.0, 0.0, -3.0]
scale = 8.0
"""


def stack_scene(n: int, **render):
    import dataclasses

    import softrender

    text = STACK + "".join(
        f'[[objects]]\nshape = "plane"\nshader = "color"\ncolor = [{(k % 3 == 0) * 0.9}, {(k % 3 == 1) * 0.9}, '
        f'{(k % 3 == 2) * 0.9}]\nalpha = 0.5\ntranslate = [0.0, 0.0, {-0.4 * k}]\nscale = {1.0 + 0.1 * k}\n'
        for k in range(n))
    scene = softrender.loads_scene(text)
    return dataclasses.replace(scene, render=dataclasses.replace(scene.render, **render))


@pytest.fixture()
def renderer(gl):
    from glref.renderer import GLRenderer

    return GLRenderer()


# ---------------------------------------------------------------------------
# The depth every method compares


def test_depth24_is_the_depth_buffers(gl_context):
    """oit_depth24(gl_FragCoord.z) is bit for bit what the 24-bit depth buffer stores."""
    import moderngl

    from glref.programs import GLSL_DIR

    ctx = gl_context
    common = (GLSL_DIR / "oit_common.glsl").read_text()
    prog = ctx.program(
        vertex_shader="#version 430 core\nin vec3 p;\nvoid main() { gl_Position = vec4(p, 1.0); }",
        fragment_shader="#version 430 core\n" + common
        + "\nlayout(location = 0) out uint z;\nvoid main() { z = oit_depth24(gl_FragCoord.z); }")
    size = (128, 96)
    tris = np.random.default_rng(7).uniform(-1.2, 1.2, (3000, 3, 3)).astype(np.float32)
    vbo = ctx.buffer(tris.tobytes())
    vao = ctx.vertex_array(prog, [(vbo, "3f", "p")])
    color, depth = ctx.texture(size, 1, dtype="u4"), ctx.depth_texture(size)
    fbo = ctx.framebuffer([color], depth)
    try:
        fbo.use()
        fbo.clear(depth=1.0)
        ctx.enable(moderngl.DEPTH_TEST)
        ctx.depth_func = "<"
        vao.render()
        ctx.disable(moderngl.DEPTH_TEST)
        z = np.frombuffer(color.read(), np.uint32).reshape(size[::-1])
        stored = np.rint(np.frombuffer(depth.read(), np.float32).reshape(size[::-1]).astype(np.float64)
                         * 16777215).astype(np.int64)
        covered = stored < 16777215
        assert covered.sum() > 0.9 * covered.size
        assert np.array_equal(z[covered].astype(np.int64), stored[covered])
    finally:
        # The framebuffer stays: moderngl rebinds the bound framebuffer whenever it makes another
        # one, which is an error once the bound one is released.
        for o in (vao, vbo, prog):
            o.release()


# ---------------------------------------------------------------------------
# Variants


@pytest.mark.parametrize("epilogue", EPILOGUES)
def test_every_twin_has_every_variant(epilogue, gl_context):
    from glref.programs import build_variant, variant_sources
    from softrender.shading.shaders import SHADERS

    for name, shader in sorted(SHADERS.items()):
        vertex, fragment = variant_sources(shader, epilogue)
        assert fragment.startswith("#version 430") and vertex.startswith("#version 430")
        assert "void shade_main()" in fragment and "out vec4 frag_color" not in fragment
        assert fragment.count("void main()") == 1  # the epilogue's; the twin's were renamed
        prog = build_variant(gl_context, shader, epilogue)
        assert "alpha" in prog, f"{name}/{epilogue}: the twin's shading was optimised away"
        prog.release()


def test_variant_needs_frag_color(tmp_path):
    from glref.programs import variant_sources

    path = tmp_path / "odd.glsl"
    path.write_text("#version 330 core\n#if defined FRAGMENT_SHADER\nout vec4 colour;\n"
                    "void main() { colour = vec4(1.0); }\n#endif\n")
    with pytest.raises(ValueError, match="frag_color"):
        variant_sources(types.SimpleNamespace(name="odd", glsl_path=path), "peel")


def test_every_gl_fact_names_a_pass_and_every_pass_is_named():
    """glref's passes and the registry's ``gl`` facts agree: no method without its pass, no pass unused."""
    from glref import oit
    from softrender.transparency.registry import IN_ORDER, methods

    named = {m.gl for m in methods().values() if m.gl is not None}
    assert IN_ORDER in named
    assert named - {IN_ORDER} == set(oit.PASSES)


def test_an_in_order_method_has_no_oit_pass(renderer):
    """Handed to glref.oit, a method blended in order is a clear error listing those it draws."""
    import softrender
    from glref import oit

    scene = softrender.Scene(render=softrender.RenderState(size=(8, 8), transparency="sorted"))
    with pytest.raises(ValueError, match="glref.oit has no method 'sorted'; it draws abuffer, depth_peeling, "
                                         "dual_depth_peeling, linked_list, weighted"):
        oit.draw_transparent(renderer, scene, [], [], renderer.framebuffer(8, 8))


def test_blend_table_is_std430():
    from glref.oit import blend_table
    from softrender.scene.blend import BlendState

    item = types.SimpleNamespace(blend=BlendState("constant_color", "one", equation="max", equation_alpha="min",
                                                  color=(0.25, 0.5, 0.75, 1.0)))
    table = blend_table([item, item], [1])
    assert table.dtype.itemsize == 48
    assert list(table[0]["factors"]) == [10, 1, 10, 1]
    assert list(table[0]["equations"][:2]) == [4, 3]
    assert list(table[0]["constant"]) == [0.25, 0.5, 0.75, 1.0]


# ---------------------------------------------------------------------------
# Layer counts: the occlusion query stops the peeling where the layers end


@pytest.mark.parametrize("n", [1, 4, 5])
def test_depth_peeling_stops_after_the_last_layer(n, renderer):
    renderer.render(stack_scene(n))
    assert renderer.last_oit.layers == n
    assert renderer.last_oit.passes == n + 1  # the last one counted no sample


@pytest.mark.parametrize("n", [1, 4, 5])
def test_dual_depth_peeling_peels_two_layers_a_pass(n, renderer):
    renderer.render(stack_scene(n, transparency="dual_depth_peeling"))
    assert renderer.last_oit.layers == math.ceil(n / 2)
    assert renderer.last_oit.passes == math.ceil(n / 2) + 2  # the range pass and the empty one


@pytest.mark.parametrize("method", ["depth_peeling", "dual_depth_peeling"])
def test_peel_layers_limits_the_passes(method, renderer):
    full = renderer.render(stack_scene(5, transparency=method))
    enough = renderer.render(stack_scene(5, transparency=method, peel_layers=5))
    assert np.array_equal(full, enough)
    cut = renderer.render(stack_scene(5, transparency=method, peel_layers=2))
    assert renderer.last_oit.layers == 2
    assert (np.abs(cut.astype(int) - full.astype(int)) > 8).any()


def test_oit_leaves_the_opaque_depth(renderer):
    """Transparent fragments write no depth: the frame's depth is the opaque objects' afterwards."""
    import dataclasses

    def depth():  # GLRenderer.read_depth reads 3 components of the depth attachment
        fbo = renderer.framebuffer(*scene.render.size)
        return np.frombuffer(fbo.read(attachment=-1, components=1, dtype="f4", alignment=1), np.float32).copy()

    scene = stack_scene(3, transparency="none")
    renderer.render(dataclasses.replace(scene, objects=scene.objects[:1]))
    opaque = depth()
    assert (opaque < 1).all()
    for method in ("depth_peeling", "dual_depth_peeling", "linked_list", "weighted"):
        renderer.render(dataclasses.replace(scene, render=dataclasses.replace(scene.render, transparency=method)))
        assert np.array_equal(depth(), opaque), method


# ---------------------------------------------------------------------------
# The linked list's limits


def test_linked_list_counts_its_nodes(renderer):
    renderer.render(stack_scene(3, transparency="linked_list"))
    stats = renderer.last_oit
    assert stats.method == "linked_list" and stats.passes == 1
    # three squares, each one pixel wider a step back: at least 3 times the nearest one's pixels
    assert stats.fragments > 3 * 0.05 * 96 * 72 and stats.fragments <= stats.capacity


def test_over_the_cap_both_paths_stop_with_the_same_error(renderer, monkeypatch):
    """The node buffer's cap is the software A-buffer's: over it, both paths refuse the frame in one sentence."""
    import softrender
    from softrender import SceneError
    from softrender.transparency import common

    renderer.render(stack_scene(4, transparency="linked_list"))
    needed = renderer.last_oit.fragments
    monkeypatch.setattr(common, "ABUFFER_CAP", needed - 1)
    from glref.renderer import GLRenderer

    fresh = GLRenderer(renderer.ctx)
    messages = []
    for render in (fresh.render, softrender.render):
        with pytest.raises(SceneError, match=f"makes {needed} transparent fragments, more than the A-buffer's "
                                             f"cap of {needed - 1}") as e:
            render(stack_scene(4, transparency="abuffer"))
        messages.append(str(e.value))
    assert messages[0] == messages[1]
    monkeypatch.setattr(common, "ABUFFER_CAP", needed)
    fresh.render(stack_scene(4, transparency="linked_list"))
    assert fresh.last_oit.fragments == needed


def test_linked_list_grows_to_the_frame(renderer, monkeypatch):
    from glref import oit

    image = renderer.render(stack_scene(5, transparency="linked_list"))
    needed = renderer.last_oit.fragments
    monkeypatch.setattr(oit, "LIST_INITIAL_PER_PIXEL", 0.1)  # far too small: the frame is drawn again
    from glref.renderer import GLRenderer

    fresh = GLRenderer(renderer.ctx)
    assert np.array_equal(fresh.render(stack_scene(5, transparency="linked_list")), image)
    assert fresh.last_oit.passes == 2 and fresh.last_oit.capacity >= needed


def deep_scene(n: int, transparency: str = "linked_list"):
    """``n`` faint squares (alpha 0.03) in front of the floor: the farthest six red, the others blue."""
    import softrender

    text = STACK.replace('transparency = "depth_peeling"', f'transparency = "{transparency}"') + "".join(
        f'[[objects]]\nshape = "plane"\nshader = "color"\ncolor = {[0.9, 0.0, 0.1] if k < 6 else [0.0, 0.2, 0.9]}\n'
        f'alpha = 0.03\ntranslate = [0.0, 0.0, {-2.9 + 2.9 * k / n}]\nscale = 1.5\n' for k in range(n))
    return softrender.loads_scene(text)


def test_linked_list_keeps_every_fragment_of_a_deep_pixel(renderer):
    """70 layers at a pixel (more than the 64 the resolve once kept): GL blends them all, as the software does."""
    import dataclasses

    import softrender

    scene = deep_scene(70)
    gl_image = renderer.render(scene)
    soft = softrender.render(scene)
    assert np.abs(gl_image.astype(int) - soft.astype(int)).max() <= 1
    # dropping the six farthest layers shows: the nearest 64 alone are another image
    near = dataclasses.replace(scene, objects=scene.objects[:1] + scene.objects[7:])
    assert np.abs(softrender.render(near).astype(int) - soft.astype(int)).max() > 2


# ---------------------------------------------------------------------------
# Weighted blended OIT: the weights themselves


@pytest.mark.parametrize("distance", [1.5, 5.0, 12.0])
def test_weighted_weights_are_equation_7(distance, renderer):
    """sum(a w) in the accumulation is a * softrender.pipeline.merge.weight for one plane at a known distance."""
    import softrender
    from glref import oit
    from softrender.pipeline.merge import weight

    scene = softrender.loads_scene(f"""
[render]
size = [32, 24]
transparency = "weighted"
[camera]
eye = [0.0, 0.0, 5.0]
target = [0.0, 0.0, 0.0]
up = [0.0, 1.0, 0.0]
near = 0.5
far = 40.0
[[objects]]
shape = "plane"
shader = "color"
alpha = 0.6
translate = [0.0, 0.0, {5.0 - distance}]
scale = 20.0
""")
    renderer.render(scene)
    accum = np.frombuffer(oit._res(renderer).targets["weighted"]["accum"].read(), np.float32).reshape(24, 32, 4)
    n, f = 0.5, 40.0
    z_window = ((f + n) / (f - n) - 2 * f * n / ((f - n) * distance) + 1) / 2
    expected = 0.6 * weight(z_window, 0.6, n, f)
    assert accum[..., 3] == pytest.approx(expected, rel=1e-4)
    assert accum[..., :3] == pytest.approx(0.8 * expected, rel=1e-4)  # c a w, c the default 0.8 grey
