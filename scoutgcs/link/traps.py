"""Traps other ground stations leave on a vehicle, recognised by their consequence.

scoutgcs cannot see what another tool did, only what the vehicle then does or holds. Two such
consequences are common enough to name (protocol.md A3, A10; MAVSDK mission_import.cpp):

- **A busy vehicle.** MAVProxy never ACKs the end of a download, so PX4 keeps that transfer open,
  refusing counts and ignoring clears, until its 5 s timeout.
- **A second home.** MAVSDK's Mission Planner importer adds a home as seq 0 for ArduPilot even when
  the .waypoints file already starts with one, so ArduPilot ends up holding the file's home line as
  its first real item: a waypoint on the ground at home.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from scoutgcs.config import GROUND_LEVEL_TOL_M
from scoutgcs.link.readback import frame_class
from scoutgcs.mission.items import Autopilot, MavCmd, MavFrame, MissionItem

BUSY_HINT = (
    "another ground station left a mission transfer open on the vehicle (MAVProxy, for one, "
    "never ACKs a download, and PX4 then stays busy for 5 s)"
)
BUSY_ADVICE = (
    "stop the other ground station's mission transfers (or wait for the vehicle's timeout), then "
    "upload again"
)


def second_home(items: Sequence[MissionItem], autopilot: Autopilot) -> str | None:
    """What to tell the user when ArduPilot's first real item is a waypoint on the ground at home
    (the home twice), else None. ``items`` is the mission list as downloaded (home at seq 0)."""
    if autopilot != Autopilot.ARDUPILOT or len(items) < 2:
        return None
    home, first = items[0], items[1]
    if first.command != MavCmd.NAV_WAYPOINT or not math.isfinite(first.z):
        return None
    kind = frame_class(first.frame)
    if kind == MavFrame.GLOBAL:
        above_home_m = first.z - home.z
    elif kind == MavFrame.GLOBAL_RELATIVE_ALT:
        above_home_m = first.z
    else:
        return None
    if abs(above_home_m) > GROUND_LEVEL_TOL_M:
        return None
    return (
        f"mission seq 1 is a waypoint at ground level ({above_home_m:+.1f} m from the home "
        "altitude): a second copy of the home, as MAVSDK's Mission Planner import adds to a "
        ".waypoints file that already has one; flown, it takes the vehicle to the ground. "
        "Upload the file with scoutgcs upload (or delete that item) before flying"
    )
