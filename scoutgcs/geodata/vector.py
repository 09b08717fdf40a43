"""Areas, sites, routes and footprints from the vector files people bring: KML, KMZ and shapefiles.

GDAL reads them (through pyogrio): KML Placemarks in every folder (polygons with their holes,
points, lines, multi-geometries), KMZ archives, ``.shp`` shapefiles, and zipped shapefiles
(``.zip``). Geometries come back as shapely objects in WGS84 (x = lon, y = lat); a shapefile in
another CRS is reprojected, and one without a ``.prj`` is refused rather than guessed. Heights in
3D coordinates are dropped (a footprint's height is an attribute). What was read is counted by
kind, so a caller can say what it used and what it left out.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from scoutgcs.errors import InputError

if TYPE_CHECKING:
    from shapely.geometry.base import BaseGeometry

__all__ = ["VECTOR_SUFFIXES", "VectorFeature", "VectorFile", "read_vector"]

VECTOR_SUFFIXES = (".kml", ".kmz", ".shp", ".zip")
WGS84 = "EPSG:4326"


@dataclass(frozen=True)
class VectorFeature:
    """One feature: its 2D geometry in WGS84 and its attributes (name, height, ...)."""

    geometry: BaseGeometry
    properties: dict[str, Any] = field(default_factory=dict)

    @property
    def name(self) -> str:
        value = self.properties.get("Name") or self.properties.get("name")
        return str(value) if value else ""


@dataclass(frozen=True)
class VectorFile:
    """Every feature of a file, across its layers (KML folders), in file order."""

    source: str
    features: tuple[VectorFeature, ...]
    skipped: int = 0
    """Features with no geometry or an empty one."""

    def of_kind(self, *kinds: str) -> list[VectorFeature]:
        """Features whose geometry type is one of ``kinds`` (``Polygon``, ``Point``, ...)."""
        return [f for f in self.features if f.geometry.geom_type in kinds]

    def polygons(self) -> list[BaseGeometry]:
        """Every polygon, multipolygons split into their parts, holes kept."""
        out: list[BaseGeometry] = []
        for f in self.of_kind("Polygon", "MultiPolygon", "GeometryCollection"):
            out.extend(_parts(f.geometry, "Polygon"))
        return out

    def points(self) -> list[tuple[float, float]]:
        """Every point as (lat_deg, lon_deg), multipoints split."""
        out: list[tuple[float, float]] = []
        for f in self.of_kind("Point", "MultiPoint", "GeometryCollection"):
            out.extend((p.y, p.x) for p in _parts(f.geometry, "Point"))
        return out

    def lines(self) -> list[list[tuple[float, float]]]:
        """Every line as (lat_deg, lon_deg) vertices, multilines split."""
        out: list[list[tuple[float, float]]] = []
        for f in self.of_kind("LineString", "MultiLineString", "GeometryCollection"):
            out.extend([(y, x) for x, y, *_ in line.coords] for line in _parts(f.geometry, "Line"))
        return out

    def summary(self) -> str:
        """What the file held, e.g. ``2 Polygon, 1 Point``."""
        counts = Counter(f.geometry.geom_type for f in self.features)
        held = ", ".join(f"{n} {kind}" for kind, n in sorted(counts.items())) or "nothing"
        return held + (f" ({self.skipped} without a geometry)" if self.skipped else "")


def _parts(geometry: BaseGeometry, kind: str) -> list[BaseGeometry]:
    if geometry.geom_type.startswith(kind):
        return list(getattr(geometry, "geoms", [geometry]))
    if geometry.geom_type == "GeometryCollection":
        return [p for g in getattr(geometry, "geoms", []) for p in _parts(g, kind)]
    return []


def _dataset(path: Path) -> str:
    """The GDAL name of ``path``: a zip is opened inside (a zipped shapefile or KML)."""
    if path.suffix.lower() == ".zip":
        return f"/vsizip/{path}"
    return str(path)


def _to_wgs84(geoms: list[BaseGeometry], crs: str | None, src: str) -> list[BaseGeometry]:
    import shapely
    from pyproj import CRS, Transformer

    if crs is None:
        raise InputError(
            f"{src}: the file does not say its coordinate system (a shapefile needs its .prj); "
            "save it with one, or as KML or GeoJSON (WGS84)"
        )
    source = CRS.from_user_input(crs)
    if source.equals(CRS.from_user_input(WGS84), ignore_axis_order=True):
        return geoms
    transformer = Transformer.from_crs(source, WGS84, always_xy=True)
    return [
        shapely.transform(g, lambda xy: _stacked(transformer.transform(xy[:, 0], xy[:, 1])))
        for g in geoms
    ]


def _stacked(xy: tuple[Any, Any]) -> Any:
    import numpy as np

    return np.column_stack(xy)


def read_vector(path: str | Path, what: str = "file") -> VectorFile:
    """The features of a KML, KMZ, shapefile or zipped shapefile, in WGS84 (x = lon, y = lat).

    Raises :class:`InputError` with one line naming the file when it cannot be read or holds no
    geometry at all.
    """
    import pyogrio
    import shapely
    from pyogrio.errors import DataLayerError, DataSourceError

    p = Path(path)
    src = f"{what} {p}"
    if not p.is_file():
        raise InputError(f"{src}: no such file")
    if p.suffix.lower() not in VECTOR_SUFFIXES:
        raise InputError(f"{src}: expected one of {', '.join(VECTOR_SUFFIXES)}")
    name = _dataset(p)
    try:
        layers = [str(row[0]) for row in pyogrio.list_layers(name)]
    except (DataSourceError, DataLayerError, OSError) as exc:
        raise InputError(f"{src}: cannot read it as KML, KMZ or a shapefile ({exc})") from None
    features: list[VectorFeature] = []
    skipped = 0
    for layer in layers:
        try:
            meta, _, wkb, fields = pyogrio.raw.read(name, layer=layer)
        except (DataSourceError, DataLayerError, OSError, ValueError) as exc:
            raise InputError(f"{src}: layer {layer!r} cannot be read ({exc})") from None
        if wkb is None:
            continue
        geoms = [None if b is None else shapely.force_2d(shapely.from_wkb(b)) for b in wkb]
        kept = [(i, g) for i, g in enumerate(geoms) if g is not None and not g.is_empty]
        skipped += len(geoms) - len(kept)
        crs = meta.get("crs")
        if p.suffix.lower() in (".kml", ".kmz") and crs is None:
            crs = WGS84  # KML is WGS84 by definition (OGC KML 2.2)
        reprojected = _to_wgs84([g for _, g in kept], crs, src)
        names = list(meta.get("fields", []))
        for (i, _), geom in zip(kept, reprojected, strict=True):
            props = {n: _plain(column[i]) for n, column in zip(names, fields, strict=True)}
            features.append(VectorFeature(geom, props))
    if not features:
        raise InputError(f"{src}: no points, lines or polygons in the file")
    return VectorFile(str(p), tuple(features), skipped)


def _plain(value: Any) -> Any:
    """A numpy scalar or bytes from GDAL as a plain Python value (None for NaN)."""
    if hasattr(value, "item"):
        value = value.item()
    if isinstance(value, bytes):
        value = value.decode("utf-8", "replace")
    if isinstance(value, float) and math.isnan(value):
        return None
    return value
