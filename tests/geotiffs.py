"""Synthetic GeoTIFFs for the terrain tests, written with rasterio: a valley rising to a ridge,
buildings standing on it, nodata holes, in a projected (UTM) or geographic CRS."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

UTM32N = "EPSG:32632"
WGS84 = "EPSG:4326"
SW_CORNER_UTM = (465_000.0, 5_247_000.0)
"""Easting, northing of the test rasters' south-west corner (near Zurich)."""
SW_CORNER_LONLAT = (8.55, 47.38)


@dataclass(frozen=True)
class Terrain:
    """Ground and surface heights (AMSL) on a north-up raster, row 0 = north."""

    dtm_m: NDArray[np.float64]
    dsm_m: NDArray[np.float64]
    pixel_m: float


def ridge_terrain(
    size_px: int = 200, pixel_m: float = 2.0, relief_m: float = 150.0, base_m: float = 400.0
) -> Terrain:
    """A valley in the west rising smoothly to a ridge in the east, with one 12 m building."""
    cols = np.arange(size_px, dtype=np.float64)
    x_m = (cols + 0.5) * pixel_m
    span = size_px * pixel_m
    rise = relief_m / (1.0 + np.exp(-(x_m - 0.6 * span) / (0.08 * span)))
    dtm = np.tile(base_m + rise, (size_px, 1))
    dsm = dtm.copy()
    r0, c0 = size_px // 2 - 10, size_px // 4
    dsm[r0 : r0 + 20, c0 : c0 + 20] += 12.0
    return Terrain(dtm, dsm, pixel_m)


def write_tif(
    path: Path,
    heights_m: NDArray[np.float64],
    *,
    crs: str | None = UTM32N,
    pixel: float = 2.0,
    west: float = SW_CORNER_UTM[0],
    south: float = SW_CORNER_UTM[1],
    nodata: float | None = -9999.0,
    tiled: bool = False,
) -> Path:
    """Write ``heights_m`` (row 0 = north) as a float32 GeoTIFF with its south-west corner at
    (west, south) in ``crs`` units and square pixels of ``pixel`` units."""
    import rasterio
    from affine import Affine

    rows, cols = heights_m.shape
    transform = Affine(pixel, 0.0, west, 0.0, -pixel, south + rows * pixel)
    profile: dict[str, object] = {
        "driver": "GTiff",
        "height": rows,
        "width": cols,
        "count": 1,
        "dtype": "float32",
        "transform": transform,
    }
    if crs is not None:
        profile["crs"] = crs
    if nodata is not None:
        profile["nodata"] = nodata
    if tiled:
        profile.update(tiled=True, blockxsize=256, blockysize=256, compress="deflate")
    with rasterio.open(path, "w", **profile) as ds:
        ds.write(heights_m.astype(np.float32), 1)
    return path
