"""Layout placement (pure) and cutting the images back out of a window screenshot."""

from __future__ import annotations

import numpy as np
import pytest

from viewer.compositor import LAYOUTS, Rect, crop, fit_scale, place


def test_fit_scale_prefers_whole_zooms():
    assert fit_scale(500, 400, 160, 120) == 3.0
    assert fit_scale(160, 120, 160, 120) == 1.0
    assert fit_scale(80, 120, 160, 120) == 0.5
    assert fit_scale(10_000, 10_000, 10, 10) == 8.0


@pytest.mark.parametrize("layout", LAYOUTS)
def test_placements_stay_inside_the_view(layout):
    view = Rect(390, 0, 710, 626)
    for size in ((160, 120), (800, 600), (1, 1), (4000, 100)):
        ps = place(layout, view, size)
        assert len(ps) == (2 if layout == "side_by_side" else 1)
        for p in ps:
            assert p.rect.x >= view.x and p.rect.y >= view.y
            assert p.rect.x + p.rect.w <= view.x + view.w and p.rect.y + p.rect.h <= view.y + view.h
            assert p.rect.w == max(int(size[0] * p.scale), 1) and p.rect.h == max(int(size[1] * p.scale), 1)


def test_side_by_side_puts_software_left():
    soft, gl = place("side_by_side", Rect(0, 0, 1000, 600), (160, 120))
    assert soft.source == "soft" and gl.source == "gl"
    assert soft.rect.x + soft.rect.w < gl.rect.x and soft.rect.y == gl.rect.y and soft.scale == gl.scale


def test_flip_shows_one_then_the_other():
    assert place("flip", Rect(0, 0, 500, 500), (10, 10), flip_shows_gl=False)[0].source == "soft"
    assert place("flip", Rect(0, 0, 500, 500), (10, 10), flip_shows_gl=True)[0].source == "gl"


def test_image_pixel_and_crop_invert_the_placement():
    p = place("software", Rect(0, 0, 400, 400), (30, 20))[0]
    k = int(p.scale)
    assert k > 1
    img = np.random.default_rng(0).integers(0, 255, (20, 30, 4), dtype=np.uint8)
    window = np.zeros((400, 400, 4), np.uint8)
    window[p.rect.y:p.rect.y + p.rect.h, p.rect.x:p.rect.x + p.rect.w] = img.repeat(k, 0).repeat(k, 1)
    assert np.array_equal(crop(window, p), img)
    assert p.image_pixel(p.rect.x + 5 * k + k - 1, p.rect.y + 7 * k, (30, 20)) == (5, 7)
    assert p.image_pixel(p.rect.x - 1, p.rect.y, (30, 20)) is None
    shrunk = place("software", Rect(0, 0, 100, 100), (300, 200))[0]
    assert shrunk.scale < 1 and crop(window, shrunk) is None
