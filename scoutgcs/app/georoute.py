"""Endpoints and maps for a plan over georeferenced data: WGS84 or local points, the window read.

With ``coords="wgs84"`` points are (lat, lon[, height]) degrees; with ``local`` they are metres
east/north of the map's local origin (for a georeferenced file loaded whole: its south-west
corner). A georeferenced file is then read only around the points, with the local frame moved to
ENU at the start (home), and the points are returned in that frame.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from scoutgcs.errors import ConfigError
from scoutgcs.maps.base import ObstacleMap
from scoutgcs.trajectory import FloatArray
from scoutgcs.wording import local_position_text

if TYPE_CHECKING:
    from scoutgcs.app.userframe import UserFrame
    from scoutgcs.mission.geo import GeoOrigin

__all__ = [
    "COORDS",
    "RoutedMap",
    "load_job_map",
    "load_map_for_path",
    "origin_for_map",
    "parse_origin_flag",
    "route_map",
    "user_frame_for",
]

COORDS = ("local", "wgs84")

Point = Sequence[float | None]


@dataclass(frozen=True)
class RoutedMap:
    """The map a plan runs on and its points in the map's local frame (heights untouched)."""

    map: ObstacleMap
    start: tuple[float | None, ...]
    target: tuple[float | None, ...]
    via: tuple[tuple[float, float], ...]
    show: Callable[[float, float], str]
    """Writes a position of the map's local frame as the user typed their points."""


def _xy(point: Point, role: str, coords: str) -> tuple[float, float]:
    vals = list(point)
    if len(vals) < 2 or vals[0] is None or vals[1] is None:
        shape = "LAT,LON" if coords == "wgs84" else "X,Y"
        raise ConfigError(f"{role} {tuple(point)!r}: expected {shape}")
    return float(vals[0]), float(vals[1])


def _lonlat(point: Point, role: str) -> tuple[float, float]:
    lat, lon = _xy(point, role, "wgs84")
    if not (abs(lat) <= 90 and abs(lon) <= 180):
        raise ConfigError(f"{role} {lat},{lon}: expected LAT,LON in degrees (-90..90, -180..180)")
    return lon, lat


