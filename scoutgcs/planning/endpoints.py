"""Endpoint checks every planner shares: one message wording, one rule for "inside an obstacle"."""

from __future__ import annotations

import numpy as np

from scoutgcs.geometry import segments_free
from scoutgcs.planning.base import PlanningProblem, PlanResult, PlanStatus


def point_problem(problem: PlanningProblem, point_m: tuple[float, float], role: str) -> str | None:
    """Why ``point_m`` cannot be a path vertex, or None when it can.

    A point is usable when it lies in the map and touches no blocked square: exactly the test a
    zero-length leg passes in :func:`segments_free`, so a planner never starts where no leg could
    be free.
    """
    grid = problem.grid
    x_m, y_m = float(point_m[0]), float(point_m[1])
    where = f"{role} ({x_m:.2f}, {y_m:.2f}) m"
    if not (np.isfinite(x_m) and np.isfinite(y_m)):
        return f"{where} is not a finite point"
    pt = np.array([[x_m, y_m]])
    x0, y0, x1, y1 = grid.bounds_m
    if not bool(grid.contains(pt)[0]):
        return f"{where} is outside the map [{x0:.2f}, {x1:.2f}] x [{y0:.2f}, {y1:.2f}] m"
    if bool(segments_free(problem.blocked, grid, pt, pt)[0]):
        return None
    ix, iy = (int(v) for v in grid.metres2cell(pt)[0])
    clearance_m = float(problem.clearance_m[ix, iy])
    return (
        f"{where} is inside an inflated obstacle or touches one "
        f"(clearance of its cell {clearance_m:.2f} m)"
    )


def check_endpoints(problem: PlanningProblem) -> PlanResult | None:
    """INVALID_START / INVALID_TARGET for a bad start, target or via point; None if all usable."""
    message = point_problem(problem, problem.start_m, "start")
    if message is not None:
        return PlanResult(PlanStatus.INVALID_START, None, message)
    for index, via in enumerate(problem.via_m):
        message = point_problem(problem, via, f"via point {index}")
        if message is not None:
            return PlanResult(PlanStatus.INVALID_TARGET, None, message)
    message = point_problem(problem, problem.target_m, "target")
    if message is not None:
        return PlanResult(PlanStatus.INVALID_TARGET, None, message)
    return None
