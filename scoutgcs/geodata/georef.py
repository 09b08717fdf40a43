"""Coordinate reference systems for georeferenced maps, all through PROJ (pyproj).

A georeferenced map's local frame is ENU (x east, y north, z up) at a reference point on the
ground. PROJ's ``topocentric`` conversion gives ENU from WGS84 exactly as pymap3d does for the
mission half, so the planner side needs no mission import. Every conversion is vectorised and
shape-preserving.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from scoutgcs.config import GEO_LATTICE_CELLS
from scoutgcs.errors import CoordinateError, MapError
from scoutgcs.trajectory import FloatArray, GridSpec

if TYPE_CHECKING:
    from pyproj import CRS, Transformer

__all__ = [
    "EnuFrame",
    "check_lonlat_deg",
    "crs2lonlat",
    "crs_label",
    "grid_centres_in_crs",
    "lonlat2crs",
    "parse_crs",
    "unwrap_lon_deg",
    "western_edge_deg",
]

WGS84_3D = "EPSG:4979"
"""Geodetic WGS84 with ellipsoidal height: the frame the ENU conversion starts from."""


LON_MAX_DEG = 360.0
"""Longitudes up to 360 deg (the 0..360 convention) are accepted and read modulo 360."""


def check_lonlat_deg(lon_deg: FloatArray, lat_deg: FloatArray, where: str) -> None:
    """Refuse coordinates that cannot be WGS84 degrees, in one line naming the likely cause:
    projected metres, [lat, lon] order, or a value out of range. ``where`` names the feature."""
    lon = np.asarray(lon_deg, dtype=np.float64).ravel()
    lat = np.asarray(lat_deg, dtype=np.float64).ravel()
    if lon.size == 0:
        return
    bad_value = ~(np.isfinite(lon) & np.isfinite(lat))
    if bad_value.any():
        i = int(np.argmax(bad_value))
        raise CoordinateError(f"{where}: coordinate ({lon[i]!r}, {lat[i]!r}) is not a number")
    off = (np.abs(lat) > 90.0) | (lon < -180.0) | (lon > LON_MAX_DEG)
    if not off.any():
        return
    i = int(np.argmax(off))
    x, y = float(lon[i]), float(lat[i])
    if max(abs(x), abs(y)) > 1000.0:
        cause = (
            "these look like projected metres, not degrees; GeoJSON and OSM are WGS84 "
            "longitude, latitude (RFC 7946): reproject to EPSG:4326 (e.g. ogr2ogr -t_srs EPSG:4326)"
        )
    elif abs(y) > 90.0 and abs(x) <= 90.0:
        cause = (
            f"latitude {y:g} is beyond +-90; if the positions are [latitude, longitude], swap "
            "them: GeoJSON and OSM give longitude first"
        )
    else:
        cause = "expected longitude -180..180 and latitude -90..90 degrees"
    raise CoordinateError(f"{where}: coordinate (lon {x:g}, lat {y:g}) is out of range: {cause}")


def western_edge_deg(lon_deg: FloatArray) -> float:
    """The western end of the shortest arc of longitude holding every ``lon_deg``: data that
    straddles the antimeridian (179.9 and -179.9) starts at 179.9, not at -179.9."""
    lon = np.unique(np.mod(np.asarray(lon_deg, dtype=np.float64).ravel(), 360.0))
    if lon.size < 2:
        return float(lon[0]) if lon.size else 0.0
    gaps = np.diff(np.concatenate([lon, lon[:1] + 360.0]))
    west = float(lon[(int(np.argmax(gaps)) + 1) % lon.size])
    return west - 360.0 if west > 180.0 else west


def unwrap_lon_deg(lon_deg: FloatArray, west_deg: float) -> FloatArray:
    """``lon_deg`` moved by whole turns into [west_deg, west_deg + 360): continuous across 180."""
    lon = np.asarray(lon_deg, dtype=np.float64)
    return np.asarray(west_deg + np.mod(lon - west_deg, 360.0), dtype=np.float64)


def parse_crs(value: object, source: str) -> CRS:
    """The pyproj CRS of ``value`` (a rasterio CRS, WKT or code); one-line MapError if absent."""
    from pyproj import CRS
    from pyproj.exceptions import CRSError

    if value is None:
        raise MapError(f"{source}: the file has no coordinate reference system (CRS)")
    from pyproj.exceptions import ProjError

    text = value.to_wkt() if hasattr(value, "to_wkt") else value
    try:
        crs = CRS.from_user_input(text)
    except CRSError as exc:
        raise MapError(f"{source}: unreadable coordinate reference system ({exc})") from None
    try:
        _to_lonlat(crs)
    except ProjError:
        raise MapError(
            f"{source}: the coordinate reference system {crs_label(crs)!r} has no conversion to "
            "WGS84 (a local or engineering CRS?); georeference the file in a geodetic CRS"
        ) from None
    return crs


def crs_label(crs: CRS) -> str:
    """``EPSG:32632`` where an authority code exists, else the CRS's name."""
    auth = crs.to_authority()
    return f"{auth[0]}:{auth[1]}" if auth else str(crs.name)


def _to_lonlat(crs: CRS) -> Transformer:
    from pyproj import Transformer

    return Transformer.from_crs(crs, "EPSG:4326", always_xy=True)


