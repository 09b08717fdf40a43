"""Sharing a task over vehicles and cutting each share into sorties, for every kind of task.

A task here is an ordered list of units with a cost estimate for any run of them; ``plan`` turns
a run into a verified flight. Each vehicle gets a balanced contiguous share
(:func:`scoutgcs.fleet.assign.fleet_shares`) at its own altitude band, and each share becomes as
few sorties as the :class:`Endurance` allows (:func:`scoutgcs.tasks.split.sorties`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from typing import TypeVar

from scoutgcs.config import MissionSettings, PlannerSettings
from scoutgcs.deadline import check_deadline

T = TypeVar("T")


@dataclass(frozen=True)
class Endurance:
    """What one sortie may use; None = no limit."""

    max_distance_m: float | None = None
    max_flight_time_s: float | None = None
    speed_m_s: float = MissionSettings().speed_m_s

    @property
    def limited(self) -> bool:
        return self.max_distance_m is not None or self.max_flight_time_s is not None

    def fits(self, distance_m: float, hold_s: float) -> bool:
        """Whether a flight of ``distance_m`` with ``hold_s`` of holds is within every limit."""
        return (self.max_distance_m is None or distance_m <= self.max_distance_m) and (
            self.max_flight_time_s is None
            or self.flight_time_s(distance_m, hold_s) <= self.max_flight_time_s
        )

    def too_big(self, unit: str, distance_m: float, hold_s: float) -> str:
        """Why ``unit`` cannot be flown at all: what it needs against the limits."""
        limits = []
        if self.max_distance_m is not None:
            limits.append(f"--max-distance {self.max_distance_m:g} m")
        if self.max_flight_time_s is not None:
            limits.append(f"--max-flight-time {self.max_flight_time_s:g} s")
        return (
            f"{unit} alone needs {distance_m:.0f} m, "
            f"{self.flight_time_s(distance_m, hold_s):.0f} s from take-off and back: "
            f"over {' and '.join(limits)}"
        )

    def flight_time_s(self, distance_m: float, hold_s: float) -> float:
        return distance_m / self.speed_m_s + hold_s


def share_and_split(
    n_units: int,
    vehicles: int,
    settings: PlannerSettings,
    endurance: Endurance,
    *,
    cost_m: Callable[[int, int], float],
    hold_estimate_s: Callable[[int, int], float],
    plan: Callable[[int, int, PlannerSettings, bool], T],
    length_m: Callable[[T], float],
    hold_s: Callable[[T], float],
    unit_name: Callable[[int], str],
) -> list[tuple[int, int, T]]:
    """(vehicle, sortie, flight) for every flight; ``plan(i, j, settings, last_of_share)``
    flies units [i, j) of the order."""
    from scoutgcs.fleet.assign import fleet_heights_m, fleet_shares
    from scoutgcs.tasks.split import sorties

    out: list[tuple[int, int, T]] = []
    shares = fleet_shares(n_units, vehicles, cost_m)
    heights = fleet_heights_m(settings.scout_height_m, len(shares))
    for v, ((lo, hi), height_m) in enumerate(zip(shares, heights, strict=True)):
        check_deadline("planning the flights of a fleet")
        own = dataclasses.replace(settings, scout_height_m=height_m)

        def run(i: int, j: int, lo: int = lo, hi: int = hi, own: PlannerSettings = own) -> T:
            return plan(lo + i, lo + j, own, lo + j == hi)

        def fits(i: int, j: int, lo: int = lo) -> bool:
            return endurance.fits(cost_m(lo + i, lo + j), hold_estimate_s(lo + i, lo + j))

        def planned_fits(f: T) -> bool:
            return endurance.fits(length_m(f), hold_s(f))

        def too_big(i: int, f: T, lo: int = lo) -> str:
            return endurance.too_big(unit_name(lo + i), length_m(f), hold_s(f))

        if endurance.limited:
            planned = sorties(hi - lo, fits, run, planned_fits, too_big)
        else:
            planned = [run(0, hi - lo)]
        out.extend((v, s, f) for s, f in enumerate(planned))
    return out
