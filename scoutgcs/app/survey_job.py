"""A survey job: lanes over the area, shared over vehicles, cut into sorties, each verified.

The planning lives in :mod:`scoutgcs.tasks` (lanes, routes) and :mod:`scoutgcs.fleet` (shares,
launch points); this module strings them together into the job's
:class:`~scoutgcs.app.flightplan.FlightPlan`, each sortie with its camera actions (on along the
lanes, off on transits, or a hold and a picture at each hover stop).
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

from scoutgcs.app.flightplan import FlightPlan, Sortie, VertexAction
from scoutgcs.app.job_options import JobOptions
from scoutgcs.app.sorties import (
    flown_sortie,
    share_and_split,
)
from scoutgcs.config import SURVEY_HOVER_S, PlannerSettings
from scoutgcs.tasks.survey import (
    SurveyFlight,
    SurveyLayout,
    SurveyRequest,
    fly_survey,
    lay_survey,
)

if TYPE_CHECKING:
    from shapely.geometry.base import BaseGeometry

    from scoutgcs.app.render_tasks import TaskPicture
    from scoutgcs.maps.base import ObstacleMap
    from scoutgcs.tasks.coverage import CoverageReport
    from scoutgcs.trajectory import FloatArray


@dataclass(frozen=True)
class SurveyJob:
    survey: SurveyLayout
    plan: FlightPlan
    coverage: CoverageReport
    plan_time_s: float


def plan_survey_job(
    m: ObstacleMap,
    request: SurveyRequest,
    options: JobOptions,
    *,
    item_limit: int | None = None,
) -> SurveyJob:
    """Lay the lanes, share them over the fleet (each vehicle from its own launch point) and
    cut each share into sorties within the endurance.

    With ``item_limit`` (the mission list the outputs must fit), the laid lanes are counted
    against it, and the flight's length against its budget, before any flight is planned.
    """
    from scoutgcs.wording import positions_shown_by

    with positions_shown_by(options.shown_in.show):  # messages quote positions as typed
        return _plan_survey_job(m, request, options, item_limit)


def _plan_survey_job(
    m: ObstacleMap, request: SurveyRequest, options: JobOptions, item_limit: int | None
) -> SurveyJob:
    from scoutgcs.tasks.sizing import check_flight_length, check_survey_items

    vehicle, settings, mission = options.vehicle, options.settings, options.mission
    vehicles, endurance = options.vehicles, options.endurance
    t0 = time.perf_counter()
    survey = lay_survey(m, request, vehicle=vehicle, settings=settings)
    check_survey_items(
        len(survey.order),
        vehicles=vehicles,
        split=endurance.limited,
        item_limit=item_limit,
        autopilot=mission.autopilot,
    )
    cost_m = survey.piece_cost_m(request.start_m)
    check_flight_length(  # lanes, hops and the way out and back in straight lines
        cost_m(0, len(survey.order)),
        vehicles=vehicles,
        split=endurance.limited,
        sample_spacing_m=settings.sample_spacing_m,
        what="survey",
    )
    model = options.time_model()
    hover = request.capture == "hover"
    launches, spacing_m = options.launch_points(m, request.start_m)

    flown: list[tuple[FloatArray, SurveyFlight]] = []  # every flight planned, by its polyline

    def est_hold_s(i: int, j: int) -> float:
        if not hover:
            return 0.0
        lane_m = sum(math.dist(*survey.lane_ends(k)) for k in range(i, j))
        return SURVEY_HOVER_S * (lane_m / survey.trigger_distance_m + 2 * (j - i))

    def plan(
        i: int, j: int, own: PlannerSettings, _last: bool, v: int, launch: tuple[float, float]
    ) -> Sortie:
        from_launch = dataclasses.replace(
            survey, request=dataclasses.replace(survey.request, start_m=launch)
        )
        flight = fly_survey(m, from_launch, range(i, j), vehicle=vehicle, settings=own)
        route = flight.route
        sortie = flown_sortie(
            m,
            route.path3d.points_m,
            route.work_leg,
            _camera_actions(flight, survey),
            vehicle=v,
            launch_m=launch,
            origin=options.origin,
            model=model,
            end=mission.end,
            metrics=flight.metrics,
        )
        # Renumbering a sortie shares its (read-only) polyline, so the array names the flight.
        flown.append((sortie.points_m, flight))
        return sortie

    flights = share_and_split(
        len(survey.order),
        launches,
        settings,
        endurance,
        model,
        cost_m=cost_m,
        hold_estimate_s=est_hold_s,
        plan=plan,
        unit_name=lambda k: f"lane {survey.order[k][0]}",
    )
    flight_plan = options.flight_plan("survey", m, flights, model, spacing_m)
    # Coverage from the pictures of the sorties kept (a split may plan runs it then drops).
    kept = [next(f for pts, f in flown if pts is s.points_m) for s in flight_plan.sorties]
    return SurveyJob(survey, flight_plan, survey.coverage_of(kept), time.perf_counter() - t0)


def _camera_actions(flight: SurveyFlight, survey: SurveyLayout) -> dict[int, VertexAction]:
    """Camera on along the lanes (each at its own trigger distance) and off on transits, or a
    hold and a picture at each stop."""
    from scoutgcs.app.missions import lane_actions

    route = flight.route
    if not flight.capture_points_m:
        return lane_actions(route.work_leg, flight.trigger_m or survey.trigger_distance_m)
    hold = VertexAction(hold_s=SURVEY_HOVER_S, photo=True)
    captures = {(round(x, 6), round(y, 6)) for x, y in flight.capture_points_m}
    return {
        k: hold
        for k, (x, y) in enumerate(route.path3d.xy_m)
        if (round(float(x), 6), round(float(y), 6)) in captures
    }


def survey_picture(job: SurveyJob, title: str = "") -> TaskPicture:
    """The survey's picture: area, cells, the cells the flights' pictures see (ground and
    overflown roofs, from the photos the mission takes), every sortie."""
    import numpy as np
    from shapely.geometry import MultiPoint

    from scoutgcs.app.pictures import job_picture

    layout = job.survey.layout
    cells = []
    for lane_ids in layout.cells:
        pts = [p for i in lane_ids for p in (layout.lanes[i].a_m, layout.lanes[i].b_m)]
        hull = MultiPoint(pts).convex_hull.buffer(job.survey.spacing_m / 2, cap_style="flat")
        if hull.geom_type == "Polygon":
            cells.append(np.asarray(hull.exterior.coords))
    return job_picture(
        job.plan,
        job.survey.too_tall,
        title,
        area_m=_rings_m(job.survey.request.area),
        cells_m=tuple(cells),
        seen=job.coverage.seen,
        notes={"coverage": f"{100 * job.coverage.fraction:.2f} % of the flyable area"},
    )


def _rings_m(area: BaseGeometry) -> FloatArray:
    """Every ring of the area (outlines and holes of each polygon), NaN rows between them so a
    plot draws them apart."""
    import numpy as np

    rings = [
        np.asarray(ring.coords)
        for poly in getattr(area, "geoms", [area])
        for ring in (poly.exterior, *poly.interiors)
    ]
    gap = np.full((1, 2), np.nan)
    return np.vstack([part for ring in rings for part in (ring[:, :2], gap)][:-1])
