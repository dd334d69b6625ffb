"""The viewer under Xvfb on a transparency scene: the fragment list at a pixel, blend edits, the blend grid.

One viewer process (through ``xvfb-run``) rests the cursor on a pixel of
``scenes/transparency_layers.toml`` (A-buffer) where several shells overlap,
changes the blend state from the blend panel's functions (the scene's and an
object's override), then opens a small scene and computes the blend grid and
clicks a cell. At each checkpoint it writes a screenshot (the images and the
scene state) and a dump of what the inspector, the blend panel and the grid
show. This process then checks

- the listed fragments equal ``softrender.pipeline.inspect.pixel_fragments`` of that
  scene state at that pixel, and the last step's ``after`` is the software
  image's pixel;
- after the blend edits the software image equals ``softrender.render`` of
  the new state (OpenGL within 1/255 of ``glref.render``), and the listed
  fragments follow the new state;
- the grid has ``blend_grid``'s layout, the clicked cell set the scene's blend
  state to that factor pair, its equation is shown, and the cell shows the
  software render of that pair, framed and marked where OpenGL differs.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from support import early, finished_process, process_record, result, viewer_helpers

import softrender
from softrender.image_io import load_png
from softrender.pipeline.inspect import pixel_fragments
from softrender_tools.blendgrid import BORDER, HEADER, LABEL, cell_scene, describe
from viewer.compositor import Rect, place
from viewer.panels import SIDEBAR_W, STATUS_H

pytestmark = pytest.mark.display

WINDOW = (1100, 700)
VIEW = Rect(SIDEBAR_W, 0, WINDOW[0] - SIDEBAR_W, WINDOW[1] - STATUS_H)
PIXEL = (204, 120)            # four shells deep (eight with cull = "none")
GRID_CELL = (16, 12)
CLICK = ("dst_color", "one_minus_src_alpha")   # the grid cell the test clicks
PLANES = """\
# two overlapping transparent planes over a translucent background (the blend grid test)
[render]
size = [96, 72]
clear_color = [0.3, 0.5, 0.7, 0.6]
cull = "none"
transparency = "ordered"
[render.blend]
color = [0.2, 0.4, 0.6, 0.8]
[camera]
eye = [0.0, -3.0, 0.0]
target = [0.0, 0.0, 0.0]
up = [0.0, 0.0, 1.0]
[[objects]]
name = "back"
shape = "plane"
shader = "color"
color = [0.9, 0.3, 0.2]
alpha = 0.7
rotate = [90.0, 0.0, 0.0]
[[objects]]
name = "front"
shape = "plane"
shader = "color"
color = [0.2, 0.6, 0.9]
alpha = 0.4
translate = [0.3, -0.5, 0.3]
rotate = [90.0, 0.0, 0.0]
"""


def _window_point(size, col, row):
    """The window point over image pixel ``(col, row)`` of the software image, side by side."""
    p = place("side_by_side", VIEW, size, False)[0]
    assert p.source == "soft"
    return p.window_point(col + 0.5, row + 0.5)


def _grid_point(src, dst, cell):
    """The middle of cell (src, dst) in the grid image, from softrender_tools.blendgrid's own layout constants."""
    names = list(softrender.scene.blend.FACTORS)
    i, j = names.index(src), names.index(dst)
    w, h = cell
    return LABEL + j * (w + 2 * BORDER) + BORDER + w / 2, HEADER + i * (h + 2 * BORDER) + BORDER + h / 2


