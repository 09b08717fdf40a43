"""The ``time`` objective's plans: over or around (raised bands) and under overhangs.

:func:`plan_by_time` keeps the cheapest of several candidate plans in flight time plus the
penalty away from the scouting height (see :mod:`scoutgcs.planning.decide3d`): today's band plan
first (the one to beat, so the answer is never costlier), then each raised band top (climbing over
what it clears), then each cruise altitude under an overhang of a 3D occupancy map, each with the
vehicle's own climb slope and with the slope its climb and descent rates keep pace with.

Most candidates cannot win, and planning them is what made this objective slow, so it is a
branch and bound. A raised band counts only if its path flies over something the band below it
flies around, and a pass underneath only if it goes under something: either must then climb to
that obstacle's top (or dip under the overhang) and back, which with the straight-line time gives
a lower bound on its cost (:func:`~scoutgcs.planning.decide3d.cost_floor_s`). Candidates are
planned cheapest bound first, and one whose bound reaches the best cost so far is skipped; the
two vehicles of one band top share its 2D path (only the altitude differs).
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from scoutgcs.app.bandplan import (
    Horizontal,
    Metric,
    PlanOutcome,
    PointLike,
    band_finish,
    band_horizontal,
    clearance_metrics,
    make_planner,
    point3,
    result_metrics,
    verified_outcome,
)
from scoutgcs.config import (
    QP_CONSTRAINT_TOL_M,
    TIME_BOUND_REL_TOL,
    TIME_OBJECTIVE_GAP,
    PlannerSettings,
    VehicleLimits,
)
from scoutgcs.deadline import check_deadline
from scoutgcs.errors import AltitudeInfeasibleError, PlanningError, VerificationError
from scoutgcs.planning.decide3d import (
    TimeModel,
    band_levels_m,
    cost_floor_s,
    lowest_need_m,
    overflown_obstacles,
    raised_needs_m,
    rate_matched_vehicle,
    under_levels_m,
)

if TYPE_CHECKING:
    from scoutgcs.maps.base import ObstacleMap

__all__ = ["Candidate", "Tried", "plan_by_time", "search_candidates"]

SLOPE_SLACK = 1e-3
"""Share by which a verified path's climb slope is taken to exceed the limit in the bounds."""
NOTHING_NEW = "nothing_new"
"""Status of a candidate whose path crosses nothing the band below it flies around: it adds
nothing a lower candidate does not have, so it is not counted (and its bound would not hold)."""


@dataclass(frozen=True)
class Candidate:
    """One plan the time objective may try: a band top or a cruise altitude, and a vehicle."""

    label: str
    level_m: float
    """The band top, or the cruise altitude under the overhangs."""
    under: bool
    vehicle: VehicleLimits
    needs_m: float | None
    """A raised band counts only if its path meets a floor this high (the lowest top plus
    clearance that the band below it flies around); None for the band at the scouting height."""
    below_m: float
    """The band top below this one (for the message when it crosses nothing new)."""
    peak: tuple[float | None, float | None]
    """What a counted plan must reach, altitude over (or under) which it flies, for its bound."""
    bound_s: float


@dataclass(frozen=True)
class Tried:
    """A candidate's fate: its plan's outcome (None: skipped) and the cost bound it had then."""

    candidate: Candidate
    outcome: PlanOutcome | None
    bound_s: float


def plan_by_time(
    m: ObstacleMap,
    start: PointLike,
    target: PointLike,
    *,
    vehicle: VehicleLimits,
    settings: PlannerSettings,
    via: Sequence[Sequence[float]] = (),
    roofs: tuple[bool, bool] = (False, False),
    prune: bool = True,
) -> PlanOutcome:
    """The cheapest verified plan among the candidates; today's band plan's failure if none.

    ``prune=False`` plans every candidate (what the tests hold the pruned search to).
    """
    t0 = time.perf_counter()
    tried = search_candidates(
        m, start, target, vehicle=vehicle, settings=settings, via=via, roofs=roofs, prune=prune
    )
    return _chosen(m, vehicle, settings, tried, t0)


