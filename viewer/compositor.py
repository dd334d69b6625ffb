"""The layouts: where the software image, the OpenGL image and their difference go in the window, and drawing them.

:func:`place` is pure: for a layout, the view area, the image size and the
image view (zoom and centre, :mod:`viewer.zoom`) it returns
:class:`Placement` s. Each layout has one pane per image (two side by side,
one otherwise); every pane shows its image through the same view, so both
halves are locked together. The image view maps image pixel ``(u, v)``
(row 0 at the top) to window point ``origin + scale * (u, v)``:

- *fit* (``zoom=None``): the largest scale at which the whole image fits the
  pane, aspect kept, the image centred;
- a zoom: ``scale = zoom`` and image point ``center`` at the pane's centre
  (the image may overflow the pane: only the part inside is drawn).

At a whole zoom the origin is a whole window pixel, so every image pixel is
exactly k x k window pixels and a screenshot of a half is the image itself
(:func:`crop`).

:class:`Compositor` draws placements with one small program: a textured quad per
placement, magnified nearest (pixels stay visible blocks) and minified
linearly (a shrunk image is averaged rather than thinned), from a texture
whose rows run top-down (an uploaded image) or bottom-up (a GL framebuffer's
colour attachment). ``wipe`` draws the software image left of the split line
and the OpenGL image right of it. The inspector's crosshair and magnifier
(:func:`magnifier_rect`) are drawn over the images after a screenshot has cut
them out, so they are never part of the compared images.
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
MAX_ZOOM = 64    # the largest zoom (window pixels per image pixel)
MIN_ZOOM = 1.0 / 16
BACKGROUND = (0.16, 0.16, 0.18, 1.0)
CROSSHAIR = (1.0, 0.2, 0.9, 1.0)   # magenta: stands out on most renders
MAGNIFIER_PIXELS = 11              # image pixels across the magnifier (odd: the inspected one in the middle)
MAGNIFIER_ZOOM = 12                # window pixels per image pixel in it


@dataclass(frozen=True)
class Rect:
    """A window rectangle in pixels, origin at the top left, y down."""

    x: int
    y: int
    w: int
    h: int

    def contains(self, px: float, py: float) -> bool:
        return self.x <= px < self.x + self.w and self.y <= py < self.y + self.h

    def intersect(self, other: "Rect") -> "Rect":
        x0, y0 = max(self.x, other.x), max(self.y, other.y)
        x1, y1 = min(self.x + self.w, other.x + other.w), min(self.y + self.h, other.y + other.h)
        return Rect(x0, y0, max(x1 - x0, 0), max(y1 - y0, 0))


@dataclass(frozen=True)
class Placement:
    """One image drawn in the window.

    Attributes
    ----------
    source : str, ``"soft"``, ``"gl"``, ``"diff"`` or ``"wipe"`` (soft left of the split, gl right)
    rect : Rect, the part of the pane the image covers (where it is drawn)
    scale : float, window pixels per image pixel
    label : str, the caption above it
    origin : (float, float), the window point of the image's top left corner (may lie outside the pane)
    pane : Rect, the area the image is shown in (it is clipped to it)
    size : (int, int), the image's width and height
    """

    source: str
    rect: Rect
    scale: float
    label: str
    origin: tuple = (0.0, 0.0)
    pane: Rect | None = None
    size: tuple = (1, 1)

    def image_pixel(self, px: float, py: float, size: tuple[int, int] | None = None) -> tuple[int, int] | None:
        """The image pixel ``(column, row)``, row 0 at the top, under window point ``(px, py)``; None outside."""
        if not self.rect.contains(px, py):
            return None
        w, h = size or self.size
        col = min(max(int(math.floor((px - self.origin[0]) / self.scale)), 0), w - 1)
        row = min(max(int(math.floor((py - self.origin[1]) / self.scale)), 0), h - 1)
        return col, row

    def window_point(self, u: float, v: float) -> tuple[float, float]:
        """The window point of image point ``(u, v)`` (image pixels, (0, 0) the top left corner)."""
        return self.origin[0] + u * self.scale, self.origin[1] + v * self.scale

    def pixel_rect(self, col: int, row: int) -> Rect:
        """The window rectangle image pixel ``(col, row)`` covers (whole pixels, may lie outside the pane)."""
        x0, y0 = self.window_point(col, row)
        x1, y1 = self.window_point(col + 1, row + 1)
        x0, y0 = int(math.floor(x0)), int(math.floor(y0))
        return Rect(x0, y0, max(int(math.floor(x1)) - x0, 1), max(int(math.floor(y1)) - y0, 1))

    def uv(self, rect: Rect) -> tuple[float, float, float, float]:
        """Texture coordinates ``(u0, v0, u1, v1)`` (0..1, v down) at the top left and bottom right of ``rect``."""
        w, h = self.size
        sw, sh = w * self.scale, h * self.scale
        return ((rect.x - self.origin[0]) / sw, (rect.y - self.origin[1]) / sh,
                (rect.x + rect.w - self.origin[0]) / sw, (rect.y + rect.h - self.origin[1]) / sh)

    def split_x(self, split: float) -> int:
        """The window column of the wipe line at ``split`` (a fraction of the image's width)."""
        return int(round(self.origin[0] + split * self.size[0] * self.scale))

    @property
    def whole(self) -> bool:
        """The whole image is inside the pane at a whole zoom: one image pixel is k x k window pixels."""
        k = self.scale
        w, h = self.size
        return k >= 1 and k == int(k) and self.rect == Rect(int(self.origin[0]), int(self.origin[1]),
                                                             int(w * k), int(h * k)) \
            and self.origin == (int(self.origin[0]), int(self.origin[1]))


def fit_scale(avail_w: float, avail_h: float, img_w: int, img_h: int) -> float:
    """The largest scale at which the whole image fits ``avail_w x avail_h``, aspect kept."""
    return min(max(min(avail_w / img_w, avail_h / img_h), 1e-3), MAX_ZOOM)


def panes(layout: str, view: Rect, ui_scale: float = 1.0) -> list[Rect]:
    """The pane of each image of ``layout`` inside ``view`` (two side by side, one otherwise)."""
    gap, label_h = int(round(GAP * ui_scale)), int(round(LABEL_H * ui_scale))
    h = max(view.h - label_h - 2 * gap, 1)
    y = view.y + label_h + gap
    if layout == "side_by_side":
        w = max((view.w - 3 * gap) // 2, 1)
        return [Rect(view.x + gap, y, w, h), Rect(view.x + 2 * gap + w, y, w, h)]
    return [Rect(view.x + gap, y, max(view.w - 2 * gap, 1), h)]


def pane_size(layout: str, view: Rect, ui_scale: float = 1.0) -> tuple[int, int]:
    """The pixel size of one pane: the render size that fills it at 1:1 (the render size can follow the window)."""
    r = panes(layout, view, ui_scale)[0]
    return r.w, r.h


def image_view(pane: Rect, size: tuple[int, int], zoom: float | None = None, center=None):
    """``(scale, origin)`` of an image of ``size`` in ``pane`` (see the module docstring)."""
    w, h = size
    if zoom is None:
        s = fit_scale(pane.w, pane.h, w, h)
        origin = (pane.x + (pane.w - w * s) / 2, pane.y + (pane.h - h * s) / 2)
    else:
        s = float(zoom)
        cx, cy = center if center is not None else (w / 2, h / 2)
        origin = (pane.x + pane.w / 2 - cx * s, pane.y + pane.h / 2 - cy * s)
    # a whole window pixel at the top left: at a whole zoom, image pixels land on whole k x k blocks
    return s, (float(math.floor(origin[0] + 0.5)), float(math.floor(origin[1] + 0.5)))


def place(layout: str, view: Rect, size: tuple[int, int], flip_shows_gl: bool = False, zoom: float | None = None,
          center=None, ui_scale: float = 1.0) -> list[Placement]:
    """The placements of ``layout`` inside the ``view`` rectangle for images of ``size = (w, h)``.

    ``zoom`` and ``center``: the image view (None: fit), the same for every pane.
    """
    w, h = size
    if layout == "side_by_side":
        sources = [("soft", "software"), ("gl", "OpenGL")]
    else:
        sources = [{
            "software": ("soft", "software"), "opengl": ("gl", "OpenGL"),
            "wipe": ("wipe", "wipe: software | OpenGL"), "difference": ("diff", "difference"),
            "flip": ("gl", "flip: OpenGL") if flip_shows_gl else ("soft", "flip: software"),
        }[layout]]
    out = []
    for (source, label), pane in zip(sources, panes(layout, view, ui_scale)):
        s, (ox, oy) = image_view(pane, size, zoom, center)
        extent = Rect(int(ox), int(oy), max(int(math.floor(ox + w * s)) - int(ox), 1),
                      max(int(math.floor(oy + h * s)) - int(oy), 1))
        out.append(Placement(source, extent.intersect(pane), s, label, (ox, oy), pane, (w, h)))
    return out


def magnifier_rect(p: Placement, ui_scale: float = 1.0) -> Rect:
    """Where the magnifier of placement ``p`` goes: the top right corner of its pane."""
    side = MAGNIFIER_PIXELS * MAGNIFIER_ZOOM
    margin = int(round(6 * ui_scale))
    return Rect(p.pane.x + p.pane.w - side - margin, p.pane.y + margin, side, side)


def crop(window_image: np.ndarray, p: Placement) -> np.ndarray | None:
    """The image as drawn at ``p``, cut back out of a window screenshot (row 0 at the top).

    Exact when the whole image is shown at a whole zoom (one window pixel
    per image pixel after taking every ``scale``-th one); None otherwise (a
    shrunk image lost pixels, a zoomed one is partly outside its pane).
    """
    if not p.whole:
        return None
    k = int(p.scale)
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
# Two programs, not one with a branch: llvmpipe ran the branch's texture fetch on every pixel of a solid quad
# too, and an image quad's shader is then a plain texture fetch.
_FRAGMENT = """
#version 330
uniform sampler2D tex;
in vec2 uv;
out vec4 frag;
void main() {
    frag = texture(tex, uv);
}
"""

_SOLID = """
#version 330
uniform vec4 color;
out vec4 frag;
void main() {
    frag = color;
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
        self.solid_prog = ctx.program(vertex_shader=_VERTEX, fragment_shader=_SOLID)
        self.solid_vao = ctx.vertex_array(self.solid_prog, [])
        self._textures: dict[str, object] = {}
        self._blended: dict[tuple, tuple] = {}   # panel background colour -> over BACKGROUND (over_background)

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

    def over_background(self, rgba) -> tuple:
        """The colour ``rgba`` (0..255) blended over :data:`BACKGROUND` as imgui's backend blends (source alpha
        for colour, one for alpha), as the driver computes it: drawn once into a pixel of its own and read back
        (cached), so that an opaque quad of it gives the pixels imgui's blended background gave, without the
        blending."""
        key = tuple(int(c) for c in rgba)
        hit = self._blended.get(key)
        if hit is None:
            ctx = self.ctx
            tex = ctx.texture((1, 1), 4)
            fbo = ctx.framebuffer(color_attachments=[tex])
            fbo.use()
            ctx.viewport = (0, 0, 1, 1)
            fbo.clear(*BACKGROUND)
            ctx.enable(ctx.BLEND)
            ctx.blend_equation = ctx.FUNC_ADD
            ctx.blend_func = ctx.SRC_ALPHA, ctx.ONE_MINUS_SRC_ALPHA, ctx.ONE, ctx.ONE_MINUS_SRC_ALPHA
            self._quad(Rect(0, 0, 1, 1), (1, 1), color=tuple(c / 255.0 for c in key))
            ctx.disable(ctx.BLEND)
            ctx.blend_func = ctx.DEFAULT_BLENDING  # as moderngl leaves it
            hit = self._blended[key] = tuple(c / 255.0 for c in fbo.read(components=4))
            fbo.release()
            tex.release()
        return hit

    def texture(self, name: str):
        return self._textures.get(name)

    def _quad(self, rect: Rect, window, uv=(0.0, 0.0, 1.0, 1.0), color=None):
        prog, vao = (self.prog, self.vao) if color is None else (self.solid_prog, self.solid_vao)
        prog["rect"] = (rect.x, rect.y, rect.w, rect.h)
        prog["window"] = window
        if color is None:
            prog["uv_rect"] = uv
        else:
            prog["color"] = color
        vao.render(mode=self.ctx.TRIANGLE_STRIP, vertices=4)

    def _image(self, rect: Rect, window, texture, top_down: bool, uv, scale: float):
        """``texture`` over ``rect`` with texture coordinates ``uv = (u0, v0, u1, v1)`` (v down, 0..1).

        Magnified (``scale >= 1``) nearest, so every image pixel is a visible block; minified linearly.
        """
        f = self.ctx.NEAREST if scale >= 1.0 else self.ctx.LINEAR
        texture.filter = (f, f)
        texture.use(0)
        u0, v0, u1, v1 = uv
        if not top_down:  # a GL framebuffer: its first row is the image's bottom
            v0, v1 = 1.0 - v0, 1.0 - v1
        self._quad(rect, window, (u0, v0, u1, v1))

    def draw(self, fbo, window_size, placements, textures: dict, split_fraction: float = 0.5,
             backgrounds=()) -> None:
        """Clear ``fbo`` and draw each placement from ``textures`` (source name -> (texture, top_down)).

        ``backgrounds``: ``(Rect, (r, g, b, a) 0..255)`` panel backgrounds, filled with the colour imgui's
        blending gives over the clear colour (:meth:`over_background`; see :func:`viewer.panels.panel_background`).

        ``top_down``: the texture's first row is the image's top (an uploaded
        image) rather than its bottom (a GL framebuffer). A placement whose
        texture is missing (no frame yet) is drawn as a dark box.
        """
        ctx = self.ctx
        fills = [(rect, self.over_background(rgba)) for rect, rgba in backgrounds if rect.w > 0 and rect.h > 0]
        fbo.use()
        ctx.viewport = (0, 0, *window_size)
        ctx.disable(ctx.DEPTH_TEST | ctx.CULL_FACE | ctx.BLEND)
        ctx.wireframe = False
        fbo.clear(*BACKGROUND)
        for rect, color in fills:
            self._quad(rect, window_size, color=color)
        for p in placements:
            r = p.rect
            if r.w <= 0 or r.h <= 0:
                continue
            names = ("soft", "gl") if p.source == "wipe" else (p.source,)
            if any(textures.get(n) is None for n in names):
                self._quad(r, window_size, color=(0.08, 0.08, 0.09, 1.0))
                continue
            if p.source != "wipe":
                self._image(r, window_size, *textures[p.source], p.uv(r), p.scale)
                continue
            # wipe: software left of the split line, OpenGL right of it, one image mapping across both
            split = min(max(p.split_x(split_fraction), r.x), r.x + r.w)
            left, right = Rect(r.x, r.y, split - r.x, r.h), Rect(split, r.y, r.x + r.w - split, r.h)
            if left.w > 0:
                self._image(left, window_size, *textures["soft"], p.uv(left), p.scale)
            if right.w > 0:
                self._image(right, window_size, *textures["gl"], p.uv(right), p.scale)
            yellow = (1.0, 0.85, 0.1, 1.0)
            self._quad(Rect(split - 1, r.y, 2, r.h), window_size, color=yellow)
            self._quad(Rect(split - 4, r.y + r.h // 2 - 12, 8, 24), window_size, color=yellow)

    def _outline(self, r: Rect, window, color, t: int = 1) -> None:
        """A frame of width ``t`` just outside rectangle ``r``."""
        for q in (Rect(r.x - t, r.y - t, r.w + 2 * t, t), Rect(r.x - t, r.y + r.h, r.w + 2 * t, t),
                  Rect(r.x - t, r.y, t, r.h), Rect(r.x + r.w, r.y, t, r.h)):
            self._quad(q, window, color=color)

    def draw_inspected(self, fbo, window_size, placements, textures: dict, pixel, split_fraction: float = 0.5,
                       ui_scale: float = 1.0) -> None:
        """The crosshair at image pixel ``pixel = (col, row)`` in every placement, and each one's magnifier.

        The crosshair: a frame around the pixel and four arms that stop short
        of it (the pixel itself stays visible). The magnifier
        (:func:`magnifier_rect`): the :data:`MAGNIFIER_PIXELS` square of image
        pixels around it at :data:`MAGNIFIER_ZOOM` x, nearest, the inspected
        pixel framed; pixels outside the image are background.
        """
        ctx = self.ctx
        fbo.use()
        ctx.viewport = (0, 0, *window_size)
        col, row = pixel
        t = max(int(round(ui_scale)), 1)
        arm, gap = int(round(10 * ui_scale)), int(round(4 * ui_scale))
        for p in placements:
            if p.pane is None or p.rect.w <= 0:
                continue
            q = p.pixel_rect(col, row)
            cx, cy = q.x + q.w // 2, q.y + q.h // 2
            self._outline(q, window_size, CROSSHAIR, t)
            for a in (Rect(q.x - gap - arm, cy, arm, t), Rect(q.x + q.w + gap, cy, arm, t),
                      Rect(cx, q.y - gap - arm, t, arm), Rect(cx, q.y + q.h + gap, t, arm)):
                a = a.intersect(p.pane)
                if a.w > 0 and a.h > 0:
                    self._quad(a, window_size, color=CROSSHAIR)
            name = p.source
            if name == "wipe":  # the magnifier shows the side of the line the pixel is on
                name = "soft" if q.x < p.split_x(split_fraction) else "gl"
            if textures.get(name) is None:
                continue
            m = magnifier_rect(p, ui_scale)
            self._outline(m, window_size, (0.9, 0.9, 0.9, 1.0), t)
            self._quad(m, window_size, color=BACKGROUND)
            half = MAGNIFIER_PIXELS // 2
            w, h = p.size
            # the part of the square inside the image, in image pixels
            c0, r0 = max(col - half, 0), max(row - half, 0)
            c1, r1 = min(col + half + 1, w), min(row + half + 1, h)
            if c1 > c0 and r1 > r0:
                k = MAGNIFIER_ZOOM
                inner = Rect(m.x + (c0 - col + half) * k, m.y + (r0 - row + half) * k, (c1 - c0) * k, (r1 - r0) * k)
                self._image(inner, window_size, *textures[name], (c0 / w, r0 / h, c1 / w, r1 / h), float(k))
            centre = Rect(m.x + half * MAGNIFIER_ZOOM, m.y + half * MAGNIFIER_ZOOM, MAGNIFIER_ZOOM, MAGNIFIER_ZOOM)
            self._outline(centre, window_size, CROSSHAIR, t)
