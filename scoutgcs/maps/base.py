"""The :class:`ObstacleMap` value every map source produces."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from scoutgcs.trajectory import FloatArray, GridSpec, frozen_array

UNBOUNDED_HEIGHT_M = np.inf
"""Height of an obstacle in a 2D map: it can never be overflown."""


@dataclass(frozen=True)
class MapGeoref:
    """Where a georeferenced map sits on Earth: the WGS84 position of local (0, 0, 0) and the CRS.

    The local frame is ENU at that point; ``alt_amsl_m`` is the ground (DTM) there, so local z is
    height above that ground. Kept free of the mission half: the app turns it into a GeoOrigin.
    """

    lat_deg: float
    lon_deg: float
    alt_amsl_m: float
    crs: str
    """The source's coordinate reference system, as its authority code or name (``EPSG:32632``)."""
    bounds_lonlat: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    """The map's extent: (lon_min, lat_min, lon_max, lat_max) in degrees."""


@dataclass(frozen=True)
class ObstacleMap:
    """An immutable obstacle map in the local ENU frame.

    ``heightmap_m[ix, iy]`` is the top of the obstacle in each column above ground level (0 = free,
    ``inf`` = unbounded, as in a 2D map). ``occupancy`` holds the source's probabilities where it
    has them: 2D ``[ix, iy]`` or 3D ``[ix, iy, iz]`` with layers of ``z_resolution_m`` from the
    ground up.
    ``unknown`` marks columns (2D) or cells (3D) whose probability is between the free and occupied
    thresholds; ``heightmap_m`` already counts them as occupied (the safe reading).
    """

    grid: GridSpec
    heightmap_m: FloatArray = field(repr=False)
    occupancy: NDArray[np.float64] | None = field(default=None, repr=False)
    z_resolution_m: float | None = None
    unknown: NDArray[np.bool_] | None = field(default=None, repr=False)
    has_heights: bool = True
    """False for 2D occupancy maps and images: their obstacles are of unbounded height."""
    source: str = ""
    ground_m: FloatArray | None = field(default=None, repr=False)
    """Ground (DTM) height ``[ix, iy]`` above local z = 0; obstacles stand on it. Flat maps: 0."""
    geo: MapGeoref | None = None
    """The geodetic reference of a georeferenced map (GeoTIFF, footprints, LiDAR); else None."""
    notes: tuple[str, ...] = ()
    """What the loader assumed that the user should hear (a default height, flat ground)."""
    ground_source: str = ""
    """The bare-earth model the ground was read from when it is not ``source`` itself (``--ground
    DTM.tif``): a path file records it, so a re-render or export reads the same ground."""
    _terrain: bool = field(init=False, repr=False, compare=False, default=False)

    def __post_init__(self) -> None:
        hm = np.asarray(self.heightmap_m, dtype=np.float64)
        if hm.shape != self.grid.shape:
            raise ValueError(f"heightmap shape {hm.shape} does not match grid {self.grid.shape}")
        object.__setattr__(self, "heightmap_m", frozen_array(hm))
        if self.occupancy is not None:
            object.__setattr__(self, "occupancy", frozen_array(self.occupancy))
        if self.unknown is not None:
            object.__setattr__(self, "unknown", frozen_array(self.unknown, dtype=np.bool_))
        if self.ground_m is None:
            # A read-only zero view costs no memory, so flat maps need no special case downstream.
            object.__setattr__(self, "ground_m", np.broadcast_to(np.float64(0.0), hm.shape))
        else:
            ground = np.asarray(self.ground_m, dtype=np.float64)
            if ground.shape != self.grid.shape or not np.all(np.isfinite(ground)):
                raise ValueError(
                    f"ground shape {ground.shape} must match grid {self.grid.shape}, all finite"
                )
            object.__setattr__(self, "ground_m", frozen_array(ground))
            object.__setattr__(self, "_terrain", bool(np.any(ground != 0.0)))

    @property
    def ground(self) -> FloatArray:
        """``ground_m`` as a plain array type (never None after construction)."""
        assert self.ground_m is not None
        return self.ground_m

    @property
    def has_terrain(self) -> bool:
        """True when the ground is not level at z = 0 (a DTM was loaded)."""
        return self._terrain

    def ground_at_m(self, points_xy_m: FloatArray) -> FloatArray:
        """Ground height (local z) under points (..., 2): the value of the cell holding each,
        clipped to the map (the ground is constant per cell, as obstacle heights are)."""
        idx = self.grid.metres2cell(np.asarray(points_xy_m, dtype=np.float64))
        ix = np.clip(idx[..., 0], 0, self.grid.shape[0] - 1)
        iy = np.clip(idx[..., 1], 0, self.grid.shape[1] - 1)
        return np.asarray(self.ground[ix, iy], dtype=np.float64)

    @property
    def resolution_m(self) -> float:
        return self.grid.resolution_m

    @property
    def shape(self) -> tuple[int, int]:
        return self.grid.shape

    @property
    def bounds_m(self) -> tuple[float, float, float, float]:
        return self.grid.bounds_m

    @property
    def occupied_fraction(self) -> float:
        return float(np.count_nonzero(self.heightmap_m > 0) / self.heightmap_m.size)
