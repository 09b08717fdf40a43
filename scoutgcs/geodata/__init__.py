"""Georeferenced map sources, read by window onto ENU grids: GeoTIFF DSM/DTM (:mod:`.geotiff`),
building footprints from GeoJSON or OSM (:mod:`.footprints`), LiDAR LAS/LAZ (:mod:`.lidar`).

The local frame of a georeferenced map is ENU at the take-off point (or the source's south-west
corner when none is given), its altitude the ground there (AMSL). Coordinates go through PROJ
(:mod:`.georef`); the area a plan needs is chosen in :mod:`.area`. Each source registers its file
suffixes with the map registry, and :func:`load_georeferenced` reads the window a plan asks for.
"""

from __future__ import annotations

from pathlib import Path

from scoutgcs.errors import MapError
from scoutgcs.geodata.area import GeoRequest
from scoutgcs.geodata.footprints import FOOTPRINT_SUFFIXES, footprints_reference, load_footprints
from scoutgcs.geodata.geotiff import GEOTIFF_SUFFIXES, load_geotiff, raster_reference
from scoutgcs.geodata.lidar import LIDAR_SUFFIXES, lidar_reference, load_lidar
from scoutgcs.maps.base import ObstacleMap
from scoutgcs.maps.registry import register_suffix

__all__ = ["GeoRequest", "is_georeferenced", "load_georeferenced", "source_reference"]


def is_georeferenced(source: str | Path) -> bool:
    """True when ``source`` is a file type that carries its own geodetic reference."""
    return Path(str(source)).suffix.lower() in (
        *GEOTIFF_SUFFIXES,
        *FOOTPRINT_SUFFIXES,
        *LIDAR_SUFFIXES,
    )


def load_georeferenced(source: str | Path, request: GeoRequest) -> ObstacleMap:
    """The part of a georeferenced source ``request`` asks for, ENU at its home."""
    path = Path(str(source))
    if path.suffix.lower() in FOOTPRINT_SUFFIXES:
        return load_footprints(path, request)
    if path.suffix.lower() in LIDAR_SUFFIXES:
        if request.ground is not None:
            raise MapError(
                f"{path}: a point cloud brings its own ground (class 2 returns); --ground is for "
                "GeoTIFF surface models and building footprints"
            )
        return load_lidar(path, request)
    return load_geotiff(path, request)


def source_reference(source: str | Path) -> tuple[float, float, float]:
    """(lon, lat, alt) of local (0, 0, 0) for a georeferenced map loaded whole (SW corner)."""
    path = Path(str(source))
    if path.suffix.lower() in FOOTPRINT_SUFFIXES:
        return footprints_reference(path)
    if path.suffix.lower() in LIDAR_SUFFIXES:
        return lidar_reference(path)
    return raster_reference(path)


register_suffix(
    GEOTIFF_SUFFIXES, lambda path, res: load_geotiff(path, GeoRequest(resolution_m=res))
)
register_suffix(
    FOOTPRINT_SUFFIXES, lambda path, res: load_footprints(path, GeoRequest(resolution_m=res))
)
register_suffix(LIDAR_SUFFIXES, lambda path, res: load_lidar(path, GeoRequest(resolution_m=res)))
