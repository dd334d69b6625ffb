"""The scene model: plain, editable dataclasses, and the constants a scene file's values are checked against.

Both back ends render a :class:`Scene`; nothing in here knows how, and nothing
here imports the renderers or their registries. ``softrender.scene.toml_io``
reads these dataclasses from TOML, strictly, and writes them back;
``softrender.resolve`` checks what only the registries know (shader,
transparency method and algorithm names, shader parameters, meshes and
images). Every key a scene file may hold is documented in ``scenes/README.md``
and listed in the ``*_KEYS`` tuples below.

Conventions
-----------
- World space is right-handed; the camera follows ``gluLookAt`` and
  ``gluPerspective`` with ``aspect = width / height``.
- An object's model matrix is ``M = T * Rz * Ry * Rx * S`` (column vectors),
  rotations in degrees.
- Colours are linear floats in [0, 1].
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from softrender.scene.blend import BlendState

CULL_MODES = ("none", "back", "front")
RENDER_MODES = ("fill", "line")
LIGHT_KINDS = ("ambient", "directional", "point")
TEXTURE_FILTERS = ("nearest", "linear", "linear_mipmap_linear")
TEXTURE_WRAPS = ("repeat", "mirrored_repeat", "clamp_to_edge")


@dataclass
class Camera:
    """A pinhole camera: ``gluLookAt(eye, target, up)`` and ``gluPerspective(fov_y, aspect, near, far)``."""

    eye: tuple[float, float, float] = (0.0, -1.2, 3.4)
    target: tuple[float, float, float] = (0.0, 0.0, 0.0)
    up: tuple[float, float, float] = (0.0, 0.0, 1.0)
    fov_y: float = 45.0
    near: float = 0.1
    far: float = 20.0


@dataclass
class Light:
    """A light source.

    ``ambient`` lights add ``color * intensity`` everywhere; ``directional``
    lights travel along ``direction`` (from the light into the scene); ``point``
    lights sit at ``position`` and are attenuated by
    ``1 / (c + l * d + q * d**2)`` with ``attenuation = (c, l, q)``, by default
    ``(1, 0, 0)``: no attenuation.
    """

    kind: str = "directional"
    color: tuple[float, float, float] = (1.0, 1.0, 1.0)
    intensity: float = 1.0
    direction: tuple[float, float, float] = (-0.3, -0.5, -0.8)
    position: tuple[float, float, float] = (0.0, 0.0, 5.0)
    attenuation: tuple[float, float, float] = (1.0, 0.0, 0.0)


@dataclass
class TextureSpec:
    """An image an object's shader samples, and how (see ``softrender.shading.texture``).

    ``path`` is relative to the scene file; None takes the image from the
    mesh file's material (OBJ ``map_Kd``, glTF ``baseColorTexture`` and
    ``normalTexture``).
    """

    path: str | None = None
    filter: str = "linear_mipmap_linear"  # one of TEXTURE_FILTERS
    wrap: str = "repeat"                  # one of TEXTURE_WRAPS


@dataclass
class Object:
    """One drawable: a built-in shape or a part of a mesh file, a shader and its parameters.

    Exactly one of ``shape`` and ``mesh`` is set. ``mesh`` is a path relative
    to the scene file; ``part`` picks one mesh of a file holding several (None:
    all of them).
    """

    shape: str | None = "cube"
    mesh: str | None = None
    part: int | None = None
    shape_params: dict[str, Any] = field(default_factory=dict)
    name: str = ""
    shader: str = "lambert_phong"
    color: tuple[float, float, float] = (0.8, 0.8, 0.8)
    alpha: float = 1.0
    alpha_mode: str = "constant"     # "constant" | "view_angle" (more opaque at grazing angles)
    translate: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rotate: tuple[float, float, float] = (0.0, 0.0, 0.0)
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0)
    params: dict[str, float] = field(default_factory=dict)  # a declared choice holds its string
    textures: dict[str, TextureSpec] = field(default_factory=dict)  # texture slot -> image and sampling
    visible: bool = True
    blend: BlendState | None = None  # overrides the scene's blend state
    render_order: int = 0            # bsp: objects are drawn by render_order, then far to near


@dataclass
class Tolerance:
    """How far the software image may be from OpenGL's (dEQP-style threshold comparison).

    ``None`` fields take the defaults of the scene's kind (see
    :func:`softrender.compare.default_tolerance`): flat unlit scenes must match
    coverage except for 0.01 % of the pixels and colours within 1/255; lit
    scenes within 2/255 on 99.9 % of the pixels and no more than 0.01 % beyond
    8/255; line scenes compare with dEQP's one-pixel line tolerance.
    """

    color: int | None = None              # per-channel threshold, in 1/255
    within: float | None = None           # fraction of pixels that must be within `color`
    outlier: int | None = None            # per-channel threshold of an outlier, in 1/255
    outlier_fraction: float | None = None  # most pixels allowed beyond `outlier`
    coverage_fraction: float | None = None  # most pixels allowed whose coverage differs


@dataclass
class RenderState:
    """Frame-wide render state."""

    size: tuple[int, int] = (800, 600)
    clear_color: tuple[float, float, float, float] = (0.95, 0.95, 0.95, 1.0)
    cull: str = "none"
    mode: str = "fill"
    transparency: str = "ordered"
    depth_test: bool = True
    depth_write: bool = True  # for blended fragments
    peel_layers: int = 0      # depth peeling passes; 0: until no fragment is peeled
    blend: BlendState = field(default_factory=BlendState)
    variants: dict[str, str] = field(default_factory=dict)  # variation point -> algorithm; unset: the default


def default_lights() -> list[Light]:
    """The lights a scene without a ``lights`` key gets: ambient 0.15 and one directional light 0.85."""
    return [
        Light(kind="ambient", color=(0.15, 0.15, 0.15)),
        Light(kind="directional", direction=(-0.3, -0.5, -0.8), color=(0.85, 0.85, 0.85)),
    ]


@dataclass
class Scene:
    """Everything both back ends need to draw one frame.

    ``path`` is the file the scene came from (mesh paths are relative to its
    folder); None for scenes built in code, whose mesh paths are then relative
    to the working directory.
    """

    render: RenderState = field(default_factory=RenderState)
    camera: Camera = field(default_factory=Camera)
    lights: list[Light] = field(default_factory=default_lights)
    objects: list[Object] = field(default_factory=list)
    tolerance: Tolerance = field(default_factory=Tolerance)
    path: str | None = None

    @property
    def base_dir(self) -> Path:
        return Path(self.path).parent if self.path else Path.cwd()

    def with_size(self, width: int, height: int) -> "Scene":
        """A copy of the scene rendered at another size."""
        return replace(self, render=replace(self.render, size=(int(width), int(height))))


# The keys of each table of a scene file (scenes/README.md documents each one).
RENDER_KEYS = ("size", "clear_color", "cull", "mode", "transparency", "depth_test", "depth_write", "peel_layers",
               "blend", "variants")
BLEND_KEYS = ("src", "dst", "src_alpha", "dst_alpha", "equation", "equation_alpha", "color")
CAMERA_KEYS = ("eye", "target", "up", "fov_y", "near", "far")
# The camera's number ranges, (lo, hi, lo_open, hi_open): checked by the reader, offered by the viewer's widgets.
CAMERA_RANGES = {"fov_y": (0.0, 180.0, True, True), "near": (0.0, math.inf, True, False)}
LIGHT_KEYS = ("kind", "color", "intensity", "direction", "position", "attenuation")
OBJECT_KEYS = ("name", "shape", "mesh", "part", "shape_params", "shader", "color", "alpha", "alpha_mode", "blend",
               "render_order",
               "translate", "rotate", "scale", "params", "textures", "visible")
TEXTURE_KEYS = ("path", "filter", "wrap")
TOLERANCE_KEYS = ("color", "within", "outlier", "outlier_fraction", "coverage_fraction")
TOP_KEYS = ("render", "camera", "lights", "objects", "tolerance")
