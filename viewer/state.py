"""The viewer's document: the scene being edited, its file, the selection and the messages (no GL, no window).

Every change goes through :meth:`Session.edit`: the edit is applied to a deep
copy, the copy is checked by the same strict reader that reads scene files
(written with ``dumps_scene`` and read back with ``loads_scene``), and only a
scene that passes replaces the current one. A bad edit, a scene file that
fails to load or a file that disappears is reported in :attr:`Session.messages`
and the last good scene stays. Values with a declared range (a shader's
:class:`softrender.Param`) are clamped to it, and the clamping is reported.

``generation`` counts accepted changes: the renderers redraw when it moves.

Every accepted change is also one step of the undo history: the scene before
it is kept (the edit already works on a copy, so the old scene object is kept
as it is), at most :data:`UNDO_STEPS` of them. While :attr:`Session.merging` is
set (an interface widget is held, a mouse drag lasts) changes with the same
label merge into one step, so a slider drag undoes in one go. Each state of the
scene has a number; the scene is *dirty* (unsaved) when the number differs from
the one last saved or opened, so undoing back to the saved state is clean again.
"""

from __future__ import annotations

import copy
import dataclasses
import os
import stat
import time
from collections import deque
from dataclasses import dataclass, replace
from importlib import resources
from pathlib import Path

import softrender
from softrender import Light, Object, Scene, SceneError
from softrender.resolve import loads_scene
from softrender.scene.model import LIGHT_KINDS
from softrender.scene.toml_io import dumps_scene

# the built-in scenes: the package data of ``scenes`` (a clone's folder or the installed one)
SCENES_DIR = Path(resources.files("scenes")).resolve()
DEFAULT_SCENE = SCENES_DIR / "default.toml"
MAX_MESSAGES = 100
UNDO_STEPS = 200      # undo history: scenes kept (each a deep copy: a few kB for the TOML scenes)


def builtin_scene() -> Scene:
    """The scene shown when there is no default scene file: one lit torus."""
    return Scene(objects=[Object(shape="torus", name="torus", shader="lambert_phong", color=(0.85, 0.55, 0.3))])


def scene_files(folder: Path = SCENES_DIR) -> list[Path]:
    """The scene files to offer in the open list: ``folder/*.toml``, sorted."""
    try:
        return sorted(folder.glob("*.toml"))
    except OSError:
        return []


def _rebase(value, src: Path, dst: Path):
    """``value`` with relative file paths (a ``mesh`` string, anything's ``path`` field) made relative to ``dst``."""
    def move(p):
        if not isinstance(p, str) or not p or Path(p).is_absolute():
            return p
        return os.path.relpath((src / p).resolve(), dst)
    if isinstance(value, dict):
        return {k: _rebase(v, src, dst) for k, v in value.items()}
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        changes = {}
        for f in dataclasses.fields(value):
            v = getattr(value, f.name)
            if f.name in ("mesh", "path"):
                changes[f.name] = move(v)
            elif isinstance(v, dict) or (dataclasses.is_dataclass(v) and not isinstance(v, type)):
                changes[f.name] = _rebase(v, src, dst)
        return replace(value, **changes) if changes else value
    return value


def scene_for_file(scene: Scene, path) -> Scene:
    """A copy of ``scene`` to be written to ``path``: relative file paths (meshes, images) rewritten to stay
    valid."""
    out = copy.deepcopy(scene)
    src, dst = scene.base_dir, Path(path).resolve().parent
    if src.resolve() != dst:
        out.objects = [_rebase(o, src, dst) for o in out.objects]
    out.path = str(path)
    return out


def is_scene_file(path) -> bool:
    """``path`` is named as a scene file: TOML (``.toml``) or Collada (``.dae``)."""
    return Path(str(path)).suffix.lower() in (".toml", ".dae")


def load_file(path) -> tuple[Scene, str | None]:
    """``(scene, scene_path)`` for a scene file (``scene_path = path``) or a model file, by its extension
    (the default scene around it, ``scene_path = None``); :class:`SceneError` when it does not load."""
    from softrender.scene.model_scene import is_model_file

    scene = softrender.load_scene(path)  # a model file: the default scene around it (softrender.resolve)
    return scene, (None if is_model_file(path) else str(path))


def declarations(shader_name: str) -> tuple:
    """A shader's declared parameters: its numeric ``params``, then its ``choices`` (declarations with ``options``)."""
    shader = softrender.get_shader(shader_name)
    return tuple(shader.params) + tuple(getattr(shader, "choices", ()))


def validate(scene: Scene) -> None:
    """Raise :class:`SceneError` unless ``scene`` is one a scene file could hold (the strict reader decides)."""
    try:
        text = dumps_scene(scene)
    except (TypeError, ValueError) as e:
        raise SceneError(f"cannot be written as a scene: {e}") from None
    loads_scene(text, file=scene.path)


