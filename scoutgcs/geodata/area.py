"""Which part of a georeferenced source to read, and the local ENU grid it is read onto.

A plan needs only the area around its endpoints (their bounding box plus a margin, or an explicit
area), so every georeferenced loader reads a window, never the whole file. The grid's size is
checked against the map budget before anything is read.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from scoutgcs.config import GEO_MAX_MAP_CELLS, GEO_WINDOW_MARGIN_M
from scoutgcs.errors import MapError
from scoutgcs.geodata.georef import EnuFrame
from scoutgcs.trajectory import FloatArray, GridSpec

__all__ = [
    "GeoRequest",
    "LabelledPoint",
    "check_cell_budget",
    "grid_lonlat_bounds",
    "local_grid",
    "rectangle_outline",
]

LabelledPoint = tuple[str, float, float]
"""A named position: (role such as ``start``, longitude deg, latitude deg)."""


@dataclass(frozen=True)
class GeoRequest:
    """What a plan needs from a georeferenced map source.

    ``home_lonlat`` anchors the local ENU frame (the take-off point; None: the source's south-west
    corner). ``points`` (start, target, via) must lie on the map and span the window, widened by
    ``margin_m``; ``area_lonlat`` (a polygon's corners) replaces that window when given.
    """

    home_lonlat: tuple[float, float] | None = None
    points: tuple[LabelledPoint, ...] = ()
    area_lonlat: tuple[tuple[float, float], ...] = ()
    resolution_m: float | None = None
    ground: Path | None = None
    """A bare-earth DTM (GeoTIFF) resampled onto the map grid; None: the map is its own ground."""
    margin_m: float = GEO_WINDOW_MARGIN_M


def rectangle_outline(
    lo: tuple[float, float], hi: tuple[float, float], points_per_edge: int = 32
) -> tuple[FloatArray, FloatArray]:
    """The boundary of the rectangle [lo, hi] as points (x, y), densified so that its image in
    another CRS follows the curved edges."""
    t = np.linspace(0.0, 1.0, points_per_edge)
    (x0, y0), (x1, y1) = lo, hi
    xs = np.concatenate(
        [x0 + (x1 - x0) * t, np.full_like(t, x1), x1 - (x1 - x0) * t, np.full_like(t, x0)]
    )
    ys = np.concatenate(
        [np.full_like(t, y0), y0 + (y1 - y0) * t, np.full_like(t, y1), y1 - (y1 - y0) * t]
    )
    return xs, ys


def grid_lonlat_bounds(grid: GridSpec, frame: EnuFrame) -> tuple[float, float, float, float]:
    """(lon_min, lat_min, lon_max, lat_max) of a local grid's corners, for ``map info``."""
    x0, y0, x1, y1 = grid.bounds_m
    corners = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])
    lon, lat, _ = frame.enu2lonlat(corners)
    return (float(lon.min()), float(lat.min()), float(lon.max()), float(lat.max()))


def _inscribed(outline_enu: FloatArray) -> tuple[FloatArray, FloatArray]:
    """The largest axis-aligned box inside a source's outline (from :func:`rectangle_outline`:
    bottom, right, top and left edges in turn). A raster in another CRS is slightly rotated in
    ENU; its bounding box would add slivers of no data along every edge."""
    n = len(outline_enu) // 4
    if n * 4 != len(outline_enu) or n < 2:
        return outline_enu.min(axis=0), outline_enu.max(axis=0)
    bottom, right, top, left = (outline_enu[k * n : (k + 1) * n] for k in range(4))
    lo = np.array([left[:, 0].max(), bottom[:, 1].max()])
    hi = np.array([right[:, 0].min(), top[:, 1].min()])
    return lo, hi


def check_cell_budget(shape: tuple[int, int], resolution_m: float, source: str) -> None:
    """Refuse a grid larger than ``GEO_MAX_MAP_CELLS`` before any memory is spent on it."""
    cells = shape[0] * shape[1]
    if cells > GEO_MAX_MAP_CELLS:
        raise MapError(
            f"{source}: the area needs {shape[0]} x {shape[1]} cells at {resolution_m:g} m "
            f"({cells:,} cells, the limit is {GEO_MAX_MAP_CELLS:,}); give --area, a coarser "
            "--resolution, or endpoints closer together"
        )


def local_grid(
    frame: EnuFrame,
    source_outline_lonlat: tuple[FloatArray, FloatArray],
    request: GeoRequest,
    resolution_m: float,
    source: str,
) -> GridSpec:
    """The ENU grid at ``frame`` covering the requested area, clipped to the source's outline."""
    lon, lat = source_outline_lonlat
    outline = frame.lonlat2enu(lon, lat)[..., :2]
    lo, hi = _inscribed(outline)
    if request.area_lonlat:
        a = np.asarray(request.area_lonlat, dtype=np.float64)
        pts = frame.lonlat2enu(a[:, 0], a[:, 1])[:, :2]
        lo, hi = np.maximum(lo, pts.min(axis=0)), np.minimum(hi, pts.max(axis=0))
    elif request.points:
        p = np.asarray([(pt[1], pt[2]) for pt in request.points], dtype=np.float64)
        pts = frame.lonlat2enu(p[:, 0], p[:, 1])[:, :2]
        margin = request.margin_m
        lo = np.maximum(lo, pts.min(axis=0) - margin)
        hi = np.minimum(hi, pts.max(axis=0) + margin)
    if not np.all(hi > lo):
        raise MapError(f"{source}: the requested area does not overlap the map")
    res = resolution_m
    # Cells on the lattice of the local frame, all inside [lo, hi]: none reaches beyond the data.
    origin = np.ceil(lo / res - 1e-9) * res + 0.0  # + 0.0: no "-0" in map info
    shape = tuple(max(1, math.floor((hi[k] - origin[k]) / res + 1e-9)) for k in (0, 1))
    check_cell_budget((int(shape[0]), int(shape[1])), res, source)
    return GridSpec((int(shape[0]), int(shape[1])), res, (float(origin[0]), float(origin[1])))