def search_candidates(
    m: ObstacleMap,
    start: PointLike,
    target: PointLike,
    *,
    vehicle: VehicleLimits,
    settings: PlannerSettings,
    via: Sequence[Sequence[float]] = (),
    roofs: tuple[bool, bool] = (False, False),
    prune: bool = True,
) -> list[Tried]:
    """Every candidate in the order tried (the band plan at the scouting height first), each
    planned, or skipped because its bound reached the best cost so far (only with ``prune``)."""
    model = TimeModel.from_settings(settings)
    # Over terrain the objective's altitudes are local z, not heights above the ground, so its
    # cost cannot tell a climb over a roof from the ground's own rise, nor bound a candidate:
    # there the band plan is the only candidate (as --cost length plans it).
    alone = m.has_terrain
    vehicles = [vehicle]  # first: the first candidate is today's band plan, the one to beat
    matched = rate_matched_vehicle(vehicle, model)
    if matched is not None and not alone:
        vehicles.append(matched)
    h = settings.scout_height_m
    ends = (point3(start, "start", h), point3(target, "target", h))
    stops = [point3(p, "stop", 0.0)[:2] for p in (start, *via, target)]
    straight_m = sum(math.dist(a, b) for a, b in itertools.pairwise(stops))
    ends_z = (ends[0][2], ends[1][2])

    def bound(
        horizontal_m: float, limits: VehicleLimits, peak: tuple[float | None, float | None]
    ) -> float:
        over_m, under_m = peak
        # The map check lets a slope through a hair over the limit: a little slack keeps it a bound.
        slope = limits.max_climb_slope * (1.0 + SLOPE_SLACK)
        return cost_floor_s(horizontal_m, ends_z, model, slope, over_m=over_m, under_m=under_m)

    base_m = min(h, vehicle.max_alt_m)
    cands: list[Candidate] = []
    # The prism projection blocks every column whatever the band top: no band to raise.
    raise_band = settings.projection == "band" and not alone
    needs = raised_needs_m(m, vehicle, settings) if raise_band else np.zeros(0)
    levels = band_levels_m(m, vehicle, settings, needs)
    for below_m, level_m in zip([-math.inf, *levels], levels, strict=False):
        needs_m = None if level_m == levels[0] else lowest_need_m(needs, below_m, level_m)
        if level_m != levels[0] and needs_m is None:
            continue  # clears nothing the band below it flies around
        # A counted plan meets that floor; its altitude stays within the QP's and the
        # simplification's tolerances above it.
        slack_m = settings.altitude_tolerance_m + QP_CONSTRAINT_TOL_M
        peak = (None if needs_m is None else needs_m - slack_m, None)
        cands += [
            Candidate(
                f"band {level_m:g} m, slope {limits.max_climb_slope:.2f}",
                level_m,
                False,
                limits,
                needs_m,
                below_m,
                peak,
                bound(straight_m, limits, peak),
            )
            for limits in vehicles
        ]
    for cruise_m in [] if alone else under_levels_m(m, vehicle, settings):
        cands += [
            Candidate(
                f"under at {cruise_m:g} m, slope {limits.max_climb_slope:.2f}",
                cruise_m,
                True,
                limits,
                None,
                base_m,
                (None, cruise_m + QP_CONSTRAINT_TOL_M),
                bound(straight_m, limits, (None, cruise_m + QP_CONSTRAINT_TOL_M)),
            )
            for limits in vehicles
        ]
    order = [cands[0], *sorted(cands[1:], key=lambda c: c.bound_s)]
    horizontals: dict[tuple[bool, float], Horizontal | PlanOutcome] = {}
    tried: list[Tried] = []
    best_s = math.inf
    for cand in order:
        check_deadline("planning the flight-time candidates")
        key = (cand.under, cand.level_m)
        floor_s = cand.bound_s
        known = horizontals.get(key)
        if isinstance(known, Horizontal):  # its 2D path is planned: its length bounds better
            floor_s = max(floor_s, bound(known.length_m, cand.vehicle, cand.peak))
        if prune and floor_s >= best_s * (1.0 - TIME_BOUND_REL_TOL - TIME_OBJECTIVE_GAP):
            tried.append(Tried(cand, None, floor_s))
            continue
        if key not in horizontals:
            if cand.under:
                horizontals[key] = _under_horizontal(m, ends, cand.level_m, vehicle, settings, via)
            else:
                level = dataclasses.replace(settings, cost="length", band_top_m=cand.level_m)
                horizontals[key] = band_horizontal(
                    m, start, target, vehicle=vehicle, settings=level, via=via, roofs=roofs
                )
        outcome = _finish(horizontals[key], cand, settings)
        tried.append(Tried(cand, outcome, floor_s))
        if outcome.planned is not None:
            best_s = min(best_s, float(outcome.metrics["time_cost_s"]))
    return tried


