"""Endpoint checks every planner shares: one message wording, one rule for "inside an obstacle"."""

from __future__ import annotations

import numpy as np

from scoutgcs.planning.geometry import segments_free
from scoutgcs.planning.path2d.base import PlanningProblem, PlanResult, PlanStatus
from scoutgcs.wording import position_text


def point_problem(problem: PlanningProblem, point_m: tuple[float, float], role: str) -> str | None:
    """Why ``point_m`` cannot be a path vertex, or None when it can.

    A point is usable when it lies in the map and touches no blocked square: exactly the test a
    zero-length leg passes in :func:`segments_free`, so a planner never starts where no leg could
    be free.
    """
    grid = problem.grid
    x_m, y_m = float(point_m[0]), float(point_m[1])
    where = f"{role} {position_text(x_m, y_m)}"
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


def check_reachable(problem: PlanningProblem) -> PlanResult | None:
    """UNREACHABLE when a stop (via point or target) lies in another free region than the one
    before it, None otherwise; for planners that would otherwise walk until they are stuck.

    Free cells are joined by a collision-free path exactly when they are 4-connected (the rule the
    default planner proves its answers with), so one labelling decides every leg at once.
    """
    from scipy import ndimage

    labels, _ = ndimage.label(~np.asarray(problem.blocked, dtype=np.bool_))
    stops = [problem.start_m, *problem.via_m, problem.target_m]
    names = ["start", *(f"via point {i}" for i in range(len(problem.via_m))), "target"]
    cells = problem.grid.metres2cell(np.asarray(stops, dtype=np.float64))
    for leg in range(len(stops) - 1):
        (ax, ay), (bx, by) = cells[leg], cells[leg + 1]
        if labels[ax, ay] != labels[bx, by]:
            a, b = stops[leg], stops[leg + 1]
            return PlanResult(
                PlanStatus.UNREACHABLE,
                None,
                f"{names[leg + 1]} {position_text(b[0], b[1])} cannot be reached from "
                f"{names[leg]} {position_text(a[0], a[1])}: no free corridor joins them",
            )
    return None
