"""Sharing a job over vehicles and cutting each share into sorties, for every kind of job.

A job here is an ordered list of units with a distance estimate for any run of them; ``plan``
turns a run into a :class:`~scoutgcs.app.flightplan.Sortie`, timed by the one flight-time model.
Each vehicle gets a balanced contiguous share (:func:`scoutgcs.fleet.assign.fleet_shares`) at its
own altitude band from its own launch point, and each share becomes as few sorties as the
:class:`Endurance` allows (:func:`scoutgcs.tasks.split.sorties`): runs are cut on the estimate,
then every planned sortie is held to the limits by its own time, take-off to landing.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from scoutgcs.app.flightplan import (
    Metric,
    Sortie,
    VehicleFlight,
    VertexAction,
    home_at,
    sortie_time,
)
from scoutgcs.config import MissionSettings, PlannerSettings
from scoutgcs.deadline import check_deadline
from scoutgcs.flight_time import FlightTimeModel
from scoutgcs.trajectory import FloatArray

if TYPE_CHECKING:
    from scoutgcs.maps.base import ObstacleMap
    from scoutgcs.mission.geo import GeoOrigin


@dataclass(frozen=True)
class Endurance:
    """What one sortie may use; None = no limit."""

    max_distance_m: float | None = None
    max_flight_time_s: float | None = None

    @property
    def limited(self) -> bool:
        return self.max_distance_m is not None or self.max_flight_time_s is not None

    def estimate_fits(
        self, model: FlightTimeModel, distance_m: float, hold_s: float, height_m: float
    ) -> bool:
        """Whether a run estimated at ``distance_m`` could fit: the time counts the climb to
        and the descent from ``height_m``, the distance at cruise speed and the holds (turns and
        detours only show once it is planned)."""
        time_s = (
            model.takeoff_s(height_m)
            + distance_m / model.cruise_speed_m_s
            + hold_s
            + model.landing_s(height_m)
        )
        return (self.max_distance_m is None or distance_m <= self.max_distance_m) and (
            self.max_flight_time_s is None or time_s <= self.max_flight_time_s
        )

    def fits(self, sortie: Sortie) -> bool:
        """Whether a planned sortie is within every limit (its whole time, take-off to landing)."""
        return (self.max_distance_m is None or sortie.length_m <= self.max_distance_m) and (
            self.max_flight_time_s is None or sortie.time.total_s <= self.max_flight_time_s
        )

    def too_big(self, unit: str, sortie: Sortie) -> str:
        """Why ``unit`` cannot be flown at all: what it needs against the limits."""
        limits = []
        if self.max_distance_m is not None:
            limits.append(f"--max-distance {self.max_distance_m:g} m")
        if self.max_flight_time_s is not None:
            limits.append(f"--max-flight-time {self.max_flight_time_s:g} s")
        return (
            f"{unit} alone needs {sortie.length_m:.0f} m, "
            f"{sortie.time.total_s:.0f} s from take-off to landing: "
            f"over {' and '.join(limits)}"
        )


PlanRun = Callable[[int, int, PlannerSettings, bool, int, tuple[float, float]], Sortie]
"""``plan(i, j, settings, last_of_share, vehicle, launch_m)`` flies units [i, j) of the order."""


def share_and_split(
    n_units: int,
    launches_m: Sequence[tuple[float, float]],
    settings: PlannerSettings,
    endurance: Endurance,
    model: FlightTimeModel,
    *,
    cost_m: Callable[[int, int], float],
    hold_estimate_s: Callable[[int, int], float],
    plan: PlanRun,
    unit_name: Callable[[int], str],
) -> tuple[VehicleFlight, ...]:
    """Every vehicle's sorties: one vehicle per launch point, each share cut to the endurance."""
    from scoutgcs.fleet.assign import fleet_heights_m, fleet_shares
    from scoutgcs.tasks.split import sorties

    out: list[VehicleFlight] = []
    shares = fleet_shares(n_units, len(launches_m), cost_m)
    heights = fleet_heights_m(settings.scout_height_m, len(shares))
    for v, ((lo, hi), height_m) in enumerate(zip(shares, heights, strict=True)):
        check_deadline("planning the flights of a fleet")
        own = dataclasses.replace(settings, scout_height_m=height_m)
        launch = launches_m[v]

        def run(
            i: int,
            j: int,
            lo: int = lo,
            hi: int = hi,
            own: PlannerSettings = own,
            v: int = v,
            launch: tuple[float, float] = launch,
        ) -> Sortie:
            return plan(lo + i, lo + j, own, lo + j == hi, v, launch)

        def fits(i: int, j: int, lo: int = lo, height_m: float = height_m) -> bool:
            return endurance.estimate_fits(
                model, cost_m(lo + i, lo + j), hold_estimate_s(lo + i, lo + j), height_m
            )

        def too_big(i: int, s: Sortie, lo: int = lo) -> str:
            return endurance.too_big(unit_name(lo + i), s)

        if endurance.limited:
            planned = sorties(hi - lo, fits, run, endurance.fits, too_big)
        else:
            planned = [run(0, hi - lo)]
        numbered = tuple(dataclasses.replace(s, number=k) for k, s in enumerate(planned))
        out.append(VehicleFlight(v, launch, height_m, numbered))
    return tuple(out)


