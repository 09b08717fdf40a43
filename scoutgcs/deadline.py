"""A wall-clock deadline for planning, checked where the planner loops and between its stages.

``--timeout S`` on a planning command sets it (:func:`planning_deadline`); the loops that can run
long (transits of a route, lane rows, candidate angles, sites, flights of a fleet) call
:func:`check_deadline` with the stage they are in, which raises :class:`DeadlineError` once the
time is up. Without a deadline the check costs one context-variable read.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass

from scoutgcs.errors import DeadlineError


@dataclass(frozen=True)
class _Deadline:
    at_s: float
    """``time.monotonic()`` when the time is up."""
    timeout_s: float
    flag: str


_CURRENT: ContextVar[_Deadline | None] = ContextVar("scoutgcs_planning_deadline", default=None)


@contextmanager
def planning_deadline(timeout_s: float | None, flag: str = "--timeout") -> Iterator[None]:
    """Planning inside the block ends with DeadlineError after ``timeout_s`` (None: never)."""
    if timeout_s is None:
        yield
        return
    token = _CURRENT.set(_Deadline(time.monotonic() + timeout_s, timeout_s, flag))
    try:
        yield
    finally:
        _CURRENT.reset(token)


def check_deadline(stage: str) -> None:
    """Raise DeadlineError naming ``stage`` if the current deadline has passed."""
    deadline = _CURRENT.get()
    if deadline is not None and time.monotonic() > deadline.at_s:
        raise DeadlineError(
            f"planning ran past {deadline.flag} {deadline.timeout_s:g} s (while {stage}): give "
            f"a larger {deadline.flag}, or a smaller task"
        )
