"""Line algorithms against OpenGL's lines (llvmpipe) and against the ideal line.

Figures:

- every algorithm: the depth of each pixel it lights that OpenGL's line
  lights too is OpenGL's, bit for bit (a line's depth is its plane at the
  pixel, set up as llvmpipe sets lines up, ``planes.line_setup``); where an
  algorithm lights other pixels, a depth buffer differs from OpenGL's there
  and the depth test may keep another edge (``tests/glref/test_depth.py``
  compares whole depth buffers with the OpenGL rule's algorithm);
- the algorithm that follows OpenGL's rule: the same pixels as GL, exactly,
  on GL_LINES segments of every kind (random, on the half-pixel grid, on
  pixel centres and corners, horizontal, vertical, 45 degrees, shorter than
  a pixel) and on every line scene (and some filled scenes drawn as lines),
  when the line setup starts from the unsnapped window positions;
- every aliased algorithm: within dEQP's line tolerance (each pixel of either
  image within one pixel of one of the other's) on every line scene;
- anti-aliased algorithms: against the ideal segment one pixel thick along
  its minor axis (the way OpenGL measures aliased line width), sampled 16 x 16
  per pixel: per pixel within ``|slope| / 4 + 1/16`` (coverage taken at the
  column centre misses the tent's kinks by at most ``|slope| / 4``), the
  total within 0.1 pixel, RMS under 0.05; end to end, white on black, the
  blended image carries that coverage to within 1/255 + rounding.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings

import softrender
from softrender.algorithms import variants
from softrender.compare import compare_images, coverage
from softrender.pipeline.framebuffer import to_unorm8
from softrender.resolve import load_scene
from tests.glref.test_depth import clipped_soups

pytestmark = pytest.mark.gl
ROOT = Path(__file__).resolve().parents[2]
LINE_SCENES = sorted(p for p in (ROOT / "scenes").glob("lines*.toml"))
AS_LINES = ["clip_sides", "shared_edges", "shader_color", "cull_back"]  # filled scenes drawn as lines
ALIASED = [n for n in variants.names("line") if not variants.get("line", n).antialiased]
SMOOTH = [n for n in variants.names("line") if variants.get("line", n).antialiased]


def algorithm(point, name):
    """A test of one algorithm: skipped where it is not registered (``softrender pack`` leaves it out with it)."""
    return pytest.mark.skipif(name not in variants.names(point), reason=f"no {point} algorithm {name!r} here")


def line_scene(path_or_stem, name):
    path = path_or_stem if isinstance(path_or_stem, Path) else ROOT / "scenes" / f"{path_or_stem}.toml"
    scene = load_scene(path)
    return replace(scene, render=replace(scene.render, mode="line", variants={"line": name}))


def covered(scene, image):
    return coverage(image, to_unorm8(scene.render.clear_color))


def pixels_of(fn, segments, size):
    """The (size, size) coverage of ``fn``'s pixels for window-space segments (n, 2, 2)."""
    out = np.zeros((size, size))
    px, py, cov = np.zeros(4096, np.int64), np.zeros(4096, np.int64), np.zeros(4096, np.float32)
    for (ax, ay), (bx, by) in segments:
        n = fn(ax, ay, bx, by, size, size, px, py, cov)
        for i in range(n):
            if 0 <= px[i] < size and 0 <= py[i] < size:
                out[py[i], px[i]] += cov[i]
    return out


