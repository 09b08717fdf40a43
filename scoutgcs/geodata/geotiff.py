"""GeoTIFF (or ESRI ASCII grid) surface (DSM) and bare-earth (DTM) models, read by window.

The DSM is sampled at each local cell centre (nearest pixel: building edges stay sharp), the DTM
bilinearly (ground is smooth); obstacles are DSM minus DTM, ground is the DTM. Without a DTM the
raster is pure terrain with nothing standing on it. Nodata, and cells beyond the raster, are
unknown: unbounded obstacles, as for unknown cells in any map. Any CRS pyproj knows is accepted.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from scoutgcs.config import DSM_BELOW_DTM_TOLERANCE_M, GEO_MIN_OBSTACLE_M
from scoutgcs.errors import MapError
from scoutgcs.geodata.area import (
    GeoRequest,
    grid_lonlat_bounds,
    intersect_grids,
    local_grid,
    rectangle_outline,
)
from scoutgcs.geodata.georef import (
    EnuFrame,
    crs2lonlat,
    crs_label,
    grid_centres_in_crs,
    lonlat2crs,
    parse_crs,
    unwrap_lon_deg,
    western_edge_deg,
)
from scoutgcs.maps.base import UNBOUNDED_HEIGHT_M, MapGeoref, ObstacleMap
from scoutgcs.trajectory import FloatArray, GridSpec

if TYPE_CHECKING:
    from pyproj import CRS
    from rasterio.io import DatasetReader

__all__ = [
    "GEOTIFF_SUFFIXES",
    "ground_at",
    "ground_on_grid",
    "load_geotiff",
    "open_raster",
    "raster_band",
    "raster_reference",
    "sample_raster",
]

GEOTIFF_SUFFIXES = (".tif", ".tiff", ".asc", ".vrt")
"""GeoTIFF, the ESRI ASCII grid (``.asc`` with its ``.prj``) and a GDAL VRT mosaic of GeoTIFF
tiles, all of which GDAL reads the same way."""
_OUTLINE_POINTS = 32
"""Points per raster edge when its outline is projected (edges bend in other CRSs)."""
_EDGE_TOL_PX = 1e-6
"""A point this close to the raster's edge (in pixels, after a CRS round trip) is on it."""
BAND_FLAG = "--band"

_BAND: ContextVar[int | None] = ContextVar("raster_band", default=None)


@contextmanager
def raster_band(band: int | None) -> Iterator[None]:
    """Read band ``band`` (1-based) of every raster opened inside the ``with`` block; None: a
    raster must have one band (which of several is the surface cannot be guessed)."""
    token = _BAND.set(band)
    try:
        yield
    finally:
        _BAND.reset(token)


def _band_of(ds: DatasetReader) -> int:
    return _BAND.get() or 1


def _check_band(ds: DatasetReader, path: Path, role: str) -> None:
    band = _BAND.get()
    if band is None and ds.count > 1:
        raise MapError(
            f"{path}: the GeoTIFF {role} has {ds.count} bands; say which holds the heights with "
            f"{BAND_FLAG} N (1..{ds.count})"
        )
    if band is not None and not 1 <= band <= ds.count:
        raise MapError(
            f"{path}: {BAND_FLAG} {band}: the GeoTIFF {role} has {ds.count} band"
            f"{'s' if ds.count > 1 else ''} (1..{ds.count})"
        )


@contextmanager
def open_raster(path: Path, role: str) -> Iterator[DatasetReader]:
    import rasterio
    from rasterio.errors import NotGeoreferencedWarning, RasterioIOError

    try:
        with warnings.catch_warnings():
            # A file without georeferencing is refused below with a clear message instead.
            warnings.simplefilter("ignore", NotGeoreferencedWarning)
            ds = rasterio.open(path)
    except RasterioIOError as exc:
        raise MapError(f"{path}: not a readable GeoTIFF {role} ({exc})") from None
    with ds:
        if ds.count < 1:
            raise MapError(f"{path}: the GeoTIFF has no raster band")
        if ds.crs is None:
            raise MapError(
                f"{path}: the GeoTIFF {role} has no coordinate reference system (CRS); "
                "georeference it (e.g. gdal_edit.py -a_srs EPSG:...)"
            )
        _check_band(ds, path, role)
        yield ds


