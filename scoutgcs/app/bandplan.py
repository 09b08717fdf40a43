"""One band plan on a loaded map: footprint -> inflate -> 2D plan -> altitude QP -> verify.

The stages every objective shares. :func:`plan_band` runs them all and returns what happened as a
value, including the partial path of a seed run that stalled or collided; :func:`band_horizontal`
and :func:`band_finish` are its two halves, so an objective that tries several vehicles on one
2D path (:mod:`scoutgcs.app.timeplan`) plans it once. Loading maps and choosing the objective is
:mod:`scoutgcs.app.pipeline`'s job, above this module.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from scoutgcs.config import GEOMETRY_TOL_M, PlannerSettings, VehicleLimits
from scoutgcs.errors import (
    ConfigError,
    InputError,
    InvalidEndpointError,
    PlanningError,
    ScoutError,
    UnreachableError,
    VerificationError,
)
from scoutgcs.planning.problem import (
    blocked_footprint,
    footprint_stages,
    make_planner,
    planning_problem,
)
from scoutgcs.trajectory import Path2D, Path3D

if TYPE_CHECKING:
    import numpy as np
    from numpy.typing import NDArray

    from scoutgcs.maps.base import ObstacleMap
    from scoutgcs.planning.altitude import AltitudeProfile
    from scoutgcs.planning.path2d.base import PlanResult
    from scoutgcs.planning.verify import VerifyReport

__all__ = [
    "CLEARANCE_KEYS",
    "Horizontal",
    "Metric",
    "PlanOutcome",
    "PlannedPath",
    "PointLike",
    "band_finish",
    "band_horizontal",
    "blocked_footprint",
    "clearance_metrics",
    "clearance_summary",
    "make_planner",
    "plan_band",
    "planning_problem",
    "point3",
    "result_metrics",
]

PointLike = Sequence[float | None]
Metric = float | int | str


@dataclass(frozen=True)
class PlannedPath:
    """A verified plan: the flyable 3D path and everything that explains it."""

    path3d: Path3D
    """Waypoints from start to target; straight legs, altitude linear along each."""
    path2d: Path2D
    """The planner's horizontal path (before altitude breakpoints were added)."""
    plan: PlanResult
    profile: AltitudeProfile
    """Dense altitude samples: distance, floor, QP altitude, ceiling (for profile pictures)."""
    report: VerifyReport
    metrics: dict[str, Metric]
    map: ObstacleMap = field(repr=False)
    blocked: NDArray[np.bool_] = field(repr=False)
    """The inflated footprint the planner saw."""
    start_m: tuple[float, float, float]
    target_m: tuple[float, float, float]
    via_m: tuple[tuple[float, float], ...] = ()
    vehicle: VehicleLimits = field(default_factory=VehicleLimits)
    """The limits it was planned with (path files keep them so pictures can be redrawn)."""
    settings: PlannerSettings = field(default_factory=PlannerSettings)


@dataclass(frozen=True)
class PlanOutcome:
    """What :func:`plan_outcome` found, without raising: a plan, or the error plan_path would raise.

    ``plan`` (the planner's own result, partial path included) is None when planning never started
    (bad endpoints). ``planned`` is set only for a verified path.
    """

    status: str
    """``ok`` or the failing stage's status: invalid_start, unreachable, stuck, collided,
    altitude_infeasible, verification_failed."""
    planned: PlannedPath | None
    plan: PlanResult | None
    error: ScoutError | None
    map: ObstacleMap = field(repr=False)
    blocked: NDArray[np.bool_] | None = field(default=None, repr=False)
    metrics: dict[str, Metric] = field(default_factory=dict)
    start_m: tuple[float, float, float] | None = None
    target_m: tuple[float, float, float] | None = None
    """The ends as planned (z filled in), so a failed plan can still be drawn."""
    settings: PlannerSettings | None = None
    vehicle: VehicleLimits | None = None

    @property
    def ok(self) -> bool:
        return self.planned is not None


def point3(value: PointLike, role: str, height_m: float) -> tuple[float, float, float]:
    vals = list(value)
    if len(vals) not in (2, 3) or vals[0] is None or vals[1] is None:
        raise InputError(f"{role} {tuple(value)!r}: expected (x, y) or (x, y, z) in metres")
    z = vals[2] if len(vals) == 3 and vals[2] is not None else height_m
    out = (float(vals[0]), float(vals[1]), float(z))
    if not all(math.isfinite(v) for v in out):
        raise InputError(f"{role} {out!r}: coordinates must be finite")
    return out


