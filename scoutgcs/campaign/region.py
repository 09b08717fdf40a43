"""The campaign area: every polygon of a GeoJSON, KML, KMZ or shapefile, in WGS84 degrees."""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

from scoutgcs.errors import InputError

if TYPE_CHECKING:
    from shapely.geometry.base import BaseGeometry

__all__ = ["read_region"]

GEOJSON_SUFFIXES = (".geojson", ".json")


def _geojson_polygons(path: Path) -> list[BaseGeometry]:
    from shapely.geometry import shape

    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(f"area {path}: not a readable GeoJSON file ({exc})") from None
    found: list[Any] = []
    if isinstance(doc, dict) and doc.get("type") == "FeatureCollection":
        found = [f.get("geometry") for f in doc.get("features", []) if isinstance(f, dict)]
    elif isinstance(doc, dict) and doc.get("type") == "Feature":
        found = [doc.get("geometry")]
    elif isinstance(doc, dict):
        found = [doc]
    polygons = []
    for n, g in enumerate(found):
        if isinstance(g, dict) and g.get("type") in ("Polygon", "MultiPolygon"):
            try:
                polygons.append(shape(g))
            except (ValueError, TypeError, AttributeError, IndexError) as exc:
                raise InputError(f"area {path} feature {n + 1}: not a polygon ({exc})") from None
    return polygons


def read_region(text: str) -> BaseGeometry:
    """The union of every polygon in the file, (lon, lat) degrees; one line if there is none."""
    from shapely.ops import unary_union
    from shapely.validation import explain_validity

    from scoutgcs.geodata.vector import VECTOR_SUFFIXES, read_vector

    path = Path(text)
    if not path.is_file():
        raise InputError(f"area {text}: no such file (expected a GeoJSON, KML, KMZ or shapefile)")
    suffix = path.suffix.lower()
    if suffix in GEOJSON_SUFFIXES:
        polygons = _geojson_polygons(path)
    elif suffix in VECTOR_SUFFIXES:
        polygons = read_vector(path, "area").polygons()
    else:
        known = ", ".join((*GEOJSON_SUFFIXES, *VECTOR_SUFFIXES))
        raise InputError(f"area {text}: unsupported suffix {path.suffix!r} (expected {known})")
    if not polygons:
        raise InputError(f"area {text}: no polygon in the file")
    for n, p in enumerate(polygons):
        if not p.is_valid or p.area <= 0:
            raise InputError(
                f"area {text} polygon {n + 1}: not a simple polygon ({explain_validity(p)})"
            )
        xs = [c for ring in [p] for c in ring.bounds]
        if not (
            -180 <= xs[0] <= 180
            and -90 <= xs[1] <= 90
            and -180 <= xs[2] <= 180
            and -90 <= xs[3] <= 90
        ):
            raise InputError(f"area {text} polygon {n + 1}: coordinates are not lon, lat degrees")
    region: BaseGeometry = unary_union(polygons)
    return region
