"""Blend-state edits for the Blend panel and the scripts (no GL, no window).

A *target* is ``"scene"`` (``render.blend``, every object without an override)
or an object index (``objects[i].blend``, that object's override, None when it
has none). Every edit goes through :meth:`viewer.state.Session.edit`, so the
strict scene reader checks it like any other; the panel's widgets and the
script actions (``["blend", "scene", "dst", "one"]``, ``["blend_override", 2,
true]``, ``["blend_preset", "scene", "additive"]``) call the same functions.
"""

from __future__ import annotations

from dataclasses import fields, replace

from softrender.scene.blend import EQUATIONS, FACTORS, BlendState, describe

from .fields import set_path

FACTOR_FIELDS = ("src", "dst", "src_alpha", "dst_alpha")
EQUATION_FIELDS = ("equation", "equation_alpha")
SEPARATE_FIELDS = ("src_alpha", "dst_alpha", "equation_alpha")   # None: the same as the colour's
BLEND_FIELDS = tuple(f.name for f in fields(BlendState))
SAME = "(same as colour)"

# Common blend functions, by what they are called (each keeps the blend colour).
PRESETS = {
    "over (non-premultiplied)": dict(src="src_alpha", dst="one_minus_src_alpha"),
    "over, alpha = a + (1 - a) Da": dict(src="src_alpha", dst="one_minus_src_alpha", src_alpha="one",
                                         dst_alpha="one_minus_src_alpha"),
    "over (premultiplied colour)": dict(src="one", dst="one_minus_src_alpha"),
    "additive": dict(src="src_alpha", dst="one"),
    "multiply": dict(src="dst_color", dst="zero"),
    "screen": dict(src="one", dst="one_minus_src_color"),
    "darken (min)": dict(src="one", dst="one", equation="min"),
    "lighten (max)": dict(src="one", dst="one", equation="max"),
    "constant colour mix": dict(src="constant_alpha", dst="one_minus_constant_alpha"),
}


def blend_path(target) -> str:
    """The scene path of the blend state ``target`` edits."""
    return "render.blend" if target == "scene" else f"objects[{int(target)}].blend"


def blend_of(scene, target) -> BlendState | None:
    """The blend state ``target`` edits (None: the object has no override)."""
    return scene.render.blend if target == "scene" else scene.objects[int(target)].blend


def effective_blend(scene, index: int) -> BlendState:
    """What object ``index`` blends with: its override, else the scene's."""
    o = scene.objects[index]
    return o.blend if o.blend is not None else scene.render.blend


def allowed(name: str) -> tuple:
    """The values field ``name`` of a blend state may take (None: the same as the colour's)."""
    unset = (None,) if name in SEPARATE_FIELDS else ()
    if name in FACTOR_FIELDS:
        return unset + tuple(FACTORS)
    if name in EQUATION_FIELDS:
        return unset + tuple(EQUATIONS)
    raise KeyError(name)


def _check(name: str, value):
    if name not in BLEND_FIELDS:
        raise KeyError(f"a blend state has no field {name!r}; fields: {', '.join(BLEND_FIELDS)}")
    if name == "color":
        c = tuple(float(v) for v in value)
        if len(c) != 4:
            raise ValueError(f"blend color needs 4 values, got {len(c)}")
        return c
    if value == SAME:
        value = None
    if value not in allowed(name):
        raise ValueError(f"{name}: {value!r} is not one of {', '.join(str(v) for v in allowed(name))}")
    return value


def set_blend(session, target, name: str, value) -> bool:
    """Set field ``name`` of the blend state ``target`` (``"scene"`` or an object with an override)."""
    try:
        value = _check(name, value)
        if blend_of(session.scene, target) is None:
            raise ValueError(f"object {target} has no blend override (turn it on first)")
    except (KeyError, ValueError, TypeError, IndexError) as e:
        session.report("error", f"blend: {e}")
        return False
    path = f"{blend_path(target)}.{name}"
    return session.edit(lambda sc: set_path(sc, path, value), path)


def set_override(session, index: int, on: bool) -> bool:
    """Give object ``index`` its own blend state (a copy of the scene's, to edit) or take it away."""
    def change(sc):
        sc.objects[index].blend = replace(sc.render.blend) if on else None
    return session.edit(change, f"objects[{index}].blend override {'on' if on else 'off'}")


def apply_preset(session, target, preset: str) -> bool:
    """Set the blend state ``target`` to one of :data:`PRESETS` (keeping its blend colour)."""
    if preset not in PRESETS:
        session.report("error", f"unknown blend preset {preset!r}; valid: {', '.join(PRESETS)}")
        return False
    if target != "scene" and blend_of(session.scene, target) is None:
        session.report("error", f"object {target} has no blend override (turn it on first)")
        return False
    values = {n: None for n in SEPARATE_FIELDS}
    values.update(PRESETS[preset])

    def change(sc):
        blend = blend_of(sc, target)
        set_path(sc, blend_path(target), replace(blend, **values))
    return session.edit(change, f"{blend_path(target)} = {preset}")


def equation_lines(blend: BlendState) -> list[str]:
    """The blend equation written out per channel (``softrender.scene.blend.describe``)."""
    return describe(blend)
