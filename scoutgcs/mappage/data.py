"""What the map page shows, as JSON-ready values, taken from missions as their files hold them.

The page draws the missions (the items a vehicle stores), never a planner's own idea of the
flight, so it shows what the written files make a vehicle fly: every positioned item with its
command and its altitude in its own frame, the line flown from home through them, the geofence
and the rally points. Heights above ground need a ground model (:class:`Terrain`); without one
the page says so instead of guessing.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from scoutgcs.mission.fence import fence_shapes
from scoutgcs.mission.items import MavCmd, MavFrame, Mission, MissionItem, looks_like_home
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
EARTH_RADIUS_M = 6_371_008.8
"""Mean Earth radius, for distances along the flight (metres, to well under 0.5 %)."""

RELATIVE_FRAMES = frozenset({MavFrame.GLOBAL_RELATIVE_ALT, MavFrame.GLOBAL_RELATIVE_ALT_INT})
AMSL_FRAMES = frozenset({MavFrame.GLOBAL, MavFrame.GLOBAL_INT})
TERRAIN_FRAMES = frozenset({MavFrame.GLOBAL_TERRAIN_ALT, MavFrame.GLOBAL_TERRAIN_ALT_INT})
FRAME_WORDS = {
    **{f: "above home" for f in RELATIVE_FRAMES},
    **{f: "AMSL" for f in AMSL_FRAMES},
    **{f: "above the terrain" for f in TERRAIN_FRAMES},
}
TAKEOFFS = frozenset({MavCmd.NAV_TAKEOFF, MavCmd.NAV_VTOL_TAKEOFF})
LANDINGS = frozenset({MavCmd.NAV_LAND, MavCmd.NAV_VTOL_LAND})


class Terrain(Protocol):
    """The ground model under a flight, in AMSL metres at WGS84 points (NaN where unknown)."""

    def ground_amsl_m(self, lat_deg: FloatArray, lon_deg: FloatArray) -> FloatArray: ...

    def surface_amsl_m(self, lat_deg: FloatArray, lon_deg: FloatArray) -> FloatArray: ...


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


def _home(mission: Mission) -> tuple[float, float, float] | None:
    if mission.has_home:
        return (mission.home_lat_deg, mission.home_lon_deg, mission.home_alt_amsl_m)
    if mission.items and looks_like_home(mission.items[0]):
        first = mission.items[0]
        return (first.lat_deg, first.lon_deg, first.z)
    return None


def _finite(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


def haversine_m(
    lat1: FloatArray, lon1: FloatArray, lat2: FloatArray, lon2: FloatArray
) -> FloatArray:
    """Great-circle distances between point pairs, metres."""
    p1, p2 = np.radians(lat1), np.radians(lat2)
    dp, dl = p2 - p1, np.radians(np.asarray(lon2) - np.asarray(lon1))
    a = np.sin(dp / 2) ** 2 + np.cos(p1) * np.cos(p2) * np.sin(dl / 2) ** 2
    distance_m: FloatArray = 2 * EARTH_RADIUS_M * np.arcsin(np.sqrt(np.clip(a, 0.0, 1.0)))
    return distance_m


@dataclass(frozen=True)
class _Vertex:
    lat_deg: float
    lon_deg: float
    alt_m: float
    frame: int
    item: MissionItem | None


def _flown_vertices(mission: Mission, home: tuple[float, float, float] | None) -> list[_Vertex]:
    """Home on the ground, then each positioned item in order (a take-off climbs over its start,
    a landing or return ends on the ground), as the autopilot steps through them."""
    items = list(mission.items)
    if items and home is not None and mission.items and looks_like_home(items[0]):
        items = items[1:]
    out: list[_Vertex] = []
    here = (home[0], home[1]) if home is not None else None
    if home is not None:
        out.append(_Vertex(home[0], home[1], 0.0, MavFrame.GLOBAL_RELATIVE_ALT, None))
    for item in items:
        if not item.has_position:
            if item.command == MavCmd.NAV_RETURN_TO_LAUNCH and home is not None and out:
                last = out[-1]
                out.append(_Vertex(home[0], home[1], last.alt_m, last.frame, item))
                out.append(_Vertex(home[0], home[1], 0.0, MavFrame.GLOBAL_RELATIVE_ALT, item))
            continue
        if item.located:
            here = (item.lat_deg, item.lon_deg)
        elif item.command not in TAKEOFFS | LANDINGS or here is None:
            continue
        out.append(_Vertex(here[0], here[1], item.z, item.frame, item))
    return out


def flight_json(
    label: str,
    mission: Mission,
    color: str,
    terrain: Terrain | None = None,
    limits: ProfileLimits | None = None,
) -> dict[str, Any]:
    """One flight for the page: markers for its positioned items, its flown line, its profile."""
    home = _home(mission)
    vertices = _flown_vertices(mission, home)
    lat = np.array([v.lat_deg for v in vertices], dtype=float)
    lon = np.array([v.lon_deg for v in vertices], dtype=float)
    ground = terrain.ground_amsl_m(lat, lon) if terrain is not None and len(lat) else None
    amsl = np.full(len(vertices), math.nan)
    for k, v in enumerate(vertices):
        if v.frame in AMSL_FRAMES:
            amsl[k] = v.alt_m
        elif v.frame in RELATIVE_FRAMES and home is not None:
            amsl[k] = home[2] + v.alt_m
        elif v.frame in TERRAIN_FRAMES and ground is not None:
            amsl[k] = ground[k] + v.alt_m
    if home is not None and len(vertices) and vertices[0].item is None:
        amsl[0] = home[2]  # home stands on the ground at its own altitude
    agl = amsl - ground if ground is not None else np.full(len(vertices), math.nan)
    leg_m = haversine_m(lat[:-1], lon[:-1], lat[1:], lon[1:]) if len(lat) > 1 else np.zeros(0)
    dist = np.concatenate([[0.0], np.cumsum(leg_m)]) if len(lat) else np.zeros(0)
    color_values = agl if np.isfinite(agl).any() else amsl
    finite = color_values[np.isfinite(color_values)]
    markers = []
    for k, v in enumerate(vertices):
        if v.item is None or (not v.item.located and v.item.command not in TAKEOFFS | LANDINGS):
            continue
        markers.append(
            {
                "seq": v.item.seq,
                "command": _command_name(v.item.command),
                "lat": v.lat_deg,
                "lon": v.lon_deg,
                "alt": _finite(v.alt_m),
                "frame": FRAME_WORDS.get(MavFrame(v.frame), f"in frame {v.frame}")
                if v.frame in FRAME_WORDS
                else f"in frame {v.frame}",
                "amsl": _finite(amsl[k]),
                "agl": _finite(agl[k]),
            }
        )
    return {
        "label": label,
        "color": color,
        "home": None if home is None else {"lat": home[0], "lon": home[1], "amsl": home[2]},
        "items": markers,
        "line": [
            {
                "lat": float(lat[k]),
                "lon": float(lon[k]),
                "amsl": _finite(amsl[k]),
                "dist_m": float(dist[k]),
                "color_value": _finite(color_values[k]),
            }
            for k in range(len(vertices))
        ],
        "color_range": [float(finite.min()), float(finite.max())] if finite.size else None,
        "color_by": "height above ground" if np.isfinite(agl).any() else "altitude AMSL",
        "profile": _profile(lat, lon, amsl, dist, terrain, limits, vertices),
    }


def _profile(
    lat: FloatArray,
    lon: FloatArray,
    amsl: FloatArray,
    dist: FloatArray,
    terrain: Terrain | None,
    limits: ProfileLimits | None,
    vertices: Sequence[_Vertex],
) -> dict[str, Any]:
    """The flight, the ground and the obstacle tops over distance, sampled along the legs.

    A terrain-frame leg follows the ground between its ends, as the autopilot flies it.
    """
    if len(dist) < 2 or not np.isfinite(amsl).any():
        return {"dist_m": [], "flight_m": [], "datum": "AMSL"}
    n = int(min(PROFILE_MAX_SAMPLES, max(2 * len(dist), 200)))
    d = np.unique(np.concatenate([np.linspace(0.0, float(dist[-1]), n), dist]))
    slat, slon = np.interp(d, dist, lat), np.interp(d, dist, lon)
    ground = terrain.ground_amsl_m(slat, slon) if terrain is not None else None
    surface = terrain.surface_amsl_m(slat, slon) if terrain is not None else None
    flight = np.interp(d, dist, amsl)
    terrain_leg = np.array(
        [
            vertices[k + 1].frame in TERRAIN_FRAMES and vertices[k].frame in TERRAIN_FRAMES
            for k in range(len(vertices) - 1)
        ]
    )
    if ground is not None and terrain_leg.any():
        leg = np.clip(np.searchsorted(dist, d, side="right") - 1, 0, len(dist) - 2)
        rel = np.interp(d, dist, [v.alt_m if v.frame in TERRAIN_FRAMES else 0.0 for v in vertices])
        follows = terrain_leg[leg]
        flight = np.where(follows, ground + rel, flight)

    def listed(values: FloatArray | None) -> list[float | None] | None:
        if values is None or not np.isfinite(values).any():
            return None
        return [_finite(round(float(v), 2)) for v in values]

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
        {
            "lat": r.lat_deg,
            "lon": r.lon_deg,
            "alt": _finite(r.z),
            "frame": FRAME_WORDS.get(MavFrame(r.frame), "") if r.frame in FRAME_WORDS else "",
        }
        for r in mission.rally
        if r.located or r.command == MavCmd.NAV_RALLY_POINT
    ]


def positioned_count(mission: Mission) -> int:
    """How many markers the page draws for ``mission``: its positioned items."""
    return sum(
        1
        for v in _flown_vertices(mission, _home(mission))
        if v.item is not None and (v.item.located or v.item.command in TAKEOFFS | LANDINGS)
    )
