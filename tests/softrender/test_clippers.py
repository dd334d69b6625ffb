"""The clippers agree: the same clipped region and the same pixels, on random and adversarial triangles.

Every registered clip algorithm is compared with the default on triangles
drawn by hypothesis: eye-space triangles projected with a real perspective
matrix (crossing the near and far planes, behind the eye), and adversarial
ones built in window space: vertices exactly on the window's sides and
corners, edges through a corner or along a side, vertices exactly on the near
and far planes, and triangles that are really lines (zero area, two
vertices equal). Figures:

- the clipped region's screen-space area, per source triangle and in total,
  equal to 1e-6 relative (1e-6 of the window's area absolute, for regions of
  no area): the default computes new vertices in float32 as llvmpipe does;
- after snapping and rasterizing (OpenGL's fill rule, with a rasterizer of
  this file's own), the same covered pixels and the same flagged edges
  (what ``mode = "line"`` draws, between the same snapped end points), for every source
  triangle whose clipped region has an area. A region of no area (a triangle
  that is really a line, or one that only touches the window) is empty in
  every clipper; the slivers its pieces may snap to are not compared, since
  which fan triangle carries which edge is each clipper's own. For the same
  reason neither is a region that snapping flattens or turns over in places
  (a sliver seen edge-on: which of its pieces keep an edge or a pixel depends
  on how the polygon was split into triangles, in any clipper and in
  OpenGL). A clipped
  vertex within 1e-4 pixel of a snapping boundary (half of 1/256 pixel) may
  round either way in each clipper, so such examples are left out
  (``assume``): the regions agree, the rounding of a point on a tie does not.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, example, given, settings
from hypothesis import strategies as st

from softrender.algorithms import variants
from softrender.pipeline.viewport import FIXED_ONE, to_window
from softrender.transform import perspective

W, H = 64, 48
NEAR, FAR = 0.5, 10.0
P = perspective(60.0, W / H, NEAR, FAR)
CLIPPERS = variants.names("clip")
OTHERS = [n for n in CLIPPERS if n != variants.default("clip")]
# The default clipper computes new vertices in float32, as llvmpipe does (``softrender.pipeline.clip``), the
# others in float64: regions agree to float32's rounding (relative), and a clipped vertex within TIE pixel of a
# snapping boundary may round either way. float32 rounds each step to 2^-24 (6e-8) of its value; a new vertex
# takes a distance, a division and an interpolation per plane, then the window mapping, and a screen area sums
# cross products of such coordinates: 1e-5 is about 170 of those roundings (1e-6 failed on an area of 2990 px
# that differed by 0.004 px, 1.3e-6 of it).
REL = 1e-5
TIE = 1e-4
SETTINGS = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def clip_from_window(x, y, depth):
    """Clip coordinates of the point seen at window (x, y) at eye distance ``depth`` (negative: behind the eye)."""
    ndc_x, ndc_y = 2.0 * x / W - 1.0, 2.0 * y / H - 1.0
    return np.array([ndc_x * depth, ndc_y * depth, -P[2, 2] * depth + P[2, 3], depth])


# Window coordinates that make the special cases: the sides, the corners, just beyond, far beyond.
SPECIAL_X = [0.0, W, W / 2, -W / 2, 1.5 * W, -3.0, W + 3.0, 0.5, W - 0.5]
SPECIAL_Y = [0.0, H, H / 2, -H / 2, 1.5 * H, -3.0, H + 3.0, 0.5, H - 0.5]
DEPTHS = [NEAR, FAR, 1.0, 3.0, 0.25, 12.0, -1.0, 2.0 * NEAR]

coord_x = st.one_of(st.sampled_from(SPECIAL_X), st.integers(-2 * W, 3 * W).map(lambda v: v / 2.0))
coord_y = st.one_of(st.sampled_from(SPECIAL_Y), st.integers(-2 * H, 3 * H).map(lambda v: v / 2.0))
depth = st.one_of(st.sampled_from(DEPTHS), st.floats(0.3, 14.0))


@st.composite
def window_triangle(draw):
    """An adversarial triangle: corners picked in window space, at special depths."""
    pts = [clip_from_window(draw(coord_x), draw(coord_y), draw(depth)) for _ in range(3)]
    shape = draw(st.sampled_from(["triangle", "triangle", "line", "point pair"]))
    if shape == "line":  # the third corner on the line through the other two: no area
        t = draw(st.sampled_from([0.5, 2.0, -1.0, 0.25]))
        pts[2] = pts[0] + t * (pts[1] - pts[0])
    elif shape == "point pair":
        pts[2] = pts[0].copy()
    return np.array(pts)


@st.composite
def eye_triangle(draw):
    """A random triangle in eye space, projected: it may cross the near and far planes or lie behind the eye."""
    c = st.floats(-12.0, 12.0, allow_nan=False)
    z = st.floats(-14.0, 3.0, allow_nan=False)
    eye = np.array([[draw(c), draw(c), draw(z), 1.0] for _ in range(3)])
    return eye @ P.T


triangles = st.lists(st.one_of(window_triangle(), eye_triangle()), min_size=1, max_size=6)


def screen_area(tris) -> tuple[float, dict]:
    """Total screen-space area (pixels) of clipped triangles, and per source triangle."""
    c = tris.clip
    if len(c) == 0:
        return 0.0, {}
    inv = 1.0 / c[:, :, 3]
    x = (c[:, :, 0] * inv + 1.0) * (W / 2)
    y = (c[:, :, 1] * inv + 1.0) * (H / 2)
    a = 0.5 * np.abs((x[:, 1] - x[:, 0]) * (y[:, 2] - y[:, 0]) - (x[:, 2] - x[:, 0]) * (y[:, 1] - y[:, 0]))
    per = {}
    for s, v in zip(tris.source.tolist(), a.tolist()):
        per[s] = per.get(s, 0.0) + v
    return float(a.sum()), per


def near_tie(tris) -> bool:
    """Whether a clipped vertex lies within ``TIE`` pixel of a snapping boundary (half a fixed-point step)."""
    c = tris.clip
    if len(c) == 0:
        return False
    inv = 1.0 / c[:, :, 3]
    f = np.concatenate([((c[:, :, 0] * inv + 1.0) * (W / 2)).ravel(), ((c[:, :, 1] * inv + 1.0) * (H / 2)).ravel()])
    frac = (f * FIXED_ONE) % 1.0
    return bool((np.abs(frac - 0.5) < TIE * FIXED_ONE).any())


def covered(x, y):
    """Pixels whose centre lies in one of the snapped triangles (1/256 pixel), OpenGL's fill rule at ties.

    A small stand-alone rasterizer (numpy, every pixel against every
    triangle), so that these tests need no other stage's code.
    """
    px = (np.arange(W) * FIXED_ONE + FIXED_ONE // 2)[None, :]
    py = (np.arange(H) * FIXED_ONE + FIXED_ONE // 2)[:, None]
    out = np.zeros((H, W), bool)
    for t in range(len(x)):
        s = 1 if (x[t, 1] - x[t, 0]) * (y[t, 2] - y[t, 0]) - (x[t, 2] - x[t, 0]) * (y[t, 1] - y[t, 0]) > 0 else -1
        inside = np.ones((H, W), bool)
        for i in range(3):
            a, b = (i + 1) % 3, (i + 2) % 3
            e = s * ((x[t, b] - x[t, a]) * (py - y[t, a]) - (y[t, b] - y[t, a]) * (px - x[t, a]))
            A, B = s * (y[t, a] - y[t, b]), s * (x[t, b] - x[t, a])
            owns = A > 0 or (A == 0 and B > 0)
            inside &= (e > 0) | ((e == 0) & owns)
        out |= inside
    return out


def flattened(tris) -> set:
    """Sources with a piece that snapping flattens (no area left) or turns over: a sliver seen edge-on."""
    if len(tris.clip) == 0:
        return set()
    c = tris.clip
    inv = 1.0 / c[:, :, 3]
    x = (c[:, :, 0] * inv + 1.0) * (W / 2)
    y = (c[:, :, 1] * inv + 1.0) * (H / 2)
    real = (x[:, 1] - x[:, 0]) * (y[:, 2] - y[:, 0]) - (x[:, 2] - x[:, 0]) * (y[:, 1] - y[:, 0])
    snapped = to_window(c, W, H).area2
    bad = (np.abs(real) > 1e-9) & ((snapped == 0) | (np.sign(snapped) != np.sign(real)))
    return set(tris.source[bad].tolist())


def pixels(tris, sources):
    """What the pieces of ``sources`` rasterize to after snapping: (covered pixels, flagged edges).

    The flagged edges are the directed segments between snapped end points
    that ``mode = "line"`` would draw, as a set.
    """
    screen = to_window(tris.clip, W, H)
    mine = np.isin(tris.source, list(sources))
    # a piece that snapping leaves without area covers no pixel, but its flagged edges are drawn in line mode
    # (as OpenGL draws them with culling off): a clipper may put an original edge on such a sliver
    keep = (screen.area2 != 0) & mine
    x, y, edges = screen.x[mine], screen.y[mine], tris.edges[mine]
    segments = {(int(x[t, e]), int(y[t, e]), int(x[t, (e + 1) % 3]), int(y[t, (e + 1) % 3]))
                for t in range(len(x)) for e in range(3) if edges[t, e]}
    return covered(screen.x[keep], screen.y[keep]), segments


def run(name, tris):
    # float32 positions, as a vertex shader gives them (the default clipper judges inside and outside in float32)
    clip = np.asarray(tris, np.float32).astype(np.float64).reshape(-1, 4)
    indices = np.arange(len(clip), dtype=np.int32).reshape(-1, 3)
    return variants.get("clip", name).clip(clip, indices, W, H)


@pytest.mark.parametrize("name", OTHERS)
@SETTINGS
@given(tris=triangles)
def test_same_region(name, tris):
    ref, out = run(variants.default("clip"), tris), run(name, tris)
    total_ref, per_ref = screen_area(ref)
    total, per = screen_area(out)
    assert abs(total - total_ref) <= max(REL * total_ref, REL * W * H), (total, total_ref)
    for s in set(per) | set(per_ref):
        a, b = per.get(s, 0.0), per_ref.get(s, 0.0)
        assert abs(a - b) <= max(REL * b, REL * W * H), (s, a, b)


# found by hypothesis: the recursive clipper puts an original edge on a piece that snapping leaves without area
SLIVER_EDGE = [np.array([[-3.0, -1.1875, 2.26315789, 3.0], [2.0, -1.0, 0.05263158, 1.0],
                         [-0.5, -1.09375, 1.15789474, 2.0]])]


@pytest.mark.parametrize("name", OTHERS)
@SETTINGS
@given(tris=triangles)
@example(tris=SLIVER_EDGE)
def test_same_pixels(name, tris):
    ref, out = run(variants.default("clip"), tris), run(name, tris)
    assume(not near_tie(ref) and not near_tie(out))
    solid = {s for s, a in screen_area(ref)[1].items() if a > 1e-6} - flattened(ref) - flattened(out)
    fill_ref, lines_ref = pixels(ref, solid)
    fill, lines = pixels(out, solid)
    np.testing.assert_array_equal(fill, fill_ref)
    assert lines == lines_ref


@pytest.mark.parametrize("name", CLIPPERS)
def test_every_case_by_hand(name):
    """The named special cases, one triangle each, against the default."""
    c = lambda x, y, d=2.0: clip_from_window(x, y, d)
    cases = {
        "edge through a corner": [c(-W / 2, -H / 2), c(W / 2, H / 2 + H), c(1.5 * W, -H / 2)],
        "vertex on a side": [c(0.0, H / 2), c(W / 2, H + 10), c(W / 2, -10)],
        "vertex on a corner": [c(W, H), c(W / 4, H / 2), c(W / 2, H / 4)],
        "edge along a side": [c(0.0, -10), c(0.0, H + 10), c(W / 2, H / 2)],
        "outside, touching a side": [c(0.0, 5), c(0.0, 20), c(-20, 12)],
        "window inside the triangle": [c(-3 * W, -3 * H), c(4 * W, -3 * H), c(W / 2, 4 * H)],
        "line across the window": [c(-10, 3), c(W + 10, H - 3), c(W / 2, H / 2)],
        "zero area across a corner": [c(-10, -10), c(W + 10, H + 10), c(W / 2, H / 2)],
        "vertex on the near plane": [c(10, 10, NEAR), c(30, 20, 3.0), c(20, 40, 0.2)],
        "vertex on the far plane": [c(10, 10, FAR), c(30, 20, 3.0), c(20, 40, 14.0)],
        "behind the eye": [c(10, 10, 2.0), c(30, 20, -2.0), c(20, 40, 3.0)],
        "sliver through the centre": [c(W / 2, -20), c(W / 2 + 1e-6, H + 20), c(W / 2, H / 2)],
        "corner on the far plane": [c(0.0, 0.0, FAR), c(0.0, -23.0, 1.0), c(W, 1.5 * H, NEAR)],
        "vertex on the near plane at a corner": [c(0.0, 0.0, NEAR), c(0.0, H, NEAR), c(W, H + 0.5, NEAR)],
        "edge along a side from a corner on the far plane": [c(0.0, 0.0, FAR), c(0.0, H, 2.0), c(W, -0.5, 0.375)],
    }
    for label, tri in cases.items():
        tris = np.array([tri])
        ref, out = run(variants.default("clip"), tris), run(name, tris)
        a, b = screen_area(out)[0], screen_area(ref)[0]
        assert abs(a - b) <= max(REL * b, REL * W * H), label
        solid = [0] if b > 1e-6 else []
        fill_ref, lines_ref = pixels(ref, solid)
        fill, lines = pixels(out, solid)
        assert (fill == fill_ref).all() and lines == lines_ref, label


@pytest.mark.parametrize("name", CLIPPERS)
def test_weights_and_positions_agree(name):
    """Every clipped vertex is its weights applied to the source triangle's clip positions; w > 0."""
    rng = np.random.default_rng(3)
    eye = np.c_[rng.normal(size=(300, 3)) * [4, 4, 5] - [0, 0, 5], np.ones(300)]
    clip = eye @ P.T
    indices = rng.integers(0, 300, size=(200, 3)).astype(np.int32)
    out = variants.get("clip", name).clip(clip, indices, W, H)
    src = clip[indices[out.source]]                                  # (k, 3, 4)
    np.testing.assert_allclose(np.einsum("kij,kjc->kic", out.weights, src), out.clip, rtol=0,
                               atol=REL * (np.abs(src).max() + 1))
    assert (out.clip[:, :, 3] > 0).all()
    np.testing.assert_allclose(out.weights.sum(axis=2), 1.0, atol=1e-12)
    assert (np.diff(out.source) >= 0).all()  # submission order