@pytest.fixture(scope="module")
def gl_lines(gl_context):
    """Window-space segments (n, 2, 2) drawn as GL_LINES into a (size, size) RGBA8 target; row 0 at the bottom."""
    import moderngl

    ctx = gl_context
    prog = ctx.program(vertex_shader="#version 330\nin vec2 p;\nvoid main() { gl_Position = vec4(p, 0.0, 1.0); }\n",
                       fragment_shader="#version 330\nout vec4 c;\nvoid main() { c = vec4(1.0); }\n")

    targets = {}  # one framebuffer per size, kept: releasing a bound framebuffer leaves GL_INVALID_OPERATION

    def draw(segments, size):
        if size not in targets:
            targets[size] = ctx.framebuffer(color_attachments=[ctx.renderbuffer((size, size), components=4)])
        fbo = targets[size]
        fbo.use()
        ctx.viewport = (0, 0, size, size)
        fbo.clear(0.0, 0.0, 0.0, 1.0)
        ctx.disable(moderngl.DEPTH_TEST | moderngl.CULL_FACE | moderngl.BLEND)
        ctx.wireframe = False
        ndc = (np.asarray(segments, np.float64) / size * 2.0 - 1.0).astype(np.float32)
        buf = ctx.buffer(ndc.tobytes())
        vao = ctx.vertex_array(prog, [(buf, "2f", "p")])
        vao.render(moderngl.LINES)
        data = np.frombuffer(fbo.read(components=4, alignment=1), np.uint8).reshape(size, size, 4)
        vao.release()
        buf.release()
        assert ctx.error == "GL_NO_ERROR"
        return data[:, :, 0] > 0

    yield draw
    prog.release()
    assert ctx.error == "GL_NO_ERROR"


def segment_family(kind, rng, cells=16, cell=16):
    """One segment per cell of a (cells * cell)^2 window, of one kind; they never touch each other's cells."""
    segs = []
    for i in range(cells):
        for j in range(cells):
            base = np.array([i * cell + 3.0, j * cell + 3.0])
            q = {"random": 256, "half": 2, "quarter": 4, "centres": 1, "corners": 1}.get(kind, 4)
            p = base + rng.integers(0, q * (cell - 6) + 1, size=(2, 2)) / q
            if kind == "centres":
                p = p + 0.5
            elif kind == "horizontal":
                p[1, 1] = p[0, 1]
            elif kind == "vertical":
                p[1, 0] = p[0, 0]
            elif kind == "near horizontal":
                p[1, 1] = p[0, 1] + rng.integers(-3, 4) / 8
            elif kind == "near vertical":
                p[1, 0] = p[0, 0] + rng.integers(-3, 4) / 8
            elif kind == "diagonal":
                p[1] = p[0] + rng.choice([-1, 1], 2) * rng.integers(1, 4)
            elif kind == "short":
                p[1] = p[0] + rng.integers(-8, 9, 2) / 8
            segs.append(p)
    return np.array(segs)


KINDS = ["random", "half", "quarter", "centres", "corners", "horizontal", "vertical", "near horizontal",
         "near vertical", "diagonal", "short"]


@algorithm("line", "diamond")
@pytest.mark.parametrize("kind", KINDS)
def test_diamond_matches_gl_lines_exactly(kind, gl_lines):
    from softrender.algorithms.line_diamond import diamond_pixels

    for seed in range(2):
        segs = segment_family(kind, np.random.default_rng(seed))
        mine = pixels_of(diamond_pixels, segs, 256) > 0
        gl = gl_lines(segs, 256)
        assert (mine != gl).sum() == 0, f"{kind}, seed {seed}: {(mine & ~gl).sum()} extra, {(gl & ~mine).sum()} missing"


@algorithm("line", "diamond")
@pytest.mark.parametrize("scene_id", [p.stem for p in LINE_SCENES] + AS_LINES)
def test_diamond_matches_gl_on_scenes_exactly(scene_id, gl):
    scene = line_scene(scene_id, "diamond")
    soft, ref = covered(scene, softrender.render(scene)), covered(scene, gl.render(scene))
    assert (soft != ref).sum() == 0, f"{(soft & ~ref).sum()} extra, {(ref & ~soft).sum()} missing pixels"


