"""``sorted``: opaque objects first, then the transparent ones back to front by the distance to their centre.

Each draw is blended as it comes, as with ``ordered``: right where the
transparent objects can be ordered as wholes, wrong where they interpenetrate
or where one object's own faces overlap (the order is by objects, not by
fragments).
"""

from __future__ import annotations

from softrender.transparency.common import eye_distance
from softrender.transparency.ordered import draw_ordered
from softrender.transparency.registry import IN_ORDER, Method


def back_to_front(scene, draws) -> list[int]:
    """Opaque draws in submission order, then transparent ones from the farthest to the nearest (stable)."""
    ### BEGIN SOLUTION
    opaque = [i for i, d in enumerate(draws) if d.opaque]
    rest = [i for i, d in enumerate(draws) if not d.opaque]
    return opaque + sorted(rest, key=lambda i: -eye_distance(scene, draws[i]))
    ### END SOLUTION


SORTED = Method(
    "sorted", "Opaque objects first, then transparent objects back to front by the distance from the eye to their "
              "centre, blended in that order.",
    order=back_to_front, software=draw_ordered, gl=IN_ORDER,
    order_independent=False, exact=False, blend_states="any")
