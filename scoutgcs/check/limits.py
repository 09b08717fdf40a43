"""The limits a mission is checked against (the vehicle's and the airspace's)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from scoutgcs.config import VehicleLimits
from scoutgcs.errors import ConfigError
from scoutgcs.flight_time import FlightTimeModel

_V = VehicleLimits()


@dataclass(frozen=True)
class CheckLimits:
    """What the flight must keep to. Angles are from the horizontal, in degrees."""

    radius_m: float = _V.radius_m
    """Vehicle radius plus safety margin: nothing may stand this close horizontally at or above
    the flight altitude."""
    min_agl_m: float = _V.min_alt_m
    """Lowest height above the ground beneath."""
    max_alt_m: float = _V.max_alt_m
    """Highest height above the ground beneath (the ceiling)."""
    max_climb_deg: float = math.degrees(math.atan(_V.max_climb_slope))
    max_descent_deg: float = math.degrees(math.atan(_V.max_climb_slope))
    max_flight_time_s: float | None = None
    flight_time: FlightTimeModel = field(default_factory=FlightTimeModel)

    def __post_init__(self) -> None:
        for name, low in (("radius_m", 0.0), ("min_agl_m", -math.inf), ("max_alt_m", 0.0)):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= low):
                raise ConfigError(
                    f"check limit {name} {value!r}: expected a finite number >= {low}"
                )
        for name in ("max_climb_deg", "max_descent_deg"):
            value = getattr(self, name)
            if not (math.isfinite(value) and 0.0 < value <= 90.0):
                raise ConfigError(f"check limit {name} {value!r}: expected degrees in (0, 90]")
        if self.max_flight_time_s is not None and not (
            math.isfinite(self.max_flight_time_s) and self.max_flight_time_s > 0
        ):
            raise ConfigError(
                f"check limit max_flight_time_s {self.max_flight_time_s!r}: expected seconds > 0"
            )
        if self.min_agl_m >= self.max_alt_m:
            raise ConfigError(
                f"check limits: min AGL {self.min_agl_m:g} m is not below the ceiling "
                f"{self.max_alt_m:g} m"
            )


def slope_angle_deg(climb_m: float, step_m: float) -> float:
    """The angle of a climb of ``climb_m`` per ``step_m`` of horizontal travel."""
    return math.degrees(math.atan2(climb_m, step_m))
