"""Task inputs from the command line or files: the survey area and site lists, in local metres.

Text is ``x,y;x,y;...`` in local ENU metres, or ``lat,lon;lat,lon;...`` with ``coords="wgs84"``.
A GeoJSON file is WGS84 ``[lon, lat]`` by RFC 7946, so it needs the origin to be placed locally;
KML, KMZ and shapefiles are read by :mod:`scoutgcs.geodata.vector` (in WGS84 too). An area file
may hold several polygons and multipolygons, with holes: all of them are read (holes kept,
overlapping polygons merged), and :func:`area_note` says what was read.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from scoutgcs.errors import ConfigError, InputError
from scoutgcs.geodata.vector import VECTOR_SUFFIXES

if TYPE_CHECKING:
    from shapely.geometry import MultiPolygon, Polygon
    from shapely.geometry.base import BaseGeometry

    from scoutgcs.mission.geo import GeoOrigin

COORDS = ("local", "wgs84")
GEOJSON_SUFFIXES = (".geojson", ".json")


def _numbers(text: str, what: str, expected: str) -> tuple[float, float]:
    parts = [p.strip() for p in text.split(",")]
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise ConfigError(f"{what} {text!r}: expected {expected}") from None
    if len(values) != 2 or not all(math.isfinite(v) for v in values):
        raise ConfigError(f"{what} {text!r}: expected {expected} (two finite numbers)")
    return values[0], values[1]


def _to_local(
    lat_lon_deg: Sequence[tuple[float, float]], origin: GeoOrigin | None, what: str
) -> list[tuple[float, float]]:
    from scoutgcs.mission.geo import geodetic2enu

    if origin is None:
        raise ConfigError(f"{what}: WGS84 coordinates need --origin LAT,LON,ALT to place them")
    arr = np.asarray(lat_lon_deg, dtype=np.float64).reshape(-1, 2)
    bad = np.flatnonzero((np.abs(arr[:, 0]) > 90) | (np.abs(arr[:, 1]) > 180))
    if bad.size:
        lat, lon = arr[bad[0]]
        raise ConfigError(f"{what} point {bad[0]}: ({lat}, {lon}) is not a latitude, longitude")
    enu = geodetic2enu(arr[:, 0], arr[:, 1], origin.alt_amsl_m, origin)
    return [(float(e), float(n)) for e, n in enu[:, :2]]


def parse_point(text: str, flag: str, coords: str, origin: GeoOrigin | None) -> tuple[float, float]:
    """One point: ``X,Y`` metres, or ``LAT,LON`` with ``coords="wgs84"``."""
    if coords == "wgs84":
        return _to_local([_numbers(text, flag, "LAT,LON in degrees")], origin, flag)[0]
    return _numbers(text, flag, "X,Y in metres")


def _geojson(path: Path, what: str) -> Any:
    """The parsed file, read within the input limits (regular files only, size, nesting)."""
    from scoutgcs.inputs import loads_json, read_text_file

    text = read_text_file(path, error=InputError, what=what)
    try:
        return loads_json(text, error=InputError)
    except json.JSONDecodeError as exc:
        raise InputError(f"{what} {path}: not JSON ({exc})") from None


def _geometries(doc: Any) -> list[dict[str, Any]]:
    """Every geometry in a GeoJSON Feature, FeatureCollection or bare geometry."""
    if not isinstance(doc, dict):
        return []
    kind = doc.get("type")
    if kind == "FeatureCollection":
        return [g for f in doc.get("features") or [] for g in _geometries(f)]
    if kind == "Feature":
        return _geometries(doc.get("geometry"))
    if kind == "GeometryCollection":
        return [g for sub in doc.get("geometries") or [] for g in _geometries(sub)]
    return [doc] if isinstance(kind, str) else []


def _lon_lat(coords: Any, where: str) -> tuple[float, float]:
    if (
        not isinstance(coords, list)
        or len(coords) < 2
        or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in coords[:2])
    ):
        raise InputError(f"{where}: expected a position [lon, lat], got {coords!r}")
    return float(coords[1]), float(coords[0])


def _geojson_polygons(path: Path, origin: GeoOrigin | None) -> list[Polygon]:
    """Every Polygon (and each part of every MultiPolygon) in the file, holes kept, in metres."""
    from shapely.geometry import Polygon
    from shapely.validation import explain_validity

    rings_of: list[list[Any]] = []
    for g in _geometries(_geojson(path, "area")):
        if g.get("type") == "Polygon":
            rings_of.append(g.get("coordinates") or [])
        elif g.get("type") == "MultiPolygon":
            rings_of.extend(g.get("coordinates") or [])
    if not rings_of:
        raise InputError(f"area {path}: no GeoJSON Polygon or MultiPolygon in the file")
    polys = []
    for k, rings in enumerate(rings_of):
        where = f"area {path} polygon {k + 1}"
        if not isinstance(rings, list) or not rings:
            raise InputError(f"{where}: expected a list of rings, got {rings!r}")
        local = []
        for r, ring in enumerate(rings):
            if not isinstance(ring, list):
                raise InputError(f"{where} ring {r}: expected a list of positions, got {ring!r}")
            latlon = [_lon_lat(c, f"{where} ring {r} vertex {i}") for i, c in enumerate(ring)]
            points = _to_local(latlon, origin, f"area {path}")
            if len({tuple(p) for p in points}) < 3:
                raise InputError(f"{where} ring {r}: a ring needs at least 3 distinct vertices")
            local.append(points)
        poly = Polygon(local[0], local[1:])
        if not poly.is_valid or poly.area <= 0:
            raise InputError(f"{where}: not a simple polygon ({explain_validity(poly)})")
        polys.append(poly)
    return polys


def _one_area(polys: list[Polygon]) -> Polygon | MultiPolygon:
    import shapely
    from shapely.geometry import MultiPolygon, Polygon

    if len(polys) == 1:
        return polys[0]
    multi = MultiPolygon(polys)
    if multi.is_valid:
        return multi
    merged = shapely.union_all(polys)  # overlapping or touching polygons become one
    if isinstance(merged, (Polygon, MultiPolygon)):
        return merged
    return MultiPolygon([g for g in getattr(merged, "geoms", []) if isinstance(g, Polygon)])


def area_note(area: BaseGeometry, read: int | None = None) -> str:
    """What an area holds, for the reader to say: polygons, holes, square metres (and how many
    polygons the file gave, when overlapping ones were merged)."""
    parts = list(getattr(area, "geoms", [area]))
    holes = sum(len(p.interiors) for p in parts)
    text = (
        f"{len(parts)} polygon{'s' if len(parts) != 1 else ''}, "
        f"{holes} hole{'s' if holes != 1 else ''}, {area.area:.0f} m²"
    )
    if read is not None and read != len(parts):
        text += f" (the file's {read} polygons, overlapping ones merged)"
    return text


def read_area(
    text: str, coords: str, origin: GeoOrigin | None
) -> tuple[Polygon | MultiPolygon, str | None]:
    """:func:`parse_area`, and what a file held (None for ``--area`` text): the reader's note.
    A GeoJSON, KML, KMZ or shapefile gives every polygon in it, holes kept."""
    from shapely.geometry import Polygon
    from shapely.validation import explain_validity

    if coords not in COORDS:
        raise ConfigError(f"--coords {coords!r} is not one of {', '.join(COORDS)}")
    path = Path(text)
    if path.suffix.lower() in VECTOR_SUFFIXES:
        polys, held = vector_polygons_m(path, origin)
        area = _one_area(polys)
        return area, f"area {path}: read {area_note(area, len(polys))}; the file holds {held}"
    if path.suffix.lower() in GEOJSON_SUFFIXES:
        polys = _geojson_polygons(path, origin)
        area = _one_area(polys)
        return area, f"area {path}: read {area_note(area, len(polys))}"
    pieces = [p for p in text.split(";") if p.strip()]
    if coords == "wgs84":
        latlon = [_numbers(p, "--area vertex", "LAT,LON in degrees") for p in pieces]
        points = _to_local(latlon, origin, "--area")
    else:
        points = [_numbers(p, "--area vertex", "X,Y in metres") for p in pieces]
    if len({tuple(p) for p in points}) < 3:
        raise ConfigError(f"area {text!r}: a polygon needs at least 3 distinct vertices")
    poly = Polygon(points)
    if not poly.is_valid or poly.area <= 0:
        raise ConfigError(f"area {text!r}: not a simple polygon ({explain_validity(poly)})")
    return poly, None


def parse_area(text: str, coords: str, origin: GeoOrigin | None) -> Polygon | MultiPolygon:
    """The survey area in local metres from ``--area`` text (one polygon) or a GeoJSON, KML,
    KMZ or shapefile (every polygon in it, holes kept)."""
    return read_area(text, coords, origin)[0]


def parse_sites(
    values: Sequence[str], coords: str, origin: GeoOrigin | None
) -> list[tuple[float, float]]:
    """Sites from ``--visit`` values: each ``X,Y`` (or ``LAT,LON``) or a GeoJSON file of Points."""
    sites: list[tuple[float, float]] = []
    for value in values:
        path = Path(value)
        if path.suffix.lower() in VECTOR_SUFFIXES:
            sites.extend(vector_sites_m(path, origin))
            continue
        if path.suffix.lower() in GEOJSON_SUFFIXES:
            points = [g for g in _geometries(_geojson(path, "sites")) if g.get("type") == "Point"]
            if not points:
                raise InputError(f"sites {path}: no GeoJSON Point in the file")
            latlon = [
                _lon_lat(g.get("coordinates"), f"sites {path} point {i}")
                for i, g in enumerate(points)
            ]
            sites.extend(_to_local(latlon, origin, f"sites {path}"))
        else:
            sites.append(parse_point(value, "--visit", coords, origin))
    return sites


# --- KML, KMZ and shapefiles (scoutgcs.geodata.vector) ------------------------------------------


def _vector_ring_m(coords: Any, origin: GeoOrigin | None, what: str) -> list[tuple[float, float]]:
    return _to_local([(float(y), float(x)) for x, y, *_ in coords], origin, what)


def vector_area_m(path: Path, origin: GeoOrigin | None) -> Polygon | MultiPolygon:
    """Every polygon of a KML, KMZ or shapefile in local metres, holes kept: one Polygon, or a
    MultiPolygon when the file holds several (overlapping ones merged)."""
    return _one_area(vector_polygons_m(path, origin)[0])


def vector_polygons_m(path: Path, origin: GeoOrigin | None) -> tuple[list[Polygon], str]:
    """Each polygon of a KML, KMZ or shapefile in local metres (multipolygons split, holes
    kept), and what the file held (its features by kind, for the reader's note)."""
    from shapely.geometry import Polygon
    from shapely.validation import explain_validity

    from scoutgcs.geodata.vector import read_vector

    found = read_vector(path, "area")
    polygons = found.polygons()
    if not polygons:
        raise InputError(f"area {path}: no polygon in the file (it holds {found.summary()})")
    local = []
    for number, polygon in enumerate(polygons):
        what = f"area {path} polygon {number + 1}"
        shell = _vector_ring_m(polygon.exterior.coords, origin, what)
        holes = [_vector_ring_m(r.coords, origin, what) for r in polygon.interiors]
        poly = Polygon(shell, holes)
        if not poly.is_valid or poly.area <= 0:
            raise InputError(f"{what}: not a simple polygon ({explain_validity(poly)})")
        local.append(poly)
    return local, found.summary()


def vector_sites_m(path: Path, origin: GeoOrigin | None) -> list[tuple[float, float]]:
    """Every point of a KML, KMZ or shapefile, in file order, as local (x, y) metres."""
    from scoutgcs.geodata.vector import read_vector

    found = read_vector(path, "sites")
    points = found.points()
    if not points:
        raise InputError(f"sites {path}: no point in the file (it holds {found.summary()})")
    return _to_local(points, origin, f"sites {path}")


def vector_route_m(path: Path, origin: GeoOrigin | None) -> list[tuple[float, float]]:
    """The one line of a KML, KMZ or shapefile (a route or corridor centre line) in local metres;
    a file with several lines is refused rather than joined in a guessed order."""
    from scoutgcs.geodata.vector import read_vector

    found = read_vector(path, "route")
    lines = found.lines()
    if len(lines) != 1:
        raise InputError(
            f"route {path}: expected one line, found {len(lines)} (the file holds "
            f"{found.summary()})"
        )
    return _to_local(lines[0], origin, f"route {path}")


def parse_polygon(text: str, flag: str, coords: str, origin: GeoOrigin | None) -> Polygon:
    """A polygon given to ``flag`` (text or file, as :func:`parse_area` reads it); errors name
    the flag."""
    try:
        return parse_area(text, coords, origin)
    except InputError as exc:
        raise type(exc)(f"{flag}: {exc}") from None


def parse_line(
    text: str, flag: str, coords: str, origin: GeoOrigin | None
) -> list[tuple[float, float]]:
    """A polyline: ``"x,y;x,y;..."`` (LAT,LON with wgs84), or the one line of a GeoJSON, KML,
    KMZ or shapefile; at least two distinct points."""
    path = Path(text)
    if path.suffix.lower() in VECTOR_SUFFIXES:
        points = vector_route_m(path, origin)
    elif path.suffix.lower() in GEOJSON_SUFFIXES:
        lines = [g for g in _geometries(_geojson(path, flag)) if g.get("type") == "LineString"]
        if len(lines) != 1:
            raise InputError(f"{flag} {path}: expected one GeoJSON LineString, found {len(lines)}")
        coords_ll = lines[0].get("coordinates") or []
        latlon = [_lon_lat(c, f"{flag} {path} vertex {i}") for i, c in enumerate(coords_ll)]
        points = _to_local(latlon, origin, f"{flag} {path}")
    else:
        pieces = [p for p in text.split(";") if p.strip()]
        if coords == "wgs84":
            latlon = [_numbers(p, f"{flag} vertex", "LAT,LON in degrees") for p in pieces]
            points = _to_local(latlon, origin, flag)
        else:
            points = [_numbers(p, f"{flag} vertex", "X,Y in metres") for p in pieces]
    distinct = [p for i, p in enumerate(points) if i == 0 or p != points[i - 1]]
    if len(distinct) < 2:
        raise InputError(f"{flag} {text!r}: a line needs at least 2 distinct points")
    return distinct


def road_ways_m(path: str, origin: GeoOrigin | None) -> list[list[tuple[float, float]]]:
    """The roads of an ``.osm`` or GeoJSON file as local polylines (placed by ``origin``)."""
    from scoutgcs.tasks.roads import road_ways

    return [_to_local(way, origin, f"roads {path}") for way in road_ways(path)]