def _finish(
    hz: Horizontal | PlanOutcome, cand: Candidate, settings: PlannerSettings
) -> PlanOutcome:
    """The candidate's plan along its 2D path; NOTHING_NEW when it crosses nothing new."""
    if isinstance(hz, PlanOutcome):  # the 2D stage failed: every vehicle shares that answer
        return hz
    if cand.under:
        return _under_finish(hz, cand.level_m, cand.vehicle, settings)
    level = dataclasses.replace(settings, cost="length", band_top_m=cand.level_m)
    outcome = band_finish(hz, vehicle=cand.vehicle, settings=level)
    if outcome.planned is None or cand.needs_m is None:
        return outcome
    floors = outcome.planned.profile.floor_m
    if float(np.max(floors)) >= cand.needs_m:
        return outcome
    below = f"band {cand.below_m:g} m"
    message = f"band {cand.level_m:g} m flies over nothing that {below} flies around"
    return dataclasses.replace(
        outcome, status=NOTHING_NEW, planned=None, error=PlanningError(message)
    )


def _chosen(
    m: ObstacleMap,
    vehicle: VehicleLimits,
    settings: PlannerSettings,
    tried: list[Tried],
    t0: float,
) -> PlanOutcome:
    """The cheapest plan tried, with the decision and every candidate's fate in its metrics."""
    done = [(t.candidate, t.outcome) for t in tried if t.outcome and t.outcome.planned]
    first = tried[0].outcome
    assert first is not None  # the band plan at the scouting height is never skipped
    if not done:
        return first
    best_cand, best = min(done, key=lambda item: float(item[1].metrics["time_cost_s"]))
    assert best.planned is not None

    def fate(t: Tried) -> str:
        if t.outcome is None:
            return f"{t.candidate.label}: skipped (at least {t.bound_s:.1f} s)"
        return f"{t.candidate.label}: " + (
            f"{float(t.outcome.metrics['time_cost_s']):.1f} s"
            if t.outcome.planned
            else t.outcome.status
        )

    summary = "; ".join(fate(t) for t in tried)
    # The band at the scouting height flies around everything its footprint holds: nothing to list.
    at_base = not best_cand.under and best_cand.needs_m is None
    crossed = (
        [] if at_base else overflown_obstacles(m, vehicle, settings, best.planned.path3d.points_m)
    )
    if m.has_terrain:
        why = "over terrain the band plan is the only candidate (heights follow the ground)"
    elif not crossed:
        why = (
            "the band plan is quickest: "
            "no obstacle taller than the band is worth flying over or under"
        )
    else:
        names = ", ".join(
            f"{'over' if o.flown_at_m >= o.top_m else 'under'} the obstacle at "
            f"({o.centre_m[0]:.0f}, {o.centre_m[1]:.0f}) m, top {o.top_m:.0f} m, "
            f"flown at {o.flown_at_m:.0f} m"
            for o in crossed
        )
        cost_s = float(best.metrics["time_cost_s"])
        if first.planned is not None:
            base_s = float(first.metrics["time_cost_s"])
            gain_s = base_s - cost_s
            why = (
                f"{names}: cost {cost_s:.1f} s against {base_s:.1f} s around "
                f"({gain_s:.1f} s, {100 * gain_s / base_s:.0f} % less)"
            )
        else:
            why = f"{names}: the band at the scouting height gives no plan ({first.status})"
    elapsed_s = time.perf_counter() - t0
    metrics = dict(best.metrics)
    metrics.update(
        {
            "cost": "time",
            "chosen": best_cand.label,
            "crossed_count": len(crossed),
            "decision": why,
            "candidates": summary,
            "candidates_planned": sum(1 for t in tried if t.outcome is not None),
            "candidates_skipped": sum(1 for t in tried if t.outcome is None),
            "plan_time_s": elapsed_s,
            "pipeline_time_s": elapsed_s,
        }
    )
    planned = dataclasses.replace(best.planned, metrics=metrics, settings=settings)
    return dataclasses.replace(best, planned=planned, metrics=metrics, settings=settings)


