"""The view's state as data: what the window shows and how, apart from the scene (no GL, no window, no imgui).

The scene under edit is the :class:`viewer.state.Session`'s. Everything else
the interface holds is here, in plain dataclasses grouped by concern:
:class:`ViewState` (layout, keyboard target, steps, panels shown) holds one
:class:`Shown` (the frames on screen and their times), one
:class:`InspectorState`, one :class:`GridState`, one :class:`PanelState`
(text typed in the panels, lists they cache) and one :class:`EditState` (the
object editor's fields and the overlay). The controllers
(:mod:`viewer.controllers`) change these; the panels (:mod:`viewer.panels`)
read them, change the view's own choices (a layout, a checkbox) and record
*intents*, the script actions (:mod:`viewer.controllers.script`) that the
application runs after the panels, e.g. ``["open", PATH]`` or ``["key", "R"]``.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

from .overlay import OverlayState

SIDEBAR_W = 390   # framebuffer pixels: the side panel
UNSAVED_MARK = "*"  # before the scene's name (title, scene panel) while it has unsaved edits
STATUS_H = 74     # framebuffer pixels: the status area under the images (3 lines)


def _times(n: int = 30):
    return field(default_factory=lambda: deque(maxlen=n))


@dataclass
class Shown:
    """The two renders on screen, their comparison, and the frame times.

    Attributes
    ----------
    soft : SoftFrame or None, the software frame on screen
    soft_times : seconds of the last software frames (first frames of a kernel configuration excluded)
    soft_first : SoftFrame or None, the last first frame of a kernel configuration (its time includes compiling)
    soft_busy : (seconds, first) or None, the frame the worker is rendering, when it has taken over a second
    gl_generation : int, the session generation the GL framebuffer shows
    gl_scale : float, the GL framebuffer's size over the scene's (below 1: a reduced frame while dragging)
    gl_seconds, gl_times : the last and recent full-size GL frame times
    gl_error : str or None, why the last GL render failed
    comparison : Comparison or None; comparison_generation its generation
    approximation : str or None, for an approximate transparency method the figures of both paths against the
        exact A-buffer (:func:`softrender.compare.approximation_summary`); approximation_generation its generation
    can_compare : bool, softrender.compare is there
    ui_times : seconds of work per interface frame; ui_intervals: seconds between frames
    """

    soft: object = None
    soft_times: deque = _times()
    soft_first: object = None
    soft_busy: tuple | None = None
    gl_generation: int = -1
    gl_scale: float = 1.0
    gl_seconds: float | None = None
    gl_times: deque = _times()
    gl_error: str | None = None
    comparison: object = None
    comparison_generation: int = -1
    approximation: str | None = None
    approximation_generation: int = -1
    can_compare: bool = True
    ui_times: deque = _times(120)
    ui_intervals: deque = _times(120)


@dataclass
class InspectorState:
    """The pixel under the cursor, both ways, and the fragment list of the inspected pixel."""

    pixel: object = None                # PixelProbe under the cursor
    fragments: object = None            # FragmentList shown
    fragments_error: str | None = None
    selected_fragment: int = 0
    pinned: bool = False                # keep the inspected pixel while the cursor moves
    inspect_at: tuple | None = None     # (col, row) whose fragments are listed


@dataclass
class GridState:
    """The blend grid: the job running (or the last one), the last finished one, what the next one computes."""

    job: object = None                  # GridJob running (or the last one)
    done: object = None                 # the last finished GridJob with an image
    equation: str = "add"
    cell: tuple = (32, 24)
    show: bool = False                  # the grid window
    window_rect: tuple | None = None    # where it was last frame (framebuffer pixels), None when hidden
    texture: object = None              # the GL texture of ``done.image`` (for the grid window)


@dataclass
class PanelState:
    """What the panels keep between frames: typed text, the dismissed error, lists listed now and then."""

    open_path: str = ""
    save_path: str = ""
    focus: str | None = None            # a text field to give the keyboard focus to ("open", "saveas"): scripts
    dismissed: object = None            # the error message whose banner was dismissed
    new_light: int = 1                  # the kind the "add light" button adds
    scene_files: list = field(default_factory=list)
    scene_files_t: float = -1e9
    resolved: dict = field(default_factory=dict)
    grid_key: tuple = (None, None)      # (generation, bgrid.scene_key of that scene)
    rects: dict = field(default_factory=dict)   # slider path -> (x0, y0, x1, y1) last drawn (imgui coordinates)


@dataclass
class EditState:
    """The object editor's choices between frames: the shape to add and its parameters, the mesh path typed,
    and the overlay (outline, axes, lights) with what it computed."""

    shape: str = "cube"
    shape_params: dict = field(default_factory=dict)   # the values chosen for the next shape (unset: defaults)
    mesh_path: str = ""
    overlay: OverlayState = field(default_factory=OverlayState)


@dataclass
class ViewState:
    """How the window shows the session, and what it shows now."""

    layout: str = "side_by_side"
    split: float = 0.5                  # the wipe line, as a fraction of the image's width
    flip_shows_gl: bool = False
    flip_auto: bool = True
    flip_every: int = 30                # frames
    target: str = "camera"              # what the keys move
    move_fraction: float = 0.05         # keyboard translation step, as a fraction of the camera's distance
    angle_step: float = 5.0             # keyboard rotation step, degrees
    show_help: bool = False
    show_sidebar: bool = True
    expand_panels: bool = False         # open every panel section (scripts and tests)
    sidebar_scroll: float | None = None  # scroll the side panel to this (scripts: screenshots of its lower panels)
    auto_compare: bool = True
    # the image view (viewer.zoom): zoom None = fit; center = the image point at the panes' centre
    zoom: float | None = None
    center: tuple | None = None
    follow_window: bool = False         # render both images at the pane's pixel size
    render_size: tuple | None = None    # (w, h) the images are rendered at while following the window
    sidebar_w: float | None = None      # framebuffer pixels; None: SIDEBAR_W times the interface scale
    ui_scale: float = 1.0               # the window's content scale (HiDPI): sizes and fonts are multiplied by it
    check_text: bool = False            # record each text against its room (tests: nothing is cut off)
    text_report: list = field(default_factory=list)   # (where, text, width, room) of the last frame
    quit: bool = False
    confirm: list | None = None         # the action waiting for Save / Discard / Cancel (unsaved edits)
    # what is on screen
    placements: list = field(default_factory=list)
    # (Rect, (r, g, b, a) 0..255) the compositor fills for the side panel and the status bar (framebuffer
    # pixels; imgui then draws them without their backgrounds: see viewer.panels.panel_background)
    panel_backgrounds: list = field(default_factory=list)
    cursor: tuple = (-1.0, -1.0)        # framebuffer pixels
    pixel_ratio: float = 1.0            # framebuffer pixels per screen coordinate
    frame_index: int = 0
    title: str = ""
    shown: Shown = field(default_factory=Shown)
    inspector: InspectorState = field(default_factory=InspectorState)
    grid: GridState = field(default_factory=GridState)
    panel: PanelState = field(default_factory=PanelState)
    edit: EditState = field(default_factory=EditState)
    intents: list = field(default_factory=list)   # script actions recorded by the panels, run after them

    def intend(self, *action) -> None:
        """Record a script action for the application to run once the panels are done."""
        self.intents.append(list(action))

    @property
    def sidebar_width(self) -> float:
        """The side panel's width in framebuffer pixels (0 when hidden)."""
        if not self.show_sidebar:
            return 0.0
        return self.sidebar_w if self.sidebar_w is not None else SIDEBAR_W * self.ui_scale

    @property
    def status_height(self) -> float:
        return STATUS_H * self.ui_scale

    def rendered(self, scene):
        """``scene`` at the size the images are rendered at (the pane's, while the render size follows the window)."""
        return scene if self.render_size is None else scene.with_size(*self.render_size)

    def inspected(self):
        """The image pixel ``(col, row)`` the inspector shows (the pinned one, else the one under the cursor)."""
        st = self.inspector
        if st.pinned and st.inspect_at is not None:
            return st.inspect_at
        return (st.pixel.col, st.pixel.row) if st.pixel is not None else None

    def placement_at(self, x: float, y: float):
        return next((p for p in self.placements if p.rect.contains(x, y)), None)