def _crs_box(ds: DatasetReader) -> tuple[float, float, float, float]:
    """(x_min, y_min, x_max, y_max) of the raster in its CRS, whichever way its rows run (a
    south-up raster, with a positive y pixel size, has ``bounds.bottom`` above ``bounds.top``)."""
    left, bottom, right, top = ds.bounds
    return min(left, right), min(bottom, top), max(left, right), max(bottom, top)


def _west_deg(ds: DatasetReader, crs: CRS) -> float | None:
    """The western edge of a raster in a geographic CRS: longitudes are read from there on, so
    one straddling 180 deg keeps its eastern half. None in a projected CRS."""
    return _crs_box(ds)[0] if crs.is_geographic else None


def _outline_lonlat(ds: DatasetReader, crs: CRS) -> tuple[FloatArray, FloatArray]:
    x0, y0, x1, y1 = _crs_box(ds)
    return crs2lonlat(crs, *rectangle_outline((x0, y0), (x1, y1), _OUTLINE_POINTS))


def _native_resolution_m(ds: DatasetReader, crs: CRS) -> float:
    """The raster's pixel size in metres at its centre (the smaller side)."""
    c, r = ds.width / 2.0, ds.height / 2.0
    corners = [ds.transform @ (c, r), ds.transform @ (c + 1, r), ds.transform @ (c, r + 1)]
    x = np.array([p[0] for p in corners])
    y = np.array([p[1] for p in corners])
    lon, lat = crs2lonlat(crs, x, y)
    enu = EnuFrame(float(lat[0]), float(lon[0])).lonlat2enu(lon, lat)[:, :2]
    return float(min(np.linalg.norm(enu[1] - enu[0]), np.linalg.norm(enu[2] - enu[0])))


@dataclass(frozen=True)
class _Samples:
    """Raster values at points, and where they are data (not nodata, not off the raster)."""

    values: FloatArray
    valid: NDArray[np.bool_]
    inside: NDArray[np.bool_] | None = None
    """Where the points lie on the raster at all (nodata or not); None: where valid."""


