"""A survey job: lanes over the area, cut into sorties and vehicles, each planned and verified.

The planning lives in :mod:`scoutgcs.tasks` (lanes, routes) and :mod:`scoutgcs.fleet` (shares);
this module strings them together for the CLI and the demo, and turns each flight into a
:class:`~scoutgcs.app.task_outputs.TaskFlight` with its camera actions.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

from scoutgcs.config import SURVEY_HOVER_S, MissionSettings, PlannerSettings, VehicleLimits
from scoutgcs.tasks.survey import SurveyFlight, SurveyLayout, SurveyRequest, fly_survey, lay_survey

if TYPE_CHECKING:
    from scoutgcs.app.render_tasks import TaskPicture
    from scoutgcs.app.task_outputs import TaskFlight
    from scoutgcs.maps.base import ObstacleMap
    from scoutgcs.tasks.coverage import CoverageReport


@dataclass(frozen=True)
class Endurance:
    """What one sortie may use; None = no limit."""

    max_distance_m: float | None = None
    max_flight_time_s: float | None = None
    speed_m_s: float = MissionSettings().speed_m_s

    @property
    def limited(self) -> bool:
        return self.max_distance_m is not None or self.max_flight_time_s is not None

    def use(self, distance_m: float, hold_s: float) -> float:
        """Share of the limit a flight uses (> 1 does not fit)."""
        shares = [0.0]
        if self.max_distance_m is not None:
            shares.append(distance_m / self.max_distance_m)
        if self.max_flight_time_s is not None:
            shares.append((distance_m / self.speed_m_s + hold_s) / self.max_flight_time_s)
        return max(shares)

    def flight_time_s(self, distance_m: float, hold_s: float) -> float:
        return distance_m / self.speed_m_s + hold_s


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
) -> SurveyJob:
    """Lay the lanes, share them over ``vehicles`` and cut each share into sorties."""
    from scoutgcs.fleet.assign import fleet_heights_m, fleet_shares
    from scoutgcs.tasks.split import sorties

    t0 = time.perf_counter()
    survey = lay_survey(m, request, vehicle=vehicle, settings=settings)
    endurance = endurance or Endurance()
    cost_m = survey.piece_cost_m(request.start_m)
    hover = request.capture == "hover"

    def est_hold_s(i: int, j: int) -> float:
        if not hover:
            return 0.0
        lane_m = sum(math.dist(*survey.lane_ends(k)) for k in range(i, j))
        return SURVEY_HOVER_S * (lane_m / survey.trigger_distance_m + 2 * (j - i))

    flights: list[tuple[int, int, SurveyFlight]] = []
    shares = fleet_shares(len(survey.order), vehicles, cost_m)
    for v, ((lo, hi), height_m) in enumerate(
        zip(shares, fleet_heights_m(settings.scout_height_m, len(shares)), strict=True)
    ):
        own = dataclasses.replace(settings, scout_height_m=height_m)

        def plan(i: int, j: int, lo: int = lo, own: PlannerSettings = own) -> SurveyFlight:
            return fly_survey(m, survey, range(lo + i, lo + j), vehicle=vehicle, settings=own)

        def use(i: int, j: int, lo: int = lo) -> float:
            return endurance.use(cost_m(lo + i, lo + j), est_hold_s(lo + i, lo + j))

        def used(f: SurveyFlight) -> float:
            return endurance.use(f.route.length_m, hover_hold_s(f))

        if endurance.limited:
            planned = sorties(hi - lo, 1.0, use, plan, used, "lane")
        else:
            planned = [plan(0, hi - lo)]
        flights.extend((v, s, f) for s, f in enumerate(planned))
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
