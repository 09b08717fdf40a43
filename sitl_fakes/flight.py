"""A kinematic stand-in for a multicopter flying a stored mission (no IO, no clock of its own).

It moves at a constant speed, straight from item to item, and reports what a real vehicle would
stream: the current item, each reached item, and the end of the flight at LAND or RTL. Good enough
to check progress reporting, not a flight model.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from scoutgcs.mission.items import GLOBAL_FRAMES, MavCmd, MavFrame, MissionItem

EARTH_RADIUS_M = 6_378_137.0
ARRIVAL_TOLERANCE_M = 0.5
ABSOLUTE_FRAMES = frozenset({MavFrame.GLOBAL, MavFrame.GLOBAL_INT})
_NAV_WITH_POSITION = frozenset(
    {
        MavCmd.NAV_WAYPOINT,
        MavCmd.NAV_LOITER_UNLIM,
        MavCmd.NAV_LOITER_TURNS,
        MavCmd.NAV_LOITER_TIME,
        MavCmd.NAV_LOITER_TO_ALT,
        MavCmd.NAV_SPLINE_WAYPOINT,
        MavCmd.NAV_TAKEOFF,
        MavCmd.NAV_VTOL_TAKEOFF,
        MavCmd.NAV_LAND,
        MavCmd.NAV_VTOL_LAND,
    }
)
_LANDINGS = frozenset({MavCmd.NAV_LAND, MavCmd.NAV_VTOL_LAND, MavCmd.NAV_RETURN_TO_LAUNCH})


@dataclass(frozen=True)
class Position:
    """Where the simulated vehicle is: WGS84 degrees and height above home in metres."""

    lat_deg: float
    lon_deg: float
    rel_alt_m: float


@dataclass(frozen=True)
class FlightEvent:
    """``current`` (seq), ``reached`` (seq) or ``finished`` (seq of the last item flown)."""

    kind: str
    seq: int


class FlightSim:
    """Flies ``items`` from ``start_seq`` at ``speed_m_s``; :meth:`step` takes simulated seconds."""

    def __init__(
        self,
        items: Sequence[MissionItem],
        home: Position,
        home_alt_amsl_m: float,
        speed_m_s: float,
        start_seq: int,
    ) -> None:
        self._items = list(items)
        self._home = home
        self._home_alt_amsl_m = home_alt_amsl_m
        self._speed_m_s = speed_m_s
        self.position = home
        self.seq = start_seq
        self.state = "flying"
        """``flying``, then ``landed`` (LAND/RTL) or ``complete`` (list ran out in the air)."""
        self.reached: list[int] = []
        self._pending: list[FlightEvent] = [FlightEvent("current", start_seq)]

    @property
    def finished(self) -> bool:
        return self.state != "flying"

    def _target(self, item: MissionItem) -> Position | None:
        cmd = item.command
        here = self.position
        if cmd == MavCmd.NAV_RETURN_TO_LAUNCH:
            return Position(self._home.lat_deg, self._home.lon_deg, here.rel_alt_m)
        if cmd not in _NAV_WITH_POSITION or item.frame not in GLOBAL_FRAMES:
            return None
        alt_m = item.z - self._home_alt_amsl_m if item.frame in ABSOLUTE_FRAMES else item.z
        if cmd in (MavCmd.NAV_LAND, MavCmd.NAV_VTOL_LAND):
            alt_m = 0.0
        if item.x == 0 and item.y == 0:  # "here": take off or land in place
            return Position(here.lat_deg, here.lon_deg, alt_m)
        return Position(item.x / 1e7, item.y / 1e7, alt_m)

    def _advance(self) -> None:
        item = self._items[self.seq]
        self.reached.append(self.seq)
        self._pending.append(FlightEvent("reached", self.seq))
        if item.command in _LANDINGS:
            if item.command == MavCmd.NAV_RETURN_TO_LAUNCH:
                self.position = Position(self.position.lat_deg, self.position.lon_deg, 0.0)
            self.state = "landed"
            self._pending.append(FlightEvent("finished", self.seq))
            return
        if self.seq + 1 >= len(self._items):
            self.state = "complete"
            self._pending.append(FlightEvent("finished", self.seq))
            return
        self.seq += 1
        self._pending.append(FlightEvent("current", self.seq))

    def step(self, dt_s: float) -> list[FlightEvent]:
        """Fly ``dt_s`` simulated seconds; return the events that happened, in order."""
        budget_m = self._speed_m_s * dt_s
        while not self.finished and self.seq < len(self._items):
            target = self._target(self._items[self.seq])
            if target is None:  # DO_/CONDITION_ items take effect at once
                self._advance()
                continue
            north_m, east_m, up_m = _offset_m(self.position, target)
            dist_m = math.sqrt(north_m**2 + east_m**2 + up_m**2)
            if dist_m <= budget_m + ARRIVAL_TOLERANCE_M:
                budget_m -= dist_m
                self.position = target
                self._advance()
                continue
            frac = budget_m / dist_m
            self.position = _moved(self.position, north_m * frac, east_m * frac, up_m * frac)
            break
        if not self.finished and self.seq >= len(self._items):
            self.state = "complete"
            self._pending.append(FlightEvent("finished", self.seq))
        events, self._pending = self._pending, []
        return events


def _offset_m(a: Position, b: Position) -> tuple[float, float, float]:
    """North, east, up metres from a to b (flat earth: fine over a mission's few km)."""
    north_m = math.radians(b.lat_deg - a.lat_deg) * EARTH_RADIUS_M
    east_m = (
        math.radians(b.lon_deg - a.lon_deg) * EARTH_RADIUS_M * math.cos(math.radians(a.lat_deg))
    )
    return north_m, east_m, b.rel_alt_m - a.rel_alt_m


def _moved(p: Position, north_m: float, east_m: float, up_m: float) -> Position:
    lat_deg = p.lat_deg + math.degrees(north_m / EARTH_RADIUS_M)
    cos_lat = max(math.cos(math.radians(p.lat_deg)), 1e-9)
    lon_deg = p.lon_deg + math.degrees(east_m / (EARTH_RADIUS_M * cos_lat))
    return Position(lat_deg, lon_deg, p.rel_alt_m + up_m)