@dataclass(frozen=True)
class Message:
    """One line for the status bar and the message log."""

    level: str   # "info", "warning" or "error"
    text: str
    time: float


class Session:
    """The scene under edit and everything about it that is not drawing.

    Parameters
    ----------
    scene : Scene
        The scene to start with (already valid).
    path : str or None
        The scene file it came from, watched for changes (and saved to).
    origin : str or None
        What was opened: the scene file, or a model file (a mesh) that the
        scene was built around (:func:`softrender.scene.model_scene.scene_for_mesh`);
        a model's scene has no ``path`` (saving it asks for a name: it never
        writes over the model). Default: ``path``.
    """

    def __init__(self, scene: Scene, path: str | None = None, origin: str | None = None):
        self.scene = scene
        self.path = str(path) if path else None
        self.origin = str(origin) if origin else self.path
        self.home_camera = replace(scene.camera)
        self.generation = 0
        self.messages: list[Message] = []
        self.selected_object = 0
        self.selected_light = 0
        self._stamp = self._file_stamp()
        self._missing_reported = False
        self._last_poll = 0.0
        self._undo: deque = deque(maxlen=UNDO_STEPS)   # (scene, version) before each step
        self._redo: list = []
        self._version = 0           # the number of the scene's state: every change makes a new one
        self._next_version = 1
        self._saved_version = 0     # the state last opened, reloaded or saved
        self._last_what = None      # the label of the last step (merging)
        self._changed_on_disk = False
        self.merging = False        # set while a widget is held: same-label changes merge into one step

    # -- construction ------------------------------------------------------

    @classmethod
    def open_initial(cls, path: str | None) -> "Session":
        """A session on ``path`` (None: the default scene).

        A ``.toml`` scene file that fails to load leaves the built-in scene
        and an error, and is watched (a fixed file loads by itself). Any other
        file that fails (a model that does not load, a file that is neither a
        scene nor a mesh) raises :class:`SceneError`: there is nothing to show
        or to watch.
        """
        if path is None:
            if DEFAULT_SCENE.is_file():
                path = str(DEFAULT_SCENE)
            else:
                s = cls(builtin_scene())
                s.report("warning", f"{DEFAULT_SCENE} is missing: showing a built-in torus")
                return s
        try:
            scene, scene_path = load_file(path)
        except SceneError as e:
            if not is_scene_file(path):
                raise
            s = cls(builtin_scene())
            s.report("error", f"{e} (showing a built-in torus)")
            s.path = str(path)  # keep watching it: a fixed file loads by itself
            s._stamp = s._file_stamp()
            return s
        s = cls(scene, scene_path, origin=path)
        s.report("info", f"opened {path}")
        return s

    # -- messages ----------------------------------------------------------

    def report(self, level: str, text: str) -> None:
        """Add a message; the same message again only refreshes the last one's time."""
        if self.messages and self.messages[-1].level == level and self.messages[-1].text == text:
            self.messages[-1] = Message(level, text, time.time())
            return
        self.messages.append(Message(level, text, time.time()))
        del self.messages[:-MAX_MESSAGES]

    @property
    def last_message(self) -> Message | None:
        return self.messages[-1] if self.messages else None

    @property
    def error(self) -> str | None:
        """The latest message if it is an error (what the error panel shows), else None."""
        m = self.last_message
        return m.text if m is not None and m.level == "error" else None

    # -- the document ------------------------------------------------------

    @property
    def dirty(self) -> bool:
        """The scene has changes that are not in its file (it was edited since it was opened or saved)."""
        return self._version != self._saved_version

    @property
    def undo_depth(self) -> int:
        return len(self._undo)

    @property
    def redo_depth(self) -> int:
        return len(self._redo)

    def _record(self, previous: Scene, what: str, merge: bool | None = None) -> None:
        """A change from ``previous`` to the current scene happened: one more undo step (or merged into the last)."""
        merge = self.merging if merge is None else merge
        if not (merge and what == self._last_what and self._undo):
            self._undo.append((previous, self._version))
        self._redo.clear()
        self._last_what = what
        self._version, self._next_version = self._next_version, self._next_version + 1

    def _forget_history(self) -> None:
        self._undo.clear()
        self._redo.clear()
        self._last_what = None
        self._version, self._next_version = self._next_version, self._next_version + 1
        self._saved_version = self._version
        self._changed_on_disk = False

    def undo(self) -> bool:
        """Go back one step; False when there is none."""
        return self._step(self._undo, self._redo, "undo")

    def redo(self) -> bool:
        """Redo the last undone step; False when there is none."""
        return self._step(self._redo, self._undo, "redo")

    def _step(self, source, target, what: str) -> bool:
        if not source:
            self.report("info", f"nothing to {what}")
            return False
        target.append((self.scene, self._version))
        self.scene, self._version = source.pop()
        self._last_what = None  # the next change is a step of its own
        self._changed()
        return True

    def _changed(self) -> None:
        self.generation += 1
        self.selected_object = min(self.selected_object, max(len(self.scene.objects) - 1, 0))
        self.selected_light = min(self.selected_light, max(len(self.scene.lights) - 1, 0))

    def view_changed(self) -> None:
        """Something the renders depend on changed outside the scene (the render size follows the window):
        render again, without an edit (no undo step, not dirty)."""
        self.generation += 1

    def replace_scene(self, scene: Scene, path: str | None = None, keep_camera: bool = False,
                      origin: str | None = None) -> None:
        """Install an already valid scene (a loaded file; ``origin``: a model it was built around, without a
        scene file of its own)."""
        if keep_camera:
            scene.camera = self.scene.camera
        else:
            self.home_camera = replace(scene.camera)
        self.scene = scene
        if path is not None:
            self.path = self.origin = str(path)
        elif origin is not None:
            self.path, self.origin = None, str(origin)
        self._stamp = self._file_stamp()
        self._missing_reported = False
        self._forget_history()  # the history was that of the scene replaced
        self._changed()

    def edit(self, change, what: str = "edit", merge: bool | None = None) -> bool:
        """Apply ``change(scene_copy)`` if the result is a valid scene; else report why and keep the scene.

        ``change`` may modify the copy in place or return a new scene. An
        accepted change is one undo step, merged into the last one when it has
        the same ``what`` and ``merge`` (default :attr:`merging`) is true.
        """
        candidate = copy.deepcopy(self.scene)
        try:
            result = change(candidate)
            candidate = result if isinstance(result, Scene) else candidate
            validate(candidate)
        except (SceneError, ValueError, TypeError, IndexError, KeyError) as e:
            self.report("error", f"{what} rejected: {e}")
            return False
        previous, self.scene = self.scene, candidate
        self._record(previous, what, merge)
        self._changed()
        return True

    def set_camera(self, camera, what: str = "camera", merge: bool | None = None) -> None:
        """Install a camera from the navigation maths (:mod:`viewer.camera`), which only makes valid ones.

        The fast path for dragging: no copy of the scene and no trip through
        the reader, since orbit, pan and zoom keep eye != target, up off the
        view direction and the values finite. Anything else goes through :meth:`edit`.
        """
        values = (*camera.eye, *camera.target, *camera.up)
        if not all(isinstance(v, float) and v == v and abs(v) != float("inf") for v in values):
            self.report("error", f"camera move rejected: not finite: {camera}")
            return
        # the scene before, for undo: a shallow copy keeps the old camera (edits never change a scene in place)
        previous = copy.copy(self.scene)
        self.scene.camera = camera
        self._record(previous, what, merge)
        self._changed()

    def snapshot(self) -> Scene:
        """A deep copy of the current scene, safe to hand to another thread."""
        return copy.deepcopy(self.scene)

    # -- files -------------------------------------------------------------

    def _file_stamp(self):
        """What is watched: the file the path resolves to (symlinks followed) and its kind, time and size.

        A symlink pointed elsewhere is a change even when the new target has the old one's time and size;
        the reload then reads through the scene reader, which takes regular files only (a FIFO or a device
        behind the link is an error on the status line, never a read that blocks).
        """
        if not self.path:
            return None
        try:
            st = os.stat(self.path)  # follows the symlinks
            resolved = os.path.realpath(self.path)
        except (OSError, ValueError):
            return None
        return (resolved, st.st_dev, st.st_ino, stat.S_IFMT(st.st_mode), st.st_mtime_ns, st.st_size)

    def open(self, path: str) -> bool:
        """Load ``path``; on failure report it and keep the current scene."""
        path = str(Path(path).expanduser())
        try:
            scene, scene_path = load_file(path)
        except SceneError as e:
            self.report("error", f"{e} (keeping the current scene)")
            return False
        self.replace_scene(scene, scene_path, origin=path)
        self.report("info", f"opened {path}" + ("" if scene_path else " (a model: Save as writes its scene)"))
        return True

    def reload(self) -> bool:
        """Read the scene's file again, keeping the camera if it did not change in the file."""
        if not self.path:
            self.report("warning", "this scene has no file to reload")
            return False
        try:
            scene = softrender.load_scene(self.path)
        except SceneError as e:
            self._stamp = self._file_stamp()  # report a broken file once, not on every poll
            self.report("error", f"{e} (keeping the last good scene)")
            return False
        self.replace_scene(scene)
        self.report("info", f"reloaded {self.path}")
        return True

    def poll_file(self, now: float | None = None, interval: float = 0.25) -> bool:
        """Reload when the file's modification time or size changed; True when the scene changed.

        A file that disappears is reported once; the scene in memory stays and
        the file is picked up again when it comes back.
        """
        now = time.monotonic() if now is None else now
        if not self.path or now - self._last_poll < interval:
            return False
        self._last_poll = now
        stamp = self._file_stamp()
        if stamp is None:
            if not self._missing_reported:
                self._missing_reported = True
                self._stamp = None
                self.report("error", f"{self.path}: the scene file disappeared (keeping the scene in memory)")
            return False
        if stamp == self._stamp:
            return False
        self._missing_reported = False
        self._stamp = stamp
        if self.dirty:  # reloading would throw the edits away: F5 asks first
            self._changed_on_disk = True
            self.report("warning", f"{self.path} changed on disk; not reloaded over the unsaved edits "
                                   "(F5 reloads, asking first)")
            return False
        return self.reload()

    def save(self, path: str | None = None) -> bool:
        """Write the scene to its file (default: its own): Collada for a ``.dae`` path, else TOML."""
        path = str(Path(path).expanduser()) if path else self.path
        if not path:
            self.report("error", "save: no file name given")
            return False
        try:
            scene = scene_for_file(self.scene, path)  # mesh paths stay valid from the new folder
            if path.lower().endswith(".dae"):  # a Collada scene stays one (TOML text would not read back)
                from softrender.scene.collada_scene import write_scene

                write_scene(scene, path)
            else:
                softrender.save_scene(scene, path)
        except (OSError, TypeError, ValueError) as e:
            self.report("error", f"save to {path} failed: {e}")
            return False
        self.scene = scene
        self.path = self.origin = path
        self._stamp = self._file_stamp()
        self._saved_version = self._version
        self._changed_on_disk = False
        self.report("info", f"saved {path}")
        return True

    # -- edits with declared ranges --------------------------------------

    def set_param(self, index: int, name: str, value) -> bool:
        """Set the shader parameter (or choice) ``name`` of object ``index``.

        A numeric :class:`softrender.Param` is clamped to its declared range
        (and the clamping reported); a choice (a declaration with ``options``)
        must name one of them.
        """
        obj = self.scene.objects[index]
        decl = next((p for p in declarations(obj.shader) if p.name == name), None)
        if decl is None:
            self.report("error", f"shader {obj.shader!r} has no parameter {name!r}")
            return False
        if hasattr(decl, "options"):
            if value not in decl.options:
                self.report("error", f"{name}: {value!r} is not one of {', '.join(map(repr, decl.options))}")
                return False
            new = value
        else:
            try:
                value = float(value)
            except (TypeError, ValueError):
                self.report("error", f"{name}: not a number: {value!r}")
                return False
            if value != value:  # NaN
                self.report("error", f"{name}: not a number: {value!r}")
                return False
            new = decl.clamp(value)
            if new != value:
                self.report("warning", f"{name} = {value:g} is outside [{decl.min:g}, {decl.max:g}]: "
                                       f"clamped to {new:g}")

        def change(s):
            s.objects[index].params[name] = new
        return self.edit(change, f"{name}")

    def set_shader(self, index: int, name: str) -> bool:
        """Give object ``index`` another shader, keeping the parameters the new shader also declares."""
        if name not in softrender.SHADERS:
            self.report("error", f"unknown shader {name!r}; valid: {', '.join(softrender.SHADERS)}")
            return False
        declared = {p.name: p for p in declarations(name)}

        def keeps(k, v):
            d = declared.get(k)
            return d is not None and (v in d.options if hasattr(d, "options") else isinstance(v, (int, float)))

        def change(s):
            obj = s.objects[index]
            obj.shader = name
            obj.params = {k: v for k, v in obj.params.items() if keeps(k, v)}
        return self.edit(change, "shader")

    def add_light(self, kind: str = "directional") -> bool:
        if kind not in LIGHT_KINDS:
            self.report("error", f"unknown light kind {kind!r}; valid: {', '.join(LIGHT_KINDS)}")
            return False
        light = Light(kind=kind, color=(0.5, 0.5, 0.5) if kind != "ambient" else (0.1, 0.1, 0.1))
        ok = self.edit(lambda s: s.lights.append(light), "add light")
        if ok:
            self.selected_light = len(self.scene.lights) - 1
        return ok

    def remove_light(self, index: int) -> bool:
        return self.edit(lambda s: s.lights.pop(index), "remove light")

    def set_light_kind(self, index: int, kind: str) -> bool:
        def change(s):
            s.lights[index] = replace(s.lights[index], kind=kind)
        return self.edit(change, "light kind")
