"""Grid geometry and path values shared by every stage (numpy only).

Frames: local ENU metres, x east, y north, z up above the map's ground level.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


def frozen_array(values: object, dtype: type = np.float64) -> NDArray:  # type: ignore[type-arg]
    """A read-only copy of ``values``: stage outputs are shared, so nobody may write into them.

    An array that is already read-only and of ``dtype`` is shared, not copied: freezing is its
    owner's promise that nobody writes into it, and a map of a hundred million cells should not
    briefly need twice its memory on the way into a dataclass.
    """
    if isinstance(values, np.ndarray) and not values.flags.writeable and values.dtype == dtype:
        return values
    array: NDArray = np.array(values, dtype=dtype, copy=True)  # type: ignore[type-arg]
    array.setflags(write=False)
    return array


def frozen_in_place(array: NDArray) -> NDArray:  # type: ignore[type-arg]
    """``array`` itself made read-only: for a fresh array its maker hands over and never touches."""
    array.setflags(write=False)
    return array


@dataclass(frozen=True)
class GridSpec:
    """Horizontal raster of ``shape`` cells of ``resolution_m``, lower corner at ``origin_m``.

    Arrays on this grid are indexed ``[ix, iy]`` (x first).
    """

    shape: tuple[int, int]
    resolution_m: float
    origin_m: tuple[float, float] = (0.0, 0.0)

    @property
    def extent_m(self) -> tuple[float, float]:
        """Width (east) and height (north) of the map in metres."""
        return (self.shape[0] * self.resolution_m, self.shape[1] * self.resolution_m)

    @property
    def bounds_m(self) -> tuple[float, float, float, float]:
        """(x_min, y_min, x_max, y_max) of the map in the local frame."""
        w, h = self.extent_m
        return (self.origin_m[0], self.origin_m[1], self.origin_m[0] + w, self.origin_m[1] + h)

    def metres2cell(self, points_m: FloatArray) -> IntArray:
        """Cell indices (ix, iy) of each point (..., 2); the upper edge is in the last cell."""
        pts = np.asarray(points_m, dtype=np.float64)
        rel = (pts[..., :2] - np.asarray(self.origin_m)) / self.resolution_m
        idx = np.floor(rel).astype(np.int64)
        # A point exactly on the far boundary belongs to the last cell, not outside the map.
        for axis in (0, 1):
            on_edge = np.isclose(rel[..., axis], self.shape[axis])
            idx[..., axis] = np.where(on_edge, self.shape[axis] - 1, idx[..., axis])
        result: IntArray = idx.astype(np.int64)
        return result

    def cell2metres(self, cells: IntArray | FloatArray) -> FloatArray:
        """Centre (x, y) in metres of each cell index (..., 2); fractional indices are allowed."""
        c = np.asarray(cells, dtype=np.float64)
        centres: FloatArray = (c + 0.5) * self.resolution_m + np.asarray(self.origin_m)
        return centres

    def contains(self, points_m: FloatArray) -> NDArray[np.bool_]:
        """True where a point (..., 2) lies inside the map bounds (edges included)."""
        pts = np.asarray(points_m, dtype=np.float64)
        x0, y0, x1, y1 = self.bounds_m
        tol = 1e-9 * max(1.0, abs(x1), abs(y1))
        return (
            (pts[..., 0] >= x0 - tol)
            & (pts[..., 0] <= x1 + tol)
            & (pts[..., 1] >= y0 - tol)
            & (pts[..., 1] <= y1 + tol)
        )


def polyline_length_m(points: FloatArray) -> float:
    """Total length of a polyline (N, D) in metres."""
    pts = np.asarray(points, dtype=np.float64)
    if len(pts) < 2:
        return 0.0
    return float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())


def cumulative_distance_m(points: FloatArray) -> FloatArray:
    """Distance along a polyline (N, D) to each vertex, starting at 0."""
    pts = np.asarray(points, dtype=np.float64)
    if len(pts) == 0:
        return np.zeros(0)
    steps = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    return np.concatenate([[0.0], np.cumsum(steps)])


def resample_polyline(points: FloatArray, spacing_m: float) -> FloatArray:
    """Points along a polyline at most ``spacing_m`` apart that keep every original vertex.

    Each leg is cut into equal pieces, so corners are never smoothed away.
    """
    if spacing_m <= 0:
        raise ValueError(f"spacing_m must be > 0, got {spacing_m}")
    pts = np.asarray(points, dtype=np.float64)
    if len(pts) < 2:
        return pts.copy()
    pieces = [pts[:1]]
    for a, b in itertools.pairwise(pts):
        n = max(1, int(np.ceil(np.linalg.norm(b - a) / spacing_m - 1e-9)))
        t = np.arange(1, n + 1, dtype=np.float64)[:, None] / n
        pieces.append(a + t * (b - a))
    return np.concatenate(pieces)


@dataclass(frozen=True)
class Path2D:
    """A horizontal path in the local ENU frame: vertices (N, 2) in metres, start first."""

    points_m: FloatArray = field(repr=False)

    def __post_init__(self) -> None:
        pts = np.asarray(self.points_m, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 1:
            raise ValueError(f"Path2D needs an (N, 2) array, got shape {pts.shape}")
        object.__setattr__(self, "points_m", frozen_array(pts))

    @property
    def length_m(self) -> float:
        return polyline_length_m(self.points_m)

    def __len__(self) -> int:
        return len(self.points_m)


@dataclass(frozen=True)
class Path3D:
    """A flyable path in the local ENU frame: vertices (N, 3) in metres, z above ground level.

    The vehicle flies straight legs between vertices with altitude linear along each leg.
    """

    points_m: FloatArray = field(repr=False)

    def __post_init__(self) -> None:
        pts = np.asarray(self.points_m, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) < 1:
            raise ValueError(f"Path3D needs an (N, 3) array, got shape {pts.shape}")
        if not np.all(np.isfinite(pts)):
            raise ValueError("Path3D coordinates must be finite")
        object.__setattr__(self, "points_m", frozen_array(pts))

    @property
    def xy_m(self) -> FloatArray:
        return self.points_m[:, :2]

    @property
    def z_m(self) -> FloatArray:
        return self.points_m[:, 2]

    @property
    def length_m(self) -> float:
        """3D length in metres."""
        return polyline_length_m(self.points_m)

    @property
    def horizontal_length_m(self) -> float:
        return polyline_length_m(self.points_m[:, :2])

    def __len__(self) -> int:
        return len(self.points_m)


def bilinear_at_m(values: FloatArray, grid: GridSpec, points_xy_m: FloatArray) -> FloatArray:
    """A per-cell field ``values[ix, iy]`` read at points (..., 2): bilinear between cell
    centres, held flat beyond the outermost centres. The ground a vehicle stands on and the
    terrain an autopilot follows are smooth between cells, unlike obstacle columns."""
    field = np.asarray(values, dtype=np.float64)
    rel = (np.asarray(points_xy_m, dtype=np.float64)[..., :2] - grid.origin_m) / (
        grid.resolution_m
    ) - 0.5
    nx, ny = field.shape
    fx = np.clip(rel[..., 0], 0.0, nx - 1.0)
    fy = np.clip(rel[..., 1], 0.0, ny - 1.0)
    ix = np.minimum(np.floor(fx).astype(np.int64), max(nx - 2, 0))
    iy = np.minimum(np.floor(fy).astype(np.int64), max(ny - 2, 0))
    ix1, iy1 = np.minimum(ix + 1, nx - 1), np.minimum(iy + 1, ny - 1)
    tx, ty = fx - ix, fy - iy
    south = field[ix, iy] * (1 - tx) + field[ix1, iy] * tx
    north = field[ix, iy1] * (1 - tx) + field[ix1, iy1] * tx
    return np.asarray(south * (1 - ty) + north * ty, dtype=np.float64)