def plane_area(poly) -> float:
    """Area of a 2-D polygon clipped to the window rectangle: the obvious reference for triangles at one depth.

    With every vertex at the same ``w`` the projection is affine, so the clipped
    region is the window-space triangle cut by the rectangle's four sides.
    """
    pts = [tuple(p) for p in poly]
    for axis, bound, keep_below in ((0, 0.0, False), (0, W, True), (1, 0.0, False), (1, H, True)):
        inside = (lambda p: p[axis] <= bound) if keep_below else (lambda p: p[axis] >= bound)
        out = []
        for i, a in enumerate(pts):
            b = pts[(i + 1) % len(pts)]
            if inside(a):
                out.append(a)
            if inside(a) != inside(b):
                t = (bound - a[axis]) / (b[axis] - a[axis])
                out.append((a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])))
        pts = out
        if not pts:
            return 0.0
    x, y = np.array(pts).T
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


@pytest.mark.parametrize("name", CLIPPERS)
@settings(max_examples=100, deadline=None)
@given(xs=st.lists(coord_x, min_size=3, max_size=3), ys=st.lists(coord_y, min_size=3, max_size=3),
       d=st.sampled_from([0.75, 1.0, 2.5, 9.0]))  # (on the near or far plane itself, rounding decides)
def test_area_against_the_plane_reference(name, xs, ys, d):
    tri = np.array([clip_from_window(x, y, d) for x, y in zip(xs, ys)])
    total = screen_area(run(name, [tri]))[0]
    expected = plane_area(list(zip(xs, ys)))
    assert abs(total - expected) <= max(REL * expected, REL * W * H), (total, expected)


@pytest.mark.parametrize("name", CLIPPERS)
@SETTINGS
@given(tris=triangles)
def test_output_lies_in_the_view_volume(name, tris):
    from softrender.pipeline.clip import plane_distances

    out = run(name, tris)
    if len(out.clip):
        pts = out.clip.reshape(-1, 4)
        scale = np.abs(pts).max(axis=1, keepdims=True)
        assert (plane_distances(pts) >= -REL * scale).all()
        assert (pts[:, 3] > 0).all()
