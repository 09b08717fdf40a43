"""A route job: one verified path from start to target, as a flight plan of one sortie.

The path comes from :mod:`scoutgcs.app.pipeline`; here it becomes the same
:class:`~scoutgcs.app.flightplan.FlightPlan` every job produces: home on the ground at the start
(on the roof when the start is one), the flown polyline, no vertex actions (the mission's camera
setting triggers along the whole route), and the sortie's time under the flight-time model.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from scoutgcs.app.flightplan import (
    FlightPlan,
    Sortie,
    VehicleFlight,
    home_at,
    sortie_time,
    time_model_for,
)
from scoutgcs.app.userframe import UserFrame
from scoutgcs.config import ROOF_MIN_HEIGHT_M, MissionSettings

if TYPE_CHECKING:
    from scoutgcs.app.outputs import Drawer, PlanWriteResult
    from scoutgcs.app.pipeline import PlannedPath
    from scoutgcs.mission.geo import GeoOrigin
    from scoutgcs.mission.items import Mission

__all__ = ["mission_for_plan", "route_flight_plan", "write_plan_outputs"]


def route_flight_plan(
    planned: PlannedPath,
    origin: GeoOrigin | None,
    mission: MissionSettings,
    frame: UserFrame | None = None,
) -> FlightPlan:
    """The flight plan of a planned route.

    A take-off from a roof (allowed by ``--start-on-roof``) puts home on the roof: the vehicle
    measures relative altitudes from where it stands, so home's altitude is the roof's.
    """
    from scoutgcs.planning.takeoff import roof_height_m

    x, y = float(planned.start_m[0]), float(planned.start_m[1])
    roof_m = roof_height_m(planned.map, (x, y))
    home = home_at(
        planned.map, (x, y), origin, roof_m=roof_m if roof_m > ROOF_MIN_HEIGHT_M else 0.0
    )
    pts = planned.path3d.points_m
    ground_end_m = float(planned.map.ground_at_m(pts[-1, :2])) if planned.map.has_terrain else 0.0
    roof_end_m = roof_height_m(planned.map, (float(pts[-1, 0]), float(pts[-1, 1])))
    ground_end_m += roof_end_m if roof_end_m > ROOF_MIN_HEIGHT_M else 0.0  # lands on the roof
    model = time_model_for(planned.settings, mission)
    time = sortie_time(model, pts, home, ground_end_m, end=mission.end, hold_s=0.0)
    sortie = Sortie(0, 0, home, pts, (False,) * (len(pts) - 1), {}, time, dict(planned.metrics))
    return FlightPlan(
        job="route",
        map=planned.map,
        origin=origin,
        frame=frame or UserFrame(plan_origin=origin),
        vehicles=(VehicleFlight(0, (x, y), planned.settings.scout_height_m, (sortie,)),),
        vehicle_limits=planned.vehicle,
        settings=planned.settings,
        mission=mission,
        time_model=model,
    )


def mission_for_plan(
    planned: PlannedPath, origin: GeoOrigin, settings: MissionSettings
) -> tuple[Mission, tuple[str, ...]]:
    """The mission that flies ``planned`` from ``origin`` (its home: the start on the ground)."""
    from scoutgcs.app.missions import sortie_mission

    plan = route_flight_plan(planned, origin, settings)
    return sortie_mission(plan, plan.sorties[0])


def write_plan_outputs(
    outputs: Sequence[str | Path],
    planned: PlannedPath,
    *,
    origin: GeoOrigin | None = None,
    mission_settings: MissionSettings | None = None,
    picture: Drawer | None = None,
) -> PlanWriteResult:
    """Write a planned route (one vehicle, one sortie) by suffix: its flight plan, written by
    :func:`scoutgcs.app.outputs.write_outputs`; the picture by default from ``planned`` alone."""
    from scoutgcs.app.outputs import write_outputs

    plan = route_flight_plan(planned, origin, mission_settings or MissionSettings())

    def draw(p: Path) -> object:
        from scoutgcs.app.pictures import plan_picture
        from scoutgcs.app.render import render_plan

        return render_plan(plan_picture(planned, mission_settings=mission_settings), p)

    return write_outputs(outputs, plan, picture=picture or draw)
