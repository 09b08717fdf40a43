"""One flight-time model: how long a multicopter takes to fly a sortie, for every job and check.

Every figure of flight time (the time objective's cost, sortie splitting under
``--max-flight-time``, each sortie's reported time, and ``scoutgcs check``) comes from here, so a
limit that planning holds is the limit the check measures. The model follows ArduPilot's waypoint
navigation with its default parameters:

- a leg takes the longer of its horizontal distance at cruise speed and its climb or descent at
  the vertical rate (WPNAV_SPEED_UP / WPNAV_SPEED_DN); the altitude is linear along the leg;
- the take-off climbs from the ground at home to the first waypoint's height at the climb rate;
- the landing descends at the descent rate down to ``LAND_ALT_LOW_M`` above the ground, then at
  ``LAND_SPEED_M_S`` (LAND_SPEED) for the last metres;
- a turn of angle theta at a vertex costs the time lost braking and accelerating the part of the
  velocity that changes: ``(speed / accel) x (1 - cos theta) / 2``, zero when flying straight on
  and ``speed / accel`` for a full reversal (WPNAV_ACCEL);
- holds (hover pictures, loiters) add their duration.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from scoutgcs.config import (
    CLIMB_RATE_M_S,
    DESCENT_RATE_M_S,
    FLIGHT_TIME_VERTICAL_LEG_M,
    LAND_ALT_LOW_M,
    LAND_SPEED_M_S,
    MISSION_SPEED_M_S,
    WPNAV_ACCEL_M_S2,
)
from scoutgcs.errors import ConfigError
from scoutgcs.trajectory import FloatArray


@dataclass(frozen=True)
class FlightTimeModel:
    """The vehicle speeds that set a flight's duration (defaults: ArduPilot Copter's)."""

    cruise_speed_m_s: float = MISSION_SPEED_M_S
    climb_rate_m_s: float = CLIMB_RATE_M_S
    descent_rate_m_s: float = DESCENT_RATE_M_S
    accel_m_s2: float = WPNAV_ACCEL_M_S2
    land_speed_m_s: float = LAND_SPEED_M_S
    land_alt_low_m: float = LAND_ALT_LOW_M

    def __post_init__(self) -> None:
        for name in (
            "cruise_speed_m_s",
            "climb_rate_m_s",
            "descent_rate_m_s",
            "accel_m_s2",
            "land_speed_m_s",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ConfigError(f"flight-time model {name} {value!r}: expected a number > 0")
        if not (math.isfinite(self.land_alt_low_m) and self.land_alt_low_m >= 0):
            raise ConfigError(
                f"flight-time model land_alt_low_m {self.land_alt_low_m!r}: expected >= 0 m"
            )

    def leg_times_s(self, points_m: FloatArray) -> FloatArray:
        """Time of each straight leg of ``points_m`` (N, 3): (N - 1,) seconds."""
        pts = np.asarray(points_m, dtype=np.float64).reshape(-1, 3)
        if len(pts) < 2:
            return np.zeros(0)
        horizontal_m = np.linalg.norm(np.diff(pts[:, :2], axis=0), axis=1)
        dz_m = np.diff(pts[:, 2])
        vertical_s = np.where(dz_m > 0, dz_m / self.climb_rate_m_s, -dz_m / self.descent_rate_m_s)
        leg_s: FloatArray = np.maximum(horizontal_m / self.cruise_speed_m_s, vertical_s)
        return leg_s

    def turn_times_s(self, points_m: FloatArray) -> FloatArray:
        """Time lost turning at each interior vertex of ``points_m`` (N, 3): (N - 2,) seconds.

        Only the horizontal direction counts; a vertex where either leg is (almost) vertical or
        of zero length costs nothing here, since its leg time already holds the stop.
        """
        pts = np.asarray(points_m, dtype=np.float64).reshape(-1, 3)
        if len(pts) < 3:
            return np.zeros(0)
        d = np.diff(pts[:, :2], axis=0)
        n = np.linalg.norm(d, axis=1)
        a, b, na, nb = d[:-1], d[1:], n[:-1], n[1:]
        ok = (na > FLIGHT_TIME_VERTICAL_LEG_M) & (nb > FLIGHT_TIME_VERTICAL_LEG_M)
        cos = np.ones(len(a))
        cos[ok] = np.clip((a[ok] * b[ok]).sum(axis=1) / (na[ok] * nb[ok]), -1.0, 1.0)
        lost_s: FloatArray = (self.cruise_speed_m_s / self.accel_m_s2) * (1.0 - cos) / 2.0
        return lost_s

    def takeoff_s(self, climb_m: float) -> float:
        """Vertical take-off from the ground to ``climb_m`` above it."""
        return max(climb_m, 0.0) / self.climb_rate_m_s

    def landing_s(self, descent_m: float) -> float:
        """Vertical landing from ``descent_m`` above the ground: fast, then slow near it."""
        h = max(descent_m, 0.0)
        slow_m = min(h, self.land_alt_low_m)
        return (h - slow_m) / self.descent_rate_m_s + slow_m / self.land_speed_m_s

    def sortie(
        self,
        points_m: FloatArray,
        *,
        takeoff_climb_m: float | None,
        landing_descent_m: float | None,
        hold_s: float = 0.0,
    ) -> SortieTime:
        """The time of one sortie flying the polyline ``points_m`` (N, 3).

        ``takeoff_climb_m`` is the first point's height above the ground at take-off (None: the
        flight starts airborne); ``landing_descent_m`` likewise at the end (None: it ends in the
        air, e.g. a return to launch is already part of the polyline).
        """
        legs = self.leg_times_s(points_m)
        turns = self.turn_times_s(points_m)
        return SortieTime(
            takeoff_s=0.0 if takeoff_climb_m is None else self.takeoff_s(takeoff_climb_m),
            legs_s=float(legs.sum()),
            turns_s=float(turns.sum()),
            holds_s=float(max(hold_s, 0.0)),
            landing_s=0.0 if landing_descent_m is None else self.landing_s(landing_descent_m),
        )


@dataclass(frozen=True)
class SortieTime:
    """A sortie's duration, by part, in seconds."""

    takeoff_s: float
    legs_s: float
    turns_s: float
    holds_s: float
    landing_s: float

    @property
    def total_s(self) -> float:
        return self.takeoff_s + self.legs_s + self.turns_s + self.holds_s + self.landing_s

    def as_dict(self) -> dict[str, float]:
        """The parts and the total, for summaries and ``--json`` (all finite)."""
        return {
            "takeoff_s": self.takeoff_s,
            "legs_s": self.legs_s,
            "turns_s": self.turns_s,
            "holds_s": self.holds_s,
            "landing_s": self.landing_s,
            "total_s": self.total_s,
        }
