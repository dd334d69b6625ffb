"""The layouts: where the software image, the OpenGL image and their difference go in the window, and drawing them.

:func:`place` is pure: for a layout, the view area and the image size it
returns :class:`Placement` s (window pixel rectangles, y down). Images are
shown at the largest whole zoom that fits (1x, 2x, ...), so every window pixel
shows exactly one image pixel and a screenshot of a half is the image itself;
only an image larger than its area is shrunk (by a fraction, nearest pixel).

:class:`Compositor` draws placements with one small program: a textured quad per
placement, sampled nearest (no blur, no rounding), from a texture whose rows
run top-down (an uploaded image) or bottom-up (a GL framebuffer's colour
attachment). ``wipe`` draws the software image left of the split line and the
OpenGL image right of it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

LAYOUTS = ("side_by_side", "software", "opengl", "wipe", "flip", "difference")
LAYOUT_LABELS = {
    "side_by_side": "side by side", "software": "software only", "opengl": "OpenGL only",
    "wipe": "wipe", "flip": "flip", "difference": "difference",
}
GAP = 8          # pixels between and around images
LABEL_H = 22     # room above an image for its caption
MAX_ZOOM = 8
BACKGROUND = (0.16, 0.16, 0.18, 1.0)


@dataclass(frozen=True)
class Rect:
    """A window rectangle in pixels, origin at the top left, y down."""

    x: int
    y: int
    w: int
    h: int

    def contains(self, px: float, py: float) -> bool:
        return self.x <= px < self.x + self.w and self.y <= py < self.y + self.h


@dataclass(frozen=True)
class Placement:
    """One image drawn in the window.

    Attributes
    ----------
    source : str, ``"soft"``, ``"gl"``, ``"diff"`` or ``"wipe"`` (soft left of the split, gl right)
    rect : Rect, where it is drawn
    scale : float, window pixels per image pixel (a whole number unless the image had to shrink)
    label : str, the caption above it
    """

    source: str
    rect: Rect
    scale: float
    label: str

    def image_pixel(self, px: float, py: float, size: tuple[int, int]) -> tuple[int, int] | None:
        """The image pixel ``(column, row)``, row 0 at the top, under window point ``(px, py)``; None outside."""
        if not self.rect.contains(px, py):
            return None
        w, h = size
        col = min(int((px - self.rect.x) / self.scale), w - 1)
        row = min(int((py - self.rect.y) / self.scale), h - 1)
        return col, row


def fit_scale(avail_w: float, avail_h: float, img_w: int, img_h: int) -> float:
    """The largest whole zoom (up to :data:`MAX_ZOOM`) at which the image fits; below 1 only if it must."""
    s = min(avail_w / img_w, avail_h / img_h)
    if s >= 1.0:
        return float(min(int(s), MAX_ZOOM))
    return max(s, 1e-3)


def place(layout: str, view: Rect, size: tuple[int, int], flip_shows_gl: bool = False) -> list[Placement]:
    """The placements of ``layout`` inside the ``view`` rectangle for images of ``size = (w, h)``."""
    w, h = size
    if layout == "side_by_side":
        avail_w, avail_h = (view.w - 3 * GAP) / 2, view.h - LABEL_H - 2 * GAP
        s = fit_scale(avail_w, avail_h, w, h)
        iw, ih = max(int(math.floor(w * s)), 1), max(int(math.floor(h * s)), 1)
        total = 2 * iw + GAP
        x0 = view.x + max((view.w - total) // 2, GAP)
        y0 = view.y + LABEL_H + GAP + max(int(avail_h - ih) // 2, 0)
        return [Placement("soft", Rect(x0, y0, iw, ih), s, "software"),
                Placement("gl", Rect(x0 + iw + GAP, y0, iw, ih), s, "OpenGL")]
    source, label = {
        "software": ("soft", "software"), "opengl": ("gl", "OpenGL"),
        "wipe": ("wipe", "wipe: software | OpenGL"), "difference": ("diff", "difference"),
        "flip": ("gl", "flip: OpenGL") if flip_shows_gl else ("soft", "flip: software"),
    }[layout]
    avail_w, avail_h = view.w - 2 * GAP, view.h - LABEL_H - 2 * GAP
    s = fit_scale(avail_w, avail_h, w, h)
    iw, ih = max(int(math.floor(w * s)), 1), max(int(math.floor(h * s)), 1)
    x0 = view.x + max((view.w - iw) // 2, GAP)
    y0 = view.y + LABEL_H + GAP + max(int(avail_h - ih) // 2, 0)
    return [Placement(source, Rect(x0, y0, iw, ih), s, label)]


def crop(window_image: np.ndarray, p: Placement) -> np.ndarray | None:
    """The image as drawn at ``p``, cut back out of a window screenshot (row 0 at the top).

    Exact at a whole zoom (one window pixel per image pixel after taking
    every ``scale``-th one); None for a shrunk image, which lost pixels.
    """
    k = p.scale
    if k < 1 or k != int(k):
        return None
    k = int(k)
    r = p.rect
    return np.ascontiguousarray(window_image[r.y:r.y + r.h:k, r.x:r.x + r.w:k])


_VERTEX = """
#version 330
uniform vec4 rect;      // x, y, w, h in window pixels, y down
uniform vec4 uv_rect;   // u0, v0, u1, v1: the texture coordinates at the rectangle's top left and bottom right
uniform vec2 window;    // window size in pixels
out vec2 uv;
void main() {
    vec2 corner = vec2(gl_VertexID & 1, gl_VertexID >> 1);      // triangle strip: (0,0) (1,0) (0,1) (1,1)
    vec2 p = rect.xy + corner * rect.zw;
    uv = mix(uv_rect.xy, uv_rect.zw, corner);
    gl_Position = vec4(2.0 * p.x / window.x - 1.0, 1.0 - 2.0 * p.y / window.y, 0.0, 1.0);
}
"""

# Nearest sampling: at a whole zoom k a window pixel centre maps to u * w = i + (j + 0.5) / k, safely
# inside texel i, so each image pixel lands on exactly k x k window pixels.
_FRAGMENT = """
#version 330
uniform sampler2D tex;
uniform bool solid;
uniform vec4 color;
in vec2 uv;
out vec4 frag;
void main() {
    frag = solid ? color : texture(tex, uv);
}
"""


class Compositor:
    """Draws placements into a framebuffer of the window's context.

    Parameters
    ----------
    ctx : moderngl.Context, the window's context
    """

    def __init__(self, ctx):
        self.ctx = ctx
        self.prog = ctx.program(vertex_shader=_VERTEX, fragment_shader=_FRAGMENT)
        self.vao = ctx.vertex_array(self.prog, [])
        self.prog["tex"] = 0
        self._textures: dict[str, object] = {}

    def upload(self, name: str, image: np.ndarray):
        """Copy an ``(H, W, 4) uint8`` image (row 0 at the top) into texture ``name``; returns the texture."""
        h, w = image.shape[:2]
        tex = self._textures.get(name)
        if tex is None or tex.size != (w, h):
            if tex is not None:
                tex.release()
            tex = self.ctx.texture((w, h), 4, alignment=1)
            tex.filter = (self.ctx.NEAREST, self.ctx.NEAREST)
            self._textures[name] = tex
        tex.write(np.ascontiguousarray(image, np.uint8).tobytes())
        return tex

    def texture(self, name: str):
        return self._textures.get(name)

    def _quad(self, rect: Rect, window, uv=(0.0, 0.0, 1.0, 1.0), color=None):
        self.prog["rect"] = (rect.x, rect.y, rect.w, rect.h)
        self.prog["uv_rect"] = uv
        self.prog["window"] = window
        self.prog["solid"] = color is not None
        if color is not None:
            self.prog["color"] = color
        self.vao.render(mode=self.ctx.TRIANGLE_STRIP, vertices=4)

    def _image(self, rect: Rect, window, texture, top_down: bool, u0: float = 0.0, u1: float = 1.0):
        texture.filter = (self.ctx.NEAREST, self.ctx.NEAREST)
        texture.use(0)
        v_top, v_bottom = (0.0, 1.0) if top_down else (1.0, 0.0)
        self._quad(rect, window, (u0, v_top, u1, v_bottom))

    def draw(self, fbo, window_size, placements, textures: dict, split_fraction: float = 0.5) -> None:
        """Clear ``fbo`` and draw each placement from ``textures`` (source name -> (texture, top_down)).

        ``top_down``: the texture's first row is the image's top (an uploaded
        image) rather than its bottom (a GL framebuffer). A placement whose
        texture is missing (no frame yet) is drawn as a dark box.
        """
        ctx = self.ctx
        fbo.use()
        ctx.viewport = (0, 0, *window_size)
        ctx.disable(ctx.DEPTH_TEST | ctx.CULL_FACE | ctx.BLEND)
        ctx.wireframe = False
        fbo.clear(*BACKGROUND)
        for p in placements:
            r = p.rect
            names = ("soft", "gl") if p.source == "wipe" else (p.source,)
            if any(textures.get(n) is None for n in names):
                self._quad(r, window_size, color=(0.08, 0.08, 0.09, 1.0))
                continue
            if p.source != "wipe":
                self._image(r, window_size, *textures[p.source])
                continue
            # wipe: software left of the split line, OpenGL right of it, one texture mapping across both
            split = int(round(r.x + split_fraction * r.w))
            left_w = min(max(split - r.x, 0), r.w)
            u = left_w / r.w
            if left_w > 0:
                self._image(Rect(r.x, r.y, left_w, r.h), window_size, *textures["soft"], 0.0, u)
            if left_w < r.w:
                self._image(Rect(r.x + left_w, r.y, r.w - left_w, r.h), window_size, *textures["gl"], u, 1.0)
            yellow = (1.0, 0.85, 0.1, 1.0)
            self._quad(Rect(split - 1, r.y, 2, r.h), window_size, color=yellow)
            self._quad(Rect(split - 4, r.y + r.h // 2 - 12, 8, 24), window_size, color=yellow)