def _under_horizontal(
    m: ObstacleMap,
    ends: tuple[tuple[float, float, float], tuple[float, float, float]],
    cruise_m: float,
    vehicle: VehicleLimits,
    settings: PlannerSettings,
    via: Sequence[Sequence[float]],
) -> Horizontal | PlanOutcome:
    """The 2D path of a pass under overhangs at ``cruise_m`` where the band would fly around.

    Horizontally, a column is closed only when neither the band nor ``cruise_m`` lets the vehicle
    through (both vehicles of this cruise altitude share the path: only the radius counts).
    """
    from scoutgcs.planning.decide3d import clear_under_mask, default_band_top_m
    from scoutgcs.planning.geometry import footprint, inflate_with_clearance
    from scoutgcs.planning.path2d.base import PlanningProblem

    t0 = time.perf_counter()
    s3, t3 = ends
    clear_m = vehicle.vertical_clearance_m
    band_raw = footprint(m, settings.projection, default_band_top_m(vehicle, settings), clear_m)
    under_ok = clear_under_mask(m, cruise_m, clear_m)
    blocked, clearance = inflate_with_clearance(
        band_raw & ~under_ok, m.grid.resolution_m, vehicle.radius_m
    )
    problem = PlanningProblem(
        m.grid,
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
    t1 = time.perf_counter()
    return Horizontal(m, blocked, result, s3, t3, problem.via_m, metrics, t0, t0, t1)


def _under_finish(
    hz: Horizontal,
    cruise_m: float,
    vehicle: VehicleLimits,
    settings: PlannerSettings,
) -> PlanOutcome:
    """The altitude of a pass under overhangs along its 2D path, then the map check.

    Each sample whose radius disk is all band-passable keeps the altitude floors of the band (and
    the ceiling); a sample that is passable only underneath must fly between the ground clearance
    and ``cruise_m``. The profile nearest the scouting height inside those bounds follows in
    closed form (:func:`~scoutgcs.planning.decide3d.envelope_profile`), its slope breakpoints are
    the waypoints, and the map check has the last word. A path that passes under nothing is
    NOTHING_NEW (the band plan has it already).
    """
    from scoutgcs.planning.altitude import AltitudeProfile, altitude_objective, leg_floors_m
    from scoutgcs.planning.decide3d import (
        breakpoints,
        clear_under_mask,
        default_band_top_m,
        envelope_profile,
        sample_polyline,
    )
    from scoutgcs.planning.geometry import footprint, inflate
    from scoutgcs.planning.verify import verify_path
    from scoutgcs.trajectory import Path3D

    t0 = time.perf_counter()
    m, result, s3, t3 = hz.map, hz.plan, hz.start_m, hz.target_m
    assert result.path is not None
    h = settings.scout_height_m
    grid, res, clear_m = m.grid, m.grid.resolution_m, vehicle.vertical_clearance_m
    metrics = dict(hz.metrics)
    band_raw = footprint(m, settings.projection, default_band_top_m(vehicle, settings), clear_m)
    under_ok = clear_under_mask(m, cruise_m, clear_m)
    samples, vertex_idx = sample_polyline(result.path.points_m, settings.sample_spacing_m)
    d = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(samples, axis=0), axis=1))])
    cells = grid.metres2cell(samples)
    by_band = ~inflate(band_raw, res, vehicle.radius_m)[cells[:, 0], cells[:, 1]]
    by_under = ~inflate(~under_ok, res, vehicle.radius_m)[cells[:, 0], cells[:, 1]]

    def failed(status: str, error: PlanningError) -> PlanOutcome:
        metrics["status"] = status
        return PlanOutcome(status, None, result, error, m, hz.blocked, metrics)

    # Floors of the band plan, from the columns with something beneath the cruise altitude only.
    floors = leg_floors_m(
        samples,
        np.where(under_ok, 0.0, m.heightmap_m),
        grid,
        vehicle,
        min_agl_m=vehicle.min_agl_floor_m(h),
    )
    lowest_m = max(clear_m, vehicle.min_alt_m, vehicle.min_agl_floor_m(h))
    lower = np.where(by_band, floors, np.where(by_under, lowest_m, np.inf))
    upper = np.where(by_band, vehicle.max_alt_m, np.where(by_under, cruise_m, -np.inf))
    # Altitude is linear along each leg, so a leg's bounds hold at both its ends.
    lower[:-1] = np.maximum(lower[:-1], lower[1:].copy())
    lower[1:] = np.maximum(lower[1:], lower[:-1].copy())
    upper[:-1] = np.minimum(upper[:-1], upper[1:].copy())
    upper[1:] = np.minimum(upper[1:], upper[:-1].copy())
    if not bool((upper[1:-1] <= cruise_m).any()):
        return failed(NOTHING_NEW, PlanningError(f"under at {cruise_m:g} m passes under nothing"))
    lower[0], upper[0], lower[-1], upper[-1] = s3[2], s3[2], t3[2], t3[2]
    z = envelope_profile(d, lower, upper, h, vehicle.max_climb_slope)
    if z is None:
        return failed(
            "altitude_infeasible",
            AltitudeInfeasibleError(f"under at {cruise_m:g} m: the climb limit cannot reach it"),
        )
    kept = breakpoints(d, z, vertex_idx)
    path3d = Path3D(np.column_stack([samples[kept], z[kept]]))
    report = verify_path(path3d, m, vehicle, min_agl_m=vehicle.min_agl_floor_m(h))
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
            "plan_time_s": hz.planned_s - hz.started_s + time.perf_counter() - t0,
        }
    )
    metrics.update(result_metrics(result, path3d.points_m, settings))
    metrics.update(clearance_metrics(report))
    return verified_outcome(hz, profile, report, metrics, vehicle=vehicle, settings=settings)
