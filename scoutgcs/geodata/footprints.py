"""Building footprints with heights: GeoJSON (RFC 7946, WGS84) or OpenStreetMap ``.osm`` XML.

Polygons and multipolygons become obstacles of their ``height`` (metres) or ``building:levels``
times ``BUILDING_LEVEL_HEIGHT_M``; a building with neither gets ``BUILDING_DEFAULT_HEIGHT_M`` and
the map says so in its notes. They are rasterised (rasterio.features, every touched cell: the safe
reading) onto the local ENU grid, over a ``--ground`` DTM or flat ground.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from scoutgcs.config import (
    BUILDING_DEFAULT_HEIGHT_M,
    BUILDING_LEVEL_HEIGHT_M,
    DEFAULT_MAP_RESOLUTION_M,
    FOOTPRINT_MARGIN_M,
)
from scoutgcs.errors import MapError
from scoutgcs.geodata.area import GeoRequest, grid_lonlat_bounds, local_grid, rectangle_outline
from scoutgcs.geodata.georef import EnuFrame
from scoutgcs.maps.base import MapGeoref, ObstacleMap
from scoutgcs.trajectory import FloatArray, GridSpec

if TYPE_CHECKING:
    from shapely.geometry.base import BaseGeometry

__all__ = ["FOOTPRINT_SUFFIXES", "Building", "load_footprints", "read_buildings"]

FOOTPRINT_SUFFIXES = (".geojson", ".osm", ".kml", ".kmz", ".shp", ".zip")
"""GeoJSON and OSM are read here; KML, KMZ and (zipped) shapefiles by :mod:`.vector`."""
_NUMBER = re.compile(r"^\s*([0-9]+(?:\.[0-9]*)?)\s*(m|metres|meters)?\s*$")
_OUTLINE_POINTS = 16


@dataclass(frozen=True)
class Building:
    """One footprint in WGS84 (shapely geometry, x = lon, y = lat) and its height above ground."""

    footprint: BaseGeometry
    height_m: float
    defaulted: bool
    """True when the source gave neither a height nor a level count."""


def _height(tags: dict[str, Any]) -> tuple[float, bool]:
    for key, factor in (("height", 1.0), ("building:levels", BUILDING_LEVEL_HEIGHT_M)):
        value = tags.get(key)
        if isinstance(value, bool) or value is None:
            continue
        if isinstance(value, int | float) and math.isfinite(value) and value > 0:
            return float(value) * factor, False
        match = _NUMBER.match(str(value))
        if match and float(match.group(1)) > 0:
            return float(match.group(1)) * factor, False
    return BUILDING_DEFAULT_HEIGHT_M, True


def _geojson_buildings(text: str, src: str) -> list[Building]:
    from shapely.geometry import shape

    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise MapError(f"{src}: not valid GeoJSON ({exc.msg} at line {exc.lineno})") from None
    if not isinstance(doc, dict):
        raise MapError(f"{src}: GeoJSON must be an object (FeatureCollection or Feature)")
    features = doc.get("features") if doc.get("type") == "FeatureCollection" else [doc]
    out: list[Building] = []
    for i, feature in enumerate(features if isinstance(features, list) else []):
        if not isinstance(feature, dict):
            continue
        geometry = feature.get("geometry")
        if not isinstance(geometry, dict) or geometry.get("type") not in (
            "Polygon",
            "MultiPolygon",
        ):
            continue
        try:
            geom = shape(geometry)
        except (ValueError, TypeError, AttributeError) as exc:
            raise MapError(f"{src}: feature {i}: unreadable polygon ({exc})") from None
        props = feature.get("properties") or {}
        height, defaulted = _height(props if isinstance(props, dict) else {})
        out.append(Building(geom, height, defaulted))
    return out


def _osm_buildings(text: str, src: str) -> list[Building]:
    import xml.etree.ElementTree as ET

    from shapely.geometry import Polygon
    from shapely.ops import unary_union

    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise MapError(f"{src}: not valid OSM XML ({exc})") from None
    nodes = {
        n.get("id"): (float(n.get("lon", "nan")), float(n.get("lat", "nan")))
        for n in root.iter("node")
    }

    def tags(el: ET.Element) -> dict[str, str]:
        return {t.get("k", ""): t.get("v", "") for t in el.findall("tag")}

    def ring(way: ET.Element) -> Polygon | None:
        refs = [nd.get("ref") for nd in way.findall("nd")]
        if len(refs) < 4 or refs[0] != refs[-1] or any(r not in nodes for r in refs):
            return None
        poly = Polygon([nodes[r] for r in refs])
        return poly if poly.is_valid and poly.area > 0 else None

    ways = {w.get("id"): w for w in root.iter("way")}
    out: list[Building] = []
    for way in ways.values():
        t = tags(way)
        if t.get("building", "no") != "no":
            poly = ring(way)
            if poly is not None:
                out.append(Building(poly, *_height(t)))
    for rel in root.iter("relation"):
        t = tags(rel)
        if t.get("type") != "multipolygon" or t.get("building", "no") == "no":
            continue
        parts: dict[str, list[Polygon]] = {"outer": [], "inner": []}
        for member in rel.findall("member"):
            found = ways.get(member.get("ref"))
            role = member.get("role", "outer") or "outer"
            poly = ring(found) if found is not None else None
            if poly is not None and role in parts:
                parts[role].append(poly)
        if parts["outer"]:
            geom = unary_union(parts["outer"]).difference(unary_union(parts["inner"]))
            out.append(Building(geom, *_height(t)))
    return out


def _vector_buildings(path: Path) -> list[Building]:
    """Footprints from a KML, KMZ or shapefile; heights from a ``height`` or ``building:levels``
    attribute (a shapefile's or KML ExtendedData's), as for GeoJSON."""
    from scoutgcs.errors import InputError
    from scoutgcs.geodata.vector import read_vector

    try:
        found = read_vector(path, "building footprints")
    except InputError as exc:
        raise MapError(str(exc)) from None
    out: list[Building] = []
    for feature in found.of_kind("Polygon", "MultiPolygon"):
        out.append(Building(feature.geometry, *_height(feature.properties)))
    return out


def read_buildings(path: Path) -> list[Building]:
    """The building footprints of a GeoJSON, OSM, KML, KMZ or shapefile; MapError if none."""
    src = str(path)
    if path.suffix.lower() in (".kml", ".kmz", ".shp", ".zip"):
        buildings = _vector_buildings(path)
        if not buildings:
            raise MapError(f"{src}: no building footprints (polygons) in the file")
        return buildings
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise MapError(f"{src}: cannot read building footprints ({exc})") from None
    if path.suffix.lower() == ".osm":
        buildings = _osm_buildings(text, src)
        what = "closed building ways or multipolygons"
    else:
        buildings = _geojson_buildings(text, src)
        what = "Polygon or MultiPolygon features"
    if not buildings:
        raise MapError(f"{src}: no building footprints ({what}) in the file")
    return buildings


def _extent_outline(
    buildings: list[Building], request: GeoRequest
) -> tuple[EnuFrame, tuple[FloatArray, FloatArray]]:
    """A frame at the south-west corner of buildings and points plus the margin, and that box's
    outline in WGS84 (footprints do not end the world: the map extends around them)."""
    lon0, lat0, lon1, lat1 = np.array([b.footprint.bounds for b in buildings]).T
    lons = [*lon0, *lon1, *(p[1] for p in request.points)]
    lats = [*lat0, *lat1, *(p[2] for p in request.points)]
    frame = EnuFrame(min(lats), min(lons))
    corners = frame.lonlat2enu(np.array([min(lons), max(lons)]), np.array([min(lats), max(lats)]))
    lo = corners[0, :2] - FOOTPRINT_MARGIN_M
    hi = corners[1, :2] + FOOTPRINT_MARGIN_M
    xs, ys = rectangle_outline(
        (float(lo[0]), float(lo[1])), (float(hi[0]), float(hi[1])), _OUTLINE_POINTS
    )
    lon, lat, _ = frame.enu2lonlat(np.stack([xs, ys], axis=-1))
    sw_lon, sw_lat, _ = frame.enu2lonlat(lo[None, :])
    return EnuFrame(float(sw_lat[0]), float(sw_lon[0])), (lon, lat)


def rasterise_heights(buildings: list[Building], grid: GridSpec, frame: EnuFrame) -> FloatArray:
    """Height above ground per cell ``[ix, iy]``: the tallest footprint touching the cell."""
    import shapely
    from affine import Affine
    from rasterio.features import rasterize

    def to_enu(coords: FloatArray) -> FloatArray:
        return np.asarray(frame.lonlat2enu(coords[:, 0], coords[:, 1])[:, :2])

    nx, ny = grid.shape
    x0, _, _, y1 = grid.bounds_m
    res = grid.resolution_m
    ordered = sorted(buildings, key=lambda b: b.height_m)  # the tallest is burnt in last
    shapes = [(shapely.transform(b.footprint, to_enu), b.height_m) for b in ordered]
    raster = rasterize(
        shapes,
        out_shape=(ny, nx),
        transform=Affine(res, 0.0, x0, 0.0, -res, y1),
        fill=0.0,
        all_touched=True,
        dtype="float64",
    )
    return np.ascontiguousarray(np.asarray(raster, dtype=np.float64)[::-1, :].T)


def load_footprints(path: Path, request: GeoRequest | None = None) -> ObstacleMap:
    """Buildings of ``path`` rasterised onto a local ENU grid (over ``request.ground`` if given)."""
    from scoutgcs.geodata.geotiff import ground_at, ground_on_grid

    req = request or GeoRequest()
    src = str(path)
    buildings = read_buildings(path)
    sw, outline = _extent_outline(buildings, req)
    home_lon, home_lat = (
        req.home_lonlat if req.home_lonlat is not None else (sw.lon_deg, sw.lat_deg)
    )
    notes: list[str] = []
    home_alt = 0.0
    if req.ground is not None:
        at_home = ground_at(req.ground, home_lon, home_lat)
        home_alt = float(at_home.values[0]) if at_home.valid[0] else 0.0
    else:
        notes.append(f"{src}: no --ground DTM: the ground is flat at home's altitude (0 m AMSL)")
    frame = EnuFrame(home_lat, home_lon, home_alt)
    res = req.resolution_m or DEFAULT_MAP_RESOLUTION_M
    grid = local_grid(frame, outline, req, res, src)
    heights = rasterise_heights(buildings, grid, frame)
    ground = None
    if req.ground is not None:
        sampled = ground_on_grid(req.ground, grid, frame, src)
        if not sampled.valid.all():
            raise MapError(f"{req.ground}: the ground model does not cover the whole area of {src}")
        ground = sampled.values - home_alt
    defaulted = sum(b.defaulted for b in buildings)
    if defaulted:
        notes.append(
            f"{src}: {defaulted} of {len(buildings)} buildings have no height or building:levels; "
            f"taken as {BUILDING_DEFAULT_HEIGHT_M:g} m"
        )
    geo = MapGeoref(
        lat_deg=home_lat,
        lon_deg=home_lon,
        alt_amsl_m=home_alt,
        crs="EPSG:4326",
        bounds_lonlat=grid_lonlat_bounds(grid, frame),
    )
    return ObstacleMap(grid, heights, source=src, ground_m=ground, geo=geo, notes=tuple(notes))


def footprints_reference(path: Path) -> tuple[float, float, float]:
    """(lon, lat, alt) of local (0, 0, 0) when the footprints are loaded whole (SW corner)."""
    sw, _ = _extent_outline(read_buildings(path), GeoRequest())
    return sw.lon_deg, sw.lat_deg, 0.0
