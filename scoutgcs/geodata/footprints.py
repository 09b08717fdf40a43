"""Building footprints with heights: GeoJSON (RFC 7946, WGS84) or OpenStreetMap ``.osm`` XML.

Polygons and multipolygons become obstacles of their ``height`` or ``building:levels`` times
``BUILDING_LEVEL_HEIGHT_M`` (:mod:`.buildings`, :mod:`.lengths`); a building with neither gets
``BUILDING_DEFAULT_HEIGHT_M`` and the map says so in its notes, as it says what the reader read,
repaired and dropped. Coordinates that cannot be WGS84 degrees are refused naming the likely
cause; longitudes are unwrapped across the antimeridian. The buildings are rasterised
(rasterio.features, every touched cell: the safe reading) onto the local ENU grid, over a
``--ground`` DTM or flat ground.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from scoutgcs.config import (
    BUILDING_DEFAULT_HEIGHT_M,
    DEFAULT_MAP_RESOLUTION_M,
    FOOTPRINT_MARGIN_M,
)
from scoutgcs.errors import MapError
from scoutgcs.geodata.area import GeoRequest, grid_lonlat_bounds, local_grid, rectangle_outline
from scoutgcs.geodata.buildings import Building, Tally, building_height, polygonal
from scoutgcs.geodata.georef import (
    EnuFrame,
    check_lonlat_deg,
    crs2lonlat,
    unwrap_lon_deg,
    western_edge_deg,
)
from scoutgcs.maps.base import MapGeoref, ObstacleMap
from scoutgcs.trajectory import FloatArray, GridSpec

__all__ = [
    "FOOTPRINT_SUFFIXES",
    "Building",
    "FootprintRead",
    "load_footprints",
    "read_buildings",
    "read_footprints",
]

FOOTPRINT_SUFFIXES = (".geojson", ".osm", ".kml", ".kmz", ".shp", ".zip")
"""GeoJSON and OSM are read here; KML, KMZ and (zipped) shapefiles by :mod:`.vector`."""
_OUTLINE_POINTS = 16


def _geojson_crs(doc: dict[str, Any], src: str) -> Any:
    """The pre-RFC 7946 ``crs`` member's CRS, when it names one other than WGS84 degrees."""
    from scoutgcs.geodata.georef import parse_crs

    member = doc.get("crs")
    if not isinstance(member, dict):
        return None
    name = (member.get("properties") or {}).get("name") if member.get("type") == "name" else None
    if not isinstance(name, str):
        return None
    crs = parse_crs(name, f"{src}: crs {name!r}")
    return None if crs.is_geographic else crs


def _geojson_buildings(text: str, src: str) -> tuple[list[Building], Tally]:
    import shapely
    from shapely.errors import GEOSException
    from shapely.geometry import shape

    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise MapError(f"{src}: not valid GeoJSON ({exc.msg} at line {exc.lineno})") from None
    except RecursionError:
        raise MapError(f"{src}: not valid GeoJSON (nested too deeply)") from None
    if not isinstance(doc, dict):
        raise MapError(f"{src}: GeoJSON must be an object (FeatureCollection or Feature)")
    projected = _geojson_crs(doc, src)
    features = doc.get("features") if doc.get("type") == "FeatureCollection" else [doc]
    tally = Tally()
    out: list[Building] = []
    for i, feature in enumerate(features if isinstance(features, list) else []):
        geometry = feature.get("geometry") if isinstance(feature, dict) else None
        if not isinstance(geometry, dict) or geometry.get("type") not in (
            "Polygon",
            "MultiPolygon",
        ):
            tally.ignored += 1
            continue
        assert isinstance(feature, dict)
        ident = feature.get("id")
        name = f"feature {i}" + (f" (id {ident!r})" if isinstance(ident, str | int) else "")
        try:
            geom = shape(geometry)
        except (ValueError, TypeError, AttributeError, IndexError, GEOSException) as exc:
            raise MapError(f"{src}: {name}: unreadable polygon ({exc})") from None
        if projected is not None:
            geom = shapely.transform(geom, lambda c: np.stack(crs2lonlat(projected, *c.T), -1))
        coords = shapely.get_coordinates(geom)
        check_lonlat_deg(coords[:, 0], coords[:, 1], f"{src}: {name}")
        props = feature.get("properties") or {}
        height = building_height(props if isinstance(props, dict) else {}, f"{src}: {name}")
        valid = polygonal(geom, name, tally)
        if valid is not None:
            out.append(Building(valid, *height, name=name))
    return out, tally


@dataclass(frozen=True)
class FootprintRead:
    """The buildings of a file and the reader's account of them."""

    buildings: list[Building]
    summary: str
    """``read 1,204 buildings, 3 repaired (...), 0 dropped``."""


