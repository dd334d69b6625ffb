"""Loading the GLSL twins: ``shaders_glsl/<name>.glsl``, one file per program with
``#if defined VERTEX_SHADER`` / ``FRAGMENT_SHADER`` sections and ``#include "file"``."""

from __future__ import annotations

import re
from pathlib import Path

GLSL_DIR = Path(__file__).resolve().parent.parent / "shaders_glsl"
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
