"""Screenshots: the window and both images to PNG, and the scene they show to TOML.

A screenshot is written at the first frame where both images show the
current scene at full size. That frame is drawn into the viewer's own
framebuffer, read back, then blitted to the window (reading the default
framebuffer leaves a GL error pending): :meth:`Screenshots.capture` takes the
two images from the window before imgui draws, :meth:`Screenshots.write`
writes everything after.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from softrender.image_io import save_png

from ..compositor import crop
from ..state import scene_for_file

SCREENSHOT_TIMEOUT = 120.0


def screenshot_paths(out: str) -> dict[str, Path]:
    p = Path(out)
    stem = p.with_suffix("")
    suffix = p.suffix or ".png"
    return {"window": p.with_suffix(suffix), "soft": Path(f"{stem}-soft{suffix}"),
            "gl": Path(f"{stem}-gl{suffix}"), "scene": Path(f"{stem}-scene.toml")}


class Screenshots:
    """Pending and written screenshots of one session and view."""

    def __init__(self, session, view):
        self.session, self.view = session, view
        self.path: str | None = None    # the pending screenshot
        self.t0 = 0.0
        self.captured: dict | None = None
        self.written: list[Path] = []

    @property
    def pending(self) -> bool:
        return self.path is not None

    def request(self, path: str) -> None:
        """Write the window and both images at the next frame where both show the current scene."""
        self.path = str(path)
        self.t0 = time.monotonic()
        self.captured = None

    def ready(self, renderers) -> bool:
        """Both images show the current scene (the software one at full size)."""
        return self.pending and renderers.current()

    def check_failed(self, failed) -> None:
        """Drop the pending screenshot when the software render of the current scene failed."""
        if self.pending and failed is not None and failed.generation == self.session.generation:
            self.session.report("error", f"screenshot {self.path} not written: {failed.error}")
            self.path = None

    def check_timeout(self) -> None:
        if self.pending and time.monotonic() - self.t0 > SCREENSHOT_TIMEOUT:
            self.session.report("error", f"screenshot {self.path}: the software frame did not arrive "
                                         f"within {SCREENSHOT_TIMEOUT:.0f} s")
            self.path = None

    def capture(self, window_image: np.ndarray, gl_image) -> None:
        """The two images of the screenshot: cut from the window when shown side by side at a whole zoom,
        otherwise the frames themselves."""
        v = self.view
        out = {}
        for p in v.placements:
            if p.source in ("soft", "gl") and v.layout == "side_by_side":
                img = crop(window_image, p)
                if img is not None:
                    out[p.source] = img
        out.setdefault("soft", v.shown.soft.image)
        if "gl" not in out:
            out["gl"] = gl_image()
        out["scene"] = v.shown.soft.scene
        self.captured = out

    def write(self, window_image: np.ndarray) -> None:
        from softrender import save_scene

        paths = screenshot_paths(self.path)
        try:
            save_png(paths["window"], window_image)
            save_png(paths["soft"], self.captured["soft"])
            save_png(paths["gl"], self.captured["gl"])
            save_scene(scene_for_file(self.captured["scene"], paths["scene"]), paths["scene"])
            self.written += [paths["window"], paths["soft"], paths["gl"], paths["scene"]]
            self.session.report("info", f"screenshot: {paths['window']} (+ -soft, -gl, -scene.toml)")
        except (OSError, ValueError, TypeError) as e:
            self.session.report("error", f"screenshot {paths['window']} failed: {e}")
        self.path = None
        self.captured = None
