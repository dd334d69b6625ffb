"""The standing fuzz suite: generated scene files, meshes and textures, valid and mutated, through ``load_scene``,
``render`` at a small size and the command line.

What must hold for every input: loading and rendering either succeed or raise the one
:class:`~softrender.errors.SceneError`; the command line exits 0 or 2 with one line on stderr and no traceback;
nothing but the requested image is left in the output folder, and nothing at all on failure; and the memory an
example takes stays within the budget. The fuzz runs under a small budget (:data:`FUZZ_BUDGET`), and each
example's peak resident memory above what the process held when it began is measured (Linux's high-water mark,
reset per example through ``/proc/self/clear_refs``) and must stay below it. (The listed large cases of the
issue, under an address-space limit, are ``tests/test_robust.py``'s.)

Two profiles (``SOFTRENDER_FUZZ``): ``short`` (the default, part of ``make test``: a few dozen examples per
test, about half a minute in all) and ``long`` (``make fuzz``: ``SOFTRENDER_FUZZ_EXAMPLES`` examples per test,
its failing examples kept in the database folder ``.hypothesis-fuzz/``, replayed first on the next run).
"""

from __future__ import annotations

import contextlib
import functools
import io
import math
import os
import struct
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.database import DirectoryBasedExampleDatabase

import softrender.budget as budget
from softrender.errors import SceneError

PROFILE = os.environ.get("SOFTRENDER_FUZZ", "short")
if PROFILE == "long":
    _fuzz = settings(max_examples=int(os.environ.get("SOFTRENDER_FUZZ_EXAMPLES", "2000")), deadline=None,
                     database=DirectoryBasedExampleDatabase(str(Path(__file__).resolve().parent.parent
                                                                / ".hypothesis-fuzz")),
                     suppress_health_check=list(HealthCheck))
else:
    _fuzz = settings(max_examples=25, deadline=None, suppress_health_check=list(HealthCheck), database=None)

# --- memory ---------------------------------------------------------------------------------------------------

FUZZ_BUDGET = 256 << 20  # SOFTRENDER_MEMORY_BUDGET during the fuzz: the examples are small, their limits are not


def _status_kb(field: str) -> int | None:
    try:
        with open("/proc/self/status") as f:
            return next(int(line.split()[1]) for line in f if line.startswith(field + ":"))
    except (OSError, StopIteration, ValueError):
        return None


@functools.cache
def _malloc_trim():
    import ctypes

    try:
        return ctypes.CDLL("libc.so.6").malloc_trim
    except (OSError, AttributeError):  # not glibc
        return None


def _reset_peak() -> bool:
    """Reset the process's resident high-water mark to its current resident size (Linux 4.0 and later).

    The C heap's free memory goes back to the system first (glibc's ``malloc_trim``): what an example allocates
    would otherwise partly land on pages the process already holds, and go unseen.
    """
    trim = _malloc_trim()
    if trim is not None:
        trim(0)
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
        return True
    except OSError:
        return False


@contextlib.contextmanager
def within_budget():
    """Run the block under :data:`FUZZ_BUDGET` and assert that its peak memory stayed below it.

    The peak is the resident high-water mark (``VmHWM``) above the resident size (``VmRSS``) when the block
    began, the mark reset first; where the mark cannot be reset (not Linux), ``ru_maxrss`` above the resident size
    is used, which sees only what passes the process's earlier peak.
    """
    import resource

    old = os.environ.get(budget.ENV)
    os.environ[budget.ENV] = str(FUZZ_BUDGET)
    reset = _reset_peak()
    start = _status_kb("VmRSS")
    measured = {}
    try:
        yield measured
    finally:
        if old is None:
            del os.environ[budget.ENV]
        else:
            os.environ[budget.ENV] = old
    peak = _status_kb("VmHWM") if reset else resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    if start is not None and peak is not None:
        measured["bytes"] = (peak - start) << 10
        assert measured["bytes"] < FUZZ_BUDGET, f"{budget.size_text(measured['bytes'])} above the start"


