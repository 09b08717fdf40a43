"""A corridor job: lanes along a centre line, shared over vehicles, cut into sorties, verified.

The lanes come from :mod:`scoutgcs.tasks.corridor`; each sortie flies its pieces from its launch
point and back through :func:`scoutgcs.tasks.route.join_stops` (the planner around what cuts the
lanes, the altitude QP, the 3D check), the camera triggered by distance along the lanes only.
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

from scoutgcs.app.flightplan import FlightPlan, Sortie
from scoutgcs.app.job_options import JobOptions
from scoutgcs.app.sorties import flown_sortie, share_and_split
from scoutgcs.config import PlannerSettings
from scoutgcs.tasks.corridor import CorridorLayout, CorridorRequest, lay_corridor

if TYPE_CHECKING:
    from scoutgcs.app.render_tasks import TaskPicture
    from scoutgcs.maps.base import ObstacleMap
    from scoutgcs.tasks.coverage import CoverageReport


@dataclass(frozen=True)
class CorridorJob:
    layout: CorridorLayout
    plan: FlightPlan
    coverage: CoverageReport
    plan_time_s: float


def plan_corridor_job(m: ObstacleMap, request: CorridorRequest, options: JobOptions) -> CorridorJob:
    """Lay the corridor's lanes and fly them from the launch points, within the endurance."""
    from scoutgcs.app.missions import lane_actions
    from scoutgcs.tasks.route import join_stops
    from scoutgcs.wording import positions_shown_by

    vehicle, settings, mission = options.vehicle, options.settings, options.mission
    with positions_shown_by(options.shown_in.show):
        t0 = time.perf_counter()
        layout = lay_corridor(m, request, vehicle=vehicle, settings=settings)
        model = options.time_model()
        launches, spacing_m = options.launch_points(m, request.start_m)
        pieces = layout.pieces
        lengths = [sum(math.dist(a, b) for a, b in itertools.pairwise(p)) for p in pieces]

        def cost_m(i: int, j: int) -> float:
            hops = sum(math.dist(pieces[k][-1], pieces[k + 1][0]) for k in range(i, j - 1))
            return (
                math.dist(request.start_m, pieces[i][0])
                + sum(lengths[i:j])
                + hops
                + math.dist(pieces[j - 1][-1], request.start_m)
            )

        def plan(
            i: int, j: int, own: PlannerSettings, _last: bool, v: int, launch: tuple[float, float]
        ) -> Sortie:
            stops: list[tuple[float, float]] = [launch]
            work: list[bool] = []
            labels = ["start"]
            for k in range(i, j):
                stops.extend(pieces[k])
                work.append(False)
                work.extend([True] * (len(pieces[k]) - 1))
                labels.extend(f"lane piece {k + 1} point {n}" for n in range(len(pieces[k])))
            stops.append(launch)
            work.append(False)
            labels.append("start (return)")
            route = join_stops(m, stops, work=work, vehicle=vehicle, settings=own, labels=labels)
            metrics: dict[str, float | int | str] = {
                "piece_count": j - i,
                "length_m": route.length_m,
                "lane_length_m": float(sum(lengths[i:j])),
                "planned_transits": route.transit_count,
                "min_clearance_m": route.report.min_clearance_m,
                "waypoint_count": len(route.path3d),
                "scout_height_m": own.scout_height_m,
            }
            return flown_sortie(
                m,
                route.path3d.points_m,
                route.work_leg,
                lane_actions(route.work_leg, layout.trigger_distance_m),
                vehicle=v,
                launch_m=launch,
                origin=options.origin,
                model=model,
                end=mission.end,
                metrics=metrics,
            )

        flights = share_and_split(
            len(pieces),
            launches,
            settings,
            options.endurance,
            model,
            cost_m=cost_m,
            hold_estimate_s=lambda i, j: 0.0,
            plan=plan,
            unit_name=lambda k: f"lane piece {k + 1}",
        )
        flight_plan = options.flight_plan("corridor", m, flights, model, spacing_m)
        return CorridorJob(layout, flight_plan, layout.coverage(), time.perf_counter() - t0)


def corridor_picture(job: CorridorJob, title: str = "") -> TaskPicture:
    """The corridor's picture: its outline, the ground the pictures see, every sortie."""
    import numpy as np
    import shapely
    from shapely.geometry import LineString

    from scoutgcs.app.pictures import job_picture

    half = job.layout.footprint_m[0] / 2
    seen = shapely.union_all(
        [LineString(p).buffer(half, cap_style="flat") for p in job.layout.pieces]
    )
    # The cells the lanes' swaths cover, on the map's grid (cell centres inside them).
    grid = job.plan.map.grid if job.plan.map is not None else None
    mask = None
    if grid is not None:
        xs = grid.origin_m[0] + (np.arange(grid.shape[0]) + 0.5) * grid.resolution_m
        ys = grid.origin_m[1] + (np.arange(grid.shape[1]) + 0.5) * grid.resolution_m
        gx, gy = np.meshgrid(xs, ys, indexing="ij")
        mask = shapely.contains_xy(seen, gx, gy)
    return job_picture(
        job.plan,
        job.layout.too_tall,
        title,
        area_m=np.asarray(job.layout.request.area.exterior.coords),
        seen=mask,
        notes={"coverage": f"{100 * job.coverage.fraction:.2f} % of the flyable corridor"},
    )
