"""Comparing a software image with the OpenGL image of the same scene, the way dEQP does.

dEQP's ``tcuImageCompare`` threshold comparison: a pixel passes when every
channel differs by at most a threshold; the image passes when the failing
pixels stay within a budget. Three kinds of scene get three sets of figures
(a scene file may override any of them under ``[tolerance]``):

``flat`` (every visible object unlit, ``shader = "color"``, filled)
    Coverage: a pixel covered in one image but not in the other, or covered
    by different primitives in each (seen as a colour beyond ``color``), is a
    coverage mismatch; at most ``coverage_fraction`` = 0.01 % of the pixels
    may be one. Colours elsewhere within ``color`` = 1/255.
``lit`` (any lit shader, filled)
    Within ``color`` = 2/255 on at least ``within`` = 99.9 % of the pixels
    covered in either image, and no more than ``outlier_fraction`` = 0.01 %
    of them beyond ``outlier`` = 8/255.
``line`` (``mode = "line"``)
    dEQP's line verification: every fragment of either image lies within one
    pixel (its 3 x 3 neighbourhood) of a fragment of the other, except for
    ``coverage_fraction`` = 0.01 % of the pixels; colours are not compared,
    since a pixel on an edge shared by two triangles may take either one's.

"Covered" means different from the clear colour.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from softrender.pipeline.framebuffer import to_unorm8
from softrender.scene.model import Scene, Tolerance

DEFAULTS = {
    "flat": Tolerance(color=1, within=1.0, outlier=1, outlier_fraction=0.0, coverage_fraction=1e-4),
    "lit": Tolerance(color=2, within=0.999, outlier=8, outlier_fraction=1e-4, coverage_fraction=1.0),
    "line": Tolerance(color=255, within=0.0, outlier=255, outlier_fraction=1.0, coverage_fraction=1e-4),
}


def scene_kind(scene: Scene) -> str:
    """``"line"``, ``"flat"`` or ``"lit"``: which default tolerance applies."""
    if scene.render.mode == "line":
        return "line"
    shaders = {o.shader for o in scene.objects if o.visible}
    return "flat" if shaders <= {"color"} else "lit"


def resolved_tolerance(scene: Scene) -> Tolerance:
    """The scene's tolerance with every unset field taken from its kind's defaults."""
    base = DEFAULTS[scene_kind(scene)]
    own = {k: v for k, v in vars(scene.tolerance).items() if v is not None}
    return replace(base, **own)


@dataclass(frozen=True)
class Comparison:
    """The outcome of comparing two images.

    Attributes
    ----------
    kind : str, ``"flat"``, ``"lit"`` or ``"line"``
    tolerance : Tolerance, fully resolved
    max_diff : int, the largest channel difference anywhere, in 1/255
    covered : int, pixels covered in either image
    within_fraction : float, covered pixels within ``tolerance.color``
    outlier_fraction : float, covered pixels beyond ``tolerance.outlier``
    coverage_fraction : float, pixels (of the whole image) whose coverage differs
    passed : bool
    """

    kind: str
    tolerance: Tolerance
    max_diff: int
    covered: int
    within_fraction: float
    outlier_fraction: float
    coverage_fraction: float
    passed: bool

    def summary(self) -> str:
        t = self.tolerance
        verdict = "PASS" if self.passed else "FAIL"
        if self.covered == 0 and self.max_diff == 0:
            return f"{verdict} {self.kind}: nothing is covered in either image (both are the clear colour)"
        if self.kind == "line":
            return (f"{verdict} line: {100 * self.coverage_fraction:.4f}% of pixels farther than 1 px from the other "
                    f"image's line (allowed {100 * t.coverage_fraction:.4f}%); max diff {self.max_diff}/255")
        if self.kind == "flat":
            return (f"{verdict} flat: coverage mismatch {100 * self.coverage_fraction:.4f}% of pixels "
                    f"(allowed {100 * t.coverage_fraction:.4f}%); {100 * self.within_fraction:.4f}% of "
                    f"{self.covered} covered pixels within {t.color}/255; max diff {self.max_diff}/255")
        return (f"{verdict} lit: {100 * self.within_fraction:.4f}% of {self.covered} covered pixels within "
                f"{t.color}/255 (need {100 * t.within:.2f}%), {100 * self.outlier_fraction:.4f}% beyond "
                f"{t.outlier}/255 (allowed {100 * t.outlier_fraction:.4f}%), coverage mismatch "
                f"{100 * self.coverage_fraction:.4f}%; max diff {self.max_diff}/255")


def _near(mask: np.ndarray) -> np.ndarray:
    """Pixels within one pixel (3 x 3 neighbourhood) of a set pixel."""
    p = np.pad(mask, 1)
    out = np.zeros_like(mask)
    h, w = mask.shape
    for dy in range(3):
        for dx in range(3):
            out |= p[dy:dy + h, dx:dx + w]
    return out


def coverage(image: np.ndarray, clear_rgba8: np.ndarray) -> np.ndarray:
    """(H, W) bool: pixels that differ from the clear colour."""
    return (image != clear_rgba8).any(axis=2)


def compare_images(soft: np.ndarray, gl: np.ndarray, scene: Scene) -> Comparison:
    """Compare two ``(H, W, 4) uint8`` renders of ``scene`` with its (resolved) tolerance."""
    if soft.shape != gl.shape:
        raise ValueError(f"image shapes differ: {soft.shape} and {gl.shape}")
    kind = scene_kind(scene)
    tol = resolved_tolerance(scene)
    clear = to_unorm8(scene.render.clear_color)
    diff = np.abs(soft.astype(np.int16) - gl.astype(np.int16)).max(axis=2)
    cov_s, cov_g = coverage(soft, clear), coverage(gl, clear)
    either = cov_s | cov_g
    n_pix = diff.size
    n_cov = int(either.sum())
    denom = max(n_cov, 1)

    if kind == "line":
        bad = (cov_s & ~_near(cov_g)) | (cov_g & ~_near(cov_s))
        cov_frac = bad.sum() / n_pix
        within = float(((diff <= tol.color) & either).sum() / denom)
        outl = float(((diff > tol.outlier) & either).sum() / denom)
        passed = cov_frac <= tol.coverage_fraction
    else:
        mismatch = cov_s != cov_g
        beyond = (diff > tol.color) & either
        if kind == "flat":
            # A pixel both images cover with colours further apart than the
            # threshold belongs to different primitives in each: a coverage
            # difference at a shared edge, counted as such.
            mismatch = mismatch | beyond
        cov_frac = mismatch.sum() / n_pix
        both = either & ~mismatch if kind == "flat" else either
        within = float(((diff <= tol.color) & both).sum() / max(int(both.sum()), 1))
        outl = float(((diff > tol.outlier) & both).sum() / max(int(both.sum()), 1))
        passed = cov_frac <= tol.coverage_fraction and within >= tol.within and outl <= tol.outlier_fraction
    if n_cov == 0 and not diff.any():
        # nothing covered on either side and the images agree exactly (an empty scene, everything behind the
        # camera or clipped): the two paths agree, even though there is no covered pixel to count
        passed, within = True, 1.0
    return Comparison(kind, tol, int(diff.max()) if diff.size else 0, n_cov, within, outl, float(cov_frac),
                      bool(passed))


def approximation_error(image: np.ndarray, exact: np.ndarray, scene: Scene, within: int = 2) -> tuple[float, int]:
    """How far an approximate method's image is from the exact one: (fraction of the pixels covered in either
    within ``within``/255 per channel, the largest channel difference in 1/255)."""
    clear = to_unorm8(scene.render.clear_color)
    covered = coverage(image, clear) | coverage(exact, clear)
    diff = np.abs(image.astype(np.int16) - exact.astype(np.int16)).max(axis=2)
    n = int(covered.sum())
    return float((diff[covered] <= within).sum() / max(n, 1)), int(diff.max())


def is_approximate(scene: Scene) -> bool:
    """The scene's transparency method is approximate (``exact = False`` in its registry entry): its image is
    to be judged against the exact A-buffer's, not only against the other path's."""
    from softrender.transparency.methods import get_method

    method = scene.render.transparency
    return method not in ("none", "ordered") and not get_method(method).exact


def exact_reference(scene: Scene) -> np.ndarray:
    """The exact image of ``scene``: the software A-buffer with the scene's blend states."""
    from dataclasses import replace

    from softrender.pipeline.draw import render

    return render(replace(scene, render=replace(scene.render, transparency="abuffer")))


