"""Order-independent transparency on OpenGL: the transparent draws of a frame over its opaque colour and depth.

``GLRenderer.draw`` draws the opaque items, then hands the transparent ones
(in the method's drawing order) to :func:`draw_transparent`, which draws them
over the colour and depth already in the frame's framebuffer. Every method
computes a fragment's colour with the object's own GLSL twin: a *variant*
keeps the twin's fragment code as ``shade_main()`` and appends an epilogue,
``shaders_glsl/oit_<name>.glsl`` (``glref.programs.build_variant``).

All methods compare a fragment's depth as the 24-bit integer the depth buffer
would hold (``oit_depth24`` in ``oit_common.glsl``, bit-exact with llvmpipe's
depth buffer) and keep it only if it is strictly in front of the opaque depth,
which they read from a copy of the frame's depth buffer, as the software path
does (``softrender.transparency.methods``).

``depth_peeling`` (Everitt 2001), run from the back (reverse depth peeling)
    One pass per layer: a fragment takes part if its depth is strictly in
    front of the previous layer's (an R32F target the previous pass wrote;
    the opaque depth bounds the first) and of the opaque depth; the depth
    test ``GREATER`` keeps the farthest. The pass writes the layer's colour,
    depth and blend state (an index into the frame's distinct states). The
    layer then goes into the frame with one full-screen pass per blend state,
    each drawing only its pixels with that state's own GL blending: the
    layers arrive back to front, each fragment blended by OpenGL's blend
    stage with its object's state, exactly what sorted drawing does, for any
    blend state. ``peel_layers`` passes (the farthest layers) or, with 0,
    until an occlusion query counts no sample. This is
    ``softrender.transparency.depth_peeling.draw_depth_peeling``, pass for pass.
``dual_depth_peeling`` (Bavoil and Myers 2008)
    A first pass finds each pixel's depth range (RG32F ``(-near, far)``, MAX
    blending); each later pass peels the nearest layer under a front
    accumulation and the farthest over a back accumulation (both RGBA32F,
    premultiplied, per-buffer blend functions), and writes the range left
    inside to the other range target (ping-pong). ``peel_layers`` counts these
    passes (each peels up to two layers); 0 runs until the occlusion query
    counts nothing. The final pass blends ``front + (1 - front.a) back`` over
    the frame with ``ONE, ONE_MINUS_SRC_ALPHA``. That composes exactly one
    blend state, premultiplied over (colour ``src_alpha,
    one_minus_src_alpha``, alpha ``one, one_minus_src_alpha``, both added);
    a frame with any other state peels from the back only, each pass's far
    layer blended with its object's own state, which is reverse depth
    peeling (``stats.fallback``): exact for every state. Equal depths on the front layer are
    composited in submission order, the earlier in front (the A-buffer puts
    the later in front): the only place it can differ from the exact result.
``weighted`` (McGuire and Bavoil 2013)
    ``sum (c a w, a w)`` in RGBA32F (``ONE, ONE``) and the revealage
    ``prod (1 - a)`` in R32F (``ZERO, ONE_MINUS_SRC_COLOR``), with equation
    (7) weights exactly as ``softrender.pipeline.merge.weight``; a full-screen pass
    blends ``(sum c a w / max(sum a w, 1e-5), revealage)`` with
    ``ONE_MINUS_SRC_ALPHA, SRC_ALPHA`` (colour) and ``ZERO, ONE`` (alpha):
    ``softrender.pipeline.merge.weighted_resolve``.
``linked_list`` (and ``abuffer``, which OpenGL draws this way)
    Per-pixel linked lists (OpenGL 4.3 shader storage): a head per pixel
    (cleared to 0xFFFFFFFF), an atomic node counter and a node buffer
    (colour, 24-bit depth, draw, primitive, next; 32 bytes). A full-screen
    resolve gathers each whole list (no per-pixel limit, as the software
    A-buffer has none), sorts it back to front (equal depths in submission order, the
    earlier first) and blends each fragment over the opaque colour with its
    own draw's blend state in llvmpipe's RGBA8 integer arithmetic
    (``softrender.pipeline.merge.blend_into``), writing the result with blending off;
    so any blend state works. The node buffer grows to what a frame needs, up
    to the software A-buffer's cap
    (``softrender.transparency.common.ABUFFER_CAP`` fragments, read at call
    time); a frame that needs more stops with the software path's error, word
    for word (:class:`softrender.SceneError`, the count and the cap): both
    paths keep the same fragments or refuse the same frame.

The scene's raster state holds in every geometry pass (culling, polygon mode
``line``). With ``depth_test = false`` the software path sends every draw,
opaque ones included, through the method (nothing was depth tested before);
so does this module: the frame is cleared again and all items are drawn by
the method, the opaque ones as layers of alpha 1.

After a frame, ``renderer.last_oit`` holds an :class:`OITStats`: how many
passes and layers a peeling method used, how many list nodes, and so on.

GL resources: texture units 0 and 1 (the shaders' own textures start at
``softrender.shading.materials.TEXTURE_UNIT0`` = 4), image unit 0, shader storage
bindings 0 to 4; the targets are made once per renderer and frame size.
The linked-list resolve is a compute shader: as a full-screen fragment pass
its list loops came out wrong on llvmpipe (Mesa 22.3) in the blocks the
clipped full-screen triangle's two halves share (``oit_list_resolve.glsl``).
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import numpy as np

from softrender.errors import SceneError
from softrender.scene.blend import GL_EQUATIONS, GL_FACTORS

from .programs import GLSL_DIR, preprocess

LIST_INITIAL_PER_PIXEL = 4    # nodes per pixel the node buffer starts with; it grows to what a frame needs
NODE_BYTES = 32
MAX_PASSES = 4096             # a safety net for peel_layers = 0; every pass peels something or stops
_NO_RANGE = -1.0e9            # oit_dual.glsl's OIT_NONE: the cleared depth range
_NOTHING_LEFT = float(1 << 24)  # a layer depth behind every 24-bit depth

_F = GL_FACTORS
_E = GL_EQUATIONS


@dataclass
class OITStats:
    """What the last frame's order-independent transparency did.

    Attributes
    ----------
    method : str, the method drawn (``abuffer`` is drawn as ``linked_list``)
    passes : int, geometry passes over the transparent draws
    layers : int, peeling passes that peeled something (depth and dual depth peeling)
    fragments : int, list nodes the frame needed (linked list)
    capacity : int, nodes the node buffer held (linked list)
    fallback : str, the method that drew instead (``depth_peeling`` for dual depth peeling under a blend state
        other than premultiplied over), or ""
    """

    method: str
    passes: int = 0
    layers: int = 0
    fragments: int = 0
    capacity: int = 0
    fallback: str = ""


# ---------------------------------------------------------------------------
# Resources, kept per renderer and frame size


class _Resources:
    """Full-screen programs and the targets of each method at one size."""

    def __init__(self, ctx):
        self.ctx = ctx
        self.composite = {}
        self.resolve = None
        self.empty_vao = {}
        self.size = None
        self.targets = {}
        self.list_nodes = None
        self.list_capacity = 0
        self.query = None

    def samples_query(self):
        if self.query is None:
            self.query = self.ctx.query(samples=True)
        return self.query

    def composite_program(self, pass_id: int):
        prog = self.composite.get(pass_id)
        if prog is None:
            path = GLSL_DIR / "oit_composite.glsl"
            d = {"OIT_PASS": pass_id}
            prog = self.composite[pass_id] = self.ctx.program(
                vertex_shader=preprocess(path, "VERTEX_SHADER", d), fragment_shader=preprocess(path, "FRAGMENT_SHADER", d))
        return prog

    def resolve_program(self):
        if self.resolve is None:
            path = GLSL_DIR / "oit_list_resolve.glsl"
            self.resolve = self.ctx.compute_shader(preprocess(path, "COMPUTE_SHADER"))
        return self.resolve

    def fullscreen(self, prog):
        vao = self.empty_vao.get(id(prog))
        if vao is None:
            vao = self.empty_vao[id(prog)] = self.ctx.vertex_array(prog, [])
        return vao

    def at_size(self, size):
        if size != self.size:
            for objs in self.targets.values():
                for o in objs.values():
                    o.release()
            self.targets = {}
            self.size = size
        return self

    def get(self, name: str, make):
        t = self.targets.get(name)
        if t is None:
            t = self.targets[name] = make()
        return t


_resources: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


def _res(renderer) -> _Resources:
    r = _resources.get(renderer)
    if r is None:
        r = _resources[renderer] = _Resources(renderer.ctx)
    return r


def _float_texture(ctx, size, components):
    tex = ctx.texture(size, components, dtype="f4")
    tex.filter = (0x2600, 0x2600)  # NEAREST; every read is a texelFetch anyway
    return tex


# ---------------------------------------------------------------------------
# Shared steps


def _opaque_copy(renderer, res, fbo, size):
    """Copies of the frame's colour (RGBA8) and depth (DEPTH_COMPONENT24) as textures."""
    ctx = renderer.ctx

    def make():
        color = ctx.texture(size, 4)
        depth = ctx.depth_texture(size)
        depth.compare_func = ""  # read values with texelFetch, not comparisons
        for t in (color, depth):
            t.filter = (0x2600, 0x2600)
        return {"color": color, "depth": depth, "fbo": ctx.framebuffer([color], depth),
                "color_fbo": ctx.framebuffer([color])}

    t = res.get("opaque", make)
    ctx.copy_framebuffer(t["fbo"], fbo)
    return t


