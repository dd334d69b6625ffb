"""A slider dragged is a drag (its frames may be reduced, the full-size frame follows the release); a click on
it is not: the click's edit comes in the frame the widget is pressed in, before it is held."""

from __future__ import annotations

from viewer.app import WidgetDrag


def test_a_click_is_no_drag():
    d = WidgetDrag()
    d.update(held=False, edited=True)   # the press frame: the value jumps to the click
    assert not d.dragging
    d.update(held=True, edited=False)   # held until the release, no motion
    assert not d.dragging
    d.update(held=False, edited=False)
    assert not d.dragging


def test_edits_while_held_are_a_drag_until_the_release():
    d = WidgetDrag()
    d.update(held=False, edited=True)
    d.update(held=True, edited=True)    # the pointer moves the slider
    assert d.dragging
    d.update(held=True, edited=False)   # held still: still a drag (the last frame may be reduced)
    assert d.dragging
    d.update(held=False, edited=False)  # released: the refinement to full size follows
    assert not d.dragging
