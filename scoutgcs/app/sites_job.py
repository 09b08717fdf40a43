"""A many-sites job: the best order on flown distances, cut into sorties and vehicles, verified.

Order and distances come from :mod:`scoutgcs.tasks.sites`, shares from :mod:`scoutgcs.fleet`,
the flights from :mod:`scoutgcs.tasks.route`; each flight becomes a
:class:`~scoutgcs.app.task_outputs.TaskFlight` with its photo or loiter at every site.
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
    from scoutgcs.app.render_tasks import TaskPicture
    from scoutgcs.app.task_outputs import TaskFlight
    from scoutgcs.app.task_shares import Endurance
    from scoutgcs.maps.base import ObstacleMap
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
class SitesFlight:
    route: Route
    sites: tuple[int, ...]
    """Site indices (0-based, as given) in flying order."""
    metrics: dict[str, float | int | str]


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
    flights: tuple[tuple[int, int, SitesFlight], ...]
    action: SiteAction
    exact: bool
    order_time_s: float
    plan_time_s: float

    @property
    def vehicles(self) -> int:
        return max(v for v, _, _ in self.flights) + 1

    def sorties_of(self, vehicle: int) -> int:
        return sum(1 for v, _, _ in self.flights if v == vehicle)


def plan_sites_job(
    m: ObstacleMap,
    start_m: Point,
    sites_m: Sequence[Point],
    *,
    end_m: Point | None,
    best: bool,
    action: SiteAction,
    vehicle: VehicleLimits,
    settings: PlannerSettings,
    vehicles: int = 1,
    endurance: Endurance | None = None,
) -> SitesJob:
    """Order the sites (best or as given), share them over vehicles, cut sorties, verify each."""
    from scoutgcs.app.pipeline import blocked_footprint
    from scoutgcs.app.task_shares import Endurance, share_and_split
    from scoutgcs.config import SITES_EXACT_MAX
    from scoutgcs.tasks.route import check_stops, join_stops
    from scoutgcs.tasks.sites import best_order, distance_table, route_length_m

    t0 = time.perf_counter()
    if not sites_m:
        raise ConfigError("--visit: give at least one site")
    endurance = endurance or Endurance()
    end = start_m if end_m is None else end_m
    _, blocked = blocked_footprint(m, vehicle, settings)
    import numpy as np

    labels = ["start", *(f"site {i + 1}" for i in range(len(sites_m))), "target"]
    check_stops(np.asarray([start_m, *sites_m, end], dtype=np.float64), blocked, m, labels)
    table = distance_table(blocked, m.grid, start_m, sites_m, end)
    given = list(range(1, len(sites_m) + 1))
    order = best_order(table.metres) if best else given
    t_order = time.perf_counter()
    d = table.metres
    seq = [n - 1 for n in order]

    def piece_m(i: int, j: int) -> float:
        """Flown-distance estimate of sites [i, j) of the order, from the start and back."""
        nodes = [0, *(s + 1 for s in seq[i:j]), 0]
        return float(sum(d[a, b] for a, b in itertools.pairwise(nodes)))

    def fly(ks: Sequence[int], own: PlannerSettings, last: bool) -> SitesFlight:
        stops = [start_m, *(sites_m[seq[k]] for k in ks), end if last else start_m]
        names = ["start", *(f"site {seq[k] + 1}" for k in ks), "target" if last else "start"]
        route = join_stops(
            m, stops, work=[False] * (len(stops) - 1), vehicle=vehicle, settings=own, labels=names
        )
        metrics: dict[str, float | int | str] = {
            "site_count": len(ks),
            "length_m": route.length_m,
            "scout_height_m": own.scout_height_m,
            "waypoint_count": len(route.path3d),
            "min_clearance_m": route.report.min_clearance_m,
        }
        return SitesFlight(route, tuple(seq[k] for k in ks), metrics)

    def plan(i: int, j: int, own: PlannerSettings, last: bool) -> SitesFlight:
        # Each vehicle's last sortie lands at the target when there is one.
        return fly(range(i, j), own, end_m is not None and last)

    def unit_name(k: int) -> str:
        x, y = sites_m[seq[k]]
        return f"site {seq[k] + 1} ({x:g}, {y:g})"

    flights = share_and_split(
        len(seq),
        vehicles,
        settings,
        endurance,
        cost_m=piece_m,
        hold_estimate_s=lambda i, j: action.loiter_s * (j - i),
        plan=plan,
        length_m=lambda f: f.route.length_m,
        hold_s=lambda f: action.loiter_s * len(f.sites),
        unit_name=unit_name,
    )
    return SitesJob(
        sites_m=tuple(sites_m),
        start_m=start_m,
        end_m=end,
        order=tuple(seq),
        ordered_length_m=route_length_m(d, order),
        given_length_m=route_length_m(d, given),
        flights=tuple(flights),
        action=action,
        exact=best and len(sites_m) <= SITES_EXACT_MAX,
        order_time_s=t_order - t0,
        plan_time_s=time.perf_counter() - t0,
    )


def site_task_flights(job: SitesJob) -> list[TaskFlight]:
    """Each flight with a photo and/or loiter at every site vertex, and its file suffix."""
    from scoutgcs.app.task_mission import VertexAction
    from scoutgcs.app.task_outputs import TaskFlight

    out: list[TaskFlight] = []
    act = VertexAction(hold_s=job.action.loiter_s, photo=job.action.photo)
    for v, s, flight in job.flights:
        route = flight.route
        actions = (
            {route.stop_vertex[k + 1]: act for k in range(len(flight.sites))}
            if act.photo or act.hold_s > 0
            else {}
        )
        suffix = (f"-v{v + 1}" if job.vehicles > 1 else "") + (
            f"-{s + 1}" if job.sorties_of(v) > 1 else ""
        )
        out.append(TaskFlight(suffix, route.path3d, route.work_leg, actions, dict(flight.metrics)))
    return out


def sites_picture(job: SitesJob, m: ObstacleMap, too_tall: object, title: str = "") -> TaskPicture:
    import numpy as np

    from scoutgcs.app.render_tasks import TaskFlightPicture, TaskPicture

    flights = tuple(
        TaskFlightPicture(
            f"vehicle {v + 1}" + (f" sortie {s + 1}" if job.sorties_of(v) > 1 else ""),
            f.route.path3d.points_m,
            f.route.work_leg,
            np.asarray([job.sites_m[i] for i in f.sites]),
        )
        for v, s, f in job.flights
    )
    return TaskPicture(
        grid=m.grid,
        heightmap_m=m.heightmap_m,
        too_tall=np.asarray(too_tall, dtype=bool),
        flights=flights,
        start_m=job.start_m,
        title=title,
        notes={"order": "exact" if job.exact else "2-opt + Or-opt"},
    )
