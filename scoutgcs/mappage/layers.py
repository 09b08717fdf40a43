"""Map layers for the page: terrain as a hillshade, obstacles coloured by height, Web Mercator.

A georeferenced DSM/DTM is read only in the window around the flights, decimated to at most
``PAGE_RASTER_MAX_PX`` on a side, and reprojected to EPSG:3857 (the map's projection) by rasterio.
A local map (grid, height map, mesh) placed by a :class:`~scoutgcs.mission.geo.GeoOrigin` is
drawn from its own arrays. The hillshade is grey and the obstacles use their own warm colour
ramp, so a 15 m building never reads as a hill. The same sources give the page its ground model
(:class:`RasterTerrain`, :class:`LocalTerrain`), for heights above ground and the profile.
"""

from __future__ import annotations

import io
import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from scoutgcs.config import OBSTACLE_COLOUR_RAMP
from scoutgcs.mappage.page import Raster
from scoutgcs.trajectory import FloatArray

if TYPE_CHECKING:
    from affine import Affine

    from scoutgcs.maps.base import ObstacleMap
    from scoutgcs.mission.geo import GeoOrigin

PAGE_RASTER_MAX_PX = 1024
"""Longest side of a raster layer on the page: a 100 M-cell DSM still makes a small page."""
PAGE_RASTER_MARGIN_DEG = 0.002
"""Margin around the flights' extent read from a large raster (about 200 m)."""
OBSTACLE_MIN_HEIGHT_M = 1.0
"""Cells lower than this above the ground are ground, not obstacles, on the obstacle layer."""
HILLSHADE_AZIMUTH_DEG = 315.0
HILLSHADE_ALTITUDE_DEG = 45.0
OBSTACLE_RAMP = np.array(
    [[int(c[i : i + 2], 16) for i in (1, 3, 5)] for c in OBSTACLE_COLOUR_RAMP], dtype=float
)
"""Obstacle height colours, low to high: the pictures' own scale (config), as RGB."""
WEB_MERCATOR = "EPSG:3857"


def _png(rgba: np.ndarray) -> bytes:
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(rgba.astype(np.uint8)), mode="RGBA").save(
        buf, format="PNG", optimize=True
    )
    return buf.getvalue()


def hillshade(elevation_m: FloatArray, cell_x_m: float, cell_y_m: float) -> FloatArray:
    """Shaded relief in [0, 1] of an image-ordered elevation array (row 0 north), NaN = no data."""
    z = np.where(np.isfinite(elevation_m), elevation_m, np.nanmean(elevation_m))
    dy, dx = np.gradient(z, cell_y_m, cell_x_m)
    slope = np.pi / 2 - np.arctan(np.hypot(dx, dy))
    aspect = np.arctan2(-dx, dy)
    az, alt = np.radians(HILLSHADE_AZIMUTH_DEG), np.radians(HILLSHADE_ALTITUDE_DEG)
    shade = np.sin(alt) * np.sin(slope) + np.cos(alt) * np.cos(slope) * np.cos(az - aspect)
    out: FloatArray = np.clip(shade, 0.0, 1.0)
    return out


def hillshade_rgba(elevation_m: FloatArray, cell_x_m: float, cell_y_m: float) -> np.ndarray:
    shade = hillshade(elevation_m, cell_x_m, cell_y_m)
    grey = 80 + 175 * shade
    alpha = np.where(np.isfinite(elevation_m), 255, 0)
    return np.stack([grey, grey, grey, alpha], axis=-1)


def obstacle_rgba(height_m: FloatArray, top_m: float) -> np.ndarray:
    """Obstacles (height above ground >= OBSTACLE_MIN_HEIGHT_M) on the warm ramp, else clear."""
    h = np.nan_to_num(height_m, nan=0.0)
    t = np.clip(h / max(top_m, 1.0), 0.0, 1.0) * (len(OBSTACLE_RAMP) - 1)
    i = np.minimum(np.floor(t).astype(int), len(OBSTACLE_RAMP) - 2)
    f = (t - i)[..., None]
    rgb = OBSTACLE_RAMP[i] * (1 - f) + OBSTACLE_RAMP[i + 1] * f
    alpha = np.where(h >= OBSTACLE_MIN_HEIGHT_M, 235, 0)[..., None]
    return np.concatenate([rgb, alpha], axis=-1)