# --- values --------------------------------------------------------------------------------------------------

floats = st.one_of(st.floats(-10, 10), st.floats(allow_nan=True, allow_infinity=True),
                   st.sampled_from([0.0, -0.0, 5e-324, 1e-320, 1e-300, 1e-9, 1e9, 1e18, 1e19, 1e38, 1e39, 1e300,
                                    3.4e38, -1e300, 179.9999999, 180.0, 1e-6]))
ints = st.one_of(st.integers(-3, 70), st.sampled_from([0, -1, 16384, 16385, 2**31, 2**63, 10**30]))
strings = st.one_of(st.text(max_size=12), st.sampled_from(["", "\0", "a\0b.obj", "../../etc/passwd", "/dev/zero",
                                                           "cube", "color", "ordered", "nosuch.png", "m.obj"]))
scalars = st.one_of(floats, ints, strings, st.booleans())
values = st.recursive(scalars, lambda inner: st.one_of(st.lists(inner, max_size=4),
                                                       st.dictionaries(st.sampled_from(["a", "b", "size"]), inner,
                                                                       max_size=3)), max_leaves=8)


def toml_value(v) -> str:
    """``v`` as a TOML value (floats as TOML writes nan and inf)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return '"' + "".join(c if c.isprintable() and c not in '"\\' else f"\\u{ord(c):04x}"
                             if ord(c) < 0x10000 and not 0xD800 <= ord(c) < 0xE000 else "?" for c in v) + '"'
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    return "{" + ", ".join(f"{k} = {toml_value(x)}" for k, x in v.items()) + "}"


# --- scenes --------------------------------------------------------------------------------------------------

VALID = {
    "render": {"size": [24, 16], "clear_color": [0.1, 0.1, 0.1, 1.0], "cull": "back", "transparency": "ordered"},
    "camera": {"eye": [0.0, -3.0, 1.0], "target": [0.0, 0.0, 0.0], "up": [0.0, 0.0, 1.0], "fov_y": 45.0,
               "near": 0.1, "far": 20.0},
    "lights": [{"kind": "directional", "direction": [-1.0, 0.5, -1.0]}, {"kind": "ambient"}],
    "objects": [{"shape": "cube", "color": [0.8, 0.2, 0.2], "shader": "lambert_phong"},
                {"mesh": "m.obj", "alpha": 0.5, "translate": [0.5, 0.0, 0.0]},
                {"shape": "sphere", "shader": "texture", "textures": {"base": "t.png"}, "scale": 0.5}],
}
KEYS = {"render": ["size", "clear_color", "cull", "mode", "transparency", "depth_test", "peel_layers"],
        "camera": ["eye", "target", "up", "fov_y", "near", "far"],
        "lights": ["kind", "direction", "position", "attenuation", "color", "intensity"],
        "objects": ["shape", "mesh", "part", "shader", "color", "alpha", "translate", "rotate", "scale", "visible",
                    "shape_params", "params", "textures", "alpha_mode", "render_order", "blend"]}


@st.composite
def scene_documents(draw) -> dict:
    """The valid scene above with a few keys replaced by arbitrary values, removed, or added."""
    import copy

    doc = copy.deepcopy(VALID)
    for _ in range(draw(st.integers(0, 3))):
        section = draw(st.sampled_from(sorted(KEYS)))
        table = doc[section]
        if isinstance(table, list):
            table = table[draw(st.integers(0, len(table) - 1))]
        key = draw(st.sampled_from(KEYS[section]))
        if draw(st.booleans()) and key in table:
            del table[key]
        else:
            table[key] = draw(values)
    return doc


def scene_text(doc: dict) -> str:
    lines = []
    for section in ("render", "camera"):
        lines += [f"[{section}]"] + [f"{k} = {toml_value(v)}" for k, v in doc[section].items()]
    for section in ("lights", "objects"):
        for table in doc[section]:
            lines += [f"[[{section}]]"] + [f"{k} = {toml_value(v)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"


@st.composite
def mutated_text(draw, text: str) -> str:
    """``text`` with a few characters replaced, deleted or duplicated, or cut short."""
    chars = list(text)
    for _ in range(draw(st.integers(1, 4))):
        i = draw(st.integers(0, len(chars) - 1))
        op = draw(st.sampled_from(["replace", "delete", "insert", "cut"]))
        if op == "replace":
            chars[i] = draw(st.sampled_from(list("[]{}=\"'#\n.,0e-") + ["\0", "\\u0000", "1e400"]))
        elif op == "delete":
            del chars[i]
        elif op == "insert":
            chars.insert(i, draw(st.sampled_from(["[" * 80, "{a=" * 70, "\n[[objects]]\n", "x = 1\n"])))
        else:
            chars = chars[:i]
        if not chars:
            break
    return "".join(chars)


# --- meshes and textures -------------------------------------------------------------------------------------

coords = st.one_of(st.floats(-2, 2), floats)


@st.composite
def obj_text(draw) -> bytes:
    n = draw(st.integers(0, 6))
    vs = [draw(st.tuples(coords, coords, coords)) for _ in range(n)]
    lines = [f"v {x!r} {y!r} {z!r}".replace("nan", "nan").replace("inf", "inf") for x, y, z in vs]
    for _ in range(draw(st.integers(0, 6))):
        lines.append("f " + " ".join(str(draw(st.integers(-2, n + 2))) for _ in range(draw(st.integers(1, 4)))))
    if draw(st.booleans()):
        lines.append(draw(st.sampled_from(["vt 0 0", "vn 0 0 1", "mtllib nosuch.mtl", "usemtl x", "o part", "#"])))
    return "\n".join(lines).encode()


def _tetrahedron():
    import trimesh

    return trimesh.Trimesh(vertices=[[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]],
                           faces=[[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]], process=False)


@st.composite
def mesh_file(draw) -> tuple[str, bytes]:
    """``(extension, bytes)``: an OBJ written here, or a PLY or STL export of a tetrahedron, then maybe corrupted."""
    ext = draw(st.sampled_from([".obj", ".ply", ".stl"]))
    if ext == ".obj":
        data = draw(obj_text())
    else:
        data = _tetrahedron().export(file_type=ext[1:])
        data = data.encode() if isinstance(data, str) else bytes(data)
    if draw(st.booleans()):
        data = draw(corrupted(data))
    return ext, data


@st.composite
def corrupted(draw, data: bytes) -> bytes:
    b = bytearray(data)
    for _ in range(draw(st.integers(1, 6))):
        if not b:
            break
        i = draw(st.integers(0, len(b) - 1))
        op = draw(st.sampled_from(["flip", "cut", "junk"]))
        if op == "flip":
            b[i] = draw(st.integers(0, 255))
        elif op == "cut":
            del b[i:]
        else:
            b[i:i] = draw(st.binary(max_size=16))
    return bytes(b)


@st.composite
def texture_file(draw) -> bytes:
    from PIL import Image

    mode = draw(st.sampled_from(["RGB", "RGBA", "L", "P", "I;16", "F", "CMYK", "1"]))
    w, h = draw(st.integers(1, 9)), draw(st.integers(1, 9))
    buf = io.BytesIO()
    fmt = draw(st.sampled_from(["PNG", "BMP", "TIFF"]))
    try:
        Image.new(mode, (w, h)).save(buf, format=fmt)
    except (OSError, ValueError, KeyError):
        Image.new("RGB", (w, h)).save(buf, format="PNG")
    data = buf.getvalue()
    if draw(st.booleans()):
        data = draw(corrupted(data))
    if draw(st.integers(0, 9)) == 0:  # a header that claims a huge image
        data = b"\x89PNG\r\n\x1a\n" + struct.pack(">I", 13) + b"IHDR" + struct.pack(">II", 60000, 60000) + \
               b"\x08\x06\x00\x00\x00" + b"\x00" * 4
    return data


def write_inputs(folder: Path, text: str, mesh: tuple[str, bytes], texture: bytes) -> Path:
    ext, data = mesh
    (folder / f"m{ext}").write_bytes(data)
    if ext != ".obj":
        text = text.replace('"m.obj"', f'"m{ext}"')
    (folder / "t.png").write_bytes(texture)
    path = folder / "s.toml"
    path.write_text(text, errors="surrogatepass")
    return path


def load_and_render(path: Path):
    """Load and render at the scene's (small) size: the image, or the SceneError."""
    from softrender.pipeline.draw import render
    from softrender.resolve import load_scene

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        try:
            scene = load_scene(path)
            w, h = scene.render.size
            image = render(scene.with_size(min(w, 24), min(h, 16)))
        except SceneError as e:
            return e
    assert image.dtype == np.uint8 and image.ndim == 3 and image.shape[2] == 4
    return image