def crs2lonlat(crs: CRS, x: FloatArray, y: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Coordinates in ``crs`` to WGS84 longitude and latitude in degrees."""
    lon, lat = _to_lonlat(crs).transform(np.asarray(x, float), np.asarray(y, float))
    return np.asarray(lon, dtype=np.float64), np.asarray(lat, dtype=np.float64)


def lonlat2crs(
    crs: CRS, lon_deg: FloatArray, lat_deg: FloatArray, lon_west_deg: float | None = None
) -> tuple[FloatArray, FloatArray]:
    """WGS84 longitude and latitude in degrees to coordinates in ``crs``.

    In a geographic ``crs`` the longitude is taken by whole turns into [lon_west_deg,
    lon_west_deg + 360) when that is given: a raster from 179.9 to 180.1 holds -179.95 at 180.05.
    """
    from pyproj import Transformer

    t = Transformer.from_crs("EPSG:4326", crs, always_xy=True)
    x, y = t.transform(np.asarray(lon_deg, float), np.asarray(lat_deg, float))
    x = np.asarray(x, dtype=np.float64)
    if lon_west_deg is not None and crs.is_geographic:
        x = unwrap_lon_deg(x, lon_west_deg)
    return x, np.asarray(y, dtype=np.float64)


@dataclass(frozen=True)
class EnuFrame:
    """A local ENU frame at ``(lat_deg, lon_deg, alt_amsl_m)`` (altitude as ellipsoidal height:
    the same convention the mission half's geodesy uses for its origin)."""

    lat_deg: float
    lon_deg: float
    alt_amsl_m: float = 0.0

    def __post_init__(self) -> None:
        # Plain floats: the PROJ string is built from their repr (numpy's would not parse).
        for name in ("lat_deg", "lon_deg", "alt_amsl_m"):
            object.__setattr__(self, name, float(getattr(self, name)))

    def _pipeline(self) -> Transformer:
        from pyproj import Transformer

        return Transformer.from_pipeline(
            "+proj=pipeline +step +proj=axisswap +order=2,1 "
            "+step +proj=unitconvert +xy_in=deg +xy_out=rad +z_in=m +z_out=m "
            "+step +proj=cart +ellps=WGS84 "
            f"+step +proj=topocentric +ellps=WGS84 +lat_0={self.lat_deg!r} "
            f"+lon_0={self.lon_deg!r} +h_0={self.alt_amsl_m!r}"
        )

    def lonlat2enu(
        self, lon_deg: FloatArray, lat_deg: FloatArray, alt_m: FloatArray | float | None = None
    ) -> FloatArray:
        """WGS84 positions to ENU metres, shape ``broadcast(...) + (3,)``; altitude defaults to
        the frame's own (points on its horizontal plane)."""
        lon, lat = np.broadcast_arrays(np.asarray(lon_deg, float), np.asarray(lat_deg, float))
        alt = np.broadcast_to(
            np.asarray(self.alt_amsl_m if alt_m is None else alt_m, float), lon.shape
        )
        e, n, u = self._pipeline().transform(lat, lon, alt)
        return np.stack([np.asarray(e), np.asarray(n), np.asarray(u)], axis=-1).astype(np.float64)

    def enu2lonlat(self, points_enu: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """ENU metres ``(..., 2 or 3)`` to WGS84 longitude, latitude (deg) and altitude (m)."""
        from pyproj.enums import TransformDirection

        pts = np.asarray(points_enu, dtype=np.float64)
        z = pts[..., 2] if pts.shape[-1] == 3 else np.zeros(pts.shape[:-1])
        lat, lon, alt = self._pipeline().transform(
            pts[..., 0], pts[..., 1], z, direction=TransformDirection.INVERSE
        )
        return (
            np.asarray(lon, dtype=np.float64),
            np.asarray(lat, dtype=np.float64),
            np.asarray(alt, dtype=np.float64),
        )


def grid_centres_in_crs(
    grid: GridSpec, frame: EnuFrame, crs: CRS, lon_west_deg: float | None = None
) -> tuple[FloatArray, FloatArray]:
    """Coordinates in ``crs`` of every cell centre of ``grid`` (ENU at ``frame``), ``[ix, iy]``.

    Only a lattice every ``GEO_LATTICE_CELLS`` cells goes through PROJ; the centres in between are
    bilinear in the lattice (projections are smooth at this scale), which keeps a 25-million-cell
    window to a fraction of a second.
    """
    step = GEO_LATTICE_CELLS
    nx, ny = grid.shape
    lx = np.arange(0, nx + step, step, dtype=np.float64)
    ly = np.arange(0, ny + step, step, dtype=np.float64)
    cx, cy = np.meshgrid(lx, ly, indexing="ij")
    centres = grid.cell2metres(np.stack([cx, cy], axis=-1))
    lon, lat, _ = frame.enu2lonlat(centres)
    x_crs, y_crs = lonlat2crs(crs, lon, lat, lon_west_deg)
    return _bilinear_from_lattice(x_crs, nx, ny, step), _bilinear_from_lattice(y_crs, nx, ny, step)


def _bilinear_from_lattice(lattice: FloatArray, nx: int, ny: int, step: int) -> FloatArray:
    """Values at every cell (nx, ny) from a lattice sampled every ``step`` cells.

    Bilinear interpolation on a regular lattice is separable: ``Wx @ lattice @ Wy.T`` with the
    hat-function weights of each axis, two small matrix products instead of per-cell gathers.
    """

    def weights(n: int, size: int) -> FloatArray:
        f = np.arange(n, dtype=np.float64)[:, None] / step
        k = np.arange(size, dtype=np.float64)[None, :]
        return np.asarray(np.maximum(0.0, 1.0 - np.abs(f - k)), dtype=np.float64)

    wx = weights(nx, lattice.shape[0])
    wy = weights(ny, lattice.shape[1])
    return np.asarray(wx @ lattice @ wy.T, dtype=np.float64)
