"""LiDAR point clouds (``.las`` / ``.laz``, laspy): DSM from first returns, DTM from ground points.

Points are projected into the local ENU frame and binned per cell: the ground (ASPRS class 2) is
the lowest ground return of each cell, cells without one take the nearest known ground; the
surface is the highest first return. Where a column holds ground returns *below* its lowest
non-ground point, the laser saw through to the ground: that is space under an overhang (a bridge,
a tree), kept as free voxels of a 3D occupancy grid. Columns with nothing under their top (roofs:
the laser never reaches the floor) are solid down to the ground. Cells without any return are
unknown.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from scoutgcs.config import (
    DEFAULT_MAP_RESOLUTION_M,
    GEO_MIN_OBSTACLE_M,
    LIDAR_FILL_MIN_NEIGHBOURS,
    LIDAR_GROUND_CLASS,
    LIDAR_MAX_ABOVE_GROUND_M,
    LIDAR_MIN_GAP_M,
    LIDAR_NOISE_CLASSES,
)
from scoutgcs.errors import MapError
from scoutgcs.geodata.area import GeoRequest, grid_lonlat_bounds, local_grid, rectangle_outline
from scoutgcs.geodata.georef import EnuFrame, crs2lonlat, crs_label, parse_crs
from scoutgcs.maps.base import UNBOUNDED_HEIGHT_M, MapGeoref, ObstacleMap
from scoutgcs.maps.budget import check_map_cells
from scoutgcs.trajectory import FloatArray

if TYPE_CHECKING:
    from pyproj import CRS

__all__ = ["LIDAR_SUFFIXES", "lidar_reference", "load_lidar"]

LIDAR_SUFFIXES = (".las", ".laz")
_OUTLINE_POINTS = 16


def _read(path: Path) -> tuple[Any, CRS]:
    import laspy
    from laspy.errors import LaspyException

    src = str(path)
    try:
        las = laspy.read(path)
    except (LaspyException, OSError, ValueError) as exc:
        raise MapError(f"{src}: not a readable LAS/LAZ point cloud ({exc})") from None
    if len(las.points) == 0:
        raise MapError(f"{src}: the point cloud is empty")
    try:
        crs = las.header.parse_crs()
    except Exception as exc:  # laspy raises several types for a broken CRS record
        raise MapError(f"{src}: unreadable coordinate reference system ({exc})") from None
    if crs is None:
        raise MapError(f"{src}: the point cloud has no coordinate reference system (CRS)")
    ground = np.asarray(las.classification) == LIDAR_GROUND_CLASS
    if not ground.any():
        raise MapError(
            f"{src}: no ground points (ASPRS class {LIDAR_GROUND_CLASS}); classify the cloud "
            "(e.g. PDAL filters.smrf) so the ground model can be built"
        )
    return las, parse_crs(crs, src)


def _outline_lonlat(las: Any, crs: CRS) -> tuple[FloatArray, FloatArray]:
    (x0, y0, _), (x1, y1, _) = las.header.mins, las.header.maxs
    return crs2lonlat(crs, *rectangle_outline((x0, y0), (x1, y1), _OUTLINE_POINTS))


def lidar_reference(path: Path) -> tuple[float, float, float]:
    """(lon, lat, alt) of local (0, 0, 0) when the cloud is loaded whole: its south-west corner
    (altitude: the lowest ground return)."""
    las, crs = _read(path)
    lon, lat = crs2lonlat(crs, np.array([las.header.mins[0]]), np.array([las.header.mins[1]]))
    ground = np.asarray(las.z)[np.asarray(las.classification) == LIDAR_GROUND_CLASS]
    return float(lon[0]), float(lat[0]), float(ground.min())


def load_lidar(path: Path, request: GeoRequest | None = None) -> ObstacleMap:
    """The part of a point cloud a plan needs, binned onto a local ENU grid."""
    from scipy.ndimage import convolve, distance_transform_edt, maximum_filter

    req = request or GeoRequest()
    src = str(path)
    las, crs = _read(path)
    classes = np.asarray(las.classification)
    signal = ~np.isin(classes, LIDAR_NOISE_CLASSES)
    x, y, z = (np.asarray(v, dtype=np.float64)[signal] for v in (las.x, las.y, las.z))
    is_ground = classes[signal] == LIDAR_GROUND_CLASS
    first = np.asarray(las.return_number)[signal] <= 1
    read_count, noise_count = len(classes), int(np.count_nonzero(~signal))
    lon, lat = crs2lonlat(crs, x, y)
    if req.home_lonlat is not None:
        home_lon, home_lat = req.home_lonlat
    else:
        ref_lon, ref_lat = crs2lonlat(
            crs, np.array([las.header.mins[0]]), np.array([las.header.mins[1]])
        )
        home_lon, home_lat = float(ref_lon[0]), float(ref_lat[0])
    frame0 = EnuFrame(home_lat, home_lon)
    xy0 = frame0.lonlat2enu(lon, lat)[:, :2]
    near = np.hypot(xy0[:, 0], xy0[:, 1])
    home_ground = z[is_ground][int(np.argmin(near[is_ground]))]
    frame = EnuFrame(home_lat, home_lon, float(home_ground))
    res = req.resolution_m or DEFAULT_MAP_RESOLUTION_M
    grid = local_grid(frame, _outline_lonlat(las, crs), req, res, src)
    xy = frame.lonlat2enu(lon, lat)[:, :2]
    cells = np.floor((xy - np.asarray(grid.origin_m)) / res).astype(np.int64)
    inside = np.all((cells >= 0) & (cells < np.asarray(grid.shape)), axis=1)
    outside_count = int(np.count_nonzero(~inside))
    cells, z, is_ground, first = cells[inside], z[inside], is_ground[inside], first[inside]
    flat = np.ravel_multi_index((cells[:, 0], cells[:, 1]), grid.shape)
    n = grid.shape[0] * grid.shape[1]

    def reduce(values: FloatArray, where: np.ndarray, op: np.ufunc, empty: float) -> FloatArray:
        out = np.full(n, empty)
        op.at(out, flat[where], values[where])
        return out.reshape(grid.shape)

    ground_low = reduce(z, is_ground, np.minimum, np.inf)
    known_ground = np.isfinite(ground_low)
    if not known_ground.any():
        raise MapError(f"{src}: no ground points in the requested area")
    idx = distance_transform_edt(~known_ground, return_distances=False, return_indices=True)
    ground = ground_low[idx[0], idx[1]]
    # A return far above its ground (a bird, a cloud, multipath) is no structure: dropped and
    # counted, or one point 10 km up would stretch every 3D column to 10 km.
    outlier = ~is_ground & (z - ground.ravel()[flat] > LIDAR_MAX_ABOVE_GROUND_M)
    outlier_count = int(np.count_nonzero(outlier))
    if outlier_count:
        keep = ~outlier
        flat, z, is_ground, first = flat[keep], z[keep], is_ground[keep], first[keep]
    surface = reduce(z, first | is_ground, np.maximum, -np.inf)
    lowest_object = reduce(z, ~is_ground, np.minimum, np.inf)
    ground_seen = reduce(z, is_ground, np.maximum, -np.inf)
    any_return = reduce(np.ones_like(z), np.ones_like(z, dtype=bool), np.maximum, 0.0) > 0
    top_m = np.where(np.isfinite(surface), surface - ground, 0.0)
    top_m = np.where(top_m >= GEO_MIN_OBSTACLE_M, top_m, 0.0)
    gap_m = np.where(np.isfinite(lowest_object), lowest_object - ground, 0.0)
    overhang = (top_m > 0) & np.isfinite(ground_seen) & (gap_m >= LIDAR_MIN_GAP_M)
    # A cell that caught no return while most of its neighbours did is a gap in the sampling, not
    # an unknown column: it takes the tallest top beside it (never lower than what stands there),
    # solid to the ground. A larger hole (water, a shadow) stays unknown.
    neighbours = convolve(any_return.astype(np.int64), np.ones((3, 3), dtype=np.int64),
                          mode="constant") - any_return  # fmt: skip
    filled = ~any_return & (neighbours >= LIDAR_FILL_MIN_NEIGHBOURS)
    if filled.any():
        beside = maximum_filter(np.where(any_return, top_m, -np.inf), size=3, mode="constant",
                                cval=-np.inf)  # fmt: skip
        top_m = np.where(filled, np.maximum(beside, 0.0), top_m)
        overhang &= ~filled
    filled_count = int(np.count_nonzero(filled))
    unknown = ~any_return & ~filled
    heights = np.where(unknown, UNBOUNDED_HEIGHT_M, top_m)
    occupancy = _occupancy(top_m, gap_m, overhang, unknown, res, src) if overhang.any() else None
    notes = (
        f"{src}: read {read_count:,} points: {read_count - noise_count - outlier_count:,} used "
        f"({outside_count:,} of them outside the area), {noise_count:,} noise (ASPRS class "
        f"{'/'.join(map(str, LIDAR_NOISE_CLASSES))}) dropped, {outlier_count:,} more than "
        f"{LIDAR_MAX_ABOVE_GROUND_M:g} m above the ground dropped; {filled_count:,} cells "
        f"without a return between cells with returns filled from their tallest neighbour, "
        f"{int(np.count_nonzero(unknown)):,} left unknown (unbounded height)",
    )
    geo = MapGeoref(
        lat_deg=home_lat,
        lon_deg=home_lon,
        alt_amsl_m=float(home_ground),
        crs=crs_label(crs),
        bounds_lonlat=grid_lonlat_bounds(grid, frame),
    )
    return ObstacleMap(
        grid,
        heights,
        occupancy=occupancy,
        z_resolution_m=res if occupancy is not None else None,
        unknown=unknown
        if occupancy is None
        else np.repeat(unknown[:, :, None], occupancy.shape[2], axis=2),
        source=src,
        ground_m=ground - float(home_ground),
        geo=geo,
        notes=notes,
    )


def _occupancy(
    top_m: FloatArray,
    gap_m: FloatArray,
    overhang: np.ndarray,
    unknown: np.ndarray,
    z_res: float,
    src: str,
) -> FloatArray:
    """Voxels from the ground up: solid from the ground (or, under an overhang, from its
    underside) to the top; unknown columns are unknown all the way (p = 0.5). The layers count
    against the map budget before anything is allocated."""
    layers = max(1, math.ceil(float(np.max(top_m)) / z_res))
    check_map_cells(src, (*top_m.shape, layers), "the 3D grid")
    k = (np.arange(layers) + 0.5) * z_res
    bottom = np.where(overhang, gap_m, 0.0)[:, :, None]
    solid = (k[None, None, :] >= bottom - z_res / 2) & (k[None, None, :] <= top_m[:, :, None])
    solid &= (top_m > 0)[:, :, None]
    occ = np.where(solid, 1.0, 0.0)
    occ[unknown] = 0.5
    return np.asarray(occ, dtype=np.float64)