@pytest.fixture(scope="module", autouse=True)
def warm(tmp_path_factory):
    """Load the kernels and modules a render uses once, before any example: what each example is measured
    taking is then its own (the first render of a process loads some hundred MB of compiled code)."""
    from softrender_tools.cli import main

    folder = tmp_path_factory.mktemp("warm")
    path = write_inputs(folder, scene_text(VALID), (".obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"),
                        _png(2, 2))
    load_and_render(path)
    with contextlib.redirect_stderr(io.StringIO()), contextlib.redirect_stdout(io.StringIO()):
        main(["render", str(path), "-o", str(folder / "o.png"), "--size", "24x16"])


def _png(w: int, h: int) -> bytes:
    from PIL import Image

    buf = io.BytesIO()
    Image.new("RGB", (w, h)).save(buf, format="PNG")
    return buf.getvalue()


inputs = st.tuples(st.one_of(scene_documents().map(scene_text),
                             scene_documents().map(scene_text).flatmap(mutated_text)),
                   mesh_file(), texture_file())


@_fuzz
@given(inputs)
def test_load_and_render_give_an_image_or_a_scene_error(tmp_path_factory, case):
    folder = tmp_path_factory.mktemp("fuzz")
    path = write_inputs(folder, *case)
    with within_budget():
        load_and_render(path)


