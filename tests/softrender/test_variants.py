"""The variation points: the registry, selecting algorithms, and algorithms of one point agreeing.

Every check here goes through the registry (``softrender.algorithms.variants``), so it
covers whatever algorithms are registered. Figures:

- fill: every algorithm gives the default's visibility buffer and fragment
  stream bit for bit (triangle, 24-bit depth, float32 barycentrics, order)
  on every scene in ``scenes/`` and on random triangles, and the same image;
- cull: on closed meshes seen from outside, the same image, and masks that
  differ only on triangles seen edge-on (under 1/64 pixel of snapped area);
- line: deterministic, the same for any number of threads.
"""

from __future__ import annotations

import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numba
import numpy as np
import pytest

import softrender
from softrender.algorithms import variants
from softrender.errors import SceneError
from softrender.pipeline.draw import batch, vertex_stage
from softrender.pipeline.rasterize import DEPTH_MAX, VisibilityBuffer
from softrender.pipeline.viewport import FIXED_ONE, ScreenTriangles, signed_area2
from softrender.resolve import load_scene
from softrender.scene.model import Camera, Object, RenderState, Scene

ROOT = Path(__file__).resolve().parents[2]
SCENES = sorted((ROOT / "scenes").glob("*.toml"))
README = ROOT / "scenes" / "README.md"


def others(point):
    return [n for n in variants.names(point) if n != variants.default(point)]


def with_variants(scene, **chosen):
    return replace(scene, render=replace(scene.render, variants={**scene.render.variants, **chosen}))


# -- the registry ------------------------------------------------------------


def test_every_point_has_a_default_and_records_of_its_kind():
    for point in variants.POINTS:
        names = variants.names(point)
        assert names and names[0] == variants.default(point)
        for name in names:
            record = variants.get(point, name)
            assert isinstance(record, variants.RECORDS[point]) and record.name == name and record.doc


def test_unknown_names_are_errors_that_list_the_valid_ones():
    for point in variants.POINTS:
        with pytest.raises(KeyError) as e:
            variants.get(point, "no_such_algorithm")
        for name in variants.names(point):
            assert name in str(e.value)
    with pytest.raises(KeyError, match="valid: line, fill, clip, cull"):
        variants.get("shading", None)


def test_duplicate_names_are_rejected():
    point = "cull"
    record = variants.get(point)
    with pytest.raises(ValueError, match="already registered"):
        variants.register(point, record)
    with pytest.raises(TypeError):
        variants.register("line", record)