def _check_under_ceiling(
    role: str, z_given: bool, point: tuple[float, float, float], vehicle: VehicleLimits
) -> None:
    """An end height above the ceiling contradicts the user's own settings: bad input (exit 3)."""
    z_m = point[2]
    if z_m <= vehicle.max_alt_m + GEOMETRY_TOL_M:
        return
    source = f"its Z in --{role}" if z_given else "--height, which its Z defaults to"
    raise ConfigError(
        f"{role} altitude {z_m:g} m is above the ceiling {vehicle.max_alt_m:g} m (--max-alt): "
        f"lower {source}, or raise --max-alt"
    )


CLEARANCE_KEYS = ("min_horizontal_clearance_m", "min_vertical_clearance_m", "min_clearance_m")
"""Horizontal clearance to the obstacles beside the path, vertical clearance over the roofs flown
over, and the path file's original name for the horizontal one (kept for its readers)."""


def clearance_metrics(report: VerifyReport) -> dict[str, Metric]:
    """The clearances that have something to be measured to; an absent key means nothing (never
    infinity): no obstacle beside the path reaches the flight height, or no roof is flown over."""
    values = (report.min_clearance_m, report.min_vertical_clearance_m, report.min_clearance_m)
    return {k: v for k, v in zip(CLEARANCE_KEYS, values, strict=True) if math.isfinite(v)}


def clearance_summary(metrics: dict[str, Metric]) -> str:
    """Both clearances in words: beside the path (horizontal) and over the roofs (vertical)."""
    beside = metrics.get("min_horizontal_clearance_m")
    over = metrics.get("min_vertical_clearance_m")
    horizontal = (
        "no obstacle beside the path reaches the flight height"
        if not isinstance(beside, int | float)
        else f"horizontal clearance {float(beside):.2f} m to the obstacles beside the path"
    )
    vertical = (
        "no roof flown over"
        if not isinstance(over, int | float)
        else f"vertical clearance {float(over):.2f} m over the roofs flown over"
    )
    return f"{horizontal}, {vertical}"


def _on_ground(m: ObstacleMap, point: tuple[float, float, float]) -> tuple[float, float, float]:
    """A point whose z is height above the ground beneath, in the map's local z."""
    if not m.has_terrain:
        return point
    import numpy as np

    ground = float(m.ground_at_m(np.asarray(point[:2], dtype=np.float64)))
    return (point[0], point[1], point[2] + ground)


def _roof_refusal(
    m: ObstacleMap,
    start: tuple[float, float, float],
    target: tuple[float, float, float],
    roofs: tuple[bool, bool],
) -> tuple[str, str] | None:
    from scoutgcs.planning.takeoff import roof_problem

    start_on_roof, target_on_roof = roofs
    if not start_on_roof:
        msg = roof_problem(m, (start[0], start[1]), "start", "--start-on-roof")
        if msg is not None:
            return "invalid_start", msg
    if not target_on_roof:
        msg = roof_problem(m, (target[0], target[1]), "target", "--target-on-roof")
        if msg is not None:
            return "invalid_target", msg
    return None


def _fmt(p: Sequence[float]) -> str:
    return f"({p[0]:.2f}, {p[1]:.2f})"


def result_metrics(
    result: PlanResult, points_m: NDArray[np.float64], settings: PlannerSettings
) -> dict[str, Metric]:
    """The 2D planner's counts and the flown path's time and cost (whatever the objective)."""
    from scoutgcs.planning.decide3d import TimeModel, flight_cost

    cost = flight_cost(points_m, TimeModel.from_settings(settings))
    return {
        **{f"planner_{k}": float(v) for k, v in result.stats.items()},
        "flight_time_s": cost.time_s,
        "off_height_m_s": cost.off_height_m_s,
        "time_cost_s": cost.cost_s,
    }


@dataclass(frozen=True)
class Horizontal:
    """A band plan up to its 2D path: the ends as planned and the planner's path (reached)."""

    map: ObstacleMap = field(repr=False)
    blocked: NDArray[np.bool_] = field(repr=False)
    plan: PlanResult
    start_m: tuple[float, float, float]
    target_m: tuple[float, float, float]
    via_m: tuple[tuple[float, float], ...]
    metrics: dict[str, Metric]
    """What the stages so far measured (each finish starts from a copy)."""
    started_s: float
    """perf_counter at the start, and once the ends were placed (map load excluded)."""
    loaded_s: float
    planned_s: float

    @property
    def length_m(self) -> float:
        """Horizontal length of the 2D path (that of every 3D path flown along it)."""
        assert self.plan.path is not None
        return self.plan.path.length_m


