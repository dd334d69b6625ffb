"""The vertex stage's compiled paths equal their numpy references bit for bit, and its caches never go stale."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from support import SCENES

from softrender.algorithms import variants
from softrender.pipeline import clip as clip_module
from softrender.pipeline import planes
from softrender.pipeline.viewport import (
    made_by_clipping,
    reference_made_by_clipping,
    signed_area2,
    to_window,
)
from softrender.scene.mesh import Mesh
from softrender.shading import shaders

W, H = 64, 48


def _random_clip(seed, n=400, spread=2.0):
    """Clip-space float32 vertices: most inside the view volume, many outside one or several planes."""
    rng = np.random.default_rng(seed)
    w = rng.uniform(0.2, 3.0, n)
    xyz = rng.uniform(-spread, spread, (n, 3)) * w[:, None]
    clip = np.concatenate([xyz, w[:, None]], axis=1)
    clip[::17, 3] *= -1.0          # behind the eye
    clip[5::23, 0] = clip[5::23, 3]  # exactly on a plane
    return clip.astype(np.float32)


def _same(a, b):
    assert a.dtype == b.dtype and a.shape == b.shape
    assert np.array_equal(a, b, equal_nan=True) and (a.view(np.uint8) == b.view(np.uint8)).all()


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("name", variants.names("clip"))
def test_clip_with_equals_the_numpy_reference(seed, name, monkeypatch):
    import importlib

    clip = _random_clip(seed)
    rng = np.random.default_rng(seed + 10)
    indices = rng.integers(0, len(clip), (600, 3)).astype(np.int32)
    clipper = variants.get("clip", name)
    got = clipper.clip(clip, indices, W, H)
    # the same clipper with clip_with swapped for its reference (wherever the clipper's module took it from)
    module = importlib.import_module(clipper.clip.__module__)
    monkeypatch.setattr(clip_module, "clip_with", clip_module.reference_clip_with)
    if hasattr(module, "clip_with"):
        monkeypatch.setattr(module, "clip_with", clip_module.reference_clip_with)
    want = clipper.clip(clip, indices, W, H)
    for field in ("clip", "weights", "source", "edges"):
        _same(getattr(got, field), getattr(want, field))
    _same(got.fresh, reference_made_by_clipping(want.weights))
    # the case mix this test needs to mean something: accepted, rejected and clipped triangles
    sources = set(got.source.tolist())
    assert 0 < len(sources) < len(indices) and len(got.source) > len(sources)


def test_clip_with_all_inside_and_empty_and_bad_indices():
    clip = _random_clip(4, spread=0.5)
    clip[:, 3] = np.abs(clip[:, 3])
    indices = np.arange(len(clip) // 3 * 3, dtype=np.int32).reshape(-1, 3)
    kernel = lambda tris: clip_module.clip_triangles_kernel(tris, clip_module._AXES, clip_module._SIGNS)
    for idx in (indices, indices[:0], indices.astype(np.int64)):
        got, want = clip_module.clip_with(kernel, clip, idx), clip_module.reference_clip_with(kernel, clip, idx)
        for field in ("clip", "weights", "source", "edges"):
            _same(getattr(got, field), getattr(want, field))
        _same(got.fresh, reference_made_by_clipping(want.weights))
    with pytest.raises(IndexError):
        clip_module.clip_with(kernel, clip, np.array([[0, 1, len(clip)]], np.int32))


def test_made_by_clipping_and_to_window_equal_their_references():
    clip = _random_clip(5)
    indices = np.random.default_rng(6).integers(0, len(clip), (500, 3)).astype(np.int32)
    tris = clip_module.clip_triangles(clip, indices)
    fresh = made_by_clipping(tris.weights)
    _same(fresh, reference_made_by_clipping(tris.weights))
    assert fresh.any() and not fresh.all()
    s = to_window(tris.clip, W, H, fresh)
    _same(s.area2, signed_area2(s.x, s.y))
    zplane, winpos = planes.depth_setup(np.asarray(tris.clip, np.float32), s.area2, W, H, fresh)
    _same(s.zplane, zplane)
    _same(s.winpos, winpos)
    _same(s.zplane, planes.reference_depth_planes(tris.clip, s.area2, W, H, fresh))


def test_compiled_transform_equals_transform_points():
    rng = np.random.default_rng(7)
    m = rng.standard_normal((4, 4)).astype(np.float32)
    xyz = (rng.standard_normal((5000, 3)) * 10.0 ** rng.integers(-6, 6, (5000, 1))).astype(np.float32)
    w = rng.standard_normal(5000).astype(np.float32)
    xyz[0], w[1] = np.inf, np.nan
    with np.errstate(invalid="ignore"):
        _same(shaders.transform_points_compiled(m, xyz, w), shaders.transform_points(m, xyz, w))
        ones = np.ones(5000, np.float32)
        _same(shaders.transform_points_compiled(m, xyz, ones), shaders.transform_points(m, xyz, np.float32(1.0)))


def _uniforms(model):
    return {"model": model.astype(np.float32), "normal_matrix": np.eye(3, dtype=np.float32),
            "base_color": np.array([1.0, 0.5, 0.25], np.float32), "view_proj": np.eye(4, dtype=np.float32)}


def test_object_space_cache_keys_on_the_uniforms_and_skips_writable_meshes():
    from softrender.scene.shapes import make_shape

    mesh = make_shape("sphere", {}, file=None, key="shape")
    model = np.eye(4)
    first = shaders._vertex_common(_uniforms(model), mesh)
    assert all(not a.flags.writeable for a in first[:3])
    moved = model.copy()
    moved[0, 3] = 0.5
    second = shaders._vertex_common(_uniforms(moved), mesh)
    assert (second[0][:, 0] != first[0][:, 0]).all()
    shaders._OBJECT_SPACE.clear()
    for got, want in zip(shaders._vertex_common(_uniforms(moved), mesh), second):
        _same(got, want)
    # a mesh whose arrays can change in place is never cached: every call sees its arrays as they are
    own = Mesh(mesh.positions.copy(), mesh.normals.copy(), mesh.indices.copy())
    before = shaders._vertex_common(_uniforms(model), own)[0].copy()
    own.positions[:, 1] += 1.0
    after = shaders._vertex_common(_uniforms(model), own)[0]
    assert np.allclose(after[:, 1], before[:, 1] + 1.0)
    assert own not in shaders._OBJECT_SPACE
    # the public helper hands out arrays of the caller's own
    assert all(a.flags.writeable for a in shaders.common_vertex(_uniforms(model), mesh))


def test_editing_a_scene_between_frames_changes_the_image():
    from softrender import load_scene, render

    scene = load_scene(SCENES / "cube.toml").with_size(W, H)
    obj = scene.objects[0]
    edits = [replace(scene, objects=[replace(obj, translate=(obj.translate[0] + 0.3, *obj.translate[1:])),
                                     *scene.objects[1:]]),
             replace(scene, objects=[replace(obj, color=(0.2, 0.9, 0.4)), *scene.objects[1:]]),
             replace(scene, objects=[replace(obj, rotate=(10.0, 20.0, 30.0)), *scene.objects[1:]])]
    images = [render(s) for s in [scene, *edits, scene]]
    assert (images[0] == images[-1]).all()
    for edited in images[1:-1]:
        assert (edited != images[0]).any()
    # and each equals a frame drawn with nothing cached
    shaders._OBJECT_SPACE.clear()
    for s, image in zip([scene, *edits], images):
        shaders._OBJECT_SPACE.clear()
        assert (render(s) == image).all()


def test_a_mesh_file_changed_between_frames_changes_the_image(tmp_path):
    import os

    from softrender import load_scene, render

    obj_file = tmp_path / "tri.obj"
    obj_file.write_text("v -1 -1 0\nv 1 -1 0\nv 0 1 0\nf 1 2 3\n")
    scene = load_scene(SCENES / "cube.toml").with_size(W, H)
    scene = replace(scene, path=str(tmp_path / "s.toml"),
                    objects=[replace(scene.objects[0], shape=None, shape_params={}, mesh=str(obj_file))])
    first = render(scene)
    obj_file.write_text("v -1 -1 0\nv 1 -1 0\nv 1 1 0\nf 1 2 3\n")
    st = obj_file.stat()
    os.utime(obj_file, ns=(st.st_atime_ns, st.st_mtime_ns + 10**9))
    second = render(scene)
    assert (first != second).any()


def test_bin_by_band_equals_the_reference():
    from softrender.pipeline.rasterize import bin_by_band, reference_bin_by_band

    rng = np.random.default_rng(8)
    y0 = rng.integers(0, 100, 500)
    y1 = y0 + rng.integers(-3, 40, 500)  # some empty (y1 < y0), some spanning many bands
    y1 = np.minimum(y1, 99)
    empty = (y0 > y1) | (rng.random(500) < 0.1)
    for band_rows in (1, 8, 7):
        got, want = bin_by_band(y0, y1, empty, band_rows, 100), reference_bin_by_band(y0, y1, empty, band_rows, 100)
        _same(got[0], want[0])
        _same(got[1], want[1])
