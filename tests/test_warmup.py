"""``softrender warmup`` reaches every scene, variant and transparency method (what the install step compiles)."""

from __future__ import annotations

from support import ROOT

from softrender.algorithms import variants
from softrender.transparency.registry import methods
from softrender_tools.warmup import frames


def test_warmup_draws_every_scene_variant_and_method_in_both_modes():
    drawn = list(frames())
    names = {what for what, _ in drawn}
    for path in (ROOT / "scenes").glob("*.toml"):
        assert path.stem in names
    modes = {s.render.mode for _, s in drawn}
    assert modes == {"fill", "line"}
    for point in ("fill", "line", "clip", "cull"):
        for name in variants.names(point):
            assert any(s.render.variants.get(point) == name for _, s in drawn), f"{point}={name}"
    assert {s.render.transparency for _, s in drawn} >= set(methods())
    assert all(s.render.size == (64, 48) for _, s in drawn)