def approximation_summary(scene: Scene, images: dict, exact: np.ndarray) -> str:
    """One line of figures for an approximate method: for each named image (``{"soft": ..., "gl": ...}``) the
    fraction of covered pixels within 2/255 of ``exact`` (:func:`exact_reference`) and the largest difference."""
    figures = []
    for name, image in images.items():
        within, largest = approximation_error(image, exact, scene)
        figures.append(f"{name} {100 * within:.2f}% of covered pixels within 2/255, largest difference {largest}/255")
    return f"{scene.render.transparency} is approximate; against the exact abuffer: {'; '.join(figures)}"


def diff_image(soft: np.ndarray, gl: np.ndarray, clear_rgba8) -> np.ndarray:
    """A heat map of the per-pixel error, ``(H, W, 4) uint8``.

    Agreeing pixels are a dimmed grey copy of the GL image; errors run from
    yellow (1/255) to red (32/255 or more); pixels covered only by the
    software image are magenta, only by GL cyan.
    """
    clear = np.asarray(clear_rgba8, np.uint8)
    diff = np.abs(soft.astype(np.int16) - gl.astype(np.int16)).max(axis=2)
    grey = gl[..., :3].astype(np.float32).mean(axis=2) * 0.3 + 40
    out = np.empty(soft.shape[:2] + (4,), np.uint8)
    out[..., 0] = out[..., 1] = out[..., 2] = grey.astype(np.uint8)
    out[..., 3] = 255
    err = diff > 0
    heat = np.clip(diff / 32.0, 0.0, 1.0)
    out[err, 0] = 255
    out[err, 1] = (255 * (1.0 - heat[err])).astype(np.uint8)
    out[err, 2] = 0
    cov_s, cov_g = coverage(soft, clear), coverage(gl, clear)
    out[cov_s & ~cov_g] = (255, 0, 255, 255)
    out[cov_g & ~cov_s] = (0, 255, 255, 255)
    return out


def side_by_side(soft: np.ndarray, gl: np.ndarray, gap: int = 4) -> np.ndarray:
    """The two images next to each other (software left, GL right) on a dark gap."""
    h, w = soft.shape[:2]
    out = np.zeros((h, 2 * w + gap, 4), np.uint8)
    out[..., 3] = 255
    out[:, :w] = soft
    out[:, w + gap:] = gl
    return out