def _geometry_state(renderer, scene, depth_test: bool):
    """The scene's culling and polygon mode, blending off, the depth test (LESS) as a pass needs it."""
    import moderngl

    ctx = renderer.ctx
    renderer.set_raster_state(scene)
    if depth_test:
        ctx.enable(moderngl.DEPTH_TEST)
        ctx.depth_func = "<"
    else:
        ctx.disable(moderngl.DEPTH_TEST)


def _fullscreen_state(ctx):
    import moderngl

    ctx.disable(moderngl.DEPTH_TEST)
    ctx.disable(moderngl.CULL_FACE)
    ctx.wireframe = False


def _blend(ctx, src, dst, src_alpha=None, dst_alpha=None, equation="add"):
    import moderngl

    ctx.enable(moderngl.BLEND)
    ctx.blend_func = (_F[src], _F[dst], _F[src_alpha or src], _F[dst_alpha or dst])
    ctx.blend_equation = (_E[equation], _E[equation])


def _blend_per_buffer(ctx, states):
    """``states[i] = (src, dst, equation)`` for draw buffer i (glBlendFuncSeparatei, glBlendEquationSeparatei)."""
    import moderngl

    from .glcalls import blend_equation_i, blend_func_i

    ctx.enable(moderngl.BLEND)
    for i, (src, dst, eq) in enumerate(states):
        blend_func_i(i, _F[src], _F[dst], _F[src], _F[dst])
        blend_equation_i(i, _E[eq], _E[eq])


