"""Pictures from plans: what each picture shows, prepared from the planned value, for the drawers.

:mod:`scoutgcs.app.render` (a route: map, paths, altitude profile) and
:mod:`scoutgcs.app.render_tasks` (a job's vehicles and sorties over the map) draw plain arrays
and know nothing of planning; this module fills them in. A job's picture is read from its
:class:`~scoutgcs.app.flightplan.FlightPlan` (every sortie's polyline in the plan's one local
frame, the take-off points), so a picture always shows the flight the files fly.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from scoutgcs.config import MissionSettings, PlannerSettings, VehicleLimits
from scoutgcs.trajectory import FloatArray
from scoutgcs.wording import counted

if TYPE_CHECKING:
    import numpy as np
    from numpy.typing import NDArray

    from scoutgcs.app.flightplan import FlightPlan
    from scoutgcs.app.pipeline import PlannedPath, PlanOutcome
    from scoutgcs.app.render import PlanPicture
    from scoutgcs.app.render_tasks import TaskFlightPicture, TaskPicture
    from scoutgcs.maps.base import ObstacleMap

__all__ = [
    "failure_picture",
    "in_map_metres",
    "job_picture",
    "outcome_note",
    "path_picture",
    "plan_picture",
]


def outcome_note(outcome: PlanOutcome) -> str:
    """One short line: how long the verified path is, or where the method gave up."""
    m = outcome.metrics
    if outcome.planned is not None:
        from scoutgcs.app.pipeline import clearance_summary

        waypoints = counted(int(m["waypoint_count"]), "waypoint")
        return f"ok, {float(m['length_m']):.0f} m, {waypoints}, {clearance_summary(m)}"
    plan = outcome.plan
    if plan is not None and plan.path is not None:
        return f"{outcome.status} after {plan.path.length_m:.0f} m (path drawn to where it stopped)"
    return outcome.status


def fence_for_picture(
    obstacle_map: ObstacleMap,
    settings: MissionSettings,
    ceiling_m: float,
    path_enu: FloatArray | None,
) -> tuple[FloatArray | None, tuple[FloatArray, ...]]:
    """The geofence a mission would get, to draw: its boundary (None if it has no fence, or if no
    fence fits: the mission file says why) and its exclusion outlines, in local ENU metres."""
    from scoutgcs.errors import ConfigError
    from scoutgcs.mission.fence import fence_outlines_m

    if not settings.fence:
        return None, ()
    try:
        outlines = fence_outlines_m(
            obstacle_map.heightmap_m, obstacle_map.grid, settings, ceiling_m, path_enu
        )
    except ConfigError:
        return None, ()
    return outlines.boundary_m, outlines.exclusions_m


def plan_picture(
    planned: PlannedPath,
    others: dict[str, PlanOutcome] | None = None,
    title: str = "",
    mission_settings: MissionSettings | None = None,
) -> PlanPicture:
    """The picture of ``planned`` (labelled by its method), with other methods' paths beside it,
    its via points and the geofence its mission gets.

    Another method's path is drawn even when it stalled or collided, so the picture shows why.
    """
    from scoutgcs.app.render import AltitudeProfile, PlanPicture

    method = str(planned.metrics.get("method", "default"))
    paths = {method: planned.path3d.points_m}
    for label, outcome in (others or {}).items():
        if outcome.planned is not None:
            paths[label] = outcome.planned.path3d.points_m
        elif outcome.plan is not None and outcome.plan.path is not None:
            import numpy as np

            xy = outcome.plan.path.points_m
            paths[label] = np.column_stack([xy, np.full(len(xy), planned.start_m[2])])
    prof = planned.profile
    boundary, exclusions = fence_for_picture(
        planned.map,
        mission_settings or MissionSettings(),
        float(prof.ceiling_m),
        planned.path3d.points_m,
    )
    return PlanPicture(
        grid=planned.map.grid,
        heightmap_m=planned.map.heightmap_m,
        inflated=planned.blocked,
        paths=paths,
        start_m=planned.start_m,
        target_m=planned.target_m,
        profile=AltitudeProfile(
            prof.distance_m,
            prof.floor_m,
            float(prof.ceiling_m),
            float(prof.height_m),
            **_terrain_profile(planned.map, prof.samples_xy_m, planned.vehicle),
        ),
        title=title,
        ground_m=planned.map.ground if planned.map.has_terrain else None,
        via_m=planned.via_m,
        fence_boundary_m=boundary,
        fence_exclusions_m=exclusions,
    )


def path_picture(
    obstacle_map: ObstacleMap,
    blocked: NDArray[np.bool_] | None,
    paths: dict[str, FloatArray],
    ends_m: tuple[tuple[float, float, float], tuple[float, float, float]],
    vehicle: VehicleLimits,
    settings: PlannerSettings,
    title: str = "",
    notes: dict[str, str] | None = None,
    via_m: tuple[tuple[float, float], ...] = (),
) -> PlanPicture:
    """The picture of ``paths`` (N x 3 ENU each) over a map, with the floor along the first one
    and the geofence a mission would get (default mission settings).

    For paths that did not come out of the pipeline whole: a path file, a failed plan.
    """
    from scoutgcs.app.render import AltitudeProfile, PlanPicture
    from scoutgcs.planning.altitude import leg_floors_m
    from scoutgcs.trajectory import cumulative_distance_m, resample_polyline

    first = next(iter(paths.values()))
    samples = resample_polyline(first[:, :2], settings.sample_spacing_m)
    m = obstacle_map
    boundary, exclusions = fence_for_picture(m, MissionSettings(), vehicle.max_alt_m, None)
    return PlanPicture(
        grid=m.grid,
        heightmap_m=m.heightmap_m,
        inflated=blocked,
        paths=paths,
        start_m=ends_m[0],
        target_m=ends_m[1],
        profile=AltitudeProfile(
            cumulative_distance_m(samples),
            leg_floors_m(
                samples, m.heightmap_m, m.grid, vehicle, m.ground if m.has_terrain else None
            ),
            vehicle.max_alt_m,
            settings.scout_height_m,
            **_terrain_profile(m, samples, vehicle),
        ),
        title=title,
        notes=dict(notes or {}),
        ground_m=m.ground if m.has_terrain else None,
        via_m=via_m,
        fence_boundary_m=boundary,
        fence_exclusions_m=exclusions,
    )


def failure_picture(outcome: PlanOutcome) -> PlanPicture | None:
    """The picture of a failed plan's partial path (the seed method's walk up to where it stopped),
    or None when planning never drew a path (bad endpoints, unreachable)."""
    import numpy as np

    plan = outcome.plan
    if plan is None or plan.path is None or outcome.start_m is None or outcome.target_m is None:
        return None
    vehicle, settings = outcome.vehicle, outcome.settings
    assert vehicle is not None and settings is not None
    xy = plan.path.points_m
    method = str(outcome.metrics.get("method", settings.method))
    return path_picture(
        outcome.map,
        outcome.blocked,
        {method: np.column_stack([xy, np.full(len(xy), outcome.start_m[2])])},
        (outcome.start_m, outcome.target_m),
        vehicle,
        settings,
        title=f"{method} method: {outcome.status} (path drawn to where it stopped)",
        notes={method: outcome_note(outcome)},
    )


def _terrain_profile(
    m: ObstacleMap, samples_xy_m: FloatArray, vehicle: VehicleLimits
) -> dict[str, FloatArray]:
    """Ground, obstacle tops and the ceiling above ground along profile samples (terrain maps
    only: an empty dict over flat ground)."""
    import numpy as np

    from scoutgcs.planning.altitude import leg_ceilings_m

    if not m.has_terrain:
        return {}
    cells = m.grid.metres2cell(samples_xy_m)
    ix = np.clip(cells[:, 0], 0, m.shape[0] - 1)
    iy = np.clip(cells[:, 1], 0, m.shape[1] - 1)
    ground = np.asarray(m.ground[ix, iy], dtype=np.float64)
    tops = m.heightmap_m[ix, iy]
    return {
        "ground_m": ground,
        "obstacle_top_m": ground + np.where(np.isfinite(tops), tops, 0.0),
        "ceiling_profile_m": leg_ceilings_m(samples_xy_m, m.ground, m.grid, vehicle),
    }


def _flight_pictures(plan: FlightPlan) -> tuple[TaskFlightPicture, ...]:
    import numpy as np

    from scoutgcs.app.render_tasks import TaskFlightPicture

    return tuple(
        TaskFlightPicture(
            plan.label(s),
            s.points_m,
            s.work_leg,
            np.asarray([plan.sites_m[i] for i in s.sites]) if s.sites else None,
            tuple(str(i + 1) for i in s.sites),
        )
        for s in plan.sorties
    )


def job_picture(
    plan: FlightPlan,
    too_tall: NDArray[np.bool_] | None,
    title: str = "",
    *,
    area_m: FloatArray | None = None,
    cells_m: tuple[FloatArray, ...] = (),
    coverage_m: tuple[FloatArray, ...] = (),
    notes: dict[str, str] | None = None,
) -> TaskPicture:
    """The picture of a job's plan: every sortie from its own take-off point, over the map."""
    import numpy as np

    from scoutgcs.app.render_tasks import TaskPicture

    assert plan.map is not None
    return TaskPicture(
        grid=plan.map.grid,
        heightmap_m=plan.map.heightmap_m,
        too_tall=None if too_tall is None else np.asarray(too_tall, dtype=bool),
        flights=_flight_pictures(plan),
        launches_m=tuple(v.launch_m for v in plan.vehicles),
        area_m=area_m,
        cells_m=cells_m,
        coverage_m=coverage_m,
        title=title,
        notes=dict(notes or {}),
        ground_m=plan.map.ground if plan.map.has_terrain else None,
    )