def _obstacle_layer(
    height_m: FloatArray, bounds: tuple[tuple[float, float], tuple[float, float]]
) -> Raster:
    finite = height_m[np.isfinite(height_m)]
    top = float(np.percentile(finite, 99.5)) if finite.size else 1.0
    return Raster(
        f"obstacles by height above ground (yellow low, dark red {top:.0f} m and up)",
        _png(obstacle_rgba(height_m, top)),
        bounds,
        opacity=0.9,
    )


@dataclass(frozen=True)
class RasterTerrain:
    """Ground (DTM) and surface (DSM) AMSL at WGS84 points, read from GeoTIFFs by window."""

    dsm: Path
    dtm: Path | None = None

    def _sample(self, path: Path, lat_deg: FloatArray, lon_deg: FloatArray) -> FloatArray:
        from scoutgcs.geodata.georef import lonlat2crs
        from scoutgcs.geodata.geotiff import open_raster, sample_raster

        with open_raster(path, "map") as ds:
            x, y = lonlat2crs(ds.crs, lon_deg, lat_deg)
            s = sample_raster(ds, x, y, bilinear=True)
        out: FloatArray = np.where(s.valid, s.values, np.nan)
        return out

    def ground_amsl_m(self, lat_deg: FloatArray, lon_deg: FloatArray) -> FloatArray:
        return self._sample(self.dtm or self.dsm, lat_deg, lon_deg)

    def surface_amsl_m(self, lat_deg: FloatArray, lon_deg: FloatArray) -> FloatArray:
        return self._sample(self.dsm, lat_deg, lon_deg)


@dataclass(frozen=True)
class LocalTerrain:
    """A local map placed by an origin: ground = origin altitude + the map's ground level."""

    obstacle_map: ObstacleMap
    origin: GeoOrigin

    def _cells(self, lat_deg: FloatArray, lon_deg: FloatArray) -> tuple[np.ndarray, np.ndarray]:
        from scoutgcs.mission.geo import geodetic2enu

        enu = geodetic2enu(lat_deg, lon_deg, self.origin.alt_amsl_m, self.origin)
        grid = self.obstacle_map.grid
        idx = grid.metres2cell(enu[..., :2])
        nx, ny = grid.shape
        inside = (idx[..., 0] >= 0) & (idx[..., 0] < nx) & (idx[..., 1] >= 0) & (idx[..., 1] < ny)
        return idx, inside

    def ground_amsl_m(self, lat_deg: FloatArray, lon_deg: FloatArray) -> FloatArray:
        idx, inside = self._cells(lat_deg, lon_deg)
        ix = np.clip(idx[..., 0], 0, self.obstacle_map.grid.shape[0] - 1)
        iy = np.clip(idx[..., 1], 0, self.obstacle_map.grid.shape[1] - 1)
        ground = self.obstacle_map.ground[ix, iy] + self.origin.alt_amsl_m
        out: FloatArray = np.where(inside, ground, np.nan)
        return out

    def surface_amsl_m(self, lat_deg: FloatArray, lon_deg: FloatArray) -> FloatArray:
        idx, inside = self._cells(lat_deg, lon_deg)
        ix = np.clip(idx[..., 0], 0, self.obstacle_map.grid.shape[0] - 1)
        iy = np.clip(idx[..., 1], 0, self.obstacle_map.grid.shape[1] - 1)
        m = self.obstacle_map
        tops = np.where(np.isfinite(m.heightmap_m), m.heightmap_m, 0.0)
        out: FloatArray = np.where(
            inside, m.ground[ix, iy] + tops[ix, iy] + self.origin.alt_amsl_m, np.nan
        )
        return out


def local_map_layers(obstacle_map: ObstacleMap, origin: GeoOrigin) -> list[Raster]:
    """The hillshade (if the map has terrain) and the obstacles of a local map, north up."""
    from scoutgcs.mission.geo import enu2geodetic

    m = obstacle_map
    x0, y0, x1, y1 = m.grid.bounds_m
    lat, lon, _ = enu2geodetic(np.array([[x0, y0, 0.0], [x1, y1, 0.0]]), origin)
    lat, lon = np.asarray(lat), np.asarray(lon)
    bounds = ((float(lat[0]), float(lon[0])), (float(lat[1]), float(lon[1])))
    step = max(1, math.ceil(max(m.grid.shape) / PAGE_RASTER_MAX_PX))
    heights = np.where(np.isfinite(m.heightmap_m), m.heightmap_m, np.nan)
    if not m.has_heights:  # a 2D map: obstacles of unbounded height, drawn at the top colour
        heights = np.where(m.heightmap_m > 0, 1e3, 0.0)
    image = heights[::step, ::step].T[::-1]  # [ix, iy] -> rows north to south
    layers = []
    if m.has_terrain:
        ground = m.ground[::step, ::step].T[::-1]
        res = m.grid.resolution_m * step
        layers.append(
            Raster(
                "terrain (hillshade of the ground)",
                _png(hillshade_rgba(ground, res, res)),
                bounds,
                0.8,
            )
        )
    layers.append(_obstacle_layer(image, bounds))
    return layers


