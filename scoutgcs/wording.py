"""How counts and durations read in messages: "1 waypoint", "3 waypoints", "40 ms", "2.5 s".

Shared by the CLI, the link and the app, so that no message says "1 waypoints" or "in 0.00 s".
"""

from __future__ import annotations

__all__ = ["counted", "duration_text", "list_count"]

MS_BELOW_S = 1.0
"""Durations shorter than this read in milliseconds."""


def counted(n: int, noun: str, plural: str | None = None) -> str:
    """``n`` and the noun in the number it needs: ``counted(1, "item")`` is ``"1 item"``."""
    return f"{n} {noun if n == 1 else (plural or noun + 's')}"


def duration_text(duration_s: float) -> str:
    """A duration as people read it: ``"40 ms"`` below a second, ``"2.5 s"`` above."""
    if duration_s < MS_BELOW_S:
        duration_ms = duration_s * 1000.0
        return "under 1 ms" if duration_ms < 1.0 else f"{duration_ms:.0f} ms"
    return f"{duration_s:.1f} s"


def list_count(mission_type: str, items: int, home_at_seq0: bool) -> str:
    """A list's size as QGroundControl shows it: ArduPilot's home at seq 0 is named, not counted."""
    if mission_type == "mission" and home_at_seq0 and items > 0:
        return f"{counted(items - 1, 'mission item')} (+ the home at seq 0: {items} on the vehicle)"
    return counted(items, f"{mission_type} item")
