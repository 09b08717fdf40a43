"""What the map page shows, as JSON-ready values, taken from missions as their files hold them.

The page draws the missions (the items a vehicle stores), never a planner's own idea of the
flight: the line is the one the preflight check judges (:func:`scoutgcs.check.flown.route` and
:func:`~scoutgcs.check.flown.fly`, each item's altitude in its own frame, terrain-following legs
following the ground) sampled against the same map surface. So the page shows what the written
files make a vehicle fly: every positioned item with its command and its altitude in its frame,
the flown line from home, its altitude profile over the ground, the geofence and rally points.
Without a map the ground is taken as level with home, and the page says so.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from scoutgcs.check.flown import FlownLine, fly, route
from scoutgcs.check.surface import NoSurface, Surface
from scoutgcs.config import MISSION_SPEED_M_S
from scoutgcs.mission.fence import fence_shapes
from scoutgcs.mission.items import MavCmd, MavFrame, Mission
from scoutgcs.trajectory import FloatArray

PALETTE = (
    "#1f77b4",
    "#d62728",
    "#2ca02c",
    "#9467bd",
    "#ff7f0e",
    "#17becf",
    "#8c564b",
    "#e377c2",
)
"""One colour per flight (vehicle or sortie), in order."""
PROFILE_MAX_SAMPLES = 1500
"""Samples of the altitude profile per flight: enough for a screen, small for a 50 km flight."""
LINE_MAX_POINTS = 2500
"""Points of the flown line drawn on the map per flight (every item's point is kept)."""

FRAME_WORDS: dict[int, str] = {
    MavFrame.GLOBAL_RELATIVE_ALT: "above home",
    MavFrame.GLOBAL_RELATIVE_ALT_INT: "above home",
    MavFrame.GLOBAL: "AMSL",
    MavFrame.GLOBAL_INT: "AMSL",
    MavFrame.GLOBAL_TERRAIN_ALT: "above the terrain",
    MavFrame.GLOBAL_TERRAIN_ALT_INT: "above the terrain",
}
TAKEOFFS = frozenset({MavCmd.NAV_TAKEOFF, MavCmd.NAV_VTOL_TAKEOFF})
LANDINGS = frozenset({MavCmd.NAV_LAND, MavCmd.NAV_VTOL_LAND})


@dataclass(frozen=True)
class ProfileLimits:
    """Lines drawn on the profile: a floor above ground and a ceiling (None: not drawn)."""

    min_agl_m: float | None = None
    max_alt_m: float | None = None
    """Highest height above the ground beneath."""


def _command_name(command: int) -> str:
    try:
        return MavCmd(command).name
    except ValueError:
        return f"MAV_CMD {command}"


def _finite(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


def _rounded(value: float, digits: int) -> float | None:
    return round(value, digits) if math.isfinite(value) else None


def _frame_words(frame: int) -> str:
    return FRAME_WORDS.get(int(frame), f"in frame {frame}")


def marked(mission: Mission) -> list[int]:
    """The items the page marks: those with a place, and take-offs and landings (which act
    where the vehicle is), as flown; ArduPilot's home placeholder is home, not an item."""
    r = route(mission)
    if r is None:
        return []
    flown = {mv.item for mv in r.moves}
    items = {it.seq: it for it in mission.items}
    return [
        seq
        for seq in sorted(flown)
        if seq in items and (items[seq].located or items[seq].command in TAKEOFFS | LANDINGS)
    ]


def positioned_count(mission: Mission) -> int:
    """How many markers the page draws for ``mission``: its positioned items."""
    return len(marked(mission))


def flown_line(mission: Mission, surface: Surface | None) -> FlownLine | None:
    """The line ``mission`` makes a vehicle fly over ``surface`` (None: no map, the ground level
    with home), as the check flies it; None when it flies nowhere."""
    r = route(mission)
    if r is None or not r.flies:
        return None
    if surface is None:
        stated = r.home.file_amsl_m
        surface = NoSurface(stated if math.isfinite(stated) else 0.0)
    return fly(r, surface, 0.0, MISSION_SPEED_M_S)


def _thin(keep: np.ndarray, most: int) -> np.ndarray:
    """Indices to draw: every ``keep`` one plus an even stride, at most about ``most``."""
    n = len(keep)
    stride = max(1, math.ceil(n / most))
    chosen = keep.copy()
    chosen[::stride] = True
    chosen[-1] = True
    return np.flatnonzero(chosen)


def _distance_m(line: FlownLine) -> FloatArray:
    step = np.linalg.norm(np.diff(line.xy_m, axis=0), axis=1)
    out: FloatArray = np.concatenate([[0.0], np.cumsum(step)])
    return out


def flight_json(
    label: str,
    mission: Mission,
    color: str,
    surface: Surface | None = None,
    limits: ProfileLimits | None = None,
) -> dict[str, Any]:
    """One flight for the page: markers for its positioned items, its flown line, its profile."""
    line = flown_line(mission, surface)
    if line is None:
        return {
            "label": label, "color": color, "home": None, "items": [],
            "line": {"lat": [], "lon": [], "dist_m": [], "color_value": []},
            "color_range": None, "color_by": "altitude AMSL",
            "profile": {"dist_m": [], "flight_m": [], "datum": "AMSL"},
        }  # fmt: skip
    known_ground = surface is not None and bool(np.isfinite(line.samples.ground_amsl_m).any())
    agl = line.agl_m if known_ground else np.full(len(line.alt_amsl_m), np.nan)
    dist = _distance_m(line)
    items = {it.seq: it for it in mission.items}
    markers = []
    for seq in marked(mission):
        where = np.flatnonzero(line.item == seq)
        if not len(where):
            continue
        k = int(where[-1])  # where the item's move ends
        it = items[seq]
        top = np.flatnonzero(line.path_item == seq)
        amsl = float(line.path_m[int(top[-1]), 2]) if len(top) else float(line.alt_amsl_m[k])
        ground = float(line.samples.ground_amsl_m[k]) if known_ground else math.nan
        markers.append(
            {
                "seq": seq,
                "command": _command_name(it.command),
                "lat": float(line.lat_deg[k]),
                "lon": float(line.lon_deg[k]),
                "alt": _finite(it.z),
                "frame": _frame_words(it.frame),
                "amsl": _finite(amsl),
                "agl": _finite(amsl - ground),
            }
        )
    vertex = np.concatenate([[True], line.item[1:] != line.item[:-1]])
    shown = _thin(vertex, LINE_MAX_POINTS)
    color_values = agl if known_ground else line.alt_amsl_m
    finite = color_values[np.isfinite(color_values)]
    return {
        "label": label,
        "color": color,
        "home": {
            "lat": line.route.home.lat_deg,
            "lon": line.route.home.lon_deg,
            "amsl": _finite(line.home_amsl_m),
        },
        "items": markers,
        # Columns, rounded (0.01 m of position, 0.1 m along, 1 cm of height): a 50 km survey's
        # line stays small; the page's script rebuilds the points.
        "line": {
            "lat": [round(float(v), 7) for v in line.lat_deg[shown]],
            "lon": [round(float(v), 7) for v in line.lon_deg[shown]],
            "dist_m": [round(float(v), 1) for v in dist[shown]],
            "color_value": [_rounded(float(v), 2) for v in color_values[shown]],
        },
        "color_range": [float(finite.min()), float(finite.max())] if finite.size else None,
        "color_by": "height above ground" if known_ground else "altitude AMSL",
        "profile": _profile(line, dist, vertex, known_ground, limits),
    }


def _profile(
    line: FlownLine,
    dist: FloatArray,
    vertex: np.ndarray,
    known_ground: bool,
    limits: ProfileLimits | None,
) -> dict[str, Any]:
    """The flight, the ground and the obstacle tops over distance, as the samples have them; a
    vertical take-off or landing is drawn from its lowest to its highest altitude."""
    keep = _thin(vertex | line.vertical, PROFILE_MAX_SAMPLES)
    d = dist[keep]
    flight = line.alt_amsl_m[keep].astype(np.float64)
    ground = line.samples.ground_amsl_m[keep] if known_ground else None
    surface = line.samples.surface_amsl_m[keep] if known_ground else None
    # A climb or descent stands at one point as its lowest altitude: add its top beside it.
    tops = []
    for j, k in enumerate(keep):
        if line.vertical[k]:
            top = np.flatnonzero(line.path_item == line.item[k])
            if len(top):
                tops.append((j, float(line.path_m[int(top[-1]), 2])))
    for offset, (j, z) in enumerate(tops):
        at = j + offset + 1
        d = np.insert(d, at, d[at - 1])
        flight = np.insert(flight, at, z)
        if ground is not None and surface is not None:
            ground = np.insert(ground, at, ground[at - 1])
            surface = np.insert(surface, at, surface[at - 1])

    def listed(values: FloatArray | None) -> list[float | None] | None:
        if values is None or not np.isfinite(values).any():
            return None
        return [_rounded(float(v), 1) for v in values]

    out: dict[str, Any] = {
        "dist_m": [round(float(v), 1) for v in d],
        "flight_m": listed(flight),
        "ground_m": listed(ground),
        "surface_m": listed(surface),
        "datum": "AMSL",
    }
    if limits is not None and ground is not None:
        if limits.min_agl_m is not None:
            out["floor_m"] = listed(ground + limits.min_agl_m)
        if limits.max_alt_m is not None:
            out["ceiling_m"] = listed(ground + limits.max_alt_m)
    return out


def fence_json(mission: Mission) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """The fence polygons and circles of ``mission`` (an unreadable fence raises its error)."""
    shapes = fence_shapes(mission.fence)
    polygons = [
        {"inclusion": p.inclusion, "vertices": [list(v) for v in p.vertices_deg]}
        for p in shapes.polygons
    ]
    circles = [
        {"inclusion": c.inclusion, "center": list(c.center_deg), "radius_m": c.radius_m}
        for c in shapes.circles
    ]
    return polygons, circles


def rally_json(mission: Mission) -> list[dict[str, Any]]:
    return [
        {"lat": r.lat_deg, "lon": r.lon_deg, "alt": _finite(r.z), "frame": _frame_words(r.frame)}
        for r in mission.rally
        if r.located or r.command == MavCmd.NAV_RALLY_POINT
    ]