def _draw_all(renderer, scene, items, order, variant, uniforms, per_draw=None):
    """Draw ``items[i] for i in order`` with the ``variant`` of their twins; ``per_draw(k)`` adds uniforms."""
    for k, i in enumerate(order):
        extra = uniforms if per_draw is None else {**uniforms, **per_draw(k)}
        renderer.draw_item(scene, items[i], variant=variant, extra_uniforms=extra)


def _finish(renderer, res, fbo, pass_id, a, b=None, blend=("one", "one_minus_src_alpha", "one", "one_minus_src_alpha")):
    """A full-screen composite of textures ``a`` (and ``b``) into the frame, with GL blending."""
    ctx = renderer.ctx
    fbo.use()
    _fullscreen_state(ctx)
    _blend(ctx, *blend)
    prog = res.composite_program(pass_id)
    a.use(location=0)
    if "oit_a" in prog:
        prog["oit_a"].value = 0
    if b is not None:
        b.use(location=1)
        if "oit_b" in prog:
            prog["oit_b"].value = 1
    res.fullscreen(prog).render(vertices=3)


# ---------------------------------------------------------------------------
# Methods


def blend_states(items, order):
    """The distinct blend states of the draws ``order`` and, for each draw, the index of its state."""
    states, index = [], []
    for i in order:
        blend = items[i].blend
        if blend not in states:
            states.append(blend)
        index.append(states.index(blend))
    return states, index


