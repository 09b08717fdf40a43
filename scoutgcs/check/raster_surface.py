"""GeoTIFF surface (DSM) and bare-earth (DTM) models as a check surface, read by window.

Only the windows along the flown line are read, one per stretch of it (never the whole raster), so
a long flight over a large DSM costs the pixels it passes. Obstacles are DSM pixels standing
``GEO_MIN_OBSTACLE_M`` or more above the DTM at the pixel's centre; without a DTM the DSM is
pure terrain, and with only a DTM there are no obstacles. Values are AMSL; nodata and the space
beyond the raster are unknown.
"""

from __future__ import annotations

import math
from contextlib import ExitStack
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from scoutgcs.check.surface import SurfaceSamples, disc_cells, in_chunks, neighbours_per_point
from scoutgcs.config import GEO_MIN_OBSTACLE_M
from scoutgcs.errors import MapError
from scoutgcs.geodata.georef import EnuFrame, crs2lonlat, lonlat2crs, parse_crs
from scoutgcs.geodata.geotiff import open_raster, sample_raster
from scoutgcs.trajectory import FloatArray

if TYPE_CHECKING:
    from pyproj import CRS
    from rasterio.io import DatasetReader


@dataclass
class _Layer:
    ds: DatasetReader
    crs: CRS
    path: Path

    def to_pixels(self, x: FloatArray, y: FloatArray) -> tuple[FloatArray, FloatArray]:
        a, b, c, d, e, f = (~self.ds.transform)[:6]
        return a * x + b * y + c, d * x + e * y + f

    def pixel_centres(self, col: FloatArray, row: FloatArray) -> tuple[FloatArray, FloatArray]:
        a, b, c, d, e, f = self.ds.transform[:6]
        cc, rc = col + 0.5, row + 0.5
        return a * cc + b * rc + c, d * cc + e * rc + f

    def pixel_size_m(self, col: float, row: float) -> tuple[float, float]:
        """Metres along a pixel's column and row directions near (col, row)."""
        a, b, c, d, e, f = self.ds.transform[:6]
        cs = np.array([col, col + 1.0, col])
        rs = np.array([row, row, row + 1.0])
        lon, lat = crs2lonlat(self.crs, a * cs + b * rs + c, d * cs + e * rs + f)
        enu = EnuFrame(float(lat[0]), float(lon[0])).lonlat2enu(lon, lat)[:, :2]
        return float(np.linalg.norm(enu[1] - enu[0])), float(np.linalg.norm(enu[2] - enu[0]))


