"""Blend-state edits for the Blend panel and the scripts (no GL, no window).

A *target* is ``"scene"`` (``render.blend``, every object without an override)
or an object index (``objects[i].blend``, that object's override, None when it
has none); a preset may also go to ``"transparent"``: every transparent object
(:func:`is_transparent`) gets it as its own override, and the opaque ones keep
the scene's state.

Presets say what they do: :func:`preset_name` names the preset a state is
(whatever fields it leaves unset), so the panel shows the active state by
name; :func:`opaque_note` explains what a state does to opaque objects when it
is not their own colour at alpha 1 (``additive``: each object is added to
what is behind it, and the image turns white), since a blend state applies to
every object that uses it, opaque or not, as in OpenGL. Every edit goes through :meth:`viewer.state.Session.edit`, so the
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

# Common blend functions, by what they are called (each keeps the blend colour; what a preset does not name is
# unset or "add": PRESET_BASE).
PRESET_BASE = dict(src_alpha=None, dst_alpha=None, equation="add", equation_alpha=None)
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


def preset_values(preset: str) -> dict:
    """Every factor and equation field of ``preset`` (:data:`PRESET_BASE` for what it does not name)."""
    return {**PRESET_BASE, **PRESETS[preset]}


def preset_name(blend: BlendState | None) -> str | None:
    """The preset ``blend`` is (factors and equations as resolved: an unset separate field is the colour's),
    or None."""
    if blend is None:
        return None
    have = blend.resolved()
    return next((name for name in PRESETS if replace(blend, **preset_values(name)).resolved() == have), None)


def is_transparent(obj) -> bool:
    """The object lets what is behind it through: ``alpha < 1`` or an alpha that varies (``alpha_mode``)."""
    return obj.alpha < 1.0 or obj.alpha_mode != "constant"


def transparent_objects(scene) -> list[int]:
    return [i for i, o in enumerate(scene.objects) if is_transparent(o)]


def apply_preset(session, target, preset: str) -> bool:
    """Set the blend state ``target`` to one of :data:`PRESETS` (keeping its blend colour).

    ``target = "transparent"``: every transparent object gets the preset as its own override (starting from
    its override or the scene's state, so it keeps that blend colour); one undo step.
    """
    if preset not in PRESETS:
        session.report("error", f"unknown blend preset {preset!r}; valid: {', '.join(PRESETS)}")
        return False
    values = preset_values(preset)
    if target == "transparent":
        which = transparent_objects(session.scene)
        if not which:
            session.report("error", f"blend preset {preset}: the scene has no transparent objects (alpha < 1); "
                                    "apply it to the scene's state (every object) instead")
            return False

        def change_all(sc):
            for i in which:
                o = sc.objects[i]
                o.blend = replace(o.blend if o.blend is not None else sc.render.blend, **values)
        ok = session.edit(change_all, f"transparent objects' blend = {preset}")
        if ok:
            session.report("info", f"{preset} applied to the {len(which)} transparent object(s) "
                                   f"({', '.join(map(str, which))}); the opaque ones keep the scene's blend state")
        return ok
    if target != "scene" and blend_of(session.scene, target) is None:
        session.report("error", f"object {target} has no blend override (turn it on first)")
        return False

    def change(sc):
        blend = blend_of(sc, target)
        set_path(sc, blend_path(target), replace(blend, **values))
    return session.edit(change, f"{blend_path(target)} = {preset}")


# The factors' values for a source of alpha 1 (an opaque fragment), where they do not depend on the colours.
_AT_ALPHA_1 = {"zero": 0.0, "one": 1.0, "src_alpha": 1.0, "one_minus_src_alpha": 0.0}


def opaque_note(scene, target) -> str | None:
    """Why opaque objects do not show their own colour under the blend state ``target`` (``"scene"``: for the
    opaque objects without an override; an index: that object, if opaque), or None when they do."""
    if target == "scene":
        users = [o for o in scene.objects if o.blend is None and not is_transparent(o)]
        blend = scene.render.blend
    else:
        o = scene.objects[int(target)]
        users = [o] if o.blend is not None and not is_transparent(o) else []
        blend = o.blend
    if not users or blend is None:
        return None
    src, dst, _, _, eq, _ = blend.resolved()
    who = "every object here is opaque" if len(users) == len(scene.objects) else \
        f"{len(users)} opaque object(s) blend with it too"
    if eq in ("min", "max"):
        return (f"{eq} ignores the factors: {who}, and each shows {eq}(S, D) with what is behind it "
                "(the background included) instead of its own colour")
    fs, fd = _AT_ALPHA_1.get(src), _AT_ALPHA_1.get(dst)
    if eq == "add" and fs == 1.0 and fd == 0.0:
        return None  # at alpha 1: S * 1 + D * 0, the object's own colour
    if eq == "add" and fs == 1.0 and dst in ("one", "src_alpha"):
        return (f"{who} (alpha 1): S + D adds each one onto what is behind it, so over the light background "
                "and where objects overlap the colours add up and clip to white; apply the preset to the "
                "transparent objects only, or give the opaque ones their own state")
    return (f"{who} (alpha 1): with this state they show {src} x S {'+' if eq == 'add' else eq} {dst} x D, "
            "not their own colour; apply the preset to the transparent objects only")


def equation_lines(blend: BlendState) -> list[str]:
    """The blend equation written out per channel (``softrender.scene.blend.describe``)."""
    return describe(blend)
