"""Blend state: glBlendFuncSeparate, glBlendEquationSeparate and glBlendColor, declared once.

The tables below are the one place the blend factors and equations are
defined: the software merger evaluates them (``merge.blend_pixel``), glref
hands the same names to OpenGL (``GL_FACTORS``, ``GL_EQUATIONS``), the scene
parser and the viewer list them; :func:`describe` writes one state out per
channel (the viewer and the inspector show it).

OpenGL's arithmetic on an RGBA8 (unorm) framebuffer, which the merger follows:
the fragment colour ``s`` is clamped to [0, 1]; the stored colour ``d`` is the
unorm value / 255; with factors ``S`` and ``D`` from the table::

    add               s * S + d * D
    subtract          s * S - d * D
    reverse_subtract  d * D - s * S
    min               min(s, d)      (factors ignored)
    max               max(s, d)      (factors ignored)

the result is clamped to [0, 1] and converted back to unorm (round to nearest).
``src_alpha_saturate`` is ``min(As, 1 - Ad)`` for the colour channels and 1
for alpha.
"""

from __future__ import annotations

from dataclasses import dataclass

# name -> code the compiled merger switches on
FACTORS = {
    "zero": 0,
    "one": 1,
    "src_color": 2,
    "one_minus_src_color": 3,
    "dst_color": 4,
    "one_minus_dst_color": 5,
    "src_alpha": 6,
    "one_minus_src_alpha": 7,
    "dst_alpha": 8,
    "one_minus_dst_alpha": 9,
    "constant_color": 10,
    "one_minus_constant_color": 11,
    "constant_alpha": 12,
    "one_minus_constant_alpha": 13,
    "src_alpha_saturate": 14,
}
EQUATIONS = {"add": 0, "subtract": 1, "reverse_subtract": 2, "min": 3, "max": 4}

# The OpenGL enums of the same names (glBlendFuncSeparate, glBlendEquationSeparate); glref passes them on.
GL_FACTORS = {
    "zero": 0x0000, "one": 0x0001, "src_color": 0x0300, "one_minus_src_color": 0x0301,
    "dst_color": 0x0306, "one_minus_dst_color": 0x0307, "src_alpha": 0x0302, "one_minus_src_alpha": 0x0303,
    "dst_alpha": 0x0304, "one_minus_dst_alpha": 0x0305, "constant_color": 0x8001,
    "one_minus_constant_color": 0x8002, "constant_alpha": 0x8003, "one_minus_constant_alpha": 0x8004,
    "src_alpha_saturate": 0x0308,
}
GL_EQUATIONS = {"add": 0x8006, "subtract": 0x800A, "reverse_subtract": 0x800B, "min": 0x8007, "max": 0x8008}


@dataclass(frozen=True)
class BlendState:
    """One blend state; ``src_alpha`` etc. None means "the same as the colour's" (glBlendFunc)."""

    src: str = "src_alpha"
    dst: str = "one_minus_src_alpha"
    src_alpha: str | None = None
    dst_alpha: str | None = None
    equation: str = "add"
    equation_alpha: str | None = None
    color: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)

    def resolved(self) -> tuple[str, str, str, str, str, str]:
        """(src, dst, src_alpha, dst_alpha, equation, equation_alpha) with the separate ones filled in."""
        return (self.src, self.dst, self.src_alpha or self.src, self.dst_alpha or self.dst,
                self.equation, self.equation_alpha or self.equation)

    def codes(self):
        """The state as the integers the compiled merger reads, and the constant colour."""
        s, d, sa, da, e, ea = self.resolved()
        return (FACTORS[s], FACTORS[d], FACTORS[sa], FACTORS[da], EQUATIONS[e], EQUATIONS[ea]), tuple(self.color)

    def replaces_when_opaque(self) -> bool:
        """True when a fragment of alpha 1 simply replaces what is stored (so opaque drawing may skip blending).

        That holds when the equations add, every source factor is 1 and
        every destination factor is 0 for any stored colour once the source
        alpha is 1.
        """
        s, d, sa, da, e, ea = self.resolved()
        one_at_alpha_1 = {"one", "src_alpha"}
        zero_at_alpha_1 = {"zero", "one_minus_src_alpha"}
        return (e == "add" and ea == "add" and s in one_at_alpha_1 and sa in one_at_alpha_1
                and d in zero_at_alpha_1 and da in zero_at_alpha_1)


OVER = BlendState()


_TERMS = {
    "zero": "0", "one": "1", "src_color": "S{c}", "one_minus_src_color": "(1 - S{c})",
    "dst_color": "D{c}", "one_minus_dst_color": "(1 - D{c})", "src_alpha": "Sa", "one_minus_src_alpha": "(1 - Sa)",
    "dst_alpha": "Da", "one_minus_dst_alpha": "(1 - Da)", "constant_color": "K{c}",
    "one_minus_constant_color": "(1 - K{c})", "constant_alpha": "Ka", "one_minus_constant_alpha": "(1 - Ka)",
    "src_alpha_saturate": "min(Sa, 1 - Da)",
}


def describe(blend: BlendState) -> list[str]:
    """The blend equation written out per channel, e.g. ``R = Sr * Sa + Dr * (1 - Sa)``."""
    s, d, sa, da, e, ea = blend.resolved()
    lines = []
    for c in "rgba":
        alpha = c == "a"
        fs, fd, eq = (sa, da, ea) if alpha else (s, d, e)
        S = _TERMS[fs].format(c=c) if not (alpha and fs == "src_alpha_saturate") else "1"
        D = _TERMS[fd].format(c=c) if not (alpha and fd == "src_alpha_saturate") else "1"
        src, dst = f"S{c} * {S}", f"D{c} * {D}"
        expr = {"add": f"{src} + {dst}", "subtract": f"{src} - {dst}", "reverse_subtract": f"{dst} - {src}",
                "min": f"min(S{c}, D{c})", "max": f"max(S{c}, D{c})"}[eq]
        lines.append(f"{c.upper()} = clamp({expr}, 0, 1)")
    return lines
