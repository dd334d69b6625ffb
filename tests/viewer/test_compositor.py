"""Layout placement and the image view (pure), cutting the images back out of a window screenshot, and the
compositor's sampling: nearest when magnified, linear when shrunk."""

from __future__ import annotations

import types

import numpy as np
import pytest

from viewer import zoom
from viewer.compositor import GAP, LABEL_H, LAYOUTS, MAX_ZOOM, Rect, crop, fit_scale, pane_size, panes, place


def test_fit_scale_fits_with_the_aspect_kept():
    assert fit_scale(500, 400, 160, 120) == pytest.approx(500 / 160)
    assert fit_scale(500, 300, 160, 120) == pytest.approx(300 / 120)
    assert fit_scale(160, 120, 160, 120) == 1.0
    assert fit_scale(80, 120, 160, 120) == 0.5


@pytest.mark.parametrize("layout", LAYOUTS)
def test_fit_placements_stay_inside_their_panes_and_touch_two_sides(layout):
    view = Rect(390, 0, 710, 626)
    for size in ((160, 120), (800, 600), (1, 1), (4000, 100)):
        ps = place(layout, view, size)
        assert len(ps) == (2 if layout == "side_by_side" else 1)
        for p in ps:
            r, pane = p.rect, p.pane
            assert pane.x >= view.x and pane.y >= view.y + LABEL_H
            assert pane.x + pane.w <= view.x + view.w and pane.y + pane.h <= view.y + view.h
            assert r == r.intersect(pane)  # inside its pane
            # the whole image, aspect kept: it fills the pane's width or its height (within a pixel)
            assert abs(r.w - size[0] * p.scale) <= 1 and abs(r.h - size[1] * p.scale) <= 1
            assert pane.w - r.w <= 1 or pane.h - r.h <= 1 or p.scale == MAX_ZOOM


def test_hidden_panel_fills_the_window():
    full = place("software", Rect(0, 0, 1280, 646), (160, 120))[0]
    assert full.pane == Rect(GAP, LABEL_H + GAP, 1280 - 2 * GAP, 646 - LABEL_H - 2 * GAP)
    assert full.rect.h == full.pane.h  # the height is the limit here: the image is as tall as the pane


def test_side_by_side_puts_software_left_and_locks_both_views():
    for z, c in ((None, None), (3.0, (40.0, 30.0)), (0.5, (10.0, 100.0))):
        soft, gl = place("side_by_side", Rect(0, 0, 1000, 600), (160, 120), zoom=z, center=c)
        assert soft.source == "soft" and gl.source == "gl"
        assert soft.pane.x + soft.pane.w < gl.pane.x and soft.scale == gl.scale
        # the same image point at the same place of each pane
        assert soft.origin[0] - soft.pane.x == gl.origin[0] - gl.pane.x and soft.origin[1] == gl.origin[1]


def test_flip_shows_one_then_the_other():
    assert place("flip", Rect(0, 0, 500, 500), (10, 10), flip_shows_gl=False)[0].source == "soft"
    assert place("flip", Rect(0, 0, 500, 500), (10, 10), flip_shows_gl=True)[0].source == "gl"


def test_image_pixel_and_crop_invert_the_placement():
    p = place("software", Rect(0, 0, 400, 400), (30, 20), zoom=4)[0]
    k = int(p.scale)
    assert k == 4 and p.whole
    img = np.random.default_rng(0).integers(0, 255, (20, 30, 4), dtype=np.uint8)
    window = np.zeros((400, 400, 4), np.uint8)
    window[p.rect.y:p.rect.y + p.rect.h, p.rect.x:p.rect.x + p.rect.w] = img.repeat(k, 0).repeat(k, 1)
    assert np.array_equal(crop(window, p), img)
    assert p.image_pixel(p.rect.x + 5 * k + k - 1, p.rect.y + 7 * k) == (5, 7)
    assert p.image_pixel(p.rect.x - 1, p.rect.y) is None
    assert p.pixel_rect(5, 7) == Rect(p.rect.x + 5 * k, p.rect.y + 7 * k, k, k)
    shrunk = place("software", Rect(0, 0, 100, 100), (300, 200))[0]
    assert shrunk.scale < 1 and crop(window, shrunk) is None
    zoomed = place("software", Rect(0, 0, 100, 100), (300, 200), zoom=2)[0]  # larger than its pane
    assert not zoomed.whole and crop(window, zoomed) is None and zoomed.rect == zoomed.pane


def test_zoomed_view_maps_the_center_to_the_pane_centre():
    p = place("software", Rect(0, 0, 801, 601), (160, 120), zoom=8, center=(80.5, 60.25))[0]
    mx, my = p.pane.x + p.pane.w / 2, p.pane.y + p.pane.h / 2
    x, y = p.window_point(80.5, 60.25)
    assert abs(x - mx) <= 0.5 and abs(y - my) <= 0.5  # the origin is rounded to a whole pixel
    assert p.origin == (int(p.origin[0]), int(p.origin[1]))
    assert p.image_pixel(x, y) == (80, 60)
    u0, v0, u1, v1 = p.uv(p.rect)  # the visible part of the image, in texture coordinates
    assert 0 < u0 < u1 < 1 and 0 < v0 < v1 < 1
    assert u1 - u0 == pytest.approx(p.rect.w / (160 * 8)) and v1 - v0 == pytest.approx(p.rect.h / (120 * 8))


