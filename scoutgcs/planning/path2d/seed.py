"""The paper's seed method: one small SQP per step towards the target, kept as published.

At each step it minimises ``w1 * |p - T|^2 + w2 * Occ(p)`` subject to ``|p - p_prev| <= c_s``
(c_s = sqrt(2) cells) and the map bounds, with scipy's SLSQP. ``Occ`` is the bilinear interpolation
of the inflated occupancy at cell centres. ``w2`` is fixed; ``w1`` grows as the vehicle nears the
target (the paper states only that it grows): we use ``w1 = 1 / (1 + d / c_s)`` clipped to
``[SEED_TARGET_WEIGHT_MIN, SEED_TARGET_WEIGHT_MAX]``, with distances in steps so that the pull per
step stays comparable to the occupancy term. Being a local method it can stop in a dead end (STUCK)
or cut an obstacle corner between steps (COLLIDED); both are reported as they are, never repaired.
"""

from __future__ import annotations

import itertools
import math
import time

import numpy as np

from scoutgcs.config import (
    PAPER_STEP_CELLS,
    SEED_OCC_WEIGHT,
    SEED_REDUCE_HALVINGS,
    SEED_REDUCE_TOL_CELLS,
    SEED_STALL_STEPS,
    SEED_STEP_BUDGET_FACTOR,
    SEED_TARGET_WEIGHT_MAX,
    SEED_TARGET_WEIGHT_MIN,
    SEED_VIA_SPACING_CELLS,
)
from scoutgcs.deadline import check_deadline
from scoutgcs.planning.geometry import segments_free
from scoutgcs.planning.path2d.base import PlanningProblem, PlanResult, PlanStatus
from scoutgcs.planning.path2d.endpoints import check_endpoints, check_reachable
from scoutgcs.trajectory import FloatArray, GridSpec, Path2D

__all__ = ["SeedPlanner", "reduce_path", "target_weight"]


def reduce_path(points_m: FloatArray, blocked: np.ndarray, grid: GridSpec) -> FloatArray:
    """The stepwise path with only the waypoints a mission needs, every leg still free.

    One step per sqrt(2) cells makes hundreds of waypoints, many of them repeats where the method
    crept; Douglas-Peucker (shapely) keeps the path within ``SEED_REDUCE_TOL_CELLS`` of the
    published one. A tolerance whose legs cut an inflated corner is halved until they are free.
    """
    from shapely import LineString

    walk = np.asarray(points_m, dtype=np.float64)
    # The first of each run of repeats (the last one has the target's coordinates exactly).
    pts: FloatArray = walk[np.concatenate([[True], np.any(np.diff(walk, axis=0) != 0.0, axis=1)])]
    if len(pts) < 3:
        return pts
    tol_m = SEED_REDUCE_TOL_CELLS * grid.resolution_m
    for _ in range(SEED_REDUCE_HALVINGS):
        line = LineString(pts).simplify(tol_m, preserve_topology=False)
        reduced: FloatArray = np.asarray(line.coords, dtype=np.float64)
        if bool(segments_free(blocked, grid, reduced[:-1], reduced[1:]).all()):
            return reduced
        tol_m /= 2.0
    return pts


def target_weight(distance_m: float, step_m: float) -> float:
    """w1 for a vehicle ``distance_m`` from its (sub)target: grows as it gets closer."""
    w1 = 1.0 / (1.0 + distance_m / step_m)
    return float(min(max(w1, SEED_TARGET_WEIGHT_MIN), SEED_TARGET_WEIGHT_MAX))


