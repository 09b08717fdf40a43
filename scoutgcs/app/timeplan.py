"""The ``time`` objective's plans: over or around (raised bands) and under overhangs.

:func:`plan_by_time` plans once per candidate and keeps the cheapest in flight time plus the
penalty away from the scouting height (see :mod:`scoutgcs.planning.decide3d`): today's band plan
first (the one to beat, so the answer is never costlier), then each raised band top (climbing over
what it clears), then each cruise altitude under an overhang of a 3D occupancy map, each with the
vehicle's own climb slope and with the slope its climb and descent rates keep pace with.
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
import math
import time
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import numpy as np

from scoutgcs.app.pipeline import (
    Metric,
    PlannedPath,
    PlanOutcome,
    PointLike,
    _point3,
    clearance_metrics,
    make_planner,
    plan_outcome,
    result_metrics,
)
from scoutgcs.config import TIME_FLOOR_REL_TOL, PlannerSettings, VehicleLimits
from scoutgcs.errors import AltitudeInfeasibleError, PlanningError, VerificationError

if TYPE_CHECKING:
    from scoutgcs.maps.base import ObstacleMap

__all__ = ["plan_by_time"]


def plan_by_time(
    m: ObstacleMap,
    start: PointLike,
    target: PointLike,
    *,
    vehicle: VehicleLimits,
    settings: PlannerSettings,
    via: Sequence[Sequence[float]],
) -> PlanOutcome:
    """The cheapest verified plan among the candidates; today's band plan's failure if none."""
    from scoutgcs.planning.decide3d import (
        TimeModel,
        band_levels_m,
        overflown_obstacles,
        rate_matched_vehicle,
        under_levels_m,
    )

    t0 = time.perf_counter()
    model = TimeModel.from_settings(settings)
    vehicles = [vehicle]  # first: tried[0] is today's band plan, the one to beat
    matched = rate_matched_vehicle(vehicle, model)
    if matched is not None:
        vehicles.append(matched)
    # No plan beats flying the straight lines between the stops at cruise speed: once one does
    # that, the rest need not be planned (a straight band plan ends the search at once).
    stops = [_point3(p, "stop", 0.0)[:2] for p in (start, *via, target)]
    floor_s = sum(math.dist(a, b) for a, b in itertools.pairwise(stops)) / model.speed_m_s
    plain = dataclasses.replace(settings, cost="length")
    plans: list[tuple[str, Callable[[], PlanOutcome]]] = []
    for level_m in band_levels_m(m, vehicle, settings):
        level = dataclasses.replace(settings, cost="length", band_top_m=level_m)
        plans += [
            (
                f"band {level_m:g} m, slope {limits.max_climb_slope:.2f}",
                functools.partial(
                    plan_outcome, m, start, target, vehicle=limits, settings=level, via=via
                ),
            )
            for limits in vehicles
        ]
    for cruise_m in under_levels_m(m, vehicle, settings):
        plans += [
            (
                f"under at {cruise_m:g} m, slope {limits.max_climb_slope:.2f}",
                functools.partial(
                    plan_under, m, start, target, cruise_m, vehicle=limits, settings=plain, via=via
                ),
            )
            for limits in vehicles
        ]
    tried: list[tuple[str, PlanOutcome]] = []
    for label, run in plans:
        outcome = run()
        tried.append((label, outcome))
        cost_s = float(outcome.metrics.get("time_cost_s", math.inf))
        if outcome.planned is not None and cost_s <= floor_s * (1.0 + TIME_FLOOR_REL_TOL):
            break
    done = [(label, o) for label, o in tried if o.planned is not None]
    if not done:
        return tried[0][1]
    best_label, best = min(done, key=lambda item: float(item[1].metrics["time_cost_s"]))
    assert best.planned is not None
    band = tried[0][1]
    crossed = overflown_obstacles(m, vehicle, settings, best.planned.path3d.points_m)
    summary = "; ".join(
        f"{label}: " + (f"{float(o.metrics['time_cost_s']):.1f} s" if o.planned else o.status)
        for label, o in tried
    )
    if not crossed:
        why = "no obstacle flown over or under: going around (or nothing in the way) is quickest"
    else:
        names = ", ".join(
            f"{'over' if o.flown_at_m >= o.top_m else 'under'} the obstacle at "
            f"({o.centre_m[0]:.0f}, {o.centre_m[1]:.0f}) m, top {o.top_m:.0f} m, "
            f"flown at {o.flown_at_m:.0f} m"
            for o in crossed
        )
        cost_s = float(best.metrics["time_cost_s"])
        if band.planned is not None:
            base_s = float(band.metrics["time_cost_s"])
            gain_s = base_s - cost_s
            why = (
                f"{names}: cost {cost_s:.1f} s against {base_s:.1f} s around "
                f"({gain_s:.1f} s, {100 * gain_s / base_s:.0f} % less)"
            )
        else:
            why = f"{names}: the band at the scouting height gives no plan ({band.status})"
    metrics = dict(best.metrics)
    metrics.update(
        {
            "cost": "time",
            "chosen": best_label,
            "crossed_count": len(crossed),
            "decision": why,
            "candidates": summary,
            "plan_time_s": time.perf_counter() - t0,
        }
    )
    planned = dataclasses.replace(best.planned, metrics=metrics, settings=settings)
    return dataclasses.replace(best, planned=planned, metrics=metrics)


def plan_under(
    m: ObstacleMap,
    start: PointLike,
    target: PointLike,
    cruise_m: float,
    *,
    vehicle: VehicleLimits,
    settings: PlannerSettings,
    via: Sequence[Sequence[float]],
) -> PlanOutcome:
    """A plan that may pass under overhangs at ``cruise_m`` where the band would fly around.

    Horizontally, a column is closed only when neither the band nor ``cruise_m`` lets the vehicle
    through. Vertically, each sample whose radius disk is all band-passable keeps the altitude
    floors of the band (and the ceiling); a sample that is passable only underneath must fly
    between the ground clearance and ``cruise_m``. The profile nearest the scouting height inside
    those bounds follows in closed form (:func:`~scoutgcs.planning.decide3d.envelope_profile`),
    its slope breakpoints are the waypoints, and the map check has the last word.
    """
    from scoutgcs.planning.altitude import AltitudeProfile, altitude_objective, leg_floors_m
    from scoutgcs.planning.decide3d import (
        breakpoints,
        clear_under_mask,
        default_band_top_m,
        envelope_profile,
        sample_polyline,
    )
    from scoutgcs.planning.geometry import footprint, inflate, inflate_with_clearance
    from scoutgcs.planning.path2d.base import PlanningProblem
    from scoutgcs.planning.verify import verify_path
    from scoutgcs.trajectory import Path3D

    t0 = time.perf_counter()
    h = settings.scout_height_m
    s3 = _point3(start, "start", h)
    t3 = _point3(target, "target", h)
    grid, res, clear_m = m.grid, m.grid.resolution_m, vehicle.vertical_clearance_m
    band_raw = footprint(m, settings.projection, default_band_top_m(vehicle, settings), clear_m)
    under_ok = clear_under_mask(m, cruise_m, clear_m)
    blocked, clearance = inflate_with_clearance(band_raw & ~under_ok, res, vehicle.radius_m)
    problem = PlanningProblem(
        grid,
        blocked,
        clearance,
        s3[:2],
        t3[:2],
        via_m=tuple((float(v[0]), float(v[1])) for v in via),
    )
    metrics: dict[str, Metric] = {"method": settings.method, "projection": settings.projection}
    result = make_planner(settings.method).plan(problem)
    if not result or result.path is None:
        metrics["status"] = result.status.value
        error = PlanningError(f"under at {cruise_m:g} m: {result.message or result.status.value}")
        return PlanOutcome(result.status.value, None, result, error, m, blocked, metrics)
    samples, vertex_idx = sample_polyline(result.path.points_m, settings.sample_spacing_m)
    d = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(samples, axis=0), axis=1))])
    cells = grid.metres2cell(samples)
    by_band = ~inflate(band_raw, res, vehicle.radius_m)[cells[:, 0], cells[:, 1]]
    by_under = ~inflate(~under_ok, res, vehicle.radius_m)[cells[:, 0], cells[:, 1]]
    # Floors of the band plan, from the columns with something beneath the cruise altitude only.
    floors = leg_floors_m(samples, np.where(under_ok, 0.0, m.heightmap_m), grid, vehicle)
    lowest_m = max(clear_m, vehicle.min_alt_m)
    lower = np.where(by_band, floors, np.where(by_under, lowest_m, np.inf))
    upper = np.where(by_band, vehicle.max_alt_m, np.where(by_under, cruise_m, -np.inf))
    # Altitude is linear along each leg, so a leg's bounds hold at both its ends.
    lower[:-1] = np.maximum(lower[:-1], lower[1:].copy())
    lower[1:] = np.maximum(lower[1:], lower[:-1].copy())
    upper[:-1] = np.minimum(upper[:-1], upper[1:].copy())
    upper[1:] = np.minimum(upper[1:], upper[:-1].copy())
    lower[0], upper[0], lower[-1], upper[-1] = s3[2], s3[2], t3[2], t3[2]
    z = envelope_profile(d, lower, upper, h, vehicle.max_climb_slope)

    def failed(status: str, error: PlanningError) -> PlanOutcome:
        metrics["status"] = status
        return PlanOutcome(status, None, result, error, m, blocked, metrics)

    if z is None:
        return failed(
            "altitude_infeasible",
            AltitudeInfeasibleError(f"under at {cruise_m:g} m: the climb limit cannot reach it"),
        )
    kept = breakpoints(d, z, vertex_idx)
    path3d = Path3D(np.column_stack([samples[kept], z[kept]]))
    report = verify_path(path3d, m, vehicle)
    if not report.ok:
        return failed(
            "verification_failed",
            VerificationError(f"under at {cruise_m:g} m fails the map check: {report.failure}"),
        )
    profile = AltitudeProfile(
        samples_xy_m=samples,
        distance_m=d,
        floor_m=np.minimum(lower, z),
        z_m=z,
        ceiling_m=vehicle.max_alt_m,
        height_m=h,
        kept=kept,
        path3d=path3d,
        objective_m2=altitude_objective(z, h),
        rmse_m=float(np.sqrt(np.mean((z - h) ** 2))),
        solve_time_s=0.0,
    )
    metrics.update(
        {
            "status": "ok",
            "length_m": path3d.length_m,
            "horizontal_length_m": path3d.horizontal_length_m,
            "min_clearance_m": report.min_clearance_m,
            "min_height_above_obstacles_m": report.min_height_above_obstacles_m,
            "max_climb_slope": report.max_climb_slope,
            "max_alt_m": report.max_alt_m,
            "altitude_rmse_m": profile.rmse_m,
            "waypoint_count": len(path3d),
            "plan_time_s": time.perf_counter() - t0,
        }
    )
    metrics.update(result_metrics(result, path3d.points_m, settings))
    metrics.update(clearance_metrics(report))
    planned = PlannedPath(
        path3d=path3d,
        path2d=result.path,
        plan=result,
        profile=profile,
        report=report,
        metrics=metrics,
        map=m,
        blocked=blocked,
        start_m=s3,
        target_m=t3,
        via_m=problem.via_m,
        vehicle=vehicle,
        settings=settings,
    )
    return PlanOutcome("ok", planned, result, None, m, blocked, metrics)
