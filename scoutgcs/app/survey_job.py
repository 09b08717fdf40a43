"""A survey job: lanes over the area, cut into sorties and vehicles, each planned and verified.

The planning lives in :mod:`scoutgcs.tasks` (lanes, routes) and :mod:`scoutgcs.fleet` (shares);
this module strings them together for the CLI and the demo, and turns each flight into a
:class:`~scoutgcs.app.task_outputs.TaskFlight` with its camera actions.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

from scoutgcs.app.task_shares import Endurance, share_and_split
from scoutgcs.config import SURVEY_HOVER_S, MissionSettings, PlannerSettings, VehicleLimits
from scoutgcs.tasks.survey import SurveyFlight, SurveyLayout, SurveyRequest, fly_survey, lay_survey

if TYPE_CHECKING:
    from scoutgcs.app.render_tasks import TaskPicture
    from scoutgcs.app.task_outputs import TaskFlight
    from scoutgcs.maps.base import ObstacleMap
    from scoutgcs.tasks.coverage import CoverageReport


@dataclass(frozen=True)
class SurveyJob:
    survey: SurveyLayout
    flights: tuple[tuple[int, int, SurveyFlight], ...]
    """(vehicle, sortie, flight), vehicles and sorties counted from 0."""
    coverage: CoverageReport
    plan_time_s: float

    @property
    def vehicles(self) -> int:
        return max(v for v, _, _ in self.flights) + 1

    def sorties_of(self, vehicle: int) -> int:
        return sum(1 for v, _, _ in self.flights if v == vehicle)


def hover_hold_s(flight: SurveyFlight) -> float:
    return SURVEY_HOVER_S * len(flight.capture_points_m)


def plan_survey_job(
    m: ObstacleMap,
    request: SurveyRequest,
    *,
    vehicle: VehicleLimits,
    settings: PlannerSettings,
    vehicles: int = 1,
    endurance: Endurance | None = None,
    item_limit: int | None = None,
    autopilot: str = "ardupilot",
) -> SurveyJob:
    """Lay the lanes, share them over ``vehicles`` and cut each share into sorties.

    With ``item_limit`` (the mission list the outputs must fit), the laid lanes are counted
    against it before any flight is planned.
    """
    from scoutgcs.tasks.sizing import check_flight_length, check_survey_items

    t0 = time.perf_counter()
    survey = lay_survey(m, request, vehicle=vehicle, settings=settings)
    endurance = endurance or Endurance()
    check_survey_items(
        len(survey.order),
        vehicles=vehicles,
        split=endurance.limited,
        item_limit=item_limit,
        autopilot=autopilot,
    )
    check_flight_length(  # lanes, hops and the way out and back in straight lines
        survey.piece_cost_m(request.start_m)(0, len(survey.order)),
        vehicles=vehicles,
        split=endurance.limited,
        sample_spacing_m=settings.sample_spacing_m,
        what="survey",
    )
    cost_m = survey.piece_cost_m(request.start_m)
    hover = request.capture == "hover"

    def est_hold_s(i: int, j: int) -> float:
        if not hover:
            return 0.0
        lane_m = sum(math.dist(*survey.lane_ends(k)) for k in range(i, j))
        return SURVEY_HOVER_S * (lane_m / survey.trigger_distance_m + 2 * (j - i))

    def plan(i: int, j: int, own: PlannerSettings, _last: bool) -> SurveyFlight:
        return fly_survey(m, survey, range(i, j), vehicle=vehicle, settings=own)

    flights = share_and_split(
        len(survey.order),
        vehicles,
        settings,
        endurance,
        cost_m=cost_m,
        hold_estimate_s=est_hold_s,
        plan=plan,
        length_m=lambda f: f.route.length_m,
        hold_s=hover_hold_s,
        unit_name=lambda k: f"lane {survey.order[k][0]}",
    )
    return SurveyJob(survey, tuple(flights), survey.coverage(), time.perf_counter() - t0)


def task_flights(job: SurveyJob, mission_settings: MissionSettings) -> list[TaskFlight]:
    """Each flight with its camera actions and the suffix its files get."""
    from scoutgcs.app.task_mission import VertexAction, lane_actions
    from scoutgcs.app.task_outputs import TaskFlight

    out: list[TaskFlight] = []
    for v, s, flight in job.flights:
        route = flight.route
        if flight.capture_points_m:
            hold = VertexAction(hold_s=SURVEY_HOVER_S, photo=True)
            captures = {(round(x, 6), round(y, 6)) for x, y in flight.capture_points_m}
            actions = {
                j: hold
                for j, (x, y) in enumerate(route.path3d.xy_m)
                if (round(float(x), 6), round(float(y), 6)) in captures
            }
        else:
            actions = lane_actions(route.work_leg, job.survey.trigger_distance_m)
        suffix = (f"-v{v + 1}" if job.vehicles > 1 else "") + (
            f"-{s + 1}" if job.sorties_of(v) > 1 else ""
        )
        out.append(TaskFlight(suffix, route.path3d, route.work_leg, actions, dict(flight.metrics)))
    return out


def survey_picture(job: SurveyJob, m: ObstacleMap, title: str = "") -> TaskPicture:
    import numpy as np
    from shapely.geometry import MultiPoint

    from scoutgcs.app.render_tasks import TaskFlightPicture, TaskPicture
    from scoutgcs.tasks.coverage import swaths

    layout = job.survey.layout
    cells = []
    for lane_ids in layout.cells:
        pts = [p for i in lane_ids for p in (layout.lanes[i].a_m, layout.lanes[i].b_m)]
        hull = MultiPoint(pts).convex_hull.buffer(job.survey.spacing_m / 2, cap_style="flat")
        if hull.geom_type == "Polygon":
            cells.append(np.asarray(hull.exterior.coords))
    seen = swaths(layout.lanes, layout.angle_deg, job.survey.footprint_m)
    rings = [np.asarray(g.exterior.coords) for g in getattr(seen, "geoms", [seen]) if g.area > 0]
    flights = tuple(
        TaskFlightPicture(
            f"vehicle {v + 1}" + (f" sortie {s + 1}" if job.sorties_of(v) > 1 else ""),
            f.route.path3d.points_m,
            f.route.work_leg,
        )
        for v, s, f in job.flights
    )
    return TaskPicture(
        grid=m.grid,
        heightmap_m=m.heightmap_m,
        too_tall=job.survey.too_tall,
        flights=flights,
        start_m=job.survey.request.start_m,
        area_m=np.asarray(job.survey.request.area.exterior.coords),
        cells_m=tuple(cells),
        coverage_m=tuple(rings),
        title=title,
        notes={"coverage": f"{100 * job.coverage.fraction:.2f} % of the flyable area"},
    )