class _Occupancy:
    """Bilinear interpolation of the inflated occupancy (1 blocked, 0 free) between cell centres."""

    def __init__(self, blocked: np.ndarray, grid: GridSpec) -> None:
        self.values = np.asarray(blocked, dtype=np.float64)
        self.grid = grid
        self.hi = np.array(self.values.shape, dtype=np.float64) - 1.0

    def value_and_gradient(self, p: FloatArray) -> tuple[float, FloatArray]:
        res = self.grid.resolution_m
        u = (p - np.asarray(self.grid.origin_m)) / res - 0.5
        u = np.clip(u, 0.0, self.hi)
        i = np.minimum(np.floor(u).astype(np.int64), np.maximum(self.hi.astype(np.int64) - 1, 0))
        f = u - i
        v = self.values
        i1 = np.minimum(i + 1, self.hi.astype(np.int64))
        v00, v10 = v[i[0], i[1]], v[i1[0], i[1]]
        v01, v11 = v[i[0], i1[1]], v[i1[0], i1[1]]
        fx, fy = f
        value = (v00 * (1 - fx) + v10 * fx) * (1 - fy) + (v01 * (1 - fx) + v11 * fx) * fy
        gx = ((v10 - v00) * (1 - fy) + (v11 - v01) * fy) / res
        gy = ((v01 - v00) * (1 - fx) + (v11 - v10) * fx) / res
        return float(value), np.array([gx, gy])


