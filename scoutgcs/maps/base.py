"""The :class:`ObstacleMap` value every map source produces."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from scoutgcs.trajectory import FloatArray, GridSpec, frozen_array

UNBOUNDED_HEIGHT_M = np.inf
"""Height of an obstacle in a 2D map: it can never be overflown."""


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

    def __post_init__(self) -> None:
        hm = np.asarray(self.heightmap_m, dtype=np.float64)
        if hm.shape != self.grid.shape:
            raise ValueError(f"heightmap shape {hm.shape} does not match grid {self.grid.shape}")
        object.__setattr__(self, "heightmap_m", frozen_array(hm))
        if self.occupancy is not None:
            object.__setattr__(self, "occupancy", frozen_array(self.occupancy))
        if self.unknown is not None:
            object.__setattr__(self, "unknown", frozen_array(self.unknown, dtype=np.bool_))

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