def _depth_peeling(renderer, scene, items, order, fbo, res, opaque, stats):
    ctx = renderer.ctx
    size = tuple(scene.render.size)

    def make():
        layer, state = _float_texture(ctx, size, 4), _float_texture(ctx, size, 1)
        depth = [_float_texture(ctx, size, 1) for _ in range(2)]
        zbuf = ctx.depth_renderbuffer(size)
        return {"layer": layer, "state": state, "depth0": depth[0], "depth1": depth[1], "zbuf": zbuf,
                "peel0": ctx.framebuffer([layer, depth[0], state], zbuf),
                "peel1": ctx.framebuffer([layer, depth[1], state], zbuf),
                "clear0": ctx.framebuffer([depth[0]]), "clear1": ctx.framebuffer([depth[1]]),
                "clear_state": ctx.framebuffer([state])}

    t = res.get("depth_peeling", make)
    states, state_of = blend_states(items, order)
    t["clear1"].use()
    t["clear1"].clear(_NOTHING_LEFT, _NOTHING_LEFT, _NOTHING_LEFT, _NOTHING_LEFT)  # before the first layer
    limit = scene.render.peel_layers or MAX_PASSES
    query = res.samples_query()
    uniforms = {"oit_opaque_depth": 0, "oit_prev_depth": 1}
    prog = res.composite_program(0)
    while stats.passes < limit:
        cur, prev = stats.passes % 2, (stats.passes + 1) % 2
        peel = t[f"peel{cur}"]
        peel.use()
        peel.clear(0.0, 0.0, 0.0, 0.0, depth=0.0)
        t[f"clear{cur}"].use()
        t[f"clear{cur}"].clear(-1.0, -1.0, -1.0, -1.0)  # where nothing is peeled, nothing is left in front
        t["clear_state"].use()
        t["clear_state"].clear(-1.0, -1.0, -1.0, -1.0)
        peel.use()
        _geometry_state(renderer, scene, depth_test=True)
        ctx.depth_func = ">"  # the farthest fragment in front of the previous layer
        opaque["depth"].use(location=0)
        t[f"depth{prev}"].use(location=1)
        with query:
            _draw_all(renderer, scene, items, order, "peel", uniforms, per_draw=lambda k: {"oit_state": state_of[k]})
        stats.passes += 1
        if query.samples == 0:  # nothing left to peel
            break
        stats.layers += 1
        # the layer into the frame: one full-screen pass per blend state, with that state's GL blending
        fbo.use()
        _fullscreen_state(ctx)
        t["layer"].use(location=0)
        t["state"].use(location=1)
        prog["oit_a"].value, prog["oit_b"].value = 0, 1
        for k, blend in enumerate(states):
            renderer.set_blend_state(blend, fbo, True, False)
            prog["oit_state"].value = k
            res.fullscreen(prog).render(vertices=3)
        renderer.set_blend_state(None, fbo, False, True)
    else:
        if not scene.render.peel_layers:
            raise RuntimeError(f"depth peeling did not finish in {MAX_PASSES} passes")


# The one blend state dual depth peeling's float accumulations compose exactly: premultiplied over for colour and
# alpha, (src_alpha, one_minus_src_alpha) and (one, one_minus_src_alpha), both added.
_DUAL_NATIVE = ("src_alpha", "one_minus_src_alpha", "one", "one_minus_src_alpha", "add", "add")


