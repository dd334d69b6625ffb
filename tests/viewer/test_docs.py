"""The key table is documented: every binding of viewer.keys appears in viewer/README.md."""

from __future__ import annotations

from pathlib import Path

from viewer.keys import HELP, LAYOUT_KEYS, MOVE_KEYS, ROTATE_KEYS

README = Path(__file__).resolve().parents[2] / "viewer" / "README.md"


def test_readme_lists_every_binding():
    text = README.read_text()
    for keys, what in HELP:
        assert f"| {keys} | {what} |" in text, f"viewer/README.md lacks the row for {keys!r}"


def test_help_covers_the_bound_keys():
    helped = " ".join(k for k, _ in HELP)
    for key in set(MOVE_KEYS) | set(ROTATE_KEYS):
        assert key in helped
    assert sorted(LAYOUT_KEYS) == [str(i) for i in range(1, 7)] and "1 .. 6" in helped