def _vector_buildings(path: Path, src: str) -> tuple[list[Building], Tally]:
    """Footprints from a KML, KMZ or shapefile (GDAL reads them; a shapefile is reprojected from
    its .prj); heights from a ``height`` or ``building:levels`` attribute, as for GeoJSON."""
    import shapely

    from scoutgcs.errors import InputError
    from scoutgcs.geodata.vector import read_vector

    try:
        found = read_vector(path, "building footprints")
    except InputError as exc:
        raise MapError(str(exc)) from None
    tally = Tally()
    out: list[Building] = []
    for i, feature in enumerate(found.of_kind("Polygon", "MultiPolygon")):
        name = f"feature {i}"
        coords = shapely.get_coordinates(feature.geometry)
        check_lonlat_deg(coords[:, 0], coords[:, 1], f"{src}: {name}")
        height = building_height(dict(feature.properties), f"{src}: {name}")
        valid = polygonal(feature.geometry, name, tally)
        if valid is not None:
            out.append(Building(valid, *height, name=name))
    return out, tally


def read_footprints(path: Path) -> FootprintRead:
    """The building footprints of a GeoJSON, OSM, KML, KMZ or shapefile; MapError if none."""
    from scoutgcs.geodata.osm import osm_buildings

    src = str(path)
    if path.suffix.lower() in (".kml", ".kmz", ".shp", ".zip"):
        buildings, tally = _vector_buildings(path, src)
        if not buildings:
            raise MapError(f"{src}: no building footprints (Polygon features) in the file")
        return FootprintRead(buildings, f"{src}: {tally.summary(len(buildings))}")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise MapError(f"{src}: cannot read building footprints ({exc})") from None
    if path.suffix.lower() == ".osm":
        buildings, tally = osm_buildings(text, src)
        what = "closed building ways or multipolygons"
    else:
        buildings, tally = _geojson_buildings(text, src)
        what = "Polygon or MultiPolygon features"
    if not buildings:
        dropped = tally.summary(0) if tally.dropped else ""
        raise MapError(
            f"{src}: no building footprints ({what}) in the file" + (f": {dropped}" * bool(dropped))
        )
    return FootprintRead(buildings, f"{src}: {tally.summary(len(buildings))}")


def read_buildings(path: Path) -> list[Building]:
    """The building footprints of a GeoJSON, OSM, KML, KMZ or shapefile; MapError if none."""
    return read_footprints(path).buildings


def _extent_outline(
    buildings: list[Building], request: GeoRequest
) -> tuple[EnuFrame, tuple[FloatArray, FloatArray]]:
    """A frame at the south-west corner of buildings and points plus the margin, and that box's
    outline in WGS84 (footprints do not end the world: the map extends around them)."""
    import shapely

    coords = [shapely.get_coordinates(b.footprint) for b in buildings]
    all_lon = np.concatenate([c[:, 0] for c in coords] + [np.array([p[1] for p in request.points])])
    # Longitudes continue across the antimeridian: 179.99 and -179.99 are 2 km apart, not 40,000.
    west = western_edge_deg(all_lon)
    lon0 = [float(unwrap_lon_deg(c[:, 0], west).min()) for c in coords]
    lon1 = [float(unwrap_lon_deg(c[:, 0], west).max()) for c in coords]
    lat0 = [float(c[:, 1].min()) for c in coords]
    lat1 = [float(c[:, 1].max()) for c in coords]
    lons = [*lon0, *lon1, *(float(unwrap_lon_deg(np.array(p[1]), west)) for p in request.points)]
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
    from scoutgcs.geodata.geotiff import (
        check_ground_covers,
        ground_at,
        ground_on_grid,
        within_ground,
    )

    req = request or GeoRequest()
    src = str(path)
    found = read_footprints(path)
    buildings = found.buildings
    sw, outline = _extent_outline(buildings, req)
    home_lon, home_lat = (
        req.home_lonlat if req.home_lonlat is not None else (sw.lon_deg, sw.lat_deg)
    )
    notes: list[str] = [found.summary]
    home_alt = 0.0
    if req.ground is not None:
        check_ground_covers(req.ground, req)
        at_home = ground_at(req.ground, home_lon, home_lat)
        home_alt = float(at_home.values[0]) if at_home.valid[0] else 0.0
    else:
        notes.append(f"{src}: no --ground DTM: the ground is flat at home's altitude (0 m AMSL)")
    frame = EnuFrame(home_lat, home_lon, home_alt)
    res = req.resolution_m or DEFAULT_MAP_RESOLUTION_M
    grid = local_grid(frame, outline, req, res, src)
    if req.ground is not None:
        grid = within_ground(req.ground, grid, frame, req, notes)
    heights = rasterise_heights(buildings, grid, frame)
    ground = None
    if req.ground is not None:
        sampled = ground_on_grid(req.ground, grid, frame, src)
        if not sampled.valid.all():
            raise MapError(
                f"{req.ground}: the ground model has no data (nodata) in "
                f"{int(np.count_nonzero(~sampled.valid)):,} cells of the area of {src}"
            )
        ground = sampled.values - home_alt
    defaulted = sum(b.defaulted for b in buildings)
    if defaulted:
        notes.append(
            f"{src}: {defaulted} of {len(buildings)} buildings have no height or building:levels "
            f"tag; taken as {BUILDING_DEFAULT_HEIGHT_M:g} m"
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