@early("blend_run")
def run_the_viewer_on_the_layers(folder) -> dict:
    """The viewer's one process through the whole script (the module's docstring); a fresh Python under Xvfb that
    depends on nothing else the suite does, so it runs beside it from its start (``early`` in tests/support.py),
    on an X server number of its own."""
    import shutil

    import viewer.state

    if shutil.which("xvfb-run") is None:
        return {"skip": "xvfb-run is not installed (apt-get install xvfb xauth): the viewer needs a display"}
    d = Path(folder)
    planes = d / "planes.toml"
    planes.write_text(PLANES)
    layers = viewer.state.SCENES_DIR / "transparency_layers.toml"
    size = tuple(softrender.load_scene(layers).render.size)
    x, y = _window_point(size, *PIXEL)
    at = lambda name: [["screenshot", str(d / f"{name}.png")], ["dump", str(d / f"{name}.json")]]
    script = [
        ["expand_panels"],  # every section open: the blend, grid and inspector panels all run
        ["mouse", x, y], ["wait_fragments"], ["fragment", 1], *at("frag"),
        # the blend panel: the scene's state, then object 3's own
        ["set", "render.cull", "none"], ["select", "object", 3],
        ["blend", "scene", "dst", "one"], ["blend", "scene", "equation_alpha", "max"],
        ["blend_override", 3, True], ["blend", 3, "src", "one_minus_dst_color"],
        ["blend", 3, "dst_alpha", "constant_alpha"], ["blend", 3, "color", [0.2, 0.4, 0.6, 0.8]],
        ["wait_fragments"], *at("blend"),
        # the blend grid on a small scene
        ["open", str(planes)], ["confirm", "discard"], ["grid", "add", *GRID_CELL], ["wait_grid"],
        ["grid_click", *_grid_point(*CLICK, GRID_CELL)], *at("grid"),
    ]
    proc = viewer_helpers().run_viewer(layers, script=script, frames=2, window_size=WINDOW, timeout=420, server=300)
    return {"folder": str(d), **process_record(proc)}


@pytest.fixture(scope="module")
def blend_run():
    data = result("blend_run")
    d, proc = Path(data["folder"]), finished_process(data)
    assert proc.returncode == 0, f"viewer failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}"
    assert "internal error" not in proc.stderr and "Traceback" not in proc.stderr, proc.stderr
    assert "gave up" not in proc.stderr, proc.stderr
    # (the grid checkpoint once showed a stale OpenGL image: glref's helper for glBlendColor made glref's
    # headless context current under the window, and every later draw failed)
    assert "OpenGL render failed" not in proc.stderr, proc.stderr
    return d, proc


def _checkpoint(d, name):
    import glref

    soft = load_png(d / f"{name}-soft.png")
    gl = load_png(d / f"{name}-gl.png")
    scene = softrender.load_scene(d / f"{name}-scene.toml")
    dump = json.loads((d / f"{name}.json").read_text())
    assert np.array_equal(soft, softrender.render(scene)), f"{name}: software image differs from softrender.render"
    diff = np.abs(gl.astype(int) - glref.render(scene).astype(int)).max()
    assert diff <= 1, f"{name}: OpenGL image differs from glref.render by {diff}/255"
    return soft, scene, dump


def _check_fragments(dump, scene, soft):
    f = dump["fragments"]
    assert f is not None, dump.get("fragments_error")
    assert (f["col"], f["row"]) == PIXEL and dump["inspect_at"] == list(PIXEL)
    assert f["generation"] == dump["generation"]  # the list is the current scene's, not an older one
    opaque, steps = pixel_fragments(scene, *PIXEL)
    assert f["opaque"] == list(opaque)
    shown = f["steps"]
    assert len(shown) == len(steps) >= 4
    for k, (row, st) in enumerate(zip(shown, steps)):
        assert row["index"] == k and row["object_index"] == st.object_index
        assert row["object"] == scene.objects[st.object_index].name
        assert row["depth"] == pytest.approx(st.depth, abs=1e-12)
        assert row["color"] == pytest.approx(list(st.color), abs=1e-7)
        assert (row["before"], row["after"], row["dropped"]) == (list(st.before), list(st.after), st.dropped)
        assert row["equation"] == list(st.equation)
    for a, b in zip(shown, shown[1:]):
        assert b["before"] == a["after"]  # each step starts from the last one's result
    assert shown[0]["before"] == f["opaque"]
    col, row = PIXEL
    assert shown[-1]["after"] == f["final"] == soft[row, col].tolist() == dump["soft_pixel"]
    return steps


