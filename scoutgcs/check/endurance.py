"""The flight's duration under the one flight-time model, and when the vehicle is where.

The sortie time is :meth:`FlightTimeModel.sortie` of the flown path (take-off climb, legs, turns,
holds, landing); legs after a DO_CHANGE_SPEED are timed at that speed. The same figures give the
time at each sample of the flown line, which the fleet check compares between vehicles.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from scoutgcs.check.findings import Finding, Severity
from scoutgcs.check.flown import FlownLine
from scoutgcs.check.limits import CheckLimits
from scoutgcs.flight_time import FlightTimeModel, SortieTime
from scoutgcs.trajectory import FloatArray


@dataclass(frozen=True)
class Timeline:
    """The sortie's time, and the arrival and departure time at each path point (s)."""

    sortie: SortieTime
    arrive_s: FloatArray
    depart_s: FloatArray
    leg_s: FloatArray


def timeline(line: FlownLine, model: FlightTimeModel) -> Timeline:
    path = line.path_m
    speeds = line.path_speed_m_s
    holds = line.path_hold_s
    legs = np.zeros(max(len(path) - 1, 0))
    turns = np.zeros(len(path))
    for speed in np.unique(speeds):
        m = dataclasses.replace(model, cruise_speed_m_s=float(speed))
        mask = speeds == speed
        legs[mask] = m.leg_times_s(path)[mask]
        if len(path) > 2:
            # A turn at a vertex is braked at the speed of the leg leaving it.
            leaving = mask[1:]
            turns[1:-1][leaving] = m.turn_times_s(path)[leaving]
    takeoff = model.takeoff_s(line.takeoff_climb_m)
    landing = None if line.landing_descent_m is None else line.landing_descent_m
    if len(np.unique(speeds)) <= 1:
        # One cruise speed (the usual case): the model's own sortie sum.
        m = model if not len(speeds) else dataclasses.replace(model, cruise_speed_m_s=speeds[0])
        sortie = m.sortie(
            path,
            takeoff_climb_m=line.takeoff_climb_m,
            landing_descent_m=landing,
            hold_s=float(holds.sum()),
        )
    else:
        sortie = SortieTime(
            takeoff_s=takeoff,
            legs_s=float(legs.sum()),
            turns_s=float(turns.sum()),
            holds_s=float(holds.sum()),
            landing_s=0.0 if landing is None else model.landing_s(landing),
        )
    # Arrive at point j after the take-off, the legs before it and the holds and turns at the
    # points before it; depart after its own hold and turn.
    stay = holds + turns
    before = np.concatenate([[0.0], np.cumsum(legs)]) + np.concatenate(
        [[0.0], np.cumsum(stay)[:-1]]
    )
    arrive = takeoff + before
    depart = arrive + stay
    return Timeline(sortie, arrive, depart, legs)


def sample_times_s(line: FlownLine, tl: Timeline) -> FloatArray:
    """When the vehicle passes each sample, seconds after the take-off began."""
    p = line.sample_point
    leg = np.concatenate([tl.leg_s, [0.0]])
    return np.asarray(tl.depart_s[p] + line.sample_frac * leg[p], dtype=np.float64)


def endurance_findings(
    line: FlownLine, tl: Timeline, limits: CheckLimits, file: str
) -> list[Finding]:
    limit = limits.max_flight_time_s
    total = tl.sortie.total_s
    if limit is None or total <= limit:
        return []
    parts = ", ".join(
        f"{k.removesuffix('_s')} {v:.0f} s"
        for k, v in tl.sortie.as_dict().items()
        if k != "total_s"
    )
    return [
        Finding(
            "flight-time",
            Severity.ERROR,
            f"the sortie takes {total:.1f} s, over the limit {limit:g} s ({parts})",
            file,
        )
    ]