def in_map_metres(pic: PlanPicture, offset_m: tuple[float, float]) -> PlanPicture:
    """``pic`` moved by ``offset_m`` (the plan frame's origin in the map's own metres), so a
    route framed at home is drawn on the axes the user's local metres and a survey use."""
    import dataclasses

    import numpy as np

    dx, dy = offset_m
    if dx == 0.0 and dy == 0.0:
        return pic
    shift3, shift2 = np.array([dx, dy, 0.0]), np.array([dx, dy])

    def moved(p: tuple[float, float, float]) -> tuple[float, float, float]:
        return (p[0] + dx, p[1] + dy, p[2])

    grid = dataclasses.replace(
        pic.grid, origin_m=(pic.grid.origin_m[0] + dx, pic.grid.origin_m[1] + dy)
    )
    return dataclasses.replace(
        pic,
        grid=grid,
        paths={k: np.asarray(v) + shift3 for k, v in pic.paths.items()},
        start_m=moved(pic.start_m),
        target_m=moved(pic.target_m),
        via_m=tuple((x + dx, y + dy) for x, y in pic.via_m),
        fence_boundary_m=None
        if pic.fence_boundary_m is None
        else np.asarray(pic.fence_boundary_m) + shift2,
        fence_exclusions_m=tuple(np.asarray(r) + shift2 for r in pic.fence_exclusions_m),
    )