def test_pane_size_is_the_pane_of_each_image():
    view = Rect(390, 0, 890, 646)
    for layout in LAYOUTS:
        assert pane_size(layout, view) == (panes(layout, view)[0].w, panes(layout, view)[0].h)
        # a render of the pane's size is shown at 1:1, filling it
        p = place(layout, view, pane_size(layout, view))[0]
        assert p.scale == 1.0 and p.rect == p.pane


def _view(layout="side_by_side", size=(160, 120), z=None, c=None, area=Rect(0, 0, 1000, 600)):
    v = types.SimpleNamespace(zoom=z, center=c, placements=[])
    v.placements = place(layout, area, size, zoom=z, center=c)
    return v


def _replace(v, size=(160, 120), area=Rect(0, 0, 1000, 600)):
    v.placements = place("side_by_side", area, size, zoom=v.zoom, center=v.center)


def test_zoom_steps_go_along_the_ladder():
    assert zoom.step_zoom(1.0, 1) == 2.0 and zoom.step_zoom(2.0, -1) == 1.0
    assert zoom.step_zoom(2.6, 1) == 3.0 and zoom.step_zoom(2.6, -1) == 2.0  # from between two rungs
    assert zoom.step_zoom(64.0, 1) == 64.0 and zoom.step_zoom(1 / 16, -1) == 1 / 16
    assert all(z == int(z) for z in zoom.ZOOM_STEPS if z >= 1)  # whole zooms when magnified


def test_zoom_at_a_point_keeps_the_image_point_under_it():
    v = _view()
    at = (300.0, 250.0)
    before = v.placements[0]
    u = ((at[0] - before.origin[0]) / before.scale, (at[1] - before.origin[1]) / before.scale)
    zoom.zoom_by(v, 2, at)
    _replace(v)
    after = v.placements[0]
    assert after.scale == zoom.step_zoom(zoom.step_zoom(before.scale, 1), 1)
    x, y = after.window_point(*u)
    assert abs(x - at[0]) <= 1 and abs(y - at[1]) <= 1  # (the origin is rounded to a whole pixel)


def test_pan_moves_the_image_with_the_drag_and_fit_comes_back():
    v = _view(z=4.0, c=(80.0, 60.0))
    o = v.placements[0].origin
    zoom.pan(v, 24, -12)
    _replace(v)
    assert v.placements[0].origin == (o[0] + 24, o[1] - 12)
    zoom.one_to_one(v)
    _replace(v)
    assert v.placements[0].scale == 1.0
    zoom.fit(v)
    assert v.zoom is None and v.center is None
    w = _view()  # panning from fit fixes the zoom at the fit scale
    s = w.placements[0].scale
    zoom.pan(w, 10, 0)
    assert w.zoom == s


def _draw(gl_context, image, p, window):
    from viewer.compositor import Compositor

    ctx = gl_context
    comp = Compositor(ctx)
    tex = comp.upload("soft", image)
    fbo = ctx.framebuffer(color_attachments=[ctx.texture(window, 4)])
    comp.draw(fbo, window, [p], {"soft": (tex, True)})
    out = np.frombuffer(fbo.read(components=4, alignment=1), np.uint8).reshape(window[1], window[0], 4)[::-1]
    # (not released: the compositor left it bound, and moderngl rebinds the bound framebuffer after a clear,
    # so releasing it would leave the session's context an error for the next GL test)
    assert ctx.error == "GL_NO_ERROR"
    return out


def test_magnified_nearest_and_shrunk_linear(gl_context):
    rng = np.random.default_rng(3)
    img = rng.integers(0, 255, (12, 16, 4), dtype=np.uint8)
    img[..., 3] = 255
    # magnified 3x, partly outside its pane: every window pixel is exactly its image pixel (nearest)
    p = place("software", Rect(0, 0, 60, 60), (16, 12), zoom=3, center=(5.0, 4.0))[0]
    out = _draw(gl_context, img, p, (60, 60))
    r = p.rect
    ys, xs = np.mgrid[r.y:r.y + r.h, r.x:r.x + r.w]
    expected = img[((ys + 0.5 - p.origin[1]) // 3).astype(int), ((xs + 0.5 - p.origin[0]) // 3).astype(int)]
    assert np.array_equal(out[r.y:r.y + r.h, r.x:r.x + r.w], expected)
    # shrunk to 1/2: linear, each window pixel the mean of a 2 x 2 block (nearest would pick one of them)
    big = np.zeros((24, 32, 4), np.uint8)
    big[..., 3] = 255
    big[::2, ::2, :3] = 200
    q = place("software", Rect(0, 0, 16 + 2 * GAP, 12 + LABEL_H + 2 * GAP), (32, 24))[0]
    assert q.scale == 0.5
    out = _draw(gl_context, big, q, (16 + 2 * GAP, 12 + LABEL_H + 2 * GAP))
    inner = out[q.rect.y:q.rect.y + q.rect.h, q.rect.x:q.rect.x + q.rect.w, 0].astype(int)
    assert np.abs(inner - 50).max() <= 1
