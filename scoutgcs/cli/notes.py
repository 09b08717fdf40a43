"""What the readers and the retargeting changed, said once on stderr, one line each.

Reading a file from another tool may normalise it (current flags, a home line that is an item,
an ignored legacy section); retargeting it for the other autopilot changes items. None of that
is an error, and none of it may happen silently.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence


def warn_notes(source: str, notes: Sequence[str]) -> None:
    """One ``scoutgcs: note:`` line per note about ``source``."""
    for note in notes:
        print(f"scoutgcs: note: {source}: {note}", file=sys.stderr)


def say_retargeted(source: str, before: str, after: str, changes: Sequence[str]) -> None:
    """One line naming the conversion and every change it made."""
    what = "; ".join(changes) if changes else "no item changed"
    print(f"scoutgcs: note: {source}: retargeted from {before} to {after}: {what}", file=sys.stderr)