def _mercator_grid(
    dsm: Path, around_deg: tuple[float, float, float, float]
) -> tuple[Affine, tuple[int, int], tuple[float, float, float, float]]:
    """The page's Web Mercator grid over the DSM around (south, west, north, east) degrees:
    (transform, (rows, cols), (west, south, east, north) degrees)."""
    import rasterio
    from rasterio.warp import transform_bounds

    from scoutgcs.geodata.geotiff import open_raster

    s, w, n, e = around_deg
    m = PAGE_RASTER_MARGIN_DEG
    with open_raster(dsm, "DSM") as ds:
        covered = transform_bounds(ds.crs, "EPSG:4326", *ds.bounds)
        w, s = max(w - m, covered[0]), max(s - m, covered[1])
        e, n = min(e + m, covered[2]), min(n + m, covered[3])
        if w >= e or s >= n:
            raise ValueError(f"{dsm}: the DSM does not cover the flights")
        native = transform_bounds(ds.crs, WEB_MERCATOR, *ds.bounds)
        native_px = min((native[2] - native[0]) / ds.width, (native[3] - native[1]) / ds.height)
    mb = transform_bounds("EPSG:4326", WEB_MERCATOR, w, s, e, n)
    px = max((mb[2] - mb[0]) / PAGE_RASTER_MAX_PX, (mb[3] - mb[1]) / PAGE_RASTER_MAX_PX, native_px)
    cols = max(1, round((mb[2] - mb[0]) / px))
    rows = max(1, round((mb[3] - mb[1]) / px))
    transform = rasterio.Affine(px, 0, mb[0], 0, -px, mb[3])
    lonlat = transform_bounds(
        WEB_MERCATOR, "EPSG:4326", mb[0], mb[3] - rows * px, mb[0] + cols * px, mb[3]
    )
    return transform, (rows, cols), lonlat


def _to_grid(path: Path, role: str, transform: Affine, shape: tuple[int, int]) -> FloatArray:
    """``path``'s first band resampled (by area average) onto the page's Mercator grid."""
    import rasterio
    from rasterio.warp import Resampling, reproject

    from scoutgcs.geodata.geotiff import open_raster

    dst = np.full(shape, np.nan, dtype=np.float64)
    with open_raster(path, role) as ds:
        reproject(
            source=rasterio.band(ds, 1),
            destination=dst,
            src_nodata=ds.nodata,
            dst_nodata=np.nan,
            dst_transform=transform,
            dst_crs=WEB_MERCATOR,
            resampling=Resampling.average,
        )
    return dst


def geotiff_layers(
    dsm: Path, dtm: Path | None, around_deg: tuple[float, float, float, float]
) -> list[Raster]:
    """Hillshade of the DTM (or DSM) and obstacles (DSM - DTM) around (south, west, north, east)."""
    transform, shape, lonlat = _mercator_grid(dsm, around_deg)
    bounds = ((lonlat[1], lonlat[0]), (lonlat[3], lonlat[2]))
    # Web Mercator stretches distances by 1 / cos(lat): undo it for the slope of the hillshade.
    cell_m = abs(transform.a) * math.cos(math.radians(0.5 * (lonlat[1] + lonlat[3])))
    surface = _to_grid(dsm, "DSM", transform, shape)
    if dtm is None:
        shade = hillshade_rgba(surface, cell_m, cell_m)
        return [Raster("surface (hillshade of the DSM)", _png(shade), bounds, 0.8)]
    ground = _to_grid(dtm, "DTM", transform, shape)
    shade = hillshade_rgba(ground, cell_m, cell_m)
    return [
        Raster("terrain (hillshade of the DTM)", _png(shade), bounds, 0.8),
        _obstacle_layer(surface - ground, bounds),
    ]