class SeedPlanner:
    """The paper's stepwise SQP planner (``seed``); see the module docstring for the method."""

    name = "seed"

    def __init__(
        self, auto_via: bool = True, occ_weight: float = SEED_OCC_WEIGHT, reduce: bool = True
    ) -> None:
        self.auto_via = auto_via
        """On large maps, head for points SEED_VIA_SPACING_CELLS apart on the straight line."""
        self.occ_weight = occ_weight
        self.reduce = reduce
        """Reduce a reached path to the waypoints a mission needs (False: every step, as
        published; a stalled or colliding path is always kept step by step, to show where)."""

    def plan(self, problem: PlanningProblem) -> PlanResult:
        t0 = time.perf_counter()
        invalid = check_endpoints(problem) or check_reachable(problem)
        if invalid is not None:
            return invalid
        grid = problem.grid
        step_m = PAPER_STEP_CELLS * grid.resolution_m
        occ = _Occupancy(problem.blocked, grid)
        goals = self._subgoals(problem)
        points = [np.asarray(problem.start_m, dtype=np.float64)]
        stats = {"steps": 0.0, "slsqp_failures": 0.0}
        for k, goal in enumerate(goals):
            final = k == len(goals) - 1
            outcome = self._walk(points, goal, final, occ, step_m, stats)
            if outcome is not None:
                stats["plan_time_s"] = time.perf_counter() - t0
                return PlanResult(PlanStatus.STUCK, Path2D(np.array(points)), outcome, stats)
        path = Path2D(np.array(points))
        stats["plan_time_s"] = time.perf_counter() - t0
        pts = path.points_m
        if len(pts) > 1:
            free = segments_free(problem.blocked, grid, pts[:-1], pts[1:])
            if not free.all():
                leg = int(np.argmin(free))
                a, b = pts[leg], pts[leg + 1]
                return PlanResult(
                    PlanStatus.COLLIDED,
                    path,
                    f"seed method: leg {leg} from ({a[0]:.2f}, {a[1]:.2f}) to "
                    f"({b[0]:.2f}, {b[1]:.2f}) m crosses an inflated obstacle",
                    stats,
                )
        if not self.reduce:
            return PlanResult(PlanStatus.REACHED, path, "", stats)
        reduced = reduce_path(pts, problem.blocked, grid)
        stats["reduced_vertices"] = float(len(reduced))
        return PlanResult(PlanStatus.REACHED, Path2D(reduced), "", stats)

    def _subgoals(self, problem: PlanningProblem) -> list[FloatArray]:
        """The via points, then the target; on large maps extra points on the straight lines."""
        anchors = [np.asarray(problem.start_m, dtype=np.float64)]
        anchors += [np.asarray(v, dtype=np.float64) for v in problem.via_m]
        anchors.append(np.asarray(problem.target_m, dtype=np.float64))
        spacing_m = SEED_VIA_SPACING_CELLS * problem.grid.resolution_m
        goals: list[FloatArray] = []
        for a, b in itertools.pairwise(anchors):
            n = math.ceil(float(np.linalg.norm(b - a)) / spacing_m) if self.auto_via else 1
            for t in np.arange(1, n) / max(n, 1):
                p = a + t * (b - a)
                cell = problem.grid.metres2cell(p)
                if not problem.blocked[cell[0], cell[1]]:
                    goals.append(p)
            goals.append(b)
        return goals

    def _walk(
        self,
        points: list[FloatArray],
        goal: FloatArray,
        final: bool,
        occ: _Occupancy,
        step_m: float,
        stats: dict[str, float],
    ) -> str | None:
        """Step towards ``goal``, appending to ``points``; a message if stuck, else None."""
        from scipy.optimize import minimize

        x0, y0, x1, y1 = occ.grid.bounds_m
        bounds = [(x0, x1), (y0, y1)]
        start = points[-1]
        budget = math.ceil(SEED_STEP_BUDGET_FACTOR * float(np.linalg.norm(goal - start)) / step_m)
        budget += SEED_STALL_STEPS
        best_m = float(np.linalg.norm(goal - start))
        since_best = 0
        for _ in range(budget):
            check_deadline("stepping the seed method")
            prev = points[-1]
            dist_m = float(np.linalg.norm(goal - prev))
            if dist_m <= step_m:
                if final or dist_m > 0:
                    points.append(goal.copy())
                    stats["steps"] += 1
                return None
            w1 = target_weight(dist_m, step_m)
            w2 = self.occ_weight
            # Distances in steps keep the two terms on one scale whatever the resolution.
            scale = 1.0 / step_m

            def cost(
                p: FloatArray, w1: float = w1, w2: float = w2, scale: float = scale
            ) -> tuple[float, FloatArray]:
                r = (p - goal) * scale
                o, g = occ.value_and_gradient(p)
                return w1 * float(r @ r) + w2 * o, 2.0 * w1 * r * scale + w2 * g

            def step_room(
                p: FloatArray, prev: FloatArray = prev, scale: float = scale
            ) -> FloatArray:
                r = (p - prev) * scale
                return np.array([1.0 - float(r @ r)])

            def step_room_jac(
                p: FloatArray, prev: FloatArray = prev, scale: float = scale
            ) -> FloatArray:
                return np.asarray([-2.0 * (p - prev) * scale * scale])

            # Start from where the vehicle is: a guess a full step ahead can land on the flat top of
            # the interpolated occupancy (gradient 0) and never feel the obstacle.
            res = minimize(
                cost,
                prev,
                jac=True,
                method="SLSQP",
                bounds=bounds,
                constraints=[{"type": "ineq", "fun": step_room, "jac": step_room_jac}],
            )
            p = np.asarray(res.x, dtype=np.float64)
            if not res.success:
                stats["slsqp_failures"] += 1
            # Keep the step on the disk and in the map even when SLSQP stops slightly outside.
            move = p - prev
            norm = float(np.linalg.norm(move))
            if norm > step_m:
                p = prev + move * (step_m / norm)
            p = np.clip(p, [x0, y0], [x1, y1])
            points.append(p)
            stats["steps"] += 1
            now_m = float(np.linalg.norm(goal - p))
            if now_m < best_m - 1e-9 * step_m:
                best_m, since_best = now_m, 0
            else:
                since_best += 1
            if since_best >= SEED_STALL_STEPS:
                return (
                    f"seed method stuck at ({p[0]:.2f}, {p[1]:.2f}) m, {now_m:.2f} m from "
                    f"({goal[0]:.2f}, {goal[1]:.2f}) after {int(stats['steps'])} steps "
                    "(no progress: a local minimum)"
                )
        p = points[-1]
        return (
            f"seed method stopped at ({p[0]:.2f}, {p[1]:.2f}) m, "
            f"{float(np.linalg.norm(goal - p)):.2f} m from ({goal[0]:.2f}, {goal[1]:.2f}): "
            f"step budget of {budget} steps used up"
        )