class RasterSurface:
    """A DSM and/or DTM GeoTIFF, open for the duration of a ``with`` block."""

    def __init__(self, dsm: Path | None, dtm: Path | None) -> None:
        if dsm is None and dtm is None:
            raise MapError("a raster surface needs a DSM or a DTM")
        self._paths = (dsm, dtm)
        self._stack = ExitStack()
        self._dsm: _Layer | None = None
        self._dtm: _Layer | None = None
        self.description = " + ".join(str(p) for p in (dsm, dtm) if p is not None)
        self.cell_m = math.inf

    def __enter__(self) -> RasterSurface:
        dsm, dtm = self._paths
        if dsm is not None:
            ds = self._stack.enter_context(open_raster(dsm, "map"))
            self._dsm = _Layer(ds, parse_crs(ds.crs, str(dsm)), dsm)
        if dtm is not None:
            ds = self._stack.enter_context(open_raster(dtm, "ground model"))
            self._dtm = _Layer(ds, parse_crs(ds.crs, str(dtm)), dtm)
        main = self._dsm or self._dtm
        assert main is not None
        self.cell_m = min(main.pixel_size_m(main.ds.width / 2.0, main.ds.height / 2.0))
        return self

    def __exit__(self, *exc: object) -> None:
        self._stack.close()

    def sample(self, lat_deg: FloatArray, lon_deg: FloatArray, radius_m: float) -> SurfaceSamples:
        lat = np.asarray(lat_deg, dtype=np.float64).ravel()
        lon = np.asarray(lon_deg, dtype=np.float64).ravel()
        if len(lat) == 0:
            return SurfaceSamples.concat([])
        surface = self._dsm or self._dtm
        assert surface is not None
        x, y = lonlat2crs(surface.crs, lon, lat)
        col, row = surface.to_pixels(x, y)
        mid = len(lat) // 2
        col_m, row_m = surface.pixel_size_m(float(col[mid]), float(row[mid]))
        if self._dtm is None or self._dtm is surface:
            gx, gy = x, y
        else:
            gx, gy = lonlat2crs(self._dtm.crs, lon, lat)
        per_point = neighbours_per_point(col_m, row_m, radius_m)

        def chunk(s: slice) -> SurfaceSamples:
            return self._chunk(surface, col[s], row[s], gx[s], gy[s], col_m, row_m, radius_m)

        return in_chunks(col, row, per_point, chunk)

    def _chunk(
        self,
        surface: _Layer,
        col_f: FloatArray,
        row_f: FloatArray,
        ground_x: FloatArray,
        ground_y: FloatArray,
        col_m: float,
        row_m: float,
        radius_m: float,
    ) -> SurfaceSamples:
        from rasterio.windows import Window

        ds = surface.ds
        discs = disc_cells(col_f, row_f, col_m, row_m, radius_m)
        on = (discs.col >= 0) & (discs.col < ds.width) & (discs.row >= 0) & (discs.row < ds.height)
        wanted = discs.within & on
        top = np.full(len(col_f), -np.inf)
        highest = np.full(len(col_f), -np.inf)
        unknown = (discs.within & ~on).any(axis=1)
        if wanted.any():
            c0, c1 = int(discs.col[wanted].min()), int(discs.col[wanted].max()) + 1
            r0, r1 = int(discs.row[wanted].min()), int(discs.row[wanted].max()) + 1
            band = ds.read(1, window=Window(c0, r0, c1 - c0, r1 - r0), masked=True)
            data = np.asarray(band.filled(0), dtype=np.float64)
            ok = ~np.ma.getmaskarray(band) & np.isfinite(data)
            ci = np.clip(discs.col - c0, 0, c1 - c0 - 1)
            ri = np.clip(discs.row - r0, 0, r1 - r0 - 1)
            values = data[ri, ci]
            valid = wanted & ok[ri, ci]
            unknown |= (wanted & ~ok[ri, ci]).any(axis=1)
            highest = np.where(valid, values, -np.inf).max(axis=1)
            if self._dsm is not None and self._dtm is not None:
                if self._same_grid():
                    dtm_band = self._dtm.ds.read(
                        1, window=Window(c0, r0, c1 - c0, r1 - r0), masked=True
                    )
                    dtm_data = np.asarray(dtm_band.filled(np.inf), dtype=np.float64)
                    dtm_data[~np.isfinite(dtm_data)] = np.inf
                    base = dtm_data[ri[valid], ci[valid]]
                else:
                    base = self._ground_under_pixels(surface, discs.col[valid], discs.row[valid])
                rise = np.full(values.shape, -np.inf)
                rise[valid] = values[valid] - base
                obstacle = valid & (rise >= GEO_MIN_OBSTACLE_M)
                top = np.where(obstacle, values, -np.inf).max(axis=1)
        ground_layer = self._dtm or surface
        ground = sample_raster(ground_layer.ds, ground_x, ground_y, bilinear=True)
        return SurfaceSamples(
            np.where(ground.valid, ground.values, np.nan),
            np.asarray(top, dtype=np.float64),
            np.asarray(highest, dtype=np.float64),
            np.asarray(unknown | ~ground.valid, dtype=bool),
        )

    def _same_grid(self) -> bool:
        """The DTM shares the DSM's pixels: its value at a DSM pixel is read, not resampled."""
        dsm, dtm = self._dsm, self._dtm
        return (
            dsm is not None
            and dtm is not None
            and dsm.crs.equals(dtm.crs)
            and dsm.ds.transform == dtm.ds.transform
            and dsm.ds.shape == dtm.ds.shape
        )

    def _ground_under_pixels(self, surface: _Layer, col: FloatArray, row: FloatArray) -> FloatArray:
        """The DTM (bilinear) at the centres of DSM pixels; an unknown ground counts as the
        surface itself there (no obstacle is invented from a hole in the DTM)."""
        assert self._dtm is not None
        x, y = surface.pixel_centres(col.astype(np.float64), row.astype(np.float64))
        if not self._dtm.crs.equals(surface.crs):
            from pyproj import Transformer

            t = Transformer.from_crs(surface.crs, self._dtm.crs, always_xy=True)
            x, y = (np.asarray(v, dtype=np.float64) for v in t.transform(x, y))
        ground = sample_raster(self._dtm.ds, x, y, bilinear=True)
        return np.where(ground.valid, ground.values, np.inf)