@pytest.fixture(scope="module")
def gl_line_depth(gl_context):
    """Window-space segments (n, 2, 3) (x, y in pixels, z the NDC depth) drawn as GL_LINES with the depth test
    into a (size, size) target: its 24-bit depth buffer (size, size) uint32, row 0 at the bottom."""
    import moderngl

    ctx = gl_context
    prog = ctx.program(vertex_shader="#version 330\nin vec3 p;\nvoid main() { gl_Position = vec4(p, 1.0); }\n",
                       fragment_shader="#version 330\nout vec4 c;\nvoid main() { c = vec4(1.0); }\n")
    targets = {}

    def draw(segments, size):
        if size not in targets:
            targets[size] = ctx.framebuffer(color_attachments=[ctx.renderbuffer((size, size), components=4)],
                                            depth_attachment=ctx.depth_renderbuffer((size, size)))
        fbo = targets[size]
        fbo.use()
        ctx.viewport = (0, 0, size, size)
        fbo.clear(0.0, 0.0, 0.0, 1.0, depth=1.0)
        ctx.disable(moderngl.CULL_FACE | moderngl.BLEND)
        ctx.enable(moderngl.DEPTH_TEST)
        ctx.wireframe = False
        buf = ctx.buffer(np.ascontiguousarray(ndc_segments(segments, size), np.float32).tobytes())
        vao = ctx.vertex_array(prog, [(buf, "3f", "p")])
        vao.render(moderngl.LINES)
        data = np.frombuffer(fbo.read(components=1, attachment=-1, dtype="u4", alignment=1), np.uint32)
        vao.release()
        buf.release()
        ctx.disable(moderngl.DEPTH_TEST)
        assert ctx.error == "GL_NO_ERROR"
        return (data.reshape(size, size) >> 8).astype(np.uint32)

    yield draw
    prog.release()
    assert ctx.error == "GL_NO_ERROR"


def ndc_segments(segments, size):
    """(n, 2, 3) float32 NDC positions of window-space segments (exact: ``size`` is a power of two)."""
    seg = np.asarray(segments, np.float64)
    return np.concatenate([seg[..., :2] / size * 2.0 - 1.0, seg[..., 2:]], axis=-1).astype(np.float32)


def line_depths(fn, segments, size):
    """Each segment's fragments by ``fn`` with their depth, as the line driver computes it (its depth plane,
    ``planes.line_setup``, set up from llvmpipe's window positions of the NDC ends): (size, size) uint32, the
    cleared depth where ``fn`` lights nothing."""
    from softrender.pipeline.planes import depth_of, line_coefficients, line_setup, window_positions
    from softrender.pipeline.rasterize import DEPTH_MAX

    ndc = ndc_segments(segments, size)
    clip = np.concatenate([ndc, np.ones(ndc.shape[:-1] + (1,), np.float32)], axis=-1)
    x, y, z, oow = window_positions(clip, size, size)
    # one row per segment, its ends as vertices 0 and 1 of a triangle whose setup order is the plain one
    winpos = np.zeros((len(ndc), 3, 4), np.float32)
    winpos[:, :2] = np.stack([x, y, oow, z], axis=-1)
    area2 = np.zeros(len(ndc), np.int64)
    out = np.full((size, size), DEPTH_MAX, np.uint32)
    px, py, cov = np.zeros(4096, np.int64), np.zeros(4096, np.int64), np.zeros(4096, np.float32)
    f32 = lambda values: tuple(np.float32(v) for v in values)  # from Python, numba returns float64 scalars
    for t in range(len(ndc)):
        g, pi, pj = line_setup(winpos, area2, t, 0, 1)
        z0, dzdx, dzdy = f32(line_coefficients(f32(g), winpos[t, pi, 3], winpos[t, pj, 3]))
        n = fn(float(x[t, 0]), float(y[t, 0]), float(x[t, 1]), float(y[t, 1]), size, size, px, py, cov)
        for i in range(n):
            if 0 <= px[i] < size and 0 <= py[i] < size and cov[i] > 0:
                out[py[i], px[i]] = min(out[py[i], px[i]], depth_of(z0, dzdx, dzdy, px[i], py[i]))
    return out


