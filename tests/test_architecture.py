"""The direction of imports: scene model <- pipeline <- (glref, viewer, tools), checked over the source.

Every module of ``softrender``, ``glref``, ``viewer`` and ``softrender_tools`` is
parsed with :mod:`ast`; every ``import`` counts, at the top of a module or inside
a function (a function-local import is as real a dependency as any other, only
later). The rules:

- nothing in ``softrender`` imports ``glref``, ``viewer``, ``softrender_tools``
  or the window and GL libraries (``moderngl``, ``glfw``, ``imgui_bundle``);
- ``glref`` imports neither ``viewer`` nor ``softrender_tools``; ``viewer`` does
  not import ``softrender_tools``;
- the scene model (``softrender/scene/``, ``softrender/errors.py``, ``budget.py``,
  ``image_io.py``, ``transform.py``) imports nothing else of ``softrender``: not
  the pipeline, shading, transparency, the algorithms, ``softrender.resolve``
  nor the ``softrender`` package itself (whose ``render`` and ``load_scene``
  load the pipeline);
- there is no import cycle among the modules of ``softrender/scene/``.

The checker is plain functions over ``{module name: source}``, so the tests
below run it on a small made-up tree too: it must find what is planted there.
"""

from __future__ import annotations

import ast
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("softrender", "glref", "viewer", "softrender_tools")

# (which modules, the modules they must not import); a name forbids itself and everything below it
RULES = [
    ("softrender", ("glref", "viewer", "softrender_tools", "moderngl", "glfw", "imgui_bundle")),
    ("glref", ("viewer", "softrender_tools")),
    ("viewer", ("softrender_tools",)),
]
SCENE_LAYER = ("softrender.scene", "softrender.errors", "softrender.budget", "softrender.image_io", "softrender.transform")


def _under(name: str, prefix: str) -> bool:
    return name == prefix or name.startswith(prefix + ".")


def read_sources(root: Path = ROOT, packages=PACKAGES) -> dict[str, tuple[str, bool]]:
    """``{module name: (source, is_package)}`` for every ``.py`` file of ``packages`` under ``root``."""
    out = {}
    for pkg in packages:
        for path in sorted((root / pkg).rglob("*.py")):
            parts = list(path.relative_to(root).with_suffix("").parts)
            is_package = parts[-1] == "__init__"
            if is_package:
                parts.pop()
            out[".".join(parts)] = (path.read_text(encoding="utf-8"), is_package)
    return out


def imports_of(module: str, source: str, is_package: bool) -> set[str]:
    """Every module name ``module`` imports, anywhere in its body (relative imports made absolute).

    ``from a.b import c`` gives ``a.b`` and ``a.b.c`` (``c`` may be a submodule);
    ``import a.b`` gives ``a.b``.
    """
    package = module if is_package else module.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(source, filename=module)):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[:len(package.split(".")) - (node.level - 1)]
                base = ".".join(base + ([node.module] if node.module else []))
            else:
                base = node.module
            found.add(base)
            found.update(f"{base}.{alias.name}" for alias in node.names if alias.name != "*")
    found.discard(module)  # a package's ``from . import x`` names the package: no edge to itself
    return found


def import_graph(sources: dict[str, tuple[str, bool]]) -> dict[str, set[str]]:
    """``{module: the names it imports}`` for every module of ``sources``."""
    return {m: imports_of(m, src, pkg) for m, (src, pkg) in sources.items()}


def violations(graph: dict[str, set[str]]) -> set[tuple[str, str]]:
    """Every import that breaks a rule, as ``(importer, imported)``."""
    out = set()
    for module, names in graph.items():
        in_layer = any(_under(module, p) for p in SCENE_LAYER)
        for name in names:
            if any(_under(module, who) and any(_under(name, f) for f in forbidden) for who, forbidden in RULES):
                out.add((module, name))
            if in_layer and _under(name, "softrender") and not any(_under(name, p) for p in SCENE_LAYER):
                out.add((module, name))  # the scene model imports only the scene model
    return out


