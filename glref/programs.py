"""Loading the GLSL twins: ``shaders_glsl/<name>.glsl``, one file per program with
``#if defined VERTEX_SHADER`` / ``FRAGMENT_SHADER`` sections and ``#include "file"``."""

from __future__ import annotations

import re
from importlib import resources
from pathlib import Path

# The package data of ``shaders_glsl`` (a clone's folder or the installed one). A wheel installs
# package data as plain files, so this is a real folder: ``#include`` resolves beside each file.
GLSL_DIR = Path(resources.files("shaders_glsl")).resolve()
_INCLUDE = re.compile(r'^\s*#include\s+"([^"]+)"\s*$', re.M)


def glsl_path(shader) -> Path:
    """The GLSL twin of a :class:`softrender.Shader`: its own ``glsl_path`` or ``shaders_glsl/<name>.glsl``."""
    own = getattr(shader, "glsl_path", None)
    return Path(own) if own else GLSL_DIR / f"{shader.name}.glsl"


def preprocess(path: Path, stage: str, defines: dict | None = None, _depth: int = 0) -> str:
    """The source of ``path`` for one stage (``VERTEX_SHADER`` ...), with includes expanded.

    The stage's ``#define`` goes right after ``#version``, as GLSL requires.
    """
    if _depth > 8:
        raise ValueError(f"{path}: #include nested too deep")
    text = path.read_text()
    text = _INCLUDE.sub(lambda m: preprocess(path.parent / m.group(1), stage, None, _depth + 1), text)
    if _depth:
        return text
    lines = text.split("\n")
    head = 1 if lines and lines[0].startswith("#version") else 0
    extra = [f"#define {stage}"] + [f"#define {k} {v}" for k, v in (defines or {}).items()]
    return "\n".join(lines[:head] + extra + lines[head:])


def build_program(ctx, shader, defines: dict | None = None):
    """Compile and link the twin of ``shader`` on ``ctx``."""
    path = glsl_path(shader)
    return ctx.program(vertex_shader=preprocess(path, "VERTEX_SHADER", defines),
                       fragment_shader=preprocess(path, "FRAGMENT_SHADER", defines))


# ---------------------------------------------------------------------------
# Variants: a twin's own shading with another ending (the order-independent transparency passes)

_VERSION = re.compile(r"^#version\s+(\d+)(\s+\w+)?\s*$", re.M)
_MAIN = re.compile(r"\bvoid\s+main\s*\(\s*(void)?\s*\)")
_FRAG_OUT = re.compile(r"^\s*(layout\s*\([^)]*\)\s*)?out\s+vec4\s+frag_color\s*;", re.M)


def epilogue_path(name: str) -> Path:
    """``shaders_glsl/oit_<name>.glsl``: the ending a variant appends to a twin's fragment shader."""
    return GLSL_DIR / f"oit_{name}.glsl"


def _with_version(source: str, version: int) -> str:
    """``source`` with its ``#version`` raised to at least ``version`` (core profile)."""
    m = _VERSION.search(source)
    if m is None:
        return f"#version {version} core\n{source}"
    if int(m.group(1)) >= version:
        return source
    return source[:m.start()] + f"#version {version} core" + source[m.end():]


def variant_sources(shader, epilogue: str, defines: dict | None = None) -> tuple[str, str]:
    """The vertex and fragment source of a variant of ``shader``'s twin.

    The twin's fragment shader is kept as it is, except that its ``void
    main()`` becomes ``void shade_main()`` and ``out vec4 frag_color`` a plain
    global, so that the epilogue (``shaders_glsl/oit_<epilogue>.glsl``, its
    ``FRAGMENT_SHADER`` section) declares the outputs and a ``main`` that calls
    ``shade_main()`` and reads ``frag_color``. Both stages get the epilogue's
    ``#version`` when it is higher than the twin's.
    """
    path, tail_path = glsl_path(shader), epilogue_path(epilogue)
    # includes expanded, no stage define of its own: it is appended to the twin's fragment source, which has one
    tail = preprocess(tail_path, "FRAGMENT_SHADER", None, _depth=1)
    m = _VERSION.search(tail)
    version = int(m.group(1)) if m else 330
    tail = _VERSION.sub("", tail, count=1)
    vertex = _with_version(preprocess(path, "VERTEX_SHADER", defines), version)
    fragment = _with_version(preprocess(path, "FRAGMENT_SHADER", defines), version)
    # Every ``main`` is renamed: the vertex section's, inside its inactive ``#if``, is harmless.
    if not _MAIN.search(fragment):
        raise ValueError(f"{path}: the fragment shader has no 'void main()'")
    if not _FRAG_OUT.search(fragment):
        raise ValueError(f"{path}: the fragment shader must declare 'out vec4 frag_color;'")
    fragment = _MAIN.sub("void shade_main()", fragment)
    fragment = _FRAG_OUT.sub("vec4 frag_color;  // read by the epilogue", fragment)
    return vertex, fragment + f"\n// ---- epilogue: {tail_path.name}\n" + tail


def build_variant(ctx, shader, epilogue: str, defines: dict | None = None):
    """Compile and link the variant of ``shader``'s twin that ends with ``oit_<epilogue>.glsl``."""
    vertex, fragment = variant_sources(shader, epilogue, defines)
    return ctx.program(vertex_shader=vertex, fragment_shader=fragment)