def _local2lonlat(source: str | Path, xy: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """Local metres of a georeferenced file loaded whole (ENU at its south-west corner) to WGS84."""
    from scoutgcs.geodata import source_reference
    from scoutgcs.geodata.georef import EnuFrame

    if not xy:
        return []
    ref_lon, ref_lat, ref_alt = source_reference(source)
    lon, lat, _ = EnuFrame(ref_lat, ref_lon, ref_alt).enu2lonlat(np.asarray(xy, dtype=np.float64))
    return [(float(a), float(b)) for a, b in zip(lon.tolist(), lat.tolist(), strict=True)]


def route_map(
    source: ObstacleMap | str | Path,
    start: Point,
    target: Point,
    via: Sequence[Point],
    *,
    coords: str = "local",
    ground: str | Path | None = None,
    area: Sequence[Point] = (),
    resolution_m: float | None = None,
) -> RoutedMap:
    """Load ``source`` for a plan between the points and give the points in its local frame."""
    from scoutgcs.geodata import GeoRequest, is_georeferenced, load_georeferenced
    from scoutgcs.geodata.georef import EnuFrame
    from scoutgcs.maps import load_map

    if coords not in COORDS:
        raise ConfigError(f"coords {coords!r} is not one of {', '.join(COORDS)}")
    roles = ["start", *(f"via point {i}" for i in range(len(via))), "target"]
    points = [start, *via, target]
    georef_file = not isinstance(source, ObstacleMap) and is_georeferenced(source)
    if isinstance(source, ObstacleMap) or not georef_file:
        if ground is not None:
            raise ConfigError(f"--ground needs a georeferenced map (GeoTIFF), not {source}")
        m = (
            source
            if isinstance(source, ObstacleMap)
            else load_map(source, resolution_m=resolution_m)
        )
        if coords == "local":
            return RoutedMap(
                m,
                tuple(start),
                tuple(target),
                tuple(_xy(v, "via", coords) for v in via),
                local_position_text,
            )
        if m.geo is None:
            raise ConfigError(
                f"--coords wgs84 needs a georeferenced map (GeoTIFF); {m.source or 'this map'} "
                "has no geodetic reference: give X,Y in local metres"
            )
        frame = EnuFrame(m.geo.lat_deg, m.geo.lon_deg, m.geo.alt_amsl_m)
        lonlat = [_lonlat(p, r) for p, r in zip(points, roles, strict=True)]
    else:
        if coords == "wgs84":
            lonlat = [_lonlat(p, r) for p, r in zip(points, roles, strict=True)]
            area_lonlat = [_lonlat(p, "area corner") for p in area]
        else:
            lonlat = _local2lonlat(
                source, [_xy(p, r, coords) for p, r in zip(points, roles, strict=True)]
            )
            area_lonlat = _local2lonlat(source, [_xy(p, "area corner", coords) for p in area])
        request = GeoRequest(
            home_lonlat=lonlat[0],
            points=tuple((r, lo, la) for r, (lo, la) in zip(roles, lonlat, strict=True)),
            area_lonlat=tuple(area_lonlat),
            resolution_m=resolution_m,
            ground=None if ground is None else Path(ground),
        )
        m = load_georeferenced(source, request)
        if ground is not None:
            m = dataclasses.replace(m, ground_source=str(ground))
        assert m.geo is not None
        frame = EnuFrame(m.geo.lat_deg, m.geo.lon_deg, m.geo.alt_amsl_m)
    ll = np.asarray(lonlat, dtype=np.float64)
    local = frame.lonlat2enu(ll[:, 0], ll[:, 1])[:, :2]

    def with_height(p: Point, xy: np.ndarray) -> tuple[float | None, ...]:
        extra = tuple(list(p)[2:3])
        return (float(xy[0]), float(xy[1]), *extra)

    from scoutgcs.mission.geo import GeoOrigin

    assert m.geo is not None
    shown = user_frame_for(
        source, coords, GeoOrigin(m.geo.lat_deg, m.geo.lon_deg, m.geo.alt_amsl_m)
    )
    return RoutedMap(
        m,
        with_height(start, local[0]),
        with_height(target, local[-1]),
        tuple((float(x), float(y)) for x, y in local[1:-1]),
        shown.show,
    )


def load_map_for_path(
    source: str,
    resolution_m: float | None,
    origin_deg: tuple[float, float, float] | None,
    waypoints_m: FloatArray,
    ground: str | None = None,
    *,
    ground_recorded: bool = True,
) -> ObstacleMap:
    """The map a path file was planned on, in the path's own frame.

    A georeferenced map is read around the waypoints with its local frame at the path's origin
    (home), so the path and the map line up, over the ``--ground`` model the plan used (recorded
    in the path file). A file from before that was recorded gets a note: its surface model is read
    as the ground. Other maps load as they are.
    """
    from scoutgcs.geodata import GeoRequest, is_georeferenced, load_georeferenced
    from scoutgcs.geodata.georef import EnuFrame
    from scoutgcs.maps import load_map

    if origin_deg is None or not is_georeferenced(source):
        return load_map(source, resolution_m=resolution_m)
    lat0, lon0, alt0 = origin_deg
    lon, lat, _ = EnuFrame(lat0, lon0, alt0).enu2lonlat(np.asarray(waypoints_m)[:, :2])
    points = tuple(
        (f"waypoint {i}", float(a), float(b))
        for i, (a, b) in enumerate(zip(lon.tolist(), lat.tolist(), strict=True))
    )
    request = GeoRequest(
        home_lonlat=(lon0, lat0),
        points=points,
        resolution_m=resolution_m,
        ground=None if ground is None else Path(ground),
    )
    m = load_georeferenced(source, request)
    if ground is not None:
        return dataclasses.replace(m, ground_source=ground)
    if ground_recorded:
        return m
    note = f"{source}: drawn without the ground model the plan may have used (not in the path file)"
    return dataclasses.replace(m, notes=(*m.notes, note))


def origin_for_map(m: ObstacleMap, origin_text: str | None) -> GeoOrigin | None:
    """The geodetic position of the map's local (0, 0, 0): a georeferenced map's own, else
    ``--origin LAT,LON,ALT``.

    A georeferenced map places itself, so an ``--origin`` beside it is refused; an origin
    without its altitude is refused too, since only a ground model could give it (a
    georeferenced map's, which places itself): a silent 0 m AMSL would put an AMSL mission
    underground.
    """
    from scoutgcs.mission.geo import GeoOrigin

    if m.geo is not None:
        if origin_text:
            raise ConfigError(
                f"--origin is not used with the georeferenced map {m.source}: home is the start "
                "on the ground, placed by the map"
            )
        return GeoOrigin(m.geo.lat_deg, m.geo.lon_deg, m.geo.alt_amsl_m)
    return parse_origin_flag(origin_text)


def parse_origin_flag(origin_text: str | None) -> GeoOrigin | None:
    """``--origin LAT,LON,ALT``; LAT,LON alone is refused (no ground model gives its altitude)."""
    from scoutgcs.mission.geo import GeoOrigin

    if not origin_text:
        return None
    if len([p for p in origin_text.split(",") if p.strip()]) == 2:
        raise ConfigError(
            f"--origin {origin_text}: give its altitude too, LAT,LON,ALT in metres AMSL "
            "(only a georeferenced map's ground model could supply it, and it places itself)"
        )
    return GeoOrigin.parse(origin_text)


def load_job_map(
    source: str, *, ground: str | None = None, resolution_m: float | None = None
) -> ObstacleMap:
    """The whole map a job plans on (a survey, a site visit, ``map info``), over the ``--ground``
    DTM when given. Its local frame is the map's own: a georeferenced map's south-west corner."""
    from scoutgcs.geodata import GeoRequest, is_georeferenced, load_georeferenced
    from scoutgcs.maps import load_map

    if ground is None:
        return load_map(source, resolution_m=resolution_m)
    if not is_georeferenced(source):
        raise ConfigError(f"--ground needs a georeferenced map (GeoTIFF), not {source}")
    m = load_georeferenced(source, GeoRequest(resolution_m=resolution_m, ground=Path(ground)))
    return dataclasses.replace(m, ground_source=str(ground))


def user_frame_for(
    source: ObstacleMap | str | Path, coords: str, origin: GeoOrigin | None
) -> UserFrame:
    """How positions of a plan framed at ``origin`` are shown in the frame the user typed: a
    georeferenced source read around its points is framed at home, but local metres count from
    the source's own local origin (its south-west corner)."""
    from scoutgcs.app.userframe import UserFrame
    from scoutgcs.geodata import is_georeferenced, source_reference
    from scoutgcs.mission.geo import GeoOrigin

    if not isinstance(source, ObstacleMap) and is_georeferenced(source):
        lon, lat, alt = source_reference(source)
        return UserFrame(coords, origin, GeoOrigin(lat, lon, alt))
    return UserFrame(coords, origin)
