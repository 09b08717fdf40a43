"""The planning pipeline's entry: the map and the points resolved, then the objective's plan.

:func:`plan_outcome` loads (or routes, for georeferenced sources) the map, then hands it to the
objective the settings name: the band plan (:mod:`scoutgcs.app.bandplan`: map -> footprint ->
inflate -> 2D plan -> altitude QP -> verify) for ``length``, the cheapest of several band plans
(:mod:`scoutgcs.app.timeplan`) for ``time``. It returns what happened as a value, including the
partial path of a seed run that stalled or collided (for benchmarks and pictures).
:func:`plan_path` is the API edge: it raises the typed error for any outcome short of a verified
path. Writing the results is :mod:`scoutgcs.app.outputs`' job.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from scoutgcs.app.bandplan import (
    CLEARANCE_KEYS,
    Metric,
    PlannedPath,
    PlanOutcome,
    PointLike,
    blocked_footprint,
    clearance_metrics,
    clearance_summary,
    make_planner,
    plan_band,
    planning_problem,
)
from scoutgcs.app.timeplan import plan_by_time
from scoutgcs.config import PlannerSettings, VehicleLimits

if TYPE_CHECKING:
    from scoutgcs.maps.base import ObstacleMap

__all__ = [
    "CLEARANCE_KEYS",
    "Metric",
    "PlanOutcome",
    "PlannedPath",
    "TerrainOptions",
    "blocked_footprint",
    "clearance_metrics",
    "clearance_summary",
    "make_planner",
    "plan_outcome",
    "plan_path",
    "planning_problem",
]


@dataclass(frozen=True)
class TerrainOptions:
    """How a plan meets real terrain: point coordinates, a ground model, roofs at the ends."""

    coords: str = "local"
    """``local`` (metres east/north of the map origin) or ``wgs84`` (LAT,LON degrees)."""
    ground: str | Path | None = None
    """A bare-earth DTM GeoTIFF for a DSM map (obstacles = DSM - DTM)."""
    area: tuple[tuple[float, float], ...] = ()
    """Corners of the area to read (in ``coords``); default: around the endpoints."""
    start_on_roof: bool = False
    target_on_roof: bool = False


def _georeferenced(source: str | Path) -> bool:
    from scoutgcs.geodata import is_georeferenced

    return is_georeferenced(source)


def plan_outcome(
    map_or_source: ObstacleMap | str | Path,
    start: PointLike,
    target: PointLike,
    *,
    vehicle: VehicleLimits,
    settings: PlannerSettings,
    via: Sequence[Sequence[float]] = (),
    map_resolution_m: float | None = None,
    terrain: TerrainOptions | None = None,
) -> PlanOutcome:
    """Run every stage and report the outcome as a value (errors in bad input still raise).

    ``terrain`` says how points are given (local metres or WGS84), which ground model to use and
    whether the start or target may be a roof. Heights given (Z, the scouting height) are above
    the ground beneath; over a flat map that ground is z = 0.
    """

    from scoutgcs.app.georoute import route_map
    from scoutgcs.app.scenario import validate_settings
    from scoutgcs.maps import load_map
    from scoutgcs.maps.base import ObstacleMap
    from scoutgcs.wording import local_position_text, positions_shown_by

    validate_settings(vehicle, settings, "settings")
    t0 = time.perf_counter()
    opts = terrain or TerrainOptions()
    from scoutgcs.maps.registry import check_map_source

    for source in (map_or_source, opts.ground):  # before any loader, georeferenced or not
        if source is not None and not isinstance(source, ObstacleMap):
            check_map_source(source)
    # Messages show local metres as given, unless the map places the points.
    show: Callable[[float, float], str] = local_position_text
    if (
        opts.coords == "local"
        and opts.ground is None
        and not opts.area
        and (isinstance(map_or_source, ObstacleMap) or not _georeferenced(map_or_source))
    ):
        m = (
            map_or_source
            if isinstance(map_or_source, ObstacleMap)
            else load_map(map_or_source, resolution_m=map_resolution_m)
        )
    else:
        routed = route_map(
            map_or_source,
            start,
            target,
            via,
            coords=opts.coords,
            ground=opts.ground,
            area=opts.area,
            resolution_m=map_resolution_m,
        )
        m, start, target, via = routed.map, routed.start, routed.target, routed.via
        show = routed.show
    from scoutgcs.planning.decide3d import TimeModel

    TimeModel.from_settings(settings)  # the cost settings are checked whichever cost is used
    roofs = (opts.start_on_roof, opts.target_on_roof)
    objective = plan_by_time if settings.cost == "time" else plan_band
    with positions_shown_by(show):  # messages quote positions as the user typed them
        outcome = objective(
            m, start, target, vehicle=vehicle, settings=settings, via=via, roofs=roofs
        )
    outcome.metrics["plan_time_s"] = time.perf_counter() - t0  # map load included
    return outcome


def plan_path(
    map_or_source: ObstacleMap | str | Path,
    start: PointLike,
    target: PointLike,
    *,
    vehicle: VehicleLimits | None = None,
    settings: PlannerSettings | None = None,
    via: Sequence[Sequence[float]] = (),
    map_resolution_m: float | None = None,
    terrain: TerrainOptions | None = None,
) -> PlannedPath:
    """Plan a verified 3D path from ``start`` to ``target`` (z defaults to the scouting height).

    Raises InvalidEndpointError (start/target outside the map or in an inflated obstacle),
    UnreachableError, PlanningError (the seed method stalled or collided),
    AltitudeInfeasibleError or VerificationError; :func:`plan_outcome` returns these as values.
    """
    outcome = plan_outcome(
        map_or_source,
        start,
        target,
        vehicle=vehicle or VehicleLimits(),
        settings=settings or PlannerSettings(),
        via=via,
        map_resolution_m=map_resolution_m,
        terrain=terrain,
    )
    if outcome.error is not None:
        raise outcome.error
    assert outcome.planned is not None
    return outcome.planned
