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


ONE_EACH = """
import os
from dataclasses import replace
from softrender import load_scene, render
from softrender_tools.warmup import specializations
for name in ("cube", "default", "shader_lambert_gouraud", "shader_texture", "texture_normal_map",
             "transparency_layers", "shared_edges", "lines_lit"):
    scene = load_scene(f"scenes/{name}.toml").with_size(32, 24)
    for fused in ("1", "0"):
        os.environ["SOFTRENDER_FUSED"] = fused
        render(scene)
# one triangle that needs no clipping, in a draw of its own (its clip weights were a read-only broadcast)
import pathlib, tempfile
mesh = pathlib.Path(tempfile.mkdtemp()) / "one.obj"
mesh.write_text("v -0.5 -0.5 0\\nv 0.5 -0.4 0\\nv 0 0.5 0\\nf 1 2 3\\n")
os.environ["SOFTRENDER_FUSED"] = "1"
cube = load_scene("scenes/cube.toml").with_size(32, 24)
render(replace(cube, objects=[replace(o, shape=None, mesh=str(mesh)) for o in cube.objects[:1]]))
counts = specializations()
print(" ".join(f"{k}={counts.get(k, 0)}" for k in (
    "softrender.shading.lighting.light_points", "softrender.pipeline.fragment.interpolate",
    "softrender.pipeline.fragment.interpolate_runs", "softrender.pipeline.planes.interpolate",
    "softrender.pipeline.fused._fused_kernel", "softrender.transparency.abuffer._abuffer_kernel",
    "softrender.pipeline.clip._cases", "softrender.pipeline.clip._assemble",
    "softrender.pipeline.viewport._window_setup", "softrender.shading.shaders._transform_points",
    "softrender.pipeline.rasterize._bin_by_band", "softrender.pipeline.fused._bin_records")))
"""


def test_kernels_fed_arrays_of_one_layout_are_compiled_once():
    """Read-only or writable mesh arrays, column views or broadcast colours, a draw of one unclipped triangle:
    one specialization each."""
    import subprocess
    import sys

    done = subprocess.run([sys.executable, "-c", ONE_EACH], cwd=ROOT, capture_output=True, text=True, check=True)
    counts = {k: int(v) for k, v in (item.split("=") for item in done.stdout.split())}
    assert all(n <= 1 for n in counts.values()), counts  # the array path's interpolation serves lines only
    for k in ("light_points", "planes.interpolate", "_fused_kernel", "_abuffer_kernel", "_cases", "_assemble",
              "_window_setup", "_transform_points", "_bin_by_band", "_bin_records"):
        assert next(n for name, n in counts.items() if name.endswith(k)) == 1, counts
