"""Ground height AMSL at WGS84 points, straight from a DEM file: what the vehicle's terrain
requests are answered with (the link gets this as a plain callable)."""

from __future__ import annotations

from contextlib import ExitStack
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from scoutgcs.geodata.georef import lonlat2crs, parse_crs
from scoutgcs.trajectory import FloatArray

if TYPE_CHECKING:
    from pyproj import CRS
    from rasterio.io import DatasetReader

__all__ = ["RasterHeights"]


class RasterHeights:
    """``heights(lat_deg, lon_deg)`` -> metres AMSL (bilinear; NaN off the raster or on nodata).

    The file stays open while the object lives (use ``with``); each call reads only the window
    around its points.
    """

    def __init__(self, path: str | Path) -> None:
        from scoutgcs.geodata.geotiff import open_raster

        self.path = Path(path)
        self._stack = ExitStack()
        self._ds: DatasetReader = self._stack.enter_context(open_raster(self.path, "DEM"))
        self._crs: CRS = parse_crs(self._ds.crs, str(self.path))
        bounds = self._ds.bounds
        self._west_deg = min(bounds.left, bounds.right) if self._crs.is_geographic else None

    def __call__(self, lat_deg: FloatArray, lon_deg: FloatArray) -> FloatArray:
        from scoutgcs.geodata.geotiff import sample_raster

        x, y = lonlat2crs(
            self._crs, np.asarray(lon_deg, float), np.asarray(lat_deg, float), self._west_deg
        )
        found = sample_raster(self._ds, x, y, bilinear=True)
        return np.where(found.valid, found.values, np.nan)

    def close(self) -> None:
        self._stack.close()

    def __enter__(self) -> RasterHeights:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
