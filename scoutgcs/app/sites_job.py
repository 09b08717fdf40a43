"""A many-sites job: the best order on flown distances, shared over vehicles, cut into sorties.

Order and distances come from :mod:`scoutgcs.tasks.sites`, shares and launch points from
:mod:`scoutgcs.fleet`, the flights from :mod:`scoutgcs.tasks.route`; they end in the job's
:class:`~scoutgcs.app.flightplan.FlightPlan`, each sortie with its photo or loiter at every site.
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

from scoutgcs.config import PlannerSettings, VehicleLimits
from scoutgcs.errors import ConfigError

if TYPE_CHECKING:
    from scoutgcs.app.flightplan import FlightPlan, Sortie, VertexAction
    from scoutgcs.app.job_options import JobOptions
    from scoutgcs.app.render_tasks import TaskPicture
    from scoutgcs.flight_time import FlightTimeModel
    from scoutgcs.maps.base import ObstacleMap
    from scoutgcs.mission.geo import GeoOrigin
    from scoutgcs.tasks.route import Route

Point = tuple[float, float]


@dataclass(frozen=True)
class SiteAction:
    """What to do at each site: a photo and/or a loiter of ``loiter_s`` seconds."""

    photo: bool = False
    loiter_s: float = 0.0

    @classmethod
    def parse(cls, text: str) -> SiteAction:
        """``photo``, ``loiter:SECONDS`` or both joined by ``+``."""
        photo, loiter_s = False, 0.0
        for part in (p.strip().lower() for p in text.split("+")):
            if part == "photo":
                photo = True
            elif part.startswith("loiter:"):
                try:
                    loiter_s = float(part.split(":", 1)[1])
                except ValueError:
                    loiter_s = -1.0
                if not (loiter_s > 0 and loiter_s < float("inf")):
                    raise ConfigError(f"--at-site {text!r}: loiter needs seconds > 0")
            else:
                raise ConfigError(f"--at-site {text!r}: expected photo, loiter:SECONDS or both")
        return cls(photo, loiter_s)


@dataclass(frozen=True)
class SitesJob:
    sites_m: tuple[Point, ...]
    start_m: Point
    end_m: Point
    order: tuple[int, ...]
    """All sites, 0-based, in the best order."""
    ordered_length_m: float
    """Length of that order on the distance fields (start to end)."""
    given_length_m: float
    """Length of the order as given, for comparison."""
    plan: FlightPlan
    action: SiteAction
    exact: bool
    order_time_s: float
    plan_time_s: float
    too_tall: object
    """The raw footprint (obstacles too tall to overfly), for the picture."""


def plan_sites_job(
    m: ObstacleMap,
    start_m: Point,
    sites_m: Sequence[Point],
    *,
    end_m: Point | None,
    best: bool,
    action: SiteAction,
    options: JobOptions,
) -> SitesJob:
    """Order the sites (best or as given), share them over vehicles (each from its own launch
    point), cut sorties within the endurance, verify each."""
    import numpy as np

    from scoutgcs.app.flightplan import VertexAction
    from scoutgcs.app.pipeline import blocked_footprint
    from scoutgcs.app.sorties import share_and_split
    from scoutgcs.config import SITES_EXACT_MAX
    from scoutgcs.tasks.route import check_stops
    from scoutgcs.tasks.sites import best_order, distance_table, route_length_m
    from scoutgcs.wording import positions_shown_by

    t0 = time.perf_counter()
    vehicle, settings, mission = options.vehicle, options.settings, options.mission
    frame = options.shown_in
    if not sites_m:
        raise ConfigError("--visit: give at least one site")
    if end_m is not None and max(options.vehicles, len(options.launches_m)) > 1:
        raise ConfigError(
            "--target with a fleet: each vehicle lands back on its own launch point; "
            "give --target for one vehicle only"
        )
    model = options.time_model()
    end = start_m if end_m is None else end_m
    raw, blocked = blocked_footprint(m, vehicle, settings)
    launches, spacing_m = options.launch_points(m, start_m, lambda: blocked)
    labels = [
        "start",
        *(f"site {i + 1}" for i in range(len(sites_m))),
        "target",
        *(f"launch {k + 1}" for k in range(len(launches))),
    ]
    stops = np.asarray([start_m, *sites_m, end, *launches], dtype=np.float64)
    with positions_shown_by(frame.show):  # messages quote positions as the user typed them
        check_stops(stops, blocked, m, labels)
        table = distance_table(blocked, m.grid, start_m, sites_m, end)
    given = list(range(1, len(sites_m) + 1))
    order = best_order(table.metres) if best else given
    t_order = time.perf_counter()
    d = table.metres
    seq = [n - 1 for n in order]
    act = VertexAction(hold_s=action.loiter_s, photo=action.photo)

    def piece_m(i: int, j: int) -> float:
        """Flown-distance estimate of sites [i, j) of the order, from the start and back."""
        nodes = [0, *(s + 1 for s in seq[i:j]), 0]
        return float(sum(d[a, b] for a, b in itertools.pairwise(nodes)))

    fly = _SiteSorties(
        m, sites_m, tuple(seq), end_m, vehicle, act, options.origin, model, mission.end
    )

    def unit_name(k: int) -> str:
        x, y = sites_m[seq[k]]
        where = frame.show(x, y)
        return f"site {seq[k] + 1} {where}"

    with positions_shown_by(frame.show):
        flights = share_and_split(
            len(seq),
            launches,
            settings,
            options.endurance,
            model,
            cost_m=piece_m,
            hold_estimate_s=lambda i, j: action.loiter_s * (j - i),
            plan=fly,
            unit_name=unit_name,
        )
    flight_plan = options.flight_plan("sites", m, flights, model, spacing_m, sites_m)
    return SitesJob(
        sites_m=tuple(sites_m),
        start_m=start_m,
        end_m=end,
        order=tuple(seq),
        ordered_length_m=route_length_m(d, order),
        given_length_m=route_length_m(d, given),
        plan=flight_plan,
        action=action,
        exact=best and len(sites_m) <= SITES_EXACT_MAX,
        order_time_s=t_order - t0,
        plan_time_s=time.perf_counter() - t0,
        too_tall=raw,
    )


@dataclass(frozen=True)
class _SiteSorties:
    """Flies a run of the site order from a launch point as a sortie (``share_and_split``'s
    ``plan``): back to the launch point, or on to the target on the last sortie."""

    m: ObstacleMap
    sites_m: Sequence[Point]
    seq: tuple[int, ...]
    """Site indices in the order flown."""
    target_m: Point | None
    vehicle: VehicleLimits
    act: VertexAction
    origin: GeoOrigin | None
    model: FlightTimeModel
    end: str

    def __call__(
        self, i: int, j: int, own: PlannerSettings, last: bool, v: int, launch: Point
    ) -> Sortie:
        from scoutgcs.app.sorties import flown_sortie

        ks = list(self.seq[i:j])
        target = self.target_m if last else None
        route = _site_route(
            self.m, launch, self.sites_m, ks, target, vehicle=self.vehicle, settings=own
        )
        actions = (
            {route.stop_vertex[n + 1]: self.act for n in range(len(ks))} if self.act.active else {}
        )
        metrics = {
            "site_count": len(ks),
            "length_m": route.length_m,
            "scout_height_m": own.scout_height_m,
            "waypoint_count": len(route.path3d),
            "min_clearance_m": route.report.min_clearance_m,
        }
        return flown_sortie(
            self.m,
            route.path3d.points_m,
            route.work_leg,
            actions,
            vehicle=v,
            launch_m=launch,
            origin=self.origin,
            model=self.model,
            end=self.end,
            metrics=metrics,
            sites=tuple(ks),
        )


def _site_route(
    m: ObstacleMap,
    launch_m: Point,
    sites_m: Sequence[Point],
    ks: Sequence[int],
    target_m: Point | None,
    *,
    vehicle: VehicleLimits,
    settings: PlannerSettings,
) -> Route:
    """The verified flight from ``launch_m`` through sites ``ks`` (in that order) and back, or
    on to ``target_m``."""
    from scoutgcs.tasks.route import join_stops

    stops = [launch_m, *(sites_m[k] for k in ks), launch_m if target_m is None else target_m]
    names = ["start", *(f"site {k + 1}" for k in ks), "start" if target_m is None else "target"]
    return join_stops(
        m, stops, work=[False] * (len(stops) - 1), vehicle=vehicle, settings=settings, labels=names
    )


def sites_picture(job: SitesJob, title: str = "") -> TaskPicture:
    """The sites' picture: each sortie with its sites numbered in visiting order."""
    import numpy as np

    from scoutgcs.app.pictures import job_picture

    return job_picture(
        job.plan,
        np.asarray(job.too_tall, dtype=bool),
        title,
        notes={"order": "exact" if job.exact else "2-opt + Or-opt"},
    )
