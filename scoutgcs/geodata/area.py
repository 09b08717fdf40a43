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

from scoutgcs.config import GEO_MAX_AREA_SIDE_M, GEO_MAX_MAP_CELLS, GEO_WINDOW_MARGIN_M
from scoutgcs.errors import MapError
from scoutgcs.geodata.georef import EnuFrame
from scoutgcs.maps.budget import check_map_cells
from scoutgcs.trajectory import FloatArray, GridSpec

__all__ = [
    "GeoRequest",
    "LabelledPoint",
    "check_cell_budget",
    "grid_lonlat_bounds",
    "intersect_grids",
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
    its four edges in turn). A raster in another CRS is rotated in ENU (slightly in UTM, by up to
    180 deg in a polar stereographic CRS, and a south-up raster's first edge is its north one);
    its bounding box would add slivers of no data along every edge. Each edge is named by where
    it lies in ENU, not by its place in the outline."""
    n = len(outline_enu) // 4
    if n * 4 != len(outline_enu) or n < 2:
        return outline_enu.min(axis=0), outline_enu.max(axis=0)
    edges = [outline_enu[k * n : (k + 1) * n] for k in range(4)]
    offsets = np.array([e.mean(axis=0) for e in edges])
    offsets -= offsets.mean(axis=0)
    bottom, top = edges[int(np.argmin(offsets[:, 1]))], edges[int(np.argmax(offsets[:, 1]))]
    left, right = edges[int(np.argmin(offsets[:, 0]))], edges[int(np.argmax(offsets[:, 0]))]
    lo = np.array([left[:, 0].max(), bottom[:, 1].max()])
    hi = np.array([right[:, 0].min(), top[:, 1].min()])
    return lo, hi


def _window_in_outline(
    outline_enu: FloatArray, lo: FloatArray | None, hi: FloatArray | None
) -> tuple[FloatArray, FloatArray] | None:
    """The bounding box of the part of the outline inside the window [lo, hi] (the whole
    outline without one): where no axis-aligned box fits inside a strongly rotated source, its
    corners beyond the data are read as unknown, the safe reading. None: they do not meet."""
    from shapely.geometry import Polygon, box

    shape = Polygon(outline_enu).buffer(0)
    if lo is not None and hi is not None:
        shape = shape.intersection(box(lo[0], lo[1], hi[0], hi[1]))
    if shape.is_empty or shape.area <= 0.0:
        return None
    x0, y0, x1, y1 = shape.bounds
    return np.array([x0, y0]), np.array([x1, y1])


def check_cell_budget(shape: tuple[int, int], resolution_m: float, source: str) -> None:
    """Refuse a grid larger than ``GEO_MAX_MAP_CELLS`` before any memory is spent on it.

    The general map budget (``--max-cells``, :mod:`scoutgcs.maps.budget`) applies too, so a lower
    budget given on the command line holds for georeferenced maps as for every other source.
    """
    check_map_cells(source, shape, "the area")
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
    want_lo: FloatArray | None = None
    want_hi: FloatArray | None = None
    if request.area_lonlat:
        a = np.asarray(request.area_lonlat, dtype=np.float64)
        pts = frame.lonlat2enu(a[:, 0], a[:, 1])[:, :2]
        want_lo, want_hi = pts.min(axis=0), pts.max(axis=0)
    elif request.points:
        p = np.asarray([(pt[1], pt[2]) for pt in request.points], dtype=np.float64)
        pts = frame.lonlat2enu(p[:, 0], p[:, 1])[:, :2]
        margin = request.margin_m
        want_lo, want_hi = pts.min(axis=0) - margin, pts.max(axis=0) + margin
    if want_lo is not None and want_hi is not None:
        lo, hi = np.maximum(lo, want_lo), np.minimum(hi, want_hi)
    if not np.all(hi > lo):
        found = _window_in_outline(outline, want_lo, want_hi)
        if found is None:
            raise MapError(f"{source}: the requested area does not overlap the map")
        lo, hi = found
    side_m = float(np.max(hi - lo))
    if side_m > GEO_MAX_AREA_SIDE_M:
        raise MapError(
            f"{source}: the area spans {side_m / 1000:,.0f} km; one local frame holds for "
            f"{GEO_MAX_AREA_SIDE_M / 1000:,.0f} km at most: give --area, or endpoints closer "
            "together"
        )
    res = resolution_m
    # Cells on the lattice of the local frame, all inside [lo, hi]: none reaches beyond the data.
    origin = np.ceil(lo / res - 1e-9) * res + 0.0  # + 0.0: no "-0" in map info
    shape = tuple(max(1, math.floor((hi[k] - origin[k]) / res + 1e-9)) for k in (0, 1))
    check_cell_budget((int(shape[0]), int(shape[1])), res, source)
    return GridSpec((int(shape[0]), int(shape[1])), res, (float(origin[0]), float(origin[1])))


def intersect_grids(a: GridSpec, b: GridSpec, source: str) -> GridSpec:
    """The cells two grids on one lattice (the same frame and resolution) share."""
    res = a.resolution_m
    lo = np.maximum(np.asarray(a.origin_m), np.asarray(b.origin_m))
    hi = np.minimum(
        np.asarray(a.origin_m) + np.asarray(a.shape) * res,
        np.asarray(b.origin_m) + np.asarray(b.shape) * res,
    )
    shape = tuple(round(float(hi[k] - lo[k]) / res) for k in (0, 1))
    if min(shape) < 1:
        raise MapError(f"{source}: does not overlap the area the plan needs")
    return GridSpec((shape[0], shape[1]), res, (float(lo[0]), float(lo[1])))