def band_horizontal(
    m: ObstacleMap,
    start: PointLike,
    target: PointLike,
    *,
    vehicle: VehicleLimits,
    settings: PlannerSettings,
    via: Sequence[Sequence[float]] = (),
    roofs: tuple[bool, bool] = (False, False),
) -> Horizontal | PlanOutcome:
    """The first half of a band plan: ends checked, footprint, the 2D path; a failure as a value.

    ``roofs`` says whether the start and the target may be on a roof. Only the vehicle's radius
    and clearances matter here, so vehicles differing in their climb share this half.
    """
    from scoutgcs.planning.path2d.base import PlanningProblem, PlanStatus
    from scoutgcs.planning.path2d.endpoints import check_endpoints

    t0 = time.perf_counter()
    h = settings.scout_height_m
    s3 = point3(start, "start", h)
    t3 = point3(target, "target", h)
    for role, given, point in (("start", start, s3), ("target", target, t3)):
        _check_under_ceiling(
            role, len(list(given)) == 3 and list(given)[2] is not None, point, vehicle
        )
    # Heights given are above the ground beneath (checked against the ceiling as such); the
    # planner works in local z, the ground there plus that height.
    s3 = _on_ground(m, s3)
    t3 = _on_ground(m, t3)
    via_m = tuple((float(v[0]), float(v[1])) for v in via)
    t_loaded = time.perf_counter()
    _, blocked, clearance_m = footprint_stages(m, vehicle, settings)
    t_footprint = time.perf_counter()
    problem = PlanningProblem(
        m.grid,
        blocked,
        clearance_m,
        (s3[0], s3[1]),
        (t3[0], t3[1]),
        via_m=via_m,
        clearance_weight=settings.clearance_weight,
    )
    metrics: dict[str, Metric] = {"method": settings.method, "projection": settings.projection}

    def failed(status: str, error: ScoutError, plan: PlanResult | None) -> PlanOutcome:
        metrics["status"] = status
        metrics["plan_time_s"] = time.perf_counter() - t0
        return PlanOutcome(
            status, None, plan, error, m, blocked, metrics, s3, t3, settings, vehicle
        )

    bad = check_endpoints(problem)
    if bad is not None:
        message = bad.message
        import numpy as np

        ends = np.array([s3[:2], *via_m, t3[:2]], dtype=np.float64)
        if not bool(m.grid.contains(ends).all()):  # which way the axes run is the usual mistake
            from scoutgcs.maps.info import axes_note

            message += f" ({axes_note(m)})"
        return failed(bad.status.value, InvalidEndpointError(message), None)
    roof = _roof_refusal(m, s3, t3, roofs)
    if roof is not None:
        status, message = roof
        return failed(status, InvalidEndpointError(message), None)
    planner = make_planner(settings.method)
    result = planner.plan(problem)
    t_planned = time.perf_counter()
    metrics["planner_time_s"] = t_planned - t0
    # Stage times, map loading excluded (for benchmarks: where the time of a plan goes).
    metrics["footprint_stage_s"] = t_footprint - t_loaded
    metrics["planner_stage_s"] = t_planned - t_footprint
    if result.status is PlanStatus.UNREACHABLE:
        msg = f"target {_fmt(t3)} is unreachable from start {_fmt(s3)}"
        if via_m:
            msg += f" ({result.message})"
        return failed("unreachable", UnreachableError(msg), result)
    if result.status in (PlanStatus.INVALID_START, PlanStatus.INVALID_TARGET):
        return failed(result.status.value, InvalidEndpointError(result.message), result)
    if result.status is not PlanStatus.REACHED or result.path is None:
        message = result.message or f"{planner.name} planner: {result.status.value}"
        return failed(result.status.value, PlanningError(message), result)
    return Horizontal(m, blocked, result, s3, t3, via_m, metrics, t0, t_loaded, t_planned)