def _pixel_of(ds: DatasetReader, x: FloatArray, y: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Fractional (col, row) of CRS points: the inverse geotransform's six coefficients applied
    directly (affine's operator builds temporaries per element group and was the hot spot)."""
    a, b, c, d, e, f = (~ds.transform)[:6]
    return a * x + b * y + c, d * x + e * y + f


def sample_raster(ds: DatasetReader, x: FloatArray, y: FloatArray, *, bilinear: bool) -> _Samples:
    """Raster values at CRS points (any shape), reading only the window that covers them."""
    from rasterio.windows import Window
    from scipy.ndimage import map_coordinates

    col, row = _pixel_of(ds, np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64))
    tol = _EDGE_TOL_PX
    inside = (col >= -tol) & (col <= ds.width + tol) & (row >= -tol) & (row <= ds.height + tol)
    if not inside.any():
        return _Samples(np.zeros(col.shape), np.zeros(col.shape, dtype=bool), inside)
    c0 = max(int(np.floor(col[inside].min())) - 1, 0)
    r0 = max(int(np.floor(row[inside].min())) - 1, 0)
    c1 = min(int(np.ceil(col[inside].max())) + 1, ds.width)
    r1 = min(int(np.ceil(row[inside].max())) + 1, ds.height)
    band = ds.read(_band_of(ds), window=Window(c0, r0, c1 - c0, r1 - r0), masked=True)
    data = np.asarray(band.filled(0), dtype=np.float64)
    ok = ~np.ma.getmaskarray(band) & np.isfinite(data)
    data = np.where(ok, data, 0.0)
    if bilinear:
        at = np.stack([row - 0.5 - r0, col - 0.5 - c0])
        values = map_coordinates(data, at, order=1, mode="nearest")
        weight = (
            np.ones(col.shape)
            if ok.all()
            else map_coordinates(ok.astype(np.float64), at, order=1, mode="nearest")
        )
        # Where a neighbour is nodata the interpolation leans on a fill value: not a ground value.
        values = np.where(weight > 0, values / np.maximum(weight, 1e-12), 0.0)
        valid = inside & (weight > 1.0 - 1e-9)
    else:
        ri = np.clip(np.floor(row).astype(np.int64) - r0, 0, r1 - r0 - 1)
        ci = np.clip(np.floor(col).astype(np.int64) - c0, 0, c1 - c0 - 1)
        values, valid = data[ri, ci], inside & ok[ri, ci]
    return _Samples(np.asarray(values, dtype=np.float64), np.asarray(valid, dtype=bool), inside)


def _point_in_crs(
    crs: CRS, lon: float, lat: float, lon_west_deg: float | None = None
) -> tuple[FloatArray, FloatArray]:
    return lonlat2crs(crs, np.array([lon]), np.array([lat]), lon_west_deg)


def _check_points_inside(
    ds: DatasetReader, crs: CRS, request: GeoRequest, src: str, what: str = "the raster"
) -> None:
    for role, lon, lat in request.points:
        x, y = _point_in_crs(crs, lon, lat, _west_deg(ds, crs))
        col, row = ~ds.transform @ (float(x[0]), float(y[0]))
        tol = _EDGE_TOL_PX
        if not (-tol <= col <= ds.width + tol and -tol <= row <= ds.height + tol):
            raise MapError(
                f"{src}: {role} ({lat:.6f}, {lon:.6f}) is outside {what}, which covers "
                f"{_extent_text(ds, crs)}"
            )


def _extent_text(ds: DatasetReader, crs: CRS) -> str:
    """``lat a..b, lon c..d`` of a raster (longitudes continuous across 180 deg)."""
    lon, lat = _outline_lonlat(ds, crs)
    lon = unwrap_lon_deg(lon, western_edge_deg(lon))
    return (
        f"lat {float(lat.min()):.6f}..{float(lat.max()):.6f}, "
        f"lon {float(lon.min()):.6f}..{float(lon.max()):.6f}"
    )


def raster_reference(path: Path) -> tuple[float, float, float]:
    """(lon, lat, alt) of local (0, 0, 0) when the raster is loaded whole: its south-west corner
    on the raster's own surface there (local X, Y of a GeoTIFF count from this point)."""
    src = str(path)
    with open_raster(path, "map") as ds:
        crs = parse_crs(ds.crs, src)
        x0, y0, _, _ = _crs_box(ds)
        x, y = np.array([x0]), np.array([y0])
        lon, lat = crs2lonlat(crs, x, y)
        surface = sample_raster(ds, x, y, bilinear=True)
    alt = float(surface.values[0]) if surface.valid[0] else 0.0
    return float(lon[0]), float(lat[0]), alt


def load_geotiff(path: Path, request: GeoRequest | None = None) -> ObstacleMap:
    """Read the part of a GeoTIFF DSM (and optional DTM) a plan needs onto a local ENU grid."""
    req = request or GeoRequest()
    src = str(path)
    notes: list[str] = []
    with open_raster(path, "map") as dsm:
        crs = parse_crs(dsm.crs, src)
        west = _west_deg(dsm, crs)
        outline = _outline_lonlat(dsm, crs)
        _check_points_inside(dsm, crs, req, src)
        if req.home_lonlat is not None:
            home_lon, home_lat = req.home_lonlat
        else:
            home_lon, home_lat, _ = raster_reference(path)
        res = req.resolution_m or _native_resolution_m(dsm, crs)
        ground_file = req.ground
        if ground_file is None:
            hx, hy = _point_in_crs(crs, home_lon, home_lat, west)
            home_ground = sample_raster(dsm, hx, hy, bilinear=True)
        else:
            check_ground_covers(ground_file, req)
            home_ground = ground_at(ground_file, home_lon, home_lat)
        home_alt = float(home_ground.values[0]) if home_ground.valid[0] else 0.0
        frame = EnuFrame(home_lat, home_lon, home_alt)
        grid = local_grid(frame, outline, req, res, src)
        if ground_file is not None:
            grid = within_ground(ground_file, grid, frame, req, notes)
        xs, ys = grid_centres_in_crs(grid, frame, crs, west)
        if ground_file is None:
            ground = sample_raster(dsm, xs, ys, bilinear=True)
            surface = base = ground
        else:
            # Obstacles are measured at the DSM pixel itself: the DTM is read at that pixel's
            # centre (its own value when both share a grid). The ground at the cell centre
            # instead would raise phantom obstacles of slope x offset on every hillside.
            surface = sample_raster(dsm, xs, ys, bilinear=False)
            px, py = _pixel_centres(dsm, xs, ys)
            base = _ground_at_crs_points(ground_file, crs, px, py)
            ground = ground_on_grid(ground_file, grid, frame, src)
            _check_datum(surface, base, src, ground_file)
        band = _band_of(dsm)
    obstacle_m = np.where(surface.valid & base.valid, surface.values - base.values, 0.0)
    obstacle_m = np.where(obstacle_m >= GEO_MIN_OBSTACLE_M, obstacle_m, 0.0)
    unknown = ~(surface.valid & ground.valid)
    if unknown.all():
        raise MapError(f"{src}: the requested area holds no data (all nodata)")
    heights = np.where(unknown, UNBOUNDED_HEIGHT_M, obstacle_m)
    ground_abs = _fill_from_nearest(ground.values, ground.valid, surface, src)
    nx, ny = grid.shape
    notes.insert(
        0,
        f"{src}: read {nx:,} x {ny:,} cells from band {band} ({crs_label(crs)}): "
        f"{int(np.count_nonzero(obstacle_m > 0)):,} obstacle cells, "
        f"{int(np.count_nonzero(unknown)):,} unknown (nodata, kept as obstacles), 0 dropped",
    )
    geo = MapGeoref(
        lat_deg=home_lat,
        lon_deg=home_lon,
        alt_amsl_m=home_alt,
        crs=crs_label(crs),
        bounds_lonlat=grid_lonlat_bounds(grid, frame),
    )
    return ObstacleMap(
        grid,
        heights,
        unknown=unknown,
        source=src,
        ground_m=ground_abs - home_alt,
        geo=geo,
        notes=tuple(notes),
    )


def _check_datum(surface: _Samples, base: _Samples, src: str, ground_file: Path) -> None:
    """Refuse a DSM that lies below its DTM: a surface never stands below the bare earth it
    covers, so the two use different vertical datums, and every obstacle would vanish."""
    both = surface.valid & base.valid
    if not both.any():
        return
    median_m = float(np.median(surface.values[both] - base.values[both]))
    if median_m < -DSM_BELOW_DTM_TOLERANCE_M:
        raise MapError(
            f"{src}: the surface model lies {-median_m:.1f} m below the ground model "
            f"{ground_file} (median; the tolerance is {DSM_BELOW_DTM_TOLERANCE_M:g} m): their "
            "vertical datums differ (ellipsoidal vs geoid heights?); bring both to one datum"
        )


def check_ground_covers(ground_file: Path, request: GeoRequest) -> None:
    """Every point the plan needs lies on the ground model; else one line naming its extent."""
    with open_raster(ground_file, "ground model") as dtm:
        crs = parse_crs(dtm.crs, str(ground_file))
        _check_points_inside(dtm, crs, request, str(ground_file), "the ground model")


def within_ground(
    ground_file: Path, grid: GridSpec, frame: EnuFrame, request: GeoRequest, notes: list[str]
) -> GridSpec:
    """``grid`` cut to the part the ground model covers (a note names the cut): beyond the DTM
    the ground is unknown, and a map edged with unknown cells reads as obstacles everywhere."""
    with open_raster(ground_file, "ground model") as dtm:
        crs = parse_crs(dtm.crs, str(ground_file))
        outline = _outline_lonlat(dtm, crs)
        extent = _extent_text(dtm, crs)
    plain = GeoRequest(
        points=request.points, area_lonlat=request.area_lonlat, margin_m=request.margin_m
    )
    covered = local_grid(frame, outline, plain, grid.resolution_m, str(ground_file))
    cut = intersect_grids(grid, covered, str(ground_file))
    if cut.shape != grid.shape:
        notes.append(
            f"{ground_file}: the ground model covers only {extent}; the map is cut to it "
            f"({cut.shape[0]:,} x {cut.shape[1]:,} of {grid.shape[0]:,} x {grid.shape[1]:,} cells)"
        )
    return cut


def _pixel_centres(
    ds: DatasetReader, x: FloatArray, y: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """CRS coordinates of the centre of the pixel holding each point."""
    col, row = _pixel_of(ds, x, y)
    a, b, c, d, e, f = ds.transform[:6]
    cc, rc = np.floor(col) + 0.5, np.floor(row) + 0.5
    return a * cc + b * rc + c, d * cc + e * rc + f


def _ground_at_crs_points(path: Path, crs: CRS, x: FloatArray, y: FloatArray) -> _Samples:
    """The DTM (bilinear) at points given in ``crs``, reprojected if the DTM uses another."""
    from pyproj import Transformer

    with open_raster(path, "ground model") as dtm:
        dtm_crs = parse_crs(dtm.crs, str(path))
        if not dtm_crs.equals(crs):
            x, y = Transformer.from_crs(crs, dtm_crs, always_xy=True).transform(x, y)
            west = _west_deg(dtm, dtm_crs)
            if west is not None:
                x = unwrap_lon_deg(np.asarray(x), west)
        return sample_raster(dtm, np.asarray(x), np.asarray(y), bilinear=True)


def ground_at(path: Path, lon: float, lat: float) -> _Samples:
    with open_raster(path, "ground model") as dtm:
        crs = parse_crs(dtm.crs, str(path))
        x, y = _point_in_crs(crs, lon, lat, _west_deg(dtm, crs))
        return sample_raster(dtm, x, y, bilinear=True)


def ground_on_grid(
    path: Path, grid: GridSpec, frame: EnuFrame, map_src: str, *, bilinear: bool = True
) -> _Samples:
    """The DTM at every cell centre of ``grid`` (bilinear: smooth ground; else nearest pixel)."""
    with open_raster(path, "ground model") as dtm:
        crs = parse_crs(dtm.crs, str(path))
        xs, ys = grid_centres_in_crs(grid, frame, crs, _west_deg(dtm, crs))
        ground = sample_raster(dtm, xs, ys, bilinear=bilinear)
    if not ground.valid.any():
        raise MapError(
            f"{path}: the ground model does not overlap the map {map_src} where the plan needs it"
        )
    return ground


def _fill_from_nearest(
    values: FloatArray, valid: NDArray[np.bool_], surface: _Samples, src: str
) -> FloatArray:
    """Ground everywhere: nodata cells take the nearest known ground (they are unknown anyway)."""
    from scipy.ndimage import distance_transform_edt

    known = valid
    if not known.any():
        known, values = surface.valid, surface.values
    if not known.any():
        raise MapError(f"{src}: no ground height is known anywhere in the requested area")
    if known.all():
        return np.asarray(values, dtype=np.float64)
    idx = distance_transform_edt(~known, return_distances=False, return_indices=True)
    return np.asarray(values[idx[0], idx[1]], dtype=np.float64)