def cycles(graph: dict[str, set[str]], within: str) -> list[list[str]]:
    """The import cycles among the modules under ``within``: strongly connected components of more than
    one module, or a module importing itself (Tarjan's algorithm)."""
    nodes = sorted(m for m in graph if _under(m, within))
    edges = {m: sorted(n for n in graph[m] if n in graph and _under(n, within)) for m in nodes}
    index, low, stack, on_stack, found = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in edges[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1 or v in edges[v]:
                found.append(sorted(component))

    for v in nodes:
        if v not in index:
            visit(v)
    return found


# ---------------------------------------------------------------------------------------------------------------


def test_the_checker_finds_planted_violations_and_cycles():
    """The checker can fail: a made-up tree with one breach of each rule, function-local ones included."""
    sources = {
        "softrender": ("", True),
        "softrender.scene": ("", True),
        "softrender.scene.model": ("from . import toml_io\n", False),
        "softrender.scene.toml_io": ("def f():\n    from softrender.scene.model import Scene\n", False),
        "softrender.scene.shapes": ("def g():\n    from ..pipeline import draw\n", False),
        "softrender.scene.mesh": ("from softrender import render\n", False),
        "softrender.errors": ("import numpy\n", False),
        "softrender.pipeline": ("", True),
        "softrender.pipeline.draw": ("from softrender.scene import model\nimport glref.renderer\n", False),
        "glref": ("def h():\n    import viewer.app\n", True),
        "viewer": ("", True),
        "viewer.grid": ("from softrender_tools.blendgrid import blend_grid\nimport glref\n", False),
    }
    graph = import_graph(sources)
    assert graph["softrender.scene.shapes"] == {"softrender.pipeline", "softrender.pipeline.draw"}
    # and nothing else: pipeline -> scene, viewer -> glref, the scene model -> itself and numpy are allowed
    assert violations(graph) == {
        ("softrender.scene.shapes", "softrender.pipeline"), ("softrender.scene.shapes", "softrender.pipeline.draw"),
        ("softrender.scene.mesh", "softrender"), ("softrender.scene.mesh", "softrender.render"),
        ("softrender.pipeline.draw", "glref.renderer"), ("glref", "viewer.app"),
        ("viewer.grid", "softrender_tools.blendgrid"), ("viewer.grid", "softrender_tools.blendgrid.blend_grid"),
    }
    assert cycles(graph, "softrender.scene") == [["softrender.scene.model", "softrender.scene.toml_io"]]
    del sources["softrender.scene.toml_io"]
    assert cycles(import_graph(sources), "softrender.scene") == []


def test_imports_point_one_way():
    found = sorted(violations(import_graph(read_sources())))
    assert not found, "imports against the layering:\n" + "\n".join(f"{a} -> {b}" for a, b in found)


def test_no_import_cycle_in_the_scene_model():
    graph = import_graph(read_sources())
    assert sum(_under(m, "softrender.scene") for m in graph) >= 8  # the walk really saw the package
    assert cycles(graph, "softrender.scene") == []


def test_the_scene_model_imports_without_the_renderer():
    """What Python really loads (the check above reads the source; this one runs it, in a fresh process):
    every module of the scene model, imported, loads no pipeline, shading, transparency or algorithm."""
    layer = sorted(m for m in read_sources() if any(_under(m, p) for p in SCENE_LAYER))
    code = ("import sys\n" + "".join(f"import {m}\n" for m in layer) +
            "print(' '.join(m for m in sys.modules if m.startswith(('softrender.pipeline', 'softrender.shading', "
            "'softrender.transparency', 'softrender.algorithms', 'softrender.resolve', 'numba'))))")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120,
                         env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == [], out.stdout


def test_the_package_keeps_its_api():
    """``softrender``'s names load on first use (so that the scene model imports alone): every one resolves."""
    import softrender

    for name in softrender.__all__:
        assert getattr(softrender, name) is not None, name
    assert set(softrender.__all__) <= set(dir(softrender))
    from softrender import load_scene, render  # noqa: F401 - the from-import form works too
