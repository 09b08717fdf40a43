"""The one interface every 2D planner implements, and the outcome it returns.

A planner sees the world only through a :class:`PlanningProblem` (the blocked footprint already
inflated, plus a clearance field) and returns a :class:`PlanResult` whose ``status`` says what
happened; outcomes are values, and only the API edge raises (OMPL's PlannerStatus, in Python).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from scoutgcs.trajectory import FloatArray, GridSpec, Path2D


class PlanStatus(Enum):
    """What a planner achieved. Only ``REACHED`` carries a usable path."""

    REACHED = "reached"
    STUCK = "stuck"  # stopped short of the target (the stepwise method's local minimum)
    COLLIDED = "collided"  # the path it produced crosses an inflated obstacle
    UNREACHABLE = "unreachable"  # proven: no collision-free path exists
    INVALID_START = "invalid_start"
    INVALID_TARGET = "invalid_target"

    def __bool__(self) -> bool:
        return self is PlanStatus.REACHED


@dataclass(frozen=True)
class PlanningProblem:
    """A 2D planning query on an inflated footprint.

    ``blocked[ix, iy]`` is True where the vehicle's centre may not be (obstacles already inflated by
    the vehicle radius). ``clearance_m[ix, iy]`` is the distance from any point of each cell's
    square to the nearest square blocked before inflation (the raw footprint; a lower bound on every
    point's clearance, see :func:`~scoutgcs.planning.geometry.clearance_field_m`), for clearance
    preferences and reports.
    """

    grid: GridSpec
    blocked: NDArray[np.bool_] = field(repr=False)
    clearance_m: FloatArray = field(repr=False)
    start_m: tuple[float, float]
    target_m: tuple[float, float]
    via_m: tuple[tuple[float, float], ...] = ()
    clearance_weight: float = 0.0


@dataclass(frozen=True)
class PlanResult:
    """A planner's outcome: the status, the path it produced (possibly partial), and why."""

    status: PlanStatus
    path: Path2D | None
    message: str = ""
    stats: dict[str, float] = field(default_factory=dict)


class Planner2D(Protocol):
    """Anything that can plan on a :class:`PlanningProblem`."""

    name: str

    def plan(self, problem: PlanningProblem) -> PlanResult: ...
