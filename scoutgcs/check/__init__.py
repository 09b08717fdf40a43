"""``scoutgcs check``: the preflight check of any mission file, by a code path of its own.

A mission file (ours, or one QGroundControl, Mission Planner or MAVProxy wrote) is read into the
line the autopilot flies (:mod:`.flown`), sampled densely against the map, the DSM and the DTM
(:mod:`.surface`: :mod:`.grid_surface` for local maps, :mod:`.raster_surface` for GeoTIFFs read by
window), and judged by each check: :mod:`.clearance` (collision within the vehicle radius,
height above the ground), :mod:`.climb` (climb and descent angles, terrain following),
:mod:`.home` (home against the ground), :mod:`.endurance` (flight time), :mod:`.geofence`
(the fence and rally points) and :mod:`.fleet` (several vehicles at once). :mod:`.run` wires them
and :mod:`.report` writes the result. Nothing here uses the planner's verification or altitude
code, so the check can catch the planner's own mistakes.
"""

from __future__ import annotations

from scoutgcs.check.findings import Finding, Severity
from scoutgcs.check.limits import CheckLimits
from scoutgcs.check.run import CheckReport, FileReport, MapSpec, check_missions

__all__ = [
    "CheckLimits",
    "CheckReport",
    "FileReport",
    "Finding",
    "MapSpec",
    "Severity",
    "check_missions",
]
