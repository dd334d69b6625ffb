"""The layouts: where the software image, the OpenGL image and their difference go in the window, and drawing them.

:func:`place` is pure: for a layout, the view area and the image size it
returns :class:`Placement` s (window pixel rectangles, y down). Images are
shown at the largest whole zoom that fits (1x, 2x, ...), so every window pixel
shows exactly one image pixel and a screenshot of a half is the image itself;
only an image larger than its area is shrunk (by a fraction, nearest pixel).

:class:`Compositor` draws placements with one small program: a quad per
placement whose fragment shader fetches the texel under each window pixel
with ``texelFetch`` (no filtering, so no blur and no rounding), from
a texture whose rows run top-down (an uploaded image) or bottom-up (a GL
framebuffer's colour attachment). ``wipe`` shows image A left of the split
line and B right of it.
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
uniform vec2 window;    // window size in pixels
void main() {
    vec2 corner = vec2(gl_VertexID & 1, gl_VertexID >> 1);      // triangle strip: (0,0) (1,0) (0,1) (1,1)
    vec2 p = rect.xy + corner * rect.zw;
    gl_Position = vec4(2.0 * p.x / window.x - 1.0, 1.0 - 2.0 * p.y / window.y, 0.0, 1.0);
}
"""

_FRAGMENT = """
#version 330
uniform sampler2D tex_a;
uniform sampler2D tex_b;
uniform bool top_down_a;    // rows stored top first (an uploaded image) or bottom first (a GL framebuffer)
uniform bool top_down_b;
uniform int mode;           // 0: image A, 1: wipe (A left of split_x, B right), 2: solid colour
uniform float split_x;      // window x of the wipe line
uniform vec4 rect;
uniform vec2 window;
uniform vec4 color;
out vec4 frag;

vec4 fetch(sampler2D t, bool top_down, vec2 local) {
    ivec2 size = textureSize(t, 0);
    vec2 scale = rect.zw / vec2(size);
    ivec2 texel = clamp(ivec2(floor(local / scale)), ivec2(0), size - 1);
    if (!top_down) texel.y = size.y - 1 - texel.y;
    return texelFetch(t, texel, 0);
}

void main() {
    if (mode == 2) { frag = color; return; }
    vec2 p = vec2(gl_FragCoord.x, window.y - gl_FragCoord.y);   // window pixel centre, y down
    vec2 local = p - rect.xy;
    if (mode == 1 && p.x >= split_x) frag = fetch(tex_b, top_down_b, local);
    else frag = fetch(tex_a, top_down_a, local);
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
        self.prog["tex_a"] = 0
        self.prog["tex_b"] = 1
        self._textures: dict[str, object] = {}

    def upload(self, name: str, image: np.ndarray):
        """Copy an ``(H, W, 4) uint8`` image (row 0 at the top) into texture ``name``; returns the texture."""
        h, w = image.shape[:2]
        tex = self._textures.get(name)
        if tex is None or tex.size != (w, h):
            if tex is not None:
                tex.release()
            tex = self.ctx.texture((w, h), 4, alignment=1)
            self._textures[name] = tex
        tex.write(np.ascontiguousarray(image, np.uint8).tobytes())
        return tex

    def texture(self, name: str):
        return self._textures.get(name)

    def _quad(self, rect: Rect, window, mode: int, color=(0, 0, 0, 0)):
        self.prog["rect"] = (rect.x, rect.y, rect.w, rect.h)
        self.prog["window"] = window
        self.prog["mode"] = mode
        self.prog["color"] = color
        self.vao.render(mode=self.ctx.TRIANGLE_STRIP, vertices=4)

    def draw(self, fbo, window_size, placements, textures: dict, split_fraction: float = 0.5) -> None:
        """Clear ``fbo`` and draw each placement from ``textures`` (source name -> (texture, top_down)).

        A placement whose texture is missing (no frame yet) is drawn as a dark box.
        """
        ctx = self.ctx
        fbo.use()
        ctx.viewport = (0, 0, *window_size)
        ctx.disable(ctx.DEPTH_TEST | ctx.CULL_FACE | ctx.BLEND)
        ctx.wireframe = False
        fbo.clear(*BACKGROUND)
        for p in placements:
            names = ("soft", "gl") if p.source == "wipe" else (p.source, p.source)
            a, b = textures.get(names[0]), textures.get(names[1])
            if a is None or b is None:
                self._quad(p.rect, window_size, 2, (0.08, 0.08, 0.09, 1.0))
                continue
            a[0].use(0)
            b[0].use(1)
            self.prog["top_down_a"] = a[1]
            self.prog["top_down_b"] = b[1]
            split = p.rect.x + split_fraction * p.rect.w
            self.prog["split_x"] = split
            self._quad(p.rect, window_size, 1 if p.source == "wipe" else 0)
            if p.source == "wipe":  # the split line the mouse drags, with a grip in the middle
                self._quad(Rect(int(round(split)) - 1, p.rect.y, 2, p.rect.h), window_size, 2, (1.0, 0.85, 0.1, 1.0))
                mid = p.rect.y + p.rect.h // 2
                self._quad(Rect(int(round(split)) - 4, mid - 12, 8, 24), window_size, 2, (1.0, 0.85, 0.1, 1.0))
