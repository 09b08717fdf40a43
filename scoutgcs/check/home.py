"""The mission's home against the ground at the take-off point.

Relative altitudes count from where the vehicle arms. A home the file places well above or
below the ground there (a plan that took a map corner's height, a QGC plan with a stale
altitude) shifts every relative waypoint by the difference: the check flies the mission from the
ground (or the roof) beneath home and reports the difference as an error.
"""

from __future__ import annotations

import math

from scoutgcs.check.findings import Finding, Severity
from scoutgcs.check.flown import FlownLine
from scoutgcs.config import CHECK_HOME_GROUND_TOL_M
from scoutgcs.mission.items import Autopilot


def home_findings(line: FlownLine, file: str) -> list[Finding]:
    home = line.route.home
    where = {"lat_deg": home.lat_deg, "lon_deg": home.lon_deg}
    ground, roof, stated = line.home_ground_amsl_m, line.home_surface_amsl_m, home.file_amsl_m
    # ArduPilot's item 0 is the home; other autopilots keep it apart from the items.
    item = 0 if home.source == "home" and line.route.autopilot == Autopilot.ARDUPILOT else None
    if not math.isfinite(stated):
        return [
            Finding(
                "home",
                Severity.WARNING,
                f"the file states no home; the flight starts at {home.source} on the ground "
                f"({line.home_amsl_m:.1f} m AMSL)",
                file,
                item=item,
                **where,
            )
        ]
    if not math.isfinite(ground):
        return []
    off_ground = stated - ground
    if abs(off_ground) <= CHECK_HOME_GROUND_TOL_M:
        return []
    if math.isfinite(roof) and abs(stated - roof) <= CHECK_HOME_GROUND_TOL_M:
        return [
            Finding(
                "home",
                Severity.WARNING,
                f"home {stated:.1f} m AMSL is on a roof, {off_ground:.1f} m above the ground",
                file,
                item=item,
                **where,
            )
        ]
    side = "above" if off_ground > 0 else "below"
    return [
        Finding(
            "home",
            Severity.ERROR,
            f"home {stated:.1f} m AMSL is {abs(off_ground):.1f} m {side} the ground "
            f"({ground:.1f} m AMSL) at the take-off point (tolerance "
            f"{CHECK_HOME_GROUND_TOL_M:g} m); relative altitudes count from the ground there",
            file,
            item=item,
            **where,
        )
    ]