def _dual_depth_peeling(renderer, scene, items, order, fbo, res, opaque, stats):
    if any(items[i].blend.resolved() != _DUAL_NATIVE for i in order):
        # A front layer can only be blended once every layer behind it is in the frame: with a general blend
        # state (not commutative, read from the destination) its accumulation under the nearer layers has no
        # meaning. So the passes peel from the back only, each far layer blended with its object's state:
        # reverse depth peeling, exact for every blend state, one layer a pass.
        stats.fallback = "depth_peeling"
        return _depth_peeling(renderer, scene, items, order, fbo, res, opaque, stats)
    ctx = renderer.ctx
    size = tuple(scene.render.size)

    def make():
        ranges = [_float_texture(ctx, size, 2) for _ in range(2)]
        front, back = _float_texture(ctx, size, 4), _float_texture(ctx, size, 4)
        return {"range0": ranges[0], "range1": ranges[1], "front": front, "back": back,
                "dual0": ctx.framebuffer([ranges[0], front, back]), "dual1": ctx.framebuffer([ranges[1], front, back]),
                "clear0": ctx.framebuffer([ranges[0]]), "clear1": ctx.framebuffer([ranges[1]]),
                "accs": ctx.framebuffer([front, back])}

    t = res.get("dual_depth_peeling", make)
    t["accs"].use()
    t["accs"].clear(0.0, 0.0, 0.0, 0.0)
    blends = [("one", "one", "max"), ("one_minus_dst_alpha", "one", "add"), ("one", "one_minus_src_alpha", "add")]
    uniforms = {"oit_opaque_depth": 0, "oit_prev_range": 1}

    def peel(target: int, init: bool):
        t[f"clear{target}"].use()
        t[f"clear{target}"].clear(_NO_RANGE, _NO_RANGE, _NO_RANGE, _NO_RANGE)
        t[f"dual{target}"].use()
        _geometry_state(renderer, scene, depth_test=False)
        _blend_per_buffer(ctx, blends)
        opaque["depth"].use(location=0)
        t[f"range{1 - target}"].use(location=1)
        _draw_all(renderer, scene, items, order, "dual", {**uniforms, "oit_init": int(init)})

    peel(0, init=True)  # the depth range of every pixel
    limit = scene.render.peel_layers or MAX_PASSES
    query = res.samples_query()
    n = 0
    while n < limit:
        n += 1
        with query:
            peel(n % 2, init=False)
        stats.passes += 1
        if query.samples == 0:
            break
        stats.layers += 1
    else:
        if not scene.render.peel_layers:
            raise RuntimeError(f"dual depth peeling did not finish in {MAX_PASSES} passes")
    stats.passes += 1  # the first pass, which finds the ranges
    _finish(renderer, res, fbo, 2, t["front"], t["back"])


def _weighted(renderer, scene, items, order, fbo, res, opaque, stats):
    ctx = renderer.ctx
    size = tuple(scene.render.size)

    def make():
        accum, reveal = _float_texture(ctx, size, 4), _float_texture(ctx, size, 1)
        return {"accum": accum, "reveal": reveal, "fbo": ctx.framebuffer([accum, reveal]),
                "clear_accum": ctx.framebuffer([accum]), "clear_reveal": ctx.framebuffer([reveal])}

    t = res.get("weighted", make)
    t["clear_accum"].use()
    t["clear_accum"].clear(0.0, 0.0, 0.0, 0.0)
    t["clear_reveal"].use()
    t["clear_reveal"].clear(1.0, 1.0, 1.0, 1.0)
    t["fbo"].use()
    _geometry_state(renderer, scene, depth_test=False)
    _blend_per_buffer(ctx, [("one", "one", "add"), ("zero", "one_minus_src_color", "add")])
    opaque["depth"].use(location=0)
    cam = scene.camera
    _draw_all(renderer, scene, items, order, "weighted",
              {"oit_opaque_depth": 0, "oit_near": float(cam.near), "oit_far": float(cam.far)})
    stats.passes = 1
    _finish(renderer, res, fbo, 3, t["accum"], t["reveal"],
            blend=("one_minus_src_alpha", "src_alpha", "zero", "one"))


def blend_table(items, order) -> np.ndarray:
    """The ``OitBlend`` records (std430, 48 bytes) of the draws ``order``: factors, equations, constant."""
    table = np.zeros(max(len(order), 1), dtype=[("factors", "<i4", 4), ("equations", "<i4", 4), ("constant", "<f4", 4)])
    for k, i in enumerate(order):
        codes, constant = items[i].blend.codes()
        table[k]["factors"] = codes[:4]
        table[k]["equations"][:2] = codes[4:]
        table[k]["constant"] = constant
    return table


