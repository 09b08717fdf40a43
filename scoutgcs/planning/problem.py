"""The 2D planning query from a map and settings: the footprint the band projects, its inflation
by the vehicle radius, the clearance field, and the planner that solves it.

Every caller that plans on a map shares these: the band plan and the time objective's candidates
(:mod:`scoutgcs.app`), and the tasks that join many legs and check the whole flight once
(:mod:`scoutgcs.tasks`). Pure planning: no MAVLink, no files.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

from scoutgcs.config import PlannerSettings, VehicleLimits

if TYPE_CHECKING:
    import numpy as np
    from numpy.typing import NDArray

    from scoutgcs.maps.base import ObstacleMap
    from scoutgcs.planning.path2d.base import Planner2D, PlanningProblem

__all__ = ["blocked_footprint", "footprint_stages", "make_planner", "planning_problem"]


def make_planner(name: str) -> Planner2D:
    """The 2D planner called ``name`` (``default`` or ``seed``)."""
    if name == "default":
        from scoutgcs.planning.path2d.default import DefaultPlanner

        return DefaultPlanner()
    if name == "seed":
        from scoutgcs.planning.path2d.seed import SeedPlanner

        return SeedPlanner()
    from scoutgcs.errors import ConfigError

    raise ConfigError(f"planner method {name!r} is not one of default, seed")


def blocked_footprint(
    m: ObstacleMap, vehicle: VehicleLimits, settings: PlannerSettings
) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
    """The columns the planner must fly around, before and after inflation by the radius."""
    raw, blocked, _ = footprint_stages(m, vehicle, settings)
    return raw, blocked


def planning_problem(
    m: ObstacleMap,
    start_m: Sequence[float],
    target_m: Sequence[float],
    vehicle: VehicleLimits,
    settings: PlannerSettings,
) -> PlanningProblem:
    """The 2D query the planner of ``settings.method`` solves between two points (for tasks that
    join many legs and check the whole flight once, instead of one pipeline run per leg)."""
    from scoutgcs.planning.path2d.base import PlanningProblem

    _, blocked, clearance_m = footprint_stages(m, vehicle, settings)
    return PlanningProblem(
        m.grid,
        blocked,
        clearance_m,
        (float(start_m[0]), float(start_m[1])),
        (float(target_m[0]), float(target_m[1])),
        clearance_weight=settings.clearance_weight,
    )


def footprint_stages(
    m: ObstacleMap, vehicle: VehicleLimits, settings: PlannerSettings
) -> tuple[NDArray[np.bool_], NDArray[np.bool_], NDArray[np.float64]]:
    """Raw footprint, inflated footprint and the clearance field, from one distance computation.

    Only a clearance preference reads the field far from obstacles; otherwise it is capped at the
    radius (a lower bound, exact inside the inflated cells that endpoint messages quote), which
    costs a few mask passes instead of a map-wide distance transform.
    """
    from scoutgcs.planning.geometry import footprint, inflate_with_clearance

    # The band reaches the scouting height, or the ceiling if that is lower: anything taller must be
    # flown around.
    band_top_m = min(settings.scout_height_m, vehicle.max_alt_m)
    if settings.band_top_m is not None:  # the time objective's raised bands
        band_top_m = settings.band_top_m
    raw = footprint(m, settings.projection, band_top_m, vehicle.vertical_clearance_m)
    cap_m = math.inf if settings.clearance_weight > 0 else vehicle.radius_m
    blocked, clearance_m = inflate_with_clearance(raw, m.grid.resolution_m, vehicle.radius_m, cap_m)
    return raw, blocked, clearance_m