@pytest.mark.parametrize("name", variants.names("line"))
def test_every_algorithm_gives_opengls_depth_where_it_lights_opengls_pixels(name, gl_line_depth):
    """Segments of every kind at random depths, apart from each other: wherever an algorithm lights a pixel
    OpenGL's line lights, its depth is OpenGL's to the bit (the line's plane, as llvmpipe sets it up)."""
    from softrender.pipeline.rasterize import DEPTH_MAX

    module = __import__(variants.get("line", name).stream.__module__, fromlist=["_"])
    fn = next(getattr(module, a) for a in dir(module) if a.endswith("_pixels"))
    rng = np.random.default_rng(7)
    shared = 0
    for kind in KINDS:
        xy = segment_family(kind, rng, cells=8)  # 64 segments in a 128 x 128 window
        segs = np.concatenate([xy, rng.uniform(-0.95, 0.95, xy.shape[:2] + (1,))], axis=-1)
        ref, mine = gl_line_depth(segs, 128), line_depths(fn, segs, 128)
        both = (ref < DEPTH_MAX) & (mine < DEPTH_MAX)
        shared += both.sum()
        assert (ref[both] == mine[both]).all(), f"{kind}: {(ref[both] != mine[both]).sum()} of {both.sum()} differ"
    assert shared > 1200  # pixels both light, of about 2600 that OpenGL lights


UNLIT_LINES = ["lines", "lines_grid", "lines_slopes"]  # the colour shader only


@pytest.fixture(scope="module")
def renderer(gl_context):
    """glref's renderer object, which also reads the depth buffer back (``read_depth24``)."""
    from glref.renderer import GLRenderer

    return GLRenderer()


@algorithm("line", "diamond")
@pytest.mark.parametrize("scene_id", [p.stem for p in LINE_SCENES])
def test_diamond_line_scenes_have_opengls_depth_and_image(scene_id, renderer):
    """OpenGL's pixels, and on them its depth (the depth buffers equal), unlit its image bit for bit, lit
    within 1/255 (float64 lighting here): ``tests/glref/test_depth.py``'s figures for the line scenes."""
    from tests.glref.test_depth import assert_depth_is_opengls, assert_within, scene_named

    scene = scene_named(scene_id, variants={"line": "diamond"})
    assert_depth_is_opengls(renderer, scene, scene_id)
    assert_within(renderer, scene, scene_id, 0 if scene_id in UNLIT_LINES else 1)


@algorithm("line", "diamond")
@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(soup=clipped_soups())
def test_diamond_lines_of_clipped_soups_have_opengls_depth(renderer, monkeypatch, soup):
    """The edges of triangles that clipping cut (``test_depth``'s clipped soups, as lines): OpenGL's depth at
    every pixel, colours within 1/255 (the clip weights' float64, as for filled triangles). Culling off,
    the edges of triangles of no area are drawn too, as OpenGL draws them (``draw.vertex_stage``)."""
    from tests.glref.test_depth import assert_depth_is_opengls, assert_within, soup_scene

    scene = soup_scene(*soup, monkeypatch, mode="line", variants={"line": "diamond"})
    assert_depth_is_opengls(renderer, scene, "soup")
    assert_within(renderer, scene, "soup", 1)


@pytest.mark.parametrize("name", ALIASED)
@pytest.mark.parametrize("path", LINE_SCENES, ids=[p.stem for p in LINE_SCENES])
def test_aliased_lines_within_the_line_tolerance(name, path, gl):
    scene = line_scene(path, name)
    result = compare_images(softrender.render(scene), gl.render(scene), scene)
    assert result.passed, result.summary()