def _linked_list(renderer, scene, items, order, fbo, res, opaque, stats):
    from softrender.transparency import common

    ctx = renderer.ctx
    width, height = size = tuple(scene.render.size)
    cap = common.ABUFFER_CAP  # the software A-buffer's, read now (tests and users may change it)

    def make():
        return {"heads": ctx.buffer(reserve=4 * width * height), "counter": ctx.buffer(reserve=16),
                "empty": ctx.empty_framebuffer(size)}

    t = res.get("linked_list", make)
    if res.list_nodes is None:
        res.list_capacity = max(1, min(cap, int(LIST_INITIAL_PER_PIXEL * width * height)))
        res.list_nodes = ctx.buffer(reserve=NODE_BYTES * max(res.list_capacity, 1))
    blends = ctx.buffer(blend_table(items, order).tobytes())
    no_head = np.full(width * height, 0xFFFFFFFF, np.uint32).tobytes()
    try:
        while True:
            t["heads"].write(no_head)
            t["counter"].write(np.zeros(4, np.uint32).tobytes())
            t["heads"].bind_to_storage_buffer(0)
            t["counter"].bind_to_storage_buffer(1)
            res.list_nodes.bind_to_storage_buffer(2)
            t["empty"].use()
            _geometry_state(renderer, scene, depth_test=False)
            opaque["depth"].use(location=0)
            _draw_all(renderer, scene, items, order, "list",
                      {"oit_opaque_depth": 0, "oit_capacity": res.list_capacity, "oit_width": width},
                      per_draw=lambda k: {"oit_draw": k})
            stats.passes += 1
            ctx.memory_barrier()
            needed = int(np.frombuffer(t["counter"].read(4), np.uint32)[0])
            if needed <= res.list_capacity:
                break
            if needed > cap:  # the software path's sentence (methods.transparent_fragments)
                raise SceneError(f"{scene.render.transparency}: the scene makes {needed} transparent fragments, "
                                 f"more than the A-buffer's cap of {cap}", scene.path, "render.transparency")
            # grow to what the frame needs (with room for the next frames) and draw the lists again
            res.list_nodes.release()
            res.list_capacity = min(cap, max(needed + needed // 4, 2 * res.list_capacity))
            res.list_nodes = ctx.buffer(reserve=NODE_BYTES * res.list_capacity)
        stats.fragments, stats.capacity = needed, res.list_capacity
        # the resolve: the lists blended into the copy of the opaque colour, which then goes back to the frame
        t["heads"].bind_to_storage_buffer(0)
        res.list_nodes.bind_to_storage_buffer(2)
        blends.bind_to_storage_buffer(3)
        opaque["color"].bind_to_image(0, read=True, write=True)
        prog = res.resolve_program()
        prog["oit_width"].value, prog["oit_height"].value = width, height
        prog.run((width + 7) // 8, (height + 7) // 8)
        ctx.memory_barrier()
        ctx.copy_framebuffer(fbo, opaque["color_fbo"])
    finally:
        blends.release()


PASSES = {
    "depth_peeling": _depth_peeling,
    "dual_depth_peeling": _dual_depth_peeling,
    "weighted": _weighted,
    "linked_list": _linked_list,
}
"""The order-independent passes by name: what a transparency method's ``gl`` fact names
(``softrender.transparency.registry.Method``; a test checks that the two agree)."""


def draw_transparent(renderer, scene, items, order, fbo) -> OITStats:
    """Draw the transparent ``items[i] for i in order`` over the opaque colour and depth in ``fbo``.

    ``fbo`` is the frame's RGBA8 + depth24 framebuffer (its colour and depth
    are copied, so they must be those formats). Returns the frame's
    :class:`OITStats`, also left in ``renderer.last_oit``.
    """
    import moderngl

    from softrender.pipeline.drawlist import drawing_order
    from softrender.transparency.registry import get_method, gl_of, methods

    method = scene.render.transparency
    gl = gl_of(get_method(method))
    if gl not in PASSES:
        drawn = [m.name for m in methods().values() if gl_of(m) in PASSES]
        raise ValueError(f"glref.oit has no method {method!r}; it draws {', '.join(drawn)}")
    run = PASSES[gl]
    ctx = renderer.ctx
    stats = OITStats(gl)
    renderer.last_oit = stats
    if not scene.render.depth_test:
        # nothing was depth tested: as on the software path, every draw goes through the method
        fbo.use()
        fbo.clear(*scene.render.clear_color, depth=1.0)
        order = drawing_order(scene, items)
    if not order:
        return stats
    res = _res(renderer).at_size(tuple(scene.render.size))
    opaque = _opaque_copy(renderer, res, fbo, tuple(scene.render.size))
    try:
        run(renderer, scene, items, order, fbo, res, opaque, stats)
    finally:
        fbo.use()
        renderer.set_raster_state(scene)
        ctx.disable(moderngl.BLEND)
    return stats