def launch_points(
    m: ObstacleMap,
    blocked: Callable[[], NDArray[np.bool_]],
    start_m: tuple[float, float],
    vehicles: int,
    given_m: Sequence[tuple[float, float]] = (),
) -> tuple[list[tuple[float, float]], float | None]:
    """Each vehicle's own take-off and landing point, and the spacing when spread here.

    Given points (``--launch``, once per vehicle) are used as they are, if far enough apart;
    otherwise the points are spread around ``start_m``, ``FLEET_LAUNCH_SPACING_M`` apart, on
    free ground inside the map's geofence (``blocked()``: the inflated footprint, computed only
    then).
    """
    from scoutgcs.config import FLEET_LAUNCH_SPACING_M, TASK_EDGE_MARGIN_M
    from scoutgcs.errors import ConfigError
    from scoutgcs.fleet.assign import check_launch_points, spread_launch_points

    if given_m:
        if len(given_m) != vehicles:
            raise ConfigError(
                f"--launch given {len(given_m)} times for --vehicles {vehicles}: "
                "give it once per vehicle, or not at all to spread them around --start"
            )
        check_launch_points(given_m, FLEET_LAUNCH_SPACING_M)
        return [(float(x), float(y)) for x, y in given_m], None
    if vehicles <= 1:
        return [(float(start_m[0]), float(start_m[1]))], None

    keep_out = np.asarray(blocked(), dtype=bool)

    x0, y0, x1, y1 = m.grid.bounds_m
    edge_m = TASK_EDGE_MARGIN_M

    def usable(points_m: FloatArray) -> NDArray[np.bool_]:
        # On the map and inside its geofence (the map less a margin), like the lanes and sites.
        px, py = points_m[:, 0], points_m[:, 1]
        inside = (px >= x0 + edge_m) & (px <= x1 - edge_m) & (py >= y0 + edge_m)
        inside &= py <= y1 - edge_m
        cells = np.clip(m.grid.metres2cell(points_m), 0, np.array(m.grid.shape) - 1)
        free = ~keep_out[cells[:, 0], cells[:, 1]]
        ok: NDArray[np.bool_] = inside & free
        return ok

    spread = spread_launch_points(start_m, vehicles, FLEET_LAUNCH_SPACING_M, usable)
    return spread, FLEET_LAUNCH_SPACING_M


def sortie_end(
    mission: MissionSettings, end_given: bool, sorties_per_vehicle: Sequence[int]
) -> MissionSettings:
    """A job split into sorties ends each with RTL (unless ``--end`` says otherwise): the vehicle
    is back over its take-off point, and RTL lands it there on the autopilot's own rules."""
    if not end_given and max(sorties_per_vehicle, default=1) > 1:
        return dataclasses.replace(mission, end="rtl")
    return mission


def flown_sortie(
    m: ObstacleMap,
    points_m: FloatArray,
    work_leg: tuple[bool, ...],
    actions: Mapping[int, VertexAction],
    *,
    vehicle: int,
    launch_m: tuple[float, float],
    origin: GeoOrigin | None,
    model: FlightTimeModel,
    end: str,
    metrics: Mapping[str, Metric],
    sites: tuple[int, ...] = (),
) -> Sortie:
    """A verified flight from ``launch_m`` as a sortie: home on the ground there, its time
    (holds from its actions, the landing at its end) under ``model``."""
    home = home_at(m, launch_m, origin)
    pts = np.asarray(points_m, dtype=np.float64)
    ground_end_m = float(m.ground_at_m(pts[-1, :2])) if m.has_terrain else 0.0
    hold_s = sum(a.hold_s for a in actions.values())
    timing = sortie_time(model, pts, home, ground_end_m, end=end, hold_s=hold_s)
    own = {**metrics, "flight_time_s": timing.total_s}
    return Sortie(vehicle, 0, home, pts, work_leg, actions, timing, own, sites)