def band_finish(
    hz: Horizontal, *, vehicle: VehicleLimits, settings: PlannerSettings
) -> PlanOutcome:
    """The second half of a band plan: the altitude QP along the 2D path, then the map check."""
    from scoutgcs.planning.altitude import plan_altitude
    from scoutgcs.planning.verify import verify_path

    m, result, s3, t3 = hz.map, hz.plan, hz.start_m, hz.target_m
    assert result.path is not None
    metrics = dict(hz.metrics)
    t_started = time.perf_counter()
    try:
        profile = plan_altitude(
            result.path,
            m.heightmap_m,
            m.grid,
            s3[2],
            t3[2],
            vehicle=vehicle,
            settings=settings,
            ground_m=m.ground if m.has_terrain else None,
        )
    except PlanningError as exc:
        metrics["status"] = "altitude_infeasible"
        metrics["plan_time_s"] = hz.planned_s - hz.started_s + time.perf_counter() - t_started
        return PlanOutcome(
            "altitude_infeasible",
            None,
            result,
            exc,
            m,
            hz.blocked,
            metrics,
            s3,
            t3,
            settings,
            vehicle,
        )
    t_altitude = time.perf_counter()
    report = verify_path(
        profile.path3d, m, vehicle, min_agl_m=vehicle.min_agl_floor_m(settings.scout_height_m)
    )
    t_verified = time.perf_counter()
    path3d = profile.path3d
    # A second finish on the same 2D path counts its own stages, not the first one's.
    planned_s = hz.planned_s - hz.started_s
    metrics.update(
        {
            "status": "ok" if report.ok else "verification_failed",
            "length_m": path3d.length_m,
            "horizontal_length_m": path3d.horizontal_length_m,
            "min_height_above_obstacles_m": report.min_height_above_obstacles_m,
            "max_climb_slope": report.max_climb_slope,
            "max_alt_m": report.max_alt_m,
            "min_height_above_ground_m": report.min_height_above_ground_m,
            "max_height_above_ground_m": report.max_height_above_ground_m,
            "min_agl_floor_m": report.min_agl_floor_m,
            "terrain": m.has_terrain,
            "altitude_rmse_m": profile.rmse_m,
            "altitude_objective_m2": profile.objective_m2,
            "qp_time_s": profile.solve_time_s,
            "altitude_samples": len(profile.z_m),
            "planner_vertices": len(result.path),
            "waypoint_count": len(path3d),
            "plan_time_s": planned_s + (t_verified - t_started),
            "altitude_stage_s": t_altitude - t_started,
            "verify_stage_s": t_verified - t_altitude,
            "pipeline_time_s": hz.planned_s - hz.loaded_s + (t_verified - t_started),
        }
    )
    metrics.update(result_metrics(result, path3d.points_m, settings))
    metrics.update(clearance_metrics(report))
    if not report.ok:
        error = VerificationError(f"planned path fails the final map check: {report.failure}")
        return PlanOutcome(
            "verification_failed",
            None,
            result,
            error,
            m,
            hz.blocked,
            metrics,
            s3,
            t3,
            settings,
            vehicle,
        )
    return verified_outcome(hz, profile, report, metrics, vehicle=vehicle, settings=settings)


def verified_outcome(
    hz: Horizontal,
    profile: AltitudeProfile,
    report: VerifyReport,
    metrics: dict[str, Metric],
    *,
    vehicle: VehicleLimits,
    settings: PlannerSettings,
) -> PlanOutcome:
    """The ``ok`` outcome of a verified flight along ``hz``'s 2D path (a band plan's or an
    under-pass's profile): every stage's result in one :class:`PlannedPath`."""
    result = hz.plan
    assert result.path is not None
    planned = PlannedPath(
        path3d=profile.path3d,
        path2d=result.path,
        plan=result,
        profile=profile,
        report=report,
        metrics=metrics,
        map=hz.map,
        blocked=hz.blocked,
        start_m=hz.start_m,
        target_m=hz.target_m,
        via_m=hz.via_m,
        vehicle=vehicle,
        settings=settings,
    )
    return PlanOutcome(
        "ok",
        planned,
        result,
        None,
        hz.map,
        hz.blocked,
        metrics,
        hz.start_m,
        hz.target_m,
        settings,
        vehicle,
    )


def plan_band(
    m: ObstacleMap,
    start: PointLike,
    target: PointLike,
    *,
    vehicle: VehicleLimits,
    settings: PlannerSettings,
    via: Sequence[Sequence[float]] = (),
    roofs: tuple[bool, bool] = (False, False),
) -> PlanOutcome:
    """A band plan on a loaded map, every stage, the outcome as a value (bad input raises)."""
    hz = band_horizontal(m, start, target, vehicle=vehicle, settings=settings, via=via, roofs=roofs)
    if isinstance(hz, PlanOutcome):
        return hz
    return band_finish(hz, vehicle=vehicle, settings=settings)
