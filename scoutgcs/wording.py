"""How counts, durations and positions read in messages: "1 waypoint", "40 ms", "(5.00, 3.00) m".

Shared by the CLI, the link, the app and the planners, so that no message says "1 waypoints" or
"in 0.00 s", and every message quotes a position the way the user typed it: a job that knows
the user's frame shows positions through it (:func:`positions_shown_by`), and every message
that names a position writes it with :func:`position_text`.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from contextvars import ContextVar

__all__ = [
    "counted",
    "duration_text",
    "list_count",
    "local_position_text",
    "position_text",
    "positions_shown_by",
]


def local_position_text(x_m: float, y_m: float) -> str:
    """A position in local metres as given: ``(x, y) m``."""
    return f"({x_m:.2f}, {y_m:.2f}) m"


_SHOWN: ContextVar[Callable[[float, float], str]] = ContextVar(
    "position_text", default=local_position_text
)


def position_text(x_m: float, y_m: float) -> str:
    """A local position as messages write it: in the user's frame while a job shows positions
    that way, else ``(x, y) m``."""
    return _SHOWN.get()(float(x_m), float(y_m))


@contextmanager
def positions_shown_by(show: Callable[[float, float], str]) -> Iterator[None]:
    """Within the block, :func:`position_text` writes local positions with ``show``."""
    token = _SHOWN.set(show)
    try:
        yield
    finally:
        _SHOWN.reset(token)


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
