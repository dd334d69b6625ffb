"""Never lose work: opening another scene, reloading or quitting with unsaved edits asks first.

:func:`request` runs an action that would replace the scene (``["open",
PATH]``, ``["reload"]``, ``["quit"]``) at once when the scene has no unsaved
edits; otherwise it keeps it in ``view.confirm`` and the panels show a modal
dialog (Save / Discard / Cancel) whose buttons call :func:`confirm`.
"""

from __future__ import annotations

GUARDED = ("open", "reload", "quit")
CHOICES = ("save", "discard", "cancel")


def _run(app, action) -> None:
    name = action[0]
    if name == "open":
        app.session.open(action[1])
    elif name == "reload":
        app.session.reload()
    elif name == "quit":
        app.view.quit = True


def request(app, *action) -> None:
    """Run ``action`` (one of :data:`GUARDED`), asking first when the scene has unsaved edits."""
    action = list(action)
    if action[0] not in GUARDED:
        raise ValueError(f"not a guarded action: {action[0]!r}")
    if app.session.dirty:
        app.view.confirm = action
        return
    _run(app, action)


def confirm(app, choice: str) -> None:
    """Answer the dialog: ``"save"`` (then go on, if the save worked), ``"discard"`` (go on) or ``"cancel"``."""
    if choice not in CHOICES:
        app.session.report("error", f"unknown answer {choice!r}; valid: {', '.join(CHOICES)}")
        return
    action, app.view.confirm = app.view.confirm, None
    if action is None or choice == "cancel":
        return
    if choice == "save" and not app.session.save():
        app.view.confirm = action  # not saved (no file name, a write error): keep asking
        return
    _run(app, action)
