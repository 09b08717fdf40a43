"""Climb and descent angles of the straight legs, and the climbs a terrain-following leg demands.

A leg between waypoints in the relative or AMSL frame climbs linearly, so its angle is the
angle between its ends. A terrain-following leg holds a height above the ground beneath, so the
vehicle climbs as the terrain does: the climb over every ``CHECK_TERRAIN_WINDOW_M`` of it is
judged (shorter bumps, a DTM's cell-to-cell noise, are not chased by the altitude controller),
and a cliff under the leg demands a climb no vehicle limit allows. Vertical take-offs, landings
and RTL climbs are not legs (the autopilot flies them straight up or down).
"""

from __future__ import annotations

import numpy as np

from scoutgcs.check.findings import Finding, Severity, runs
from scoutgcs.check.flown import FlownLine
from scoutgcs.check.limits import CheckLimits
from scoutgcs.config import CHECK_CLIMB_ANGLE_TOL_DEG, CHECK_TERRAIN_WINDOW_M
from scoutgcs.mission.geo import enu2geodetic
from scoutgcs.trajectory import FloatArray

_MIN_LEG_M = 1e-6
"""Legs shorter than this horizontally are vertical moves, not climbs at an angle."""


def leg_angles_deg(line: FlownLine) -> FloatArray:
    """The angle from the horizontal of each path leg (NaN for vertical moves), (M - 1,).

    On a terrain-following stretch, the angle at a point is the climb over the next
    ``CHECK_TERRAIN_WINDOW_M`` of it (or what is left of the stretch).
    """
    p = line.path_m
    if len(p) < 2:
        return np.zeros(0)
    dh = np.linalg.norm(np.diff(p[:, :2], axis=0), axis=1)
    dz = np.diff(p[:, 2])
    angle = np.degrees(np.arctan2(dz, np.maximum(dh, _MIN_LEG_M)))
    terrain = line.path_terrain[1:]
    for lo, hi in runs(terrain):
        along = np.concatenate([[0.0], np.cumsum(dh[lo:hi])])
        ahead = np.searchsorted(along, along[:-1] + CHECK_TERRAIN_WINDOW_M)
        ahead = np.clip(ahead, np.arange(1, hi - lo + 1), hi - lo)
        start = np.arange(hi - lo)
        rise = p[lo + ahead, 2] - p[lo + start, 2]
        run_m = along[ahead] - along[start]
        angle[lo:hi] = np.degrees(np.arctan2(rise, np.maximum(run_m, _MIN_LEG_M)))
    return np.where(dh > _MIN_LEG_M, angle, np.nan)


def _where(line: FlownLine, point: int) -> tuple[float, float]:
    x, y, _ = line.path_m[point]
    lat, lon, _ = enu2geodetic(np.array([x, y, 0.0]), line.route.frame)
    return float(lat), float(lon)  # type: ignore[arg-type]


def climb_findings(line: FlownLine, limits: CheckLimits, file: str) -> list[Finding]:
    angles = leg_angles_deg(line)
    terrain = line.path_terrain[1:] if len(angles) else np.zeros(0, dtype=bool)
    found: list[Finding] = []
    with np.errstate(invalid="ignore"):
        up = angles > limits.max_climb_deg + CHECK_CLIMB_ANGLE_TOL_DEG
        down = angles < -(limits.max_descent_deg + CHECK_CLIMB_ANGLE_TOL_DEG)
    for mask, word, limit in (
        (up, "climbs", limits.max_climb_deg),
        (down, "descends", limits.max_descent_deg),
    ):
        for lo, hi in runs(mask & ~terrain):
            for leg in range(lo, hi):
                found.append(_leg_finding(line, leg, angles, word, limit, file))
        for lo, hi in runs(mask & terrain):
            leg = lo + int(np.nanargmax(np.abs(angles[lo:hi])))
            found.append(_terrain_finding(line, leg, lo, hi, angles, word, limit, file))
    return found


def _leg_finding(
    line: FlownLine, leg: int, angles: FloatArray, word: str, limit: float, file: str
) -> Finding:
    lat, lon = _where(line, leg + 1)
    check = "climb" if word == "climbs" else "descent"
    return Finding(
        check,
        Severity.ERROR,
        f"the leg {word} at {abs(angles[leg]):.1f} deg, over the limit {limit:.1f} deg",
        file,
        item=int(line.path_item[leg + 1]),
        lat_deg=lat,
        lon_deg=lon,
    )


def _terrain_finding(
    line: FlownLine,
    leg: int,
    lo: int,
    hi: int,
    angles: FloatArray,
    word: str,
    limit: float,
    file: str,
) -> Finding:
    lat, lon = _where(line, leg + 1)
    rise = float(line.path_m[hi, 2] - line.path_m[lo, 2])
    run_m = float(np.linalg.norm(line.path_m[hi, :2] - line.path_m[lo, :2]))
    return Finding(
        "terrain-follow",
        Severity.ERROR,
        f"following the terrain, the vehicle {word} at {abs(angles[leg]):.1f} deg (limit "
        f"{limit:.1f} deg): {abs(rise):.1f} m in {run_m:.1f} m",
        file,
        item=int(line.path_item[leg + 1]),
        lat_deg=lat,
        lon_deg=lon,
    )


def climb_figures(line: FlownLine) -> dict[str, float | None]:
    angles = leg_angles_deg(line)
    finite = angles[np.isfinite(angles)]
    if not len(finite):
        return {"max_climb_deg": None, "max_descent_deg": None}
    return {
        "max_climb_deg": max(float(finite.max()), 0.0) + 0.0,
        "max_descent_deg": max(float(-finite.min()), 0.0) + 0.0,
    }
