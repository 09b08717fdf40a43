"""A block's sortie as one flight: take-off at the launch spot, the transit out, the survey
planned on the block's own window from its entry point, the transit back, landing.

The result is one :class:`~scoutgcs.app.flightplan.FlightPlan`, so the mission writers and the
flight-time model (:func:`~scoutgcs.app.flightplan.sortie_time`) stay the single source of
truth. The survey was planned on the block's window, whose frame places z = 0 at the window's
ground; the composed plan keeps that frame's east and north but counts z from a base below every
ground the sortie passes over (the mission writers refuse a waypoint below the plan's floor, and
without a map covering the transit that floor is the frame's zero). The composed plan carries no
map: nothing downstream may look up the ground of a point the block's window does not hold.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

import numpy as np

from scoutgcs.app.flightplan import FlightPlan, Home, Sortie, VehicleFlight, sortie_time
from scoutgcs.campaign.transit import Transit
from scoutgcs.config import CAMPAIGN_TRANSIT_TOL_M
from scoutgcs.errors import PlanningError

if TYPE_CHECKING:
    from shapely.geometry.base import BaseGeometry

    from scoutgcs.maps.base import ObstacleMap
    from scoutgcs.mission.geo import GeoOrigin

__all__ = ["compose_sorties", "entry_point", "sortie_plan"]

BASE_BELOW_M = 10.0
"""The composed frame's zero lies this far below the lowest ground of the sortie."""


def entry_point(
    m: ObstacleMap, area: BaseGeometry, launch_m: tuple[float, float], radius_m: float
) -> tuple[float, float]:
    """Where the survey starts: the free cell nearest the launch spot among those within the
    block (or just outside it), with nothing standing within the vehicle radius and clear of the
    window's edge."""
    import math

    import shapely
    from scipy import ndimage

    from scoutgcs.config import CAMPAIGN_WINDOW_MARGIN_M, TASK_EDGE_MARGIN_M
    from scoutgcs.errors import PlanningError

    grid = m.grid
    steps = max(1, math.ceil(radius_m / grid.resolution_m) + 1)
    free = ndimage.binary_erosion(np.asarray(m.heightmap_m) <= 0.0, iterations=steps)
    edge = max(1, math.ceil(TASK_EDGE_MARGIN_M / grid.resolution_m))
    free[:edge, :] = free[-edge:, :] = False
    free[:, :edge] = free[:, -edge:] = False
    cells = np.argwhere(free)
    if not len(cells):
        raise PlanningError("the block's window has no free ground to start the survey from")
    xy = grid.cell2metres(cells)
    near = shapely.contains_xy(area.buffer(CAMPAIGN_WINDOW_MARGIN_M / 4.0), xy[:, 0], xy[:, 1])
    if near.any():
        xy = xy[near]
    d = np.hypot(xy[:, 0] - launch_m[0], xy[:, 1] - launch_m[1])
    k = int(np.argmin(d))
    return float(xy[k, 0]), float(xy[k, 1])


def compose_sorties(
    survey: FlightPlan,
    transit: Transit,
    launch_m: tuple[float, float],
    m: ObstacleMap,
    origin: GeoOrigin,
) -> tuple[list[Sortie], GeoOrigin]:
    """Every survey sortie flown from the launch spot: transit out, the survey, transit back."""
    from scoutgcs.mission.geo import GeoOrigin, enu2geodetic

    lowest_m = min(
        transit.ground_min_amsl_m,
        transit.launch_ground_amsl_m,
        float(np.min(m.ground)) + origin.alt_amsl_m,
    )
    base = lowest_m - BASE_BELOW_M
    plan_origin = GeoOrigin(origin.lat_deg, origin.lon_deg, base)
    shift = origin.alt_amsl_m - base
    home_z = transit.launch_ground_amsl_m - base
    lat, lon, _ = enu2geodetic(np.array([launch_m[0], launch_m[1], home_z]), plan_origin)
    home = Home(
        (launch_m[0], launch_m[1], home_z),
        GeoOrigin(float(lat), float(lon), transit.launch_ground_amsl_m),
    )
    out = np.column_stack([transit.xy_m, transit.z_amsl_m - base])
    model = survey.time_model
    end = survey.mission.end
    composed: list[Sortie] = []
    for s in survey.sorties:
        pts = np.asarray(s.points_m, dtype=np.float64) + np.array([0.0, 0.0, shift])
        # The descent to the survey and the climb back are vertical moves: the transit meets
        # the survey's own first and last points, straight above them.
        there, back = out.copy(), out[::-1].copy()
        for leg, meet in ((there[-1], pts[0]), (back[0], pts[-1])):
            end_xy = meet[:2]
            if float(np.hypot(*(leg[:2] - end_xy))) > CAMPAIGN_TRANSIT_TOL_M:
                raise PlanningError(
                    f"the survey starts or ends {float(np.hypot(*(leg[:2] - end_xy))):.1f} m "
                    "from the transit's entry point"
                )
            leg[:2] = _same_place_xy(end_xy, float(leg[2]), float(meet[2]), plan_origin)
        path = np.vstack([there, pts, back])
        lead = len(out)
        work = (False,) * lead + tuple(s.work_leg) + (False,) * len(out)
        actions = {k + lead: a for k, a in s.actions.items()}
        timing = sortie_time(
            model, path, home, home_z, end=end, hold_s=sum(a.hold_s for a in actions.values())
        )
        metrics = {**s.metrics, "flight_time_s": timing.total_s}
        composed.append(
            dataclasses.replace(
                s,
                home=home,
                points_m=path,
                work_leg=work,
                actions=actions,
                time=timing,
                metrics=metrics,
            )
        )
    return composed, plan_origin


def _same_place_xy(
    xy_m: np.ndarray, z_m: float, z_at_m: float, plan_origin: GeoOrigin
) -> tuple[float, float]:
    """The local x, y at height ``z_m`` straight above (the local vertical, not the frame's
    up axis) the point ``xy_m`` at ``z_at_m``: away from the frame's origin its up axis leans,
    so the same x, y at another height is a few mm off in latitude and longitude, enough to
    round to another 1e-7 degree in the mission file and read as a 89.8 deg descent there."""
    from scoutgcs.mission.geo import enu2geodetic, geodetic2enu

    lat, lon, h = enu2geodetic(np.array([xy_m[0], xy_m[1], z_at_m]), plan_origin)
    above = np.array([xy_m[0], xy_m[1], z_at_m], dtype=np.float64)
    for _ in range(3):  # along the local vertical until the frame's z is z_m (converges at once)
        h = h + (z_m - above[2])
        above = np.asarray(geodetic2enu(lat, lon, h, plan_origin), dtype=np.float64)
    return float(above[0]), float(above[1])


def sortie_plan(
    survey: FlightPlan,
    sorties: list[Sortie],
    plan_origin: GeoOrigin,
    launch_m: tuple[float, float],
) -> FlightPlan:
    """The block's flight plan: one vehicle, its composed sorties in order, no map."""
    from scoutgcs.app.userframe import UserFrame

    height = survey.vehicles[0].scout_height_m if survey.vehicles else 0.0
    return dataclasses.replace(
        survey,
        map=None,
        origin=plan_origin,
        frame=UserFrame(plan_origin=plan_origin),
        vehicles=(VehicleFlight(0, launch_m, height, tuple(sorties)),),
        mission=dataclasses.replace(survey.mission, fence=False),
        launch_spacing_m=None,
    )
