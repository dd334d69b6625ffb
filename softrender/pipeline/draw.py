"""The software render loop, stage by stage.

::

    per item of the draw list (``drawlist``: an object's mesh, shader, uniforms, blend state):
                 vertex shading -> primitive assembly + clipping
                 -> perspective divide + viewport + snapping -> culling
    per frame:   opaque draws:      rasterization with the depth test (visibility buffer)
                                    -> fragment shading of the surviving fragments -> framebuffer
                 the other draws:   rasterization of every fragment (fragment stream)
                                    -> fragment shading -> output merger (blending, or an
                                    order-independent transparency resolve)

Draws are taken in the order the transparency method gives (submission order,
unless ``sorted`` or an order-independent method reorders them). The leading
run of opaque draws (alpha 1 with a blend state under which an opaque fragment
simply replaces the stored one) goes through the visibility buffer: for them,
shading only the fragments that survive the depth test gives exactly the image
forward shading would, since shading has no side effects. Everything after the
first transparent draw is shaded fragment by fragment and handed to the
method's software implementation (``transparency.registry``): merged in
order, as OpenGL does, or resolved by an order-independent method.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from softrender.algorithms.variants import selected
from softrender.budget import check_frame
from softrender.memory import keep_freed_memory
from softrender.pipeline import fused, planes
from softrender.pipeline.clip import ClippedTriangles
from softrender.pipeline.drawlist import draw_list, drawing_order
from softrender.pipeline.fragment import (
    barycentric_gradients,
    covered_pixels,
    frozen,
    group_by_draw,
    interpolate,
    interpolate_runs,
    quad_barycentrics,
)
from softrender.pipeline.framebuffer import Framebuffer, packed_rgba8
from softrender.pipeline.rasterize import FragmentStream, VisibilityBuffer, rasterize_fill, resolve_visibility
from softrender.pipeline.viewport import ScreenTriangles, made_by_clipping, to_window
from softrender.scene.blend import BlendState
from softrender.scene.mesh import Mesh
from softrender.scene.model import Scene
from softrender.shading.shaders import Shader
from softrender.transparency.registry import get_method, software_of

_NO_PIXELS = np.zeros(0, np.int64)  # planes.interpolate: the rows are the pixels

keep_freed_memory()  # frames reuse the blocks the previous frame freed (see ``memory``)


@dataclass(frozen=True)
class Draw:
    """One mesh of one object after vertex shading, clipping and triangle setup.

    Attributes
    ----------
    object_index : int, the object's position in ``scene.objects``
    shader : Shader
    uniforms : dict, the shader's uniforms by GLSL name
    mesh : Mesh
    varyings : (n, c) float32, the vertex shader's outputs per vertex
    triangles : ClippedTriangles
    screen : ScreenTriangles, the clipped triangles in window space that survived culling
    blend : BlendState
    opaque : bool, every fragment has alpha 1 and simply replaces what is stored
    """

    object_index: int
    shader: Shader
    uniforms: dict
    mesh: Mesh
    varyings: np.ndarray
    triangles: ClippedTriangles
    screen: ScreenTriangles
    blend: BlendState
    opaque: bool

    @property
    def model(self) -> np.ndarray:
        return self.uniforms["model"]


@dataclass(frozen=True)
class Batch:
    """The triangles of several draws as one stream, in drawing order.

    Attributes
    ----------
    screen : ScreenTriangles, all the draws' triangles, concatenated
    draw : (k,) int64, each triangle's draw (index into the frame's draw list)
    weights : (k, 3, 3) float64, clip weights of each triangle's vertices on its source triangle
    source : (k,) int64, the source triangle in its draw's mesh
    edges : (k, 3) bool, edge flags
    """

    screen: ScreenTriangles
    draw: np.ndarray
    weights: np.ndarray
    source: np.ndarray
    edges: np.ndarray


def vertex_stage(scene: Scene) -> list[Draw]:
    """Shade the vertices of every item of the draw list, clip, map to the window and cull its triangles."""
    width, height = scene.render.size
    clipper, culler = selected(scene, "clip"), selected(scene, "cull")
    # Anti-aliased lines put their coverage in the alpha: their draws are always blended.
    aa_lines = scene.render.mode == "line" and selected(scene, "line").antialiased
    # Drawn as lines with culling off, a triangle of no area still has edges: OpenGL (Mesa's draw module, with
    # no cull stage) draws them, for instance the edge of a sliver that clipping cut off next to a plane.
    uncull = scene.render.mode == "line" and scene.render.cull == "none"
    draws = []
    for item in draw_list(scene):
        clip, varyings = item.shader.vertex(item.uniforms, item.mesh)
        varyings = np.ascontiguousarray(varyings)  # one layout for the kernels that read them (one specialization)
        tris = clipper.clip(clip, item.mesh.indices, width, height)
        screen = to_window(tris.clip, width, height, made_by_clipping(tris.weights))
        if not uncull:
            screen = screen.take(culler.mask(screen, tris.clip, scene.render.cull))
        draws.append(Draw(item.object_index, item.shader, item.uniforms, item.mesh, varyings, tris, screen,
                          item.blend, item.opaque and not aa_lines))
    return draws


def batch(draws: list[Draw], order, lines: bool = False) -> Batch:
    """The triangles of ``draws[i] for i in order``, as one stream; with ``lines``, their lines
    (:func:`line_batch`)."""
    if lines:
        return line_batch(batch(draws, order))
    parts = [draws[i] for i in order]
    if not parts:
        z = np.zeros(0, np.int64)
        return Batch(ScreenTriangles(np.zeros((0, 3), np.int64), np.zeros((0, 3), np.int64), np.zeros((0, 3)),
                                     np.zeros((0, 3)), z, z), z, np.zeros((0, 3, 3)), z, np.zeros((0, 3), bool))
    # one draw's arrays are used as they are (no copy); the batch only reads them
    cat = lambda f: f(parts[0]) if len(parts) == 1 else np.concatenate([f(d) for d in parts])
    screen = ScreenTriangles(cat(lambda d: d.screen.x), cat(lambda d: d.screen.y), cat(lambda d: d.screen.z),
                             cat(lambda d: d.screen.inv_w), cat(lambda d: d.screen.prim),
                             cat(lambda d: d.screen.area2),
                             cat(lambda d: d.screen.window) if all(d.screen.window is not None for d in parts)
                             else None, cat(lambda d: d.screen.zplane),
                             cat(lambda d: d.screen.winpos) if all(d.screen.winpos is not None for d in parts)
                             else None)
    return Batch(screen, np.concatenate([np.full(len(draws[i].screen), i, np.int64) for i in order]),
                 cat(lambda d: _kept(d.triangles.weights, d.screen.prim)),
                 cat(lambda d: _kept(d.triangles.source, d.screen.prim)),
                 cat(lambda d: _kept(d.triangles.edges, d.screen.prim)))


def line_batch(b: Batch) -> Batch:
    """Each flagged edge of ``b``'s triangles as a row of its own: a line, the way OpenGL's polygon mode
    (Mesa's unfilled stage) turns a triangle into the lines of its edges.

    A row is its triangle's (screen positions, draw, weights, source) with one
    edge flag set; the rows come in the order the lines are drawn (each
    triangle's edges v2 -> v0, v0 -> v1, v1 -> v2, ``algorithms.lines``), so
    a fragment's row (``tri``) names its line, from which its varyings are
    set up (``planes.interpolate_lines``), and still its triangle's draw.
    """
    from softrender.algorithms.lines import EDGE_FLAG

    t, o = np.nonzero(b.edges[:, EDGE_FLAG])  # row-major: per triangle, its flagged edges in drawing order
    edges = np.zeros((len(t), 3), np.bool_)
    edges[np.arange(len(t)), EDGE_FLAG[o]] = True
    return Batch(b.screen.take(t), b.draw[t], b.weights[t], b.source[t], edges)


def _kept(a: np.ndarray, prim: np.ndarray) -> np.ndarray:
    """``a[prim]`` for the increasing indices ``prim`` of culling's survivors: ``a`` itself when all survived."""
    return a if len(prim) == len(a) else np.take(a, prim, axis=0)


def shade(draws: list[Draw], b: Batch, index, tri, b1, b2, pixel=None, width: int = 0, coverage=None,
          lines: bool = False):
    """Run the fragment shaders over fragments ``index`` (rows of ``tri``, ``b1``, ``b2``; ``tri < 0`` is none).

    ``pixel`` maps rows to flat pixel indices (None: the rows are pixel
    indices). A shader that declares ``quad = True`` also receives its
    varyings at the three reference pixels of each fragment's 2 x 2 quad,
    ``v["quad"] = (at (x0, y0), at (x0 + 1, y0), at (x0, y0 + 1))``, from which
    it takes screen-space derivatives (texture level of detail) the way a GPU
    does. ``coverage`` (rows' pixel coverage, anti-aliased lines; None: full)
    multiplies the shaded alpha.

    Varyings are interpolated as llvmpipe interpolates them, from plane
    equations at the pixel, so that they equal OpenGL's: a filled triangle's
    (``planes.interpolate``), or with ``lines`` (a batch of lines,
    :func:`line_batch`) a line's, set up as llvmpipe sets lines up
    (``planes.interpolate_lines``). Triangles without llvmpipe's window
    positions (``ScreenTriangles.winpos``) take the barycentric
    interpolation of ``fragment.interpolate``.

    Yields ``(rows, rgba)`` per draw: the fragments' rows and their float RGBA (n, 4).
    """
    sel = index if index is not None else np.arange(len(tri))
    # A fragment stream comes in runs of one triangle; a visibility buffer's pixels change triangle often.
    interp = interpolate if index is not None else interpolate_runs
    grad = None
    for d, rows in enumerate(group_by_draw(tri, b.draw, len(draws), sel)):
        if len(rows) == 0:
            continue
        draw = draws[d]
        if b.screen.winpos is not None:
            pix = _NO_PIXELS if pixel is None else pixel
            if lines:
                at_pixel = lambda which, t, p, dx, dy: draw.shader.split(planes.interpolate_lines(
                    which, t, p, width, dx, dy, b.screen.winpos, b.screen.area2, b.edges, b.weights, b.source,
                    frozen(draw.mesh.indices), draw.varyings))
            else:
                at_pixel = lambda which, t, p, dx, dy: draw.shader.split(planes.interpolate(
                    which, t, p, width, dx, dy, b.screen.winpos, b.screen.area2, b.weights, b.source,
                    frozen(draw.mesh.indices), draw.varyings))
            v = at_pixel(rows, tri, pix, -1, -1)
            if getattr(draw.shader, "quad", False):
                t, px = tri[rows], rows if pixel is None else pixel[rows]
                local = np.arange(len(rows))
                v["quad"] = tuple(at_pixel(local, t, px, dx, dy) for dx, dy in ((0, 0), (1, 0), (0, 1)))
            rgba = draw.shader.fragment(draw.uniforms, v)
            if coverage is not None:
                rgba = np.concatenate([rgba[:, :3], rgba[:, 3:] * coverage[rows, None]], axis=1)
            yield rows, rgba
            continue
        at = lambda which, t, l1, l2: draw.shader.split(interp(
            which, t, l1, l2, b.screen.inv_w, b.weights, b.source, frozen(draw.mesh.indices), draw.varyings))
        v = at(rows, tri, b1, b2)
        if getattr(draw.shader, "quad", False):
            if grad is None:
                grad = barycentric_gradients(b.screen.x, b.screen.y, b.screen.area2)
            t, px = tri[rows], rows if pixel is None else pixel[rows]
            local = np.arange(len(rows))
            v["quad"] = tuple(at(local, t, *quad_barycentrics(px, width, t, b1[rows], b2[rows], grad, dx, dy))
                              for dx, dy in ((0, 0), (1, 0), (0, 1)))
        rgba = draw.shader.fragment(draw.uniforms, v)
        if coverage is not None:
            rgba = np.concatenate([rgba[:, :3], rgba[:, 3:] * coverage[rows, None]], axis=1)
        yield rows, rgba


def rasterize_stream(scene: Scene, b: Batch, bound: np.ndarray, cap: int) -> FragmentStream:
    """Every fragment of a batch nearer than ``bound`` (line or fill, as the scene says)."""
    if scene.render.mode == "line":
        return selected(scene, "line").stream(b.screen, b.edges, bound, cap)
    return selected(scene, "fill").stream(b.screen, bound, cap)


def opaque_pass(scene: Scene, draws: list[Draw], order, fb: Framebuffer, clear=None) -> None:
    """Draw opaque draws through the visibility buffer into ``fb`` (colour and depth).

    With ``clear`` (an RGBA colour), ``fb`` comes uncleared and is cleared
    here first: by the fused kernel, band by band as it draws, when it runs.
    """
    height, width = fb.depth.shape
    if not order:
        if clear is not None:
            fb.clear(clear)
        return
    lines = scene.render.mode == "line"
    b = batch(draws, order, lines)
    # Draws whose shader declares a compiled fragment function are shaded by the fused kernel, band by band
    # while the band is in cache (``fused``); with the edge-function fill it rasterizes the band too. Lines
    # are shaded by the array path: their varyings come from their own planes (``planes.interpolate_lines``).
    table = fused.draw_table(draws, order) if fused.enabled() and not lines else None
    fill = selected(scene, "fill")
    vis = VisibilityBuffer.uncleared(width, height, depth=fb.depth)  # the depth test writes the framebuffer's depth
    # All in one pass: each band is cleared (as asked), rasterized and shaded while it is in cache.
    if not (table is not None and fill.fill is rasterize_fill
            and fused.run(b, vis, table, fb.color, rasterize=True,
                          clear=None if clear is None else packed_rgba8(clear))):
        if clear is not None:
            fb.clear(clear)
        vis.tri.fill(-1)
        if lines:
            resolve_visibility(selected(scene, "line").stream(b.screen, b.edges, vis.depth,
                                                              np.iinfo(np.int64).max), vis)
        else:
            fill.fill(b.screen, vis)
        if table is not None and not fused.run(b, vis, table, fb.color, rasterize=False):
            table = None
    if table is not None and table.complete:
        return
    tri = vis.tri.ravel()
    pixels = covered_pixels(tri)
    if table is not None:  # what the kernel left: the draws without a fused fragment function
        pixels = pixels[table.kind[b.draw[tri[pixels]]] == fused.NOT_FUSED]
    for pixels, rgba in shade(draws, b, pixels, tri, vis.b1.ravel(), vis.b2.ravel(), width=width, lines=lines):
        fb.write(pixels, rgba)


def opaque_frame(scene: Scene) -> tuple[list[Draw], list[int], Framebuffer]:
    """The frame up to its first transparent draw: ``(draws, rest, fb)``.

    The draws come in the transparency method's order; the leading run of
    opaque ones (with the depth test on) is drawn into ``fb`` through the
    visibility buffer, and ``rest`` is the order of the draws after it, which
    the method draws.
    """
    width, height = scene.render.size
    check_frame(scene)  # the memory budget (softrender.budget), before anything is allocated
    draws = vertex_stage(scene)
    fb = Framebuffer.uncleared(width, height)  # the opaque pass clears it (in the fused kernel, band by band)
    order = drawing_order(scene, draws)
    n_opaque = 0  # the leading run of opaque draws goes through the visibility buffer
    while scene.render.depth_test and n_opaque < len(order) and draws[order[n_opaque]].opaque:
        n_opaque += 1
    opaque_pass(scene, draws, order[:n_opaque], fb, clear=scene.render.clear_color)
    return draws, order[n_opaque:], fb


def draw_frame(scene: Scene) -> Framebuffer:
    """Render ``scene`` into a new :class:`Framebuffer`."""
    draws, rest, fb = opaque_frame(scene)
    if rest:
        software_of(get_method(scene.render.transparency))(scene, draws, rest, fb)
    return fb


def render(scene: Scene) -> np.ndarray:
    """Render ``scene`` in software: ``(H, W, 4) uint8``, row 0 at the top."""
    return draw_frame(scene).image()