def test_scene_key_with_an_unknown_algorithm_names_the_key_and_lists_the_valid_ones(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('[render.variants]\nfill = "no_such_fill"\n')
    with pytest.raises(SceneError) as e:
        load_scene(path)
    message = str(e.value)
    assert "render.variants.fill" in message
    for name in variants.names("fill"):
        assert name in message


def test_command_line_variant_with_an_unknown_name_is_exit_2_listing_the_valid_ones(tmp_path):
    scene = ROOT / "scenes" / "lines_grid.toml"
    out = subprocess.run([sys.executable, "-m", "softrender_tools.cli", "render", str(scene), "-o", str(tmp_path / "x.png"),
                          "--variant", "line=no_such_line"], capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 2 and "Traceback" not in out.stderr
    for name in variants.names("line"):
        assert name in out.stderr
    assert not (tmp_path / "x.png").exists()


def test_every_algorithm_is_documented_in_the_scene_readme():
    text = README.read_text()
    for point in variants.POINTS:
        for name in variants.names(point):
            record = variants.get(point, name)
            row = f"| `{point}` | `{name}` | {record.doc} |"
            assert row in text, f"scenes/README.md has no row {row!r}"


def test_selection_round_trips_through_the_scene_file(tmp_path):
    from softrender.scene.toml_io import save_scene

    scene = load_scene(ROOT / "scenes" / "lines_grid.toml")
    for point in variants.POINTS:
        for name in variants.names(point):
            chosen = with_variants(scene, **{point: name})
            save_scene(chosen, tmp_path / "s.toml")
            assert load_scene(tmp_path / "s.toml").render.variants == {point: name}


# -- fill: bit-identical -----------------------------------------------------


def screen_tris(xy: np.ndarray, z: np.ndarray) -> ScreenTriangles:
    x = np.rint(xy[:, :, 0] * FIXED_ONE).astype(np.int64)
    y = np.rint(xy[:, :, 1] * FIXED_ONE).astype(np.int64)
    keep = signed_area2(x, y) != 0
    x, y, z = x[keep], y[keep], z[keep]
    return ScreenTriangles(x, y, z, np.ones((len(x), 3)), np.arange(len(x)), signed_area2(x, y))


def assert_same_fill(default, other, tris, width, height, bound):
    a, b = VisibilityBuffer.empty(width, height), VisibilityBuffer.empty(width, height)
    default.fill(tris, a)
    other.fill(tris, b)
    for f in ("tri", "depth"):
        np.testing.assert_array_equal(getattr(b, f), getattr(a, f), err_msg=f)
    drawn = a.tri >= 0  # barycentrics mean something only where a triangle was drawn
    for f in ("b1", "b2"):
        np.testing.assert_array_equal(getattr(b, f)[drawn], getattr(a, f)[drawn], err_msg=f)
    sa, sb = default.stream(tris, bound, 10 ** 9), other.stream(tris, bound, 10 ** 9)
    for f in ("pixel", "tri", "b1", "b2", "depth", "band_start"):
        np.testing.assert_array_equal(getattr(sb, f), getattr(sa, f), err_msg=f)


@pytest.mark.parametrize("name", others("fill"))
@pytest.mark.parametrize("seed", range(40))
def test_fill_bit_identical_on_random_triangles(name, seed):
    """Random triangles, half with corners on a 1/2, 1/4 or 1/256 grid (ties), horizontal edges, partly outside."""
    rng = np.random.default_rng(seed)
    w, h = int(rng.integers(1, 48)), int(rng.integers(1, 48))
    n = 80
    xy = rng.random((n, 3, 2)) * [w + 6, h + 6] - 3
    q = rng.choice([2, 4, 256])
    xy[: n // 2] = np.round(xy[: n // 2] * q) / q
    xy[:10, 1, 1] = xy[:10, 0, 1]  # horizontal edges
    xy[10:15, 2] = xy[10:15, 0] + rng.random() * (xy[10:15, 1] - xy[10:15, 0])  # slivers: all but collinear
    tris = screen_tris(xy, rng.random((n, 3)))
    bound = np.full((h, w), DEPTH_MAX, np.uint32)
    bound[::2] = rng.integers(0, DEPTH_MAX, size=bound[::2].shape)
    assert_same_fill(variants.get("fill"), variants.get("fill", name), tris, w, h, bound)


@pytest.mark.parametrize("name", variants.names("fill"))
@pytest.mark.parametrize("seed", range(6))
def test_fill_matches_the_reference_rasterizer(name, seed):
    """Against the slow, obvious per-pixel loop (``rasterize.rasterize_reference``): triangles, depths, barycentrics."""
    from softrender.pipeline.rasterize import rasterize_reference

    rng = np.random.default_rng(100 + seed)
    w, h = 23, 17
    xy = rng.random((30, 3, 2)) * [w + 6, h + 6] - 3
    xy[:10] = np.round(xy[:10] * 2) / 2
    tris = screen_tris(xy, rng.random((30, 3)))
    vis = VisibilityBuffer.empty(w, h)
    variants.get("fill", name).fill(tris, vis)
    ref = rasterize_reference(tris, w, h)
    np.testing.assert_array_equal(vis.tri, ref.tri)
    np.testing.assert_array_equal(vis.depth, ref.depth)
    drawn = ref.tri >= 0  # barycentrics mean something only where a triangle was drawn
    np.testing.assert_allclose(vis.b1[drawn], ref.b1[drawn], atol=1e-6)
    np.testing.assert_allclose(vis.b2[drawn], ref.b2[drawn], atol=1e-6)


@pytest.mark.parametrize("name", others("fill"))
@pytest.mark.parametrize("path", SCENES, ids=[p.stem for p in SCENES])
def test_fill_bit_identical_on_every_scene(name, path):
    """All of a scene's triangles as one batch: the same visibility buffer and fragment stream."""
    scene = load_scene(path)
    draws = vertex_stage(scene)
    b = batch(draws, list(range(len(draws))))
    width, height = scene.render.size
    bound = np.full((height, width), DEPTH_MAX, np.uint32)
    assert_same_fill(variants.get("fill"), variants.get("fill", name), b.screen, width, height, bound)


IMAGE_SCENES = ["shared_edges_flat", "clip_near", "overlap", "subpixel", "lines_grid"] + \
               sorted(p.stem for p in SCENES if p.stem.startswith("transparency"))[:2]


@pytest.mark.parametrize("name", others("fill"))
@pytest.mark.parametrize("stem", IMAGE_SCENES)
def test_fill_bit_identical_images(name, stem):
    """Whole renders, opaque and blended, fill and line mode: the same image (at a third of the size)."""
    scene = load_scene(ROOT / "scenes" / f"{stem}.toml")
    w, h = scene.render.size
    scene = scene.with_size(max(w // 3, 16), max(h // 3, 16))
    np.testing.assert_array_equal(softrender.render(with_variants(scene, fill=name)), softrender.render(scene))


# -- cull: the same faces on closed meshes -----------------------------------


def closed_mesh_scene(shape, seed):
    rng = np.random.default_rng(seed)
    d = rng.normal(size=3)
    eye = tuple(d / np.linalg.norm(d) * rng.uniform(2.2, 8.0))
    return Scene(render=RenderState(size=(160, 120), cull="back"),
                 camera=Camera(eye=eye, target=(0.0, 0.0, 0.0), up=tuple(rng.normal(size=3)), fov_y=50.0, near=0.1,
                               far=30.0),
                 objects=[Object(shape=shape, shader="color", color=(0.8, 0.3, 0.2))])


@pytest.mark.parametrize("name", others("cull"))
@pytest.mark.parametrize("shape", ["sphere", "torus", "cube"])
@pytest.mark.parametrize("seed", range(4))
def test_cull_agrees_on_closed_meshes_from_outside(name, shape, seed):
    from softrender.pipeline.viewport import to_window

    scene = closed_mesh_scene(shape, seed)
    for mode in ("back", "front"):
        s = replace(scene, render=replace(scene.render, cull=mode))
        np.testing.assert_array_equal(softrender.render(with_variants(s, cull=name)), softrender.render(s))
        draw = vertex_stage(s)[0]
        screen = to_window(draw.triangles.clip, *s.render.size)
        a = variants.get("cull").mask(screen, draw.triangles.clip, mode)
        b = variants.get("cull", name).mask(screen, draw.triangles.clip, mode)
        differ = a != b
        assert (np.abs(screen.area2[differ]) < FIXED_ONE * FIXED_ONE / 64).all()  # only edge-on slivers
        assert differ.sum() <= max(2, len(a) // 500)


@pytest.mark.parametrize("name", variants.names("cull"))
@pytest.mark.parametrize("shape", ["sphere", "torus"])
def test_cull_keeps_the_faces_that_look_at_the_eye(name, shape):
    """Against world-space geometry: a face is front when its normal points to the eye (edge-on ones aside)."""
    from softrender.pipeline.viewport import to_window
    from softrender.scene.geometry import object_meshes
    from softrender.transform import model_matrix

    scene = closed_mesh_scene(shape, 7)
    mesh = object_meshes(scene, scene.objects[0])[0]
    o = scene.objects[0]
    m = model_matrix(o.translate, o.rotate, o.scale if isinstance(o.scale, tuple) else (o.scale,) * 3)
    p = (np.c_[mesh.positions, np.ones(len(mesh.positions))] @ m.T)[:, :3][mesh.indices]  # (k, 3, 3) world
    n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    towards = np.einsum("ij,ij->i", n, np.asarray(scene.camera.eye) - p[:, 0]) > 0
    draw = vertex_stage(replace(scene, render=replace(scene.render, cull="none")))[0]
    screen = to_window(draw.triangles.clip, *scene.render.size)
    keep = variants.get("cull", name).mask(screen, draw.triangles.clip, "back")
    src = draw.triangles.source
    seen_on = np.abs(screen.area2) >= FIXED_ONE * FIXED_ONE / 64  # not edge-on
    assert (keep[seen_on] == towards[src][seen_on]).all()
    assert keep.sum() > 0.3 * len(keep)


@pytest.mark.parametrize("name", variants.names("cull"))
def test_cull_never_keeps_triangles_of_no_area(name):
    scene = closed_mesh_scene("sphere", 0)
    draw = vertex_stage(scene)[0]
    from softrender.pipeline.viewport import to_window

    screen = to_window(draw.triangles.clip, *scene.render.size)
    for mode in ("none", "back", "front"):
        keep = variants.get("cull", name).mask(screen, draw.triangles.clip, mode)
        assert not (keep & (screen.area2 == 0)).any()


# -- line: deterministic -----------------------------------------------------


@pytest.mark.parametrize("name", variants.names("line"))
def test_lines_are_deterministic_for_any_thread_count(name):
    scene = with_variants(load_scene(ROOT / "scenes" / "lines.toml"), line=name)
    first = softrender.render(scene)
    threads = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        single = softrender.render(scene)
    finally:
        numba.set_num_threads(threads)
    np.testing.assert_array_equal(single, first)
    np.testing.assert_array_equal(softrender.render(scene), first)


def two_triangles_sharing_an_edge(tmp_path, name):
    """Two coplanar triangles, one object each (red first, blue second), sharing the diagonal of a square."""
    (tmp_path / "a.obj").write_text("v -0.6 -0.5 0\nv 0.55 -0.45 0\nv 0.5 0.6 0\nf 1 2 3\n")
    (tmp_path / "b.obj").write_text("v -0.6 -0.5 0\nv 0.5 0.6 0\nv -0.5 0.55 0\nf 1 2 3\n")
    return Scene(render=RenderState(size=(64, 64), clear_color=(0.0, 0.0, 0.0, 1.0), mode="line",
                                    variants={"line": name}),
                 camera=Camera(eye=(0.0, 0.0, 1.0), target=(0.0, 0.0, 0.0), up=(0.0, 1.0, 0.0), fov_y=90.0,
                               near=0.5, far=2.0),
                 lights=[], objects=[
                     Object(shape=None, mesh=str(tmp_path / "a.obj"), shader="color", color=(1.0, 0.0, 0.0)),
                     Object(shape=None, mesh=str(tmp_path / "b.obj"), shader="color", color=(0.0, 0.0, 1.0))])


@pytest.mark.parametrize("name", variants.names("line"))
def test_a_shared_edge_never_flickers(name, tmp_path):
    """At equal depth the first triangle's fragments stay (LESS): every pixel its edges drew keeps its colour."""
    scene = two_triangles_sharing_an_edge(tmp_path, name)
    img = softrender.render(scene)
    first = softrender.render(replace(scene, objects=scene.objects[:1]))
    drawn_first = (first[:, :, :3] != 0).any(axis=2)
    for _ in range(3):
        np.testing.assert_array_equal(softrender.render(scene), img)
    if not variants.get("line", name).antialiased:  # (anti-aliased lines blend over each other)
        np.testing.assert_array_equal(img[drawn_first], first[drawn_first])
        assert (img[~drawn_first & (img[:, :, :3] != 0).any(axis=2)][:, 2] == 255).all()


@pytest.mark.parametrize("name", variants.names("line"))
def test_each_line_algorithm_draws_only_flagged_edges(name):
    """lines_clip: the edges that clipping made are not drawn, by any algorithm (OpenGL's edge flags)."""
    scene = with_variants(load_scene(ROOT / "scenes" / "lines_clip.toml"), line=name)
    draws = vertex_stage(scene)
    b = batch(draws, list(range(len(draws))))
    width, height = scene.render.size
    bound = np.full((height, width), DEPTH_MAX, np.uint32)
    frags = variants.get("line", name).stream(b.screen, b.edges, bound, 10 ** 9)
    none = variants.get("line", name).stream(b.screen, np.zeros_like(b.edges), bound, 10 ** 9)
    assert len(frags) > 1000 and len(none) == 0
    assert (frags.coverage is not None) == variants.get("line", name).antialiased