@_fuzz
@given(inputs)
def test_command_line_exits_0_or_2_in_one_line(tmp_path_factory, case):
    from softrender_tools.cli import main

    folder = tmp_path_factory.mktemp("cli")
    path = write_inputs(folder, *case)
    before = sorted(p.name for p in folder.iterdir())
    out = folder / "out" / "o.png"
    err = io.StringIO()
    with within_budget(), contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        rc = main(["render", str(path), "-o", str(out), "--size", "24x16"])
    lines = err.getvalue().splitlines()
    after = sorted(p.name for p in folder.iterdir())
    if rc == 0:
        assert lines == [] and out.is_file()
        assert sorted(p.name for p in out.parent.iterdir()) == ["o.png"]
    else:
        assert rc == 2 and len(lines) == 1 and lines[0].startswith("softrender: error: "), lines
        assert after == before or (after == sorted(before + ["out"]) and not any(out.parent.iterdir()))


def test_the_memory_measure_sees_an_allocation():
    """The peak is measured (a block that touches 64 MB is seen taking them), and past the budget it fails."""
    with within_budget() as measured:
        block = np.ones(8 << 20)  # 64 MB, written
        del block
    assert 60 << 20 <= measured["bytes"] < 96 << 20, measured  # (less a few pages the process held free)
    with pytest.raises(AssertionError, match="above the start"):
        with within_budget():
            block = np.ones(FUZZ_BUDGET // 8 + (1 << 20))
            del block
