"""An in-memory local map (``.npz``, ``builtin:``, mesh, footprints, LiDAR) as a check surface.

The map's cells are in its local ENU frame; ``origin`` places local (0, 0, 0) on Earth (``--origin``
for a local map, the map's own reference for a georeferenced one). Obstacle tops are the height
map over the ground, AMSL; the ground beneath a point is bilinear between cell centres (a terrain
that the autopilot follows is smooth, not a staircase of cells).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.ndimage import map_coordinates

from scoutgcs.check.surface import SurfaceSamples, disc_cells, in_chunks, neighbours_per_point
from scoutgcs.maps.base import ObstacleMap
from scoutgcs.mission.geo import GeoOrigin, geodetic2enu
from scoutgcs.trajectory import FloatArray


@dataclass(frozen=True)
class GridSurface:
    """``obstacle_map`` placed at ``origin`` (the geodetic position of its local (0, 0, 0))."""

    obstacle_map: ObstacleMap
    origin: GeoOrigin
    description: str = ""
    _top_m: FloatArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        m = self.obstacle_map
        # AMSL of each column's top; a free column's "top" is its ground (not an obstacle).
        top = self.origin.alt_amsl_m + m.ground + np.asarray(m.heightmap_m)
        object.__setattr__(self, "_top_m", top)
        if not self.description:
            object.__setattr__(self, "description", m.source or "map")

    @property
    def cell_m(self) -> float:
        return self.obstacle_map.resolution_m

    def local_xy_m(self, lat_deg: FloatArray, lon_deg: FloatArray) -> FloatArray:
        """Points in the map's local frame, (N, 2) metres."""
        enu = geodetic2enu(lat_deg, lon_deg, self.origin.alt_amsl_m, self.origin)
        return np.asarray(enu[..., :2], dtype=np.float64).reshape(-1, 2)

    def sample(self, lat_deg: FloatArray, lon_deg: FloatArray, radius_m: float) -> SurfaceSamples:
        grid = self.obstacle_map.grid
        xy = self.local_xy_m(lat_deg, lon_deg)
        col_f = (xy[:, 0] - grid.origin_m[0]) / grid.resolution_m
        row_f = (xy[:, 1] - grid.origin_m[1]) / grid.resolution_m
        res = grid.resolution_m
        per_point = neighbours_per_point(res, res, radius_m)
        return in_chunks(
            col_f, row_f, per_point, lambda s: self._chunk(col_f[s], row_f[s], radius_m)
        )

    def _chunk(self, col_f: FloatArray, row_f: FloatArray, radius_m: float) -> SurfaceSamples:
        m = self.obstacle_map
        nx, ny = m.shape
        res = m.resolution_m
        discs = disc_cells(col_f, row_f, res, res, radius_m)
        on_map = (discs.col >= 0) & (discs.col < nx) & (discs.row >= 0) & (discs.row < ny)
        ci = np.clip(discs.col, 0, nx - 1)
        ri = np.clip(discs.row, 0, ny - 1)
        seen = discs.within & on_map
        heights = np.asarray(m.heightmap_m)[ci, ri]
        top = self._top_m[ci, ri]
        obstacle = seen & (heights > 0)
        top_amsl = np.where(obstacle, top, -np.inf).max(axis=1)
        surface_amsl = np.where(seen, top, -np.inf).max(axis=1)
        unknown = (discs.within & ~on_map).any(axis=1)
        if m.unknown is not None and m.unknown.ndim == 2:
            unknown |= (seen & np.asarray(m.unknown)[ci, ri]).any(axis=1)
        ground = self.origin.alt_amsl_m + map_coordinates(
            np.asarray(m.ground, dtype=np.float64),
            np.stack([col_f - 0.5, row_f - 0.5]),
            order=1,
            mode="nearest",
        )
        inside = (col_f >= 0) & (col_f <= nx) & (row_f >= 0) & (row_f <= ny)
        return SurfaceSamples(
            np.where(inside, ground, np.nan),
            np.asarray(top_amsl, dtype=np.float64),
            np.asarray(surface_amsl, dtype=np.float64),
            np.asarray(unknown | ~inside, dtype=bool),
        )
