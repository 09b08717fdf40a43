"""The flight and the rally points against the mission's geofence.

Every inclusion shape (polygon or circle) must hold the whole flown line, and no exclusion shape
may: MAVLink's fence items say "the vehicle must stay within (outside) this area" of each. Rally
points, where the vehicle may be sent instead of home, must lie inside the fence too.
"""

from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry import Polygon

from scoutgcs.check.findings import Finding, Severity, runs
from scoutgcs.check.flown import FlownLine
from scoutgcs.mission.fence import FenceShapes, fence_shapes
from scoutgcs.mission.geo import GeoOrigin, geodetic2enu
from scoutgcs.mission.items import MissionItem
from scoutgcs.trajectory import FloatArray


def _local(lat: FloatArray, lon: FloatArray, frame: GeoOrigin) -> FloatArray:
    enu = geodetic2enu(lat, lon, frame.alt_amsl_m, frame)
    return np.asarray(enu[..., :2], dtype=np.float64).reshape(-1, 2)


def breaches(
    shapes: FenceShapes, xy_m: FloatArray, frame: GeoOrigin
) -> list[tuple[str, FloatArray]]:
    """For each fence shape, its name and where (bool per point) the points break it."""
    x, y = xy_m[:, 0], xy_m[:, 1]
    found: list[tuple[str, FloatArray]] = []
    for number, polygon in enumerate(shapes.polygons):
        vertices = np.asarray(polygon.vertices_deg, dtype=np.float64)
        ring = _local(vertices[:, 0], vertices[:, 1], frame)
        shape = Polygon(ring)
        kind = "inclusion" if polygon.inclusion else "exclusion"
        if polygon.inclusion:
            out = ~shapely.intersects_xy(shape, x, y)
        else:
            out = shapely.contains_xy(shape, x, y)
        found.append((f"{kind} polygon {number + 1}", np.asarray(out, dtype=bool)))
    for number, circle in enumerate(shapes.circles):
        centre = _local(np.array([circle.center_deg[0]]), np.array([circle.center_deg[1]]), frame)
        dist = np.hypot(x - centre[0, 0], y - centre[0, 1])
        kind = "inclusion" if circle.inclusion else "exclusion"
        out = dist > circle.radius_m if circle.inclusion else dist < circle.radius_m
        found.append((f"{kind} circle {number + 1}", np.asarray(out, dtype=bool)))
    return found


Lists = list[tuple[str, tuple[MissionItem, ...]]]
"""Fence or rally lists with the file each came from ("" for the mission file's own)."""


def _named(name: str, source: str) -> str:
    return f"{name} ({source})" if source else name


def fence_findings(
    fences: Lists, rallies: Lists, line: FlownLine | None, file: str
) -> list[Finding]:
    """The flight and every rally point against every fence list."""
    fences = [(src, items) for src, items in fences if items]
    located = [(src, r) for src, items in rallies for r in items if r.located]
    if not fences:
        return []
    if line is not None:
        frame = line.route.frame
    elif located:
        first = located[0][1]
        frame = GeoOrigin(first.lat_deg, first.lon_deg, 0.0)
    else:
        return []
    found: list[Finding] = []
    for source, items in fences:
        shapes = fence_shapes(items)
        if line is not None:
            for name, out in breaches(shapes, line.xy_m, frame):
                verb = "leaves" if name.startswith("inclusion") else "enters"
                for lo, _hi in runs(out):
                    found.append(
                        Finding(
                            "geofence",
                            Severity.ERROR,
                            f"the flight {verb} the fence's {_named(name, source)}",
                            file,
                            item=int(line.item[lo]),
                            lat_deg=float(line.lat_deg[lo]),
                            lon_deg=float(line.lon_deg[lo]),
                        )
                    )
        if not located:
            continue
        lat = np.array([r.lat_deg for _, r in located])
        lon = np.array([r.lon_deg for _, r in located])
        for name, out in breaches(shapes, _local(lat, lon, frame), frame):
            for k in np.flatnonzero(out):
                rally_source, rally = located[k]
                found.append(
                    Finding(
                        "rally",
                        Severity.ERROR,
                        f"{_named(f'rally point {rally.seq}', rally_source)} is outside the "
                        f"fence's {_named(name, source)}",
                        file,
                        item=rally.seq,
                        lat_deg=float(lat[k]),
                        lon_deg=float(lon[k]),
                    )
                )
    return found