def test_fragment_list_at_the_pixel(blend_run, gl_context):
    d, _ = blend_run
    soft, scene, dump = _checkpoint(d, "frag")
    assert scene.render.transparency == "abuffer"
    steps = _check_fragments(dump, scene, soft)
    assert len({st.object_index for st in steps}) >= 4  # several shells, back to front
    assert [st.depth for st in steps] == sorted((st.depth for st in steps), reverse=True)
    assert dump["selected_fragment"] == 1 and dump["selected_equation"] == list(steps[1].equation)
    assert dump["selected_equation"][0] == "R = clamp(Sr * Sa + Dr * (1 - Sa), 0, 1)"


def test_blend_panel_edits_reach_both_paths(blend_run, gl_context):
    d, _ = blend_run
    before = load_png(d / "frag-soft.png")
    soft, scene, dump = _checkpoint(d, "blend")
    b, o = scene.render.blend, scene.objects[3].blend
    assert (b.src, b.dst, b.src_alpha, b.dst_alpha, b.equation, b.equation_alpha) == \
        ("src_alpha", "one", "one", "one_minus_src_alpha", "add", "max")
    assert o is not None and (o.src, o.dst_alpha, o.color) == ("one_minus_dst_color", "constant_alpha",
                                                               (0.2, 0.4, 0.6, 0.8))
    assert all(x.blend is None for k, x in enumerate(scene.objects) if k != 3)
    assert not np.array_equal(soft, before)
    # the panel writes each equation out; the fragment list follows the new state, object 3 its own
    assert dump["blend"]["scene"] == describe(b)
    assert dump["blend"]["object_index"] == 3 and dump["blend"]["object_override"]
    assert dump["blend"]["object"] == describe(o)
    steps = _check_fragments(dump, scene, soft)
    assert len(steps) >= 8  # cull = "none": the shells' far sides too
    for st in steps:
        assert st.equation == describe(o if st.object_index == 3 else b)
    assert any(st.object_index == 3 for st in steps)


def test_blend_grid_cell_selects_the_pair(blend_run, gl_context):
    import glref
    from viewer import grid as bgrid

    d, _ = blend_run
    soft, scene, dump = _checkpoint(d, "grid")
    g = dump["grid"]
    assert g["state"] == "done" and g["done"] == g["total"] == 225 and g["equation"] == "add"
    assert g["cell"] == list(GRID_CELL)
    image = load_png(d / "grid-grid.png")
    w, h = GRID_CELL
    assert image.shape == (HEADER + 15 * (h + 2 * BORDER), LABEL + 15 * (w + 2 * BORDER), 4)
    assert list(image.shape) == g["shape"]
    # the click set the scene's blend state to the cell's pair and the panel writes its equation out
    b = scene.render.blend
    assert (b.src, b.dst, b.equation) == (*CLICK, "add")
    assert b.src_alpha is None and b.dst_alpha is None and b.equation_alpha is None
    assert b.color == (0.2, 0.4, 0.6, 0.8)
    assert g["selected"] == list(CLICK) and g["selected_equation"] == describe(b)
    assert g["selected_equation"][0] == "R = clamp(Sr * Dr + Dr * (1 - Sa), 0, 1)"
    # the cell shows the software render of that pair, framed green or red as `softrender compare` passes it
    # (its comparison and tolerance, not the grid's code), the pixels beyond the tolerance magenta where it
    # fails; a second cell too
    from softrender.compare import compare_images, resolved_tolerance

    original = softrender.loads_scene(PLANES)
    for src, dst in (CLICK, ("one", "zero")):
        cs = cell_scene(original, src, dst, "add", GRID_CELL)
        sw, ref = softrender.render(cs), glref.render(cs)
        failed = not np.array_equal(sw, ref) and not compare_images(sw, ref, cs).passed
        differs = np.abs(sw.astype(int) - ref.astype(int)).max(axis=2) > resolved_tolerance(cs).color
        differs &= failed
        x, y, cw, ch = bgrid.cell_box(*bgrid.cell_of(src, dst), GRID_CELL)
        inner = image[y + BORDER:y + BORDER + h, x + BORDER:x + BORDER + w]
        assert np.array_equal(inner[~differs], sw[~differs])
        assert (inner[differs] == (255, 0, 255, 255)).all()
        frame = (200, 40, 40, 255) if failed else (60, 170, 60, 255)
        assert (image[y + ch - 1, x:x + cw] == frame).all()