def ideal_line(ax, ay, bx, by, size, samples=16):
    """Coverage of the segment one pixel thick along its minor axis, ``samples`` x ``samples`` per pixel."""
    off = (np.arange(samples) + 0.5) / samples
    s = (np.arange(size)[:, None] + off[None, :]).ravel()
    X, Y = np.meshgrid(s, s)
    dx, dy = bx - ax, by - ay
    if abs(dx) >= abs(dy):
        t = (X - ax) / dx
        inside = (t >= 0) & (t <= 1) & (np.abs(Y - (ay + t * dy)) <= 0.5)
    else:
        t = (Y - ay) / dy
        inside = (t >= 0) & (t <= 1) & (np.abs(X - (ax + t * dx)) <= 0.5)
    return inside.reshape(size, samples, size, samples).mean(axis=(1, 3))


@pytest.mark.parametrize("name", SMOOTH)
def test_antialiased_coverage_against_the_supersampled_ideal_line(name):
    module = __import__(variants.get("line", name).stream.__module__, fromlist=["_"])
    fn = next(getattr(module, a) for a in dir(module) if a.endswith("_pixels"))
    rng = np.random.default_rng(0)
    size, rms = 40, []
    for k in range(120):
        a, b = rng.uniform(5, 35, 2), rng.uniform(5, 35, 2)
        if k % 4 == 0:
            b[1] = a[1] + rng.uniform(-1, 1)  # near horizontal
        if k % 4 == 1:
            b = a + rng.uniform(-2, 2, 2)     # short
        if np.allclose(a, b):
            continue
        ref = ideal_line(*a, *b, size)
        got = pixels_of(fn, [(a, b)], size)
        slope = min(abs(b - a)) / max(abs(b - a))
        assert np.abs(got - ref).max() <= slope / 4 + 1 / 16, (a, b)
        assert abs(got.sum() - ref.sum()) <= 0.1, (a, b)
        rms.append(np.sqrt(((got - ref)[(got + ref) > 0] ** 2).mean()))
    assert np.mean(rms) < 0.05


@pytest.mark.parametrize("name", SMOOTH)
def test_antialiased_lines_are_blended_with_their_coverage(name, tmp_path):
    """White edges on black through the whole pipeline: each pixel is its first fragment's coverage, blended."""
    from softrender.pipeline.draw import batch, vertex_stage
    from softrender.pipeline.rasterize import DEPTH_MAX
    from softrender.scene.model import Camera, Object, RenderState, Scene

    (tmp_path / "t.obj").write_text("v -0.71 -0.62 0\nv 0.83 -0.2 0\nv -0.1 0.77 0\nf 1 2 3\n")
    scene = Scene(render=RenderState(size=(64, 64), clear_color=(0.0, 0.0, 0.0, 1.0), mode="line",
                                     variants={"line": name}),
                  camera=Camera(eye=(0.0, 0.0, 1.0), target=(0.0, 0.0, 0.0), up=(0.0, 1.0, 0.0), fov_y=90.0,
                                near=0.5, far=2.0),
                  lights=[], objects=[Object(shape=None, mesh=str(tmp_path / "t.obj"), shader="color",
                                             color=(1.0, 1.0, 1.0))])
    draws = vertex_stage(scene)
    assert not draws[0].opaque  # coverage in the alpha: the blended path
    b = batch(draws, [0])
    frags = variants.get("line", name).stream(b.screen, b.edges, np.full((64, 64), DEPTH_MAX, np.uint32), 10 ** 9)
    first = np.zeros(64 * 64)
    seen = np.zeros(64 * 64, bool)
    for p, c in zip(frags.pixel, frags.coverage):  # coplanar edges: a later fragment at equal depth fails LESS
        if not seen[p]:
            first[p], seen[p] = c, True
    expected = np.rint(first * 255).reshape(64, 64)[::-1]
    image = softrender.render(scene)
    assert np.abs(image[:, :, 0].astype(int) - expected).max() <= 1
    assert len(np.unique(image[:, :, 0])) > 20  # really shades of grey, not a hard line


def test_the_line_scenes_are_line_scenes():
    for path in LINE_SCENES:
        assert load_scene(path).render.mode == "line", path.name
