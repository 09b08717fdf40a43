"""Grid geometry the planners rely on: footprint, inflation, clearance, traversal, sight lines.

Arrays are indexed ``[ix, iy]`` on a :class:`~scoutgcs.trajectory.GridSpec`; cell ``(ix, iy)`` is
the closed square ``[x0 + ix*res, x0 + (ix+1)*res] x [y0 + iy*res, y0 + (iy+1)*res]``.
Everything here treats cells as those closed squares, never as points, so a path that passes these
checks keeps the promised distance from every point of every obstacle cell.

The distance used throughout is the square-to-square distance: two cells offset by ``(dx, dy)``
have nearest points ``res * hypot(max(|dx|-1, 0), max(|dy|-1, 0))`` apart. That equals the
centre-to-centre Euclidean distance transform to the blocked mask dilated by one cell (3x3), so one
scipy call gives it.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from scoutgcs.config import GEOMETRY_EPS_CELLS, SEGMENT_BATCH_EVENTS
from scoutgcs.errors import ConfigError
from scoutgcs.maps.base import ObstacleMap
from scoutgcs.trajectory import FloatArray, GridSpec, IntArray

BoolArray = NDArray[np.bool_]

PROJECTIONS = ("band", "all")
"""``all``: the paper's prism rule; ``band``: obstacles below the flight band are overflown."""


def footprint(
    m: ObstacleMap,
    projection: str = "band",
    band_top_m: float = 35.0,
    vertical_clearance_m: float = 5.0,
) -> BoolArray:
    """The 2D mask of columns the vehicle may not cross horizontally.

    ``all`` blocks every column with anything in it (``heightmap_m > 0``). ``band`` blocks only
    columns whose obstacle top plus ``vertical_clearance_m`` exceeds ``band_top_m`` (the highest the
    vehicle may fly there); lower obstacles are flown over and become altitude floors. Ground
    (height 0) is never blocked. A 2D map has no heights, so every occupied column is blocked in
    either projection.
    """
    if projection not in PROJECTIONS:
        raise ConfigError(f"projection {projection!r} is not one of {', '.join(PROJECTIONS)}")
    occupied = np.asarray(m.heightmap_m > 0, dtype=np.bool_)
    if projection == "all" or not m.has_heights:
        return occupied
    reaches_band = (m.heightmap_m + vertical_clearance_m) > band_top_m
    return np.asarray(occupied & reaches_band, dtype=np.bool_)


def clearance_field_m(blocked: BoolArray, resolution_m: float) -> FloatArray:
    """Distance in metres from each cell's square to the nearest blocked cell's square.

    This is the smallest distance from ANY point of the cell to any point of any blocked cell, so it
    is a lower bound on the clearance of every point inside the cell (the cell centre's own
    clearance is between this value + 0.5 * res and + 0.71 * res). Blocked cells and their 8
    neighbours get 0 (their squares touch a blocked square). A mask with no blocked cell gives
    ``inf`` everywhere. The map edge is not an obstacle here: leaving the map is checked apart.
    """
    mask = np.asarray(blocked, dtype=np.bool_)
    if mask.ndim != 2:
        raise ValueError(f"blocked must be a 2D [ix, iy] mask, got shape {mask.shape}")
    if not np.any(mask):
        return np.full(mask.shape, np.inf)
    grown = ndimage.binary_dilation(mask, structure=np.ones((3, 3), dtype=bool))
    # EDT measures the distance to the nearest zero, so the obstacles must be the zeros.
    dist_cells = ndimage.distance_transform_edt(~grown)
    return np.asarray(dist_cells, dtype=np.float64) * resolution_m


def inflate(blocked: BoolArray, resolution_m: float, radius_m: float) -> BoolArray:
    """Blocked cells grown by ``radius_m``.

    Guarantee: every point of a cell left free is at distance >= ``radius_m`` from every point of
    every blocked cell (square-to-square distance, see :func:`clearance_field_m`). With
    ``radius_m <= 0`` nothing grows. Monotone: a larger radius never frees a cell.
    """
    mask = np.asarray(blocked, dtype=np.bool_)
    if resolution_m <= 0:
        raise ValueError(f"resolution_m must be > 0, got {resolution_m}")
    if radius_m <= 0 or not np.any(mask):
        return mask.copy()
    return np.asarray(clearance_field_m(mask, resolution_m) < radius_m, dtype=np.bool_)


def clearance_at_m(clearance_field: FloatArray, grid: GridSpec, points_m: FloatArray) -> FloatArray:
    """Look up :func:`clearance_field_m` at points (..., 2); points outside the map get 0.

    The value is that of the cell holding the point, hence a lower bound on the point's clearance.
    """
    pts = np.asarray(points_m, dtype=np.float64)
    field = np.asarray(clearance_field, dtype=np.float64)
    if field.shape != grid.shape:
        raise ValueError(f"clearance field shape {field.shape} does not match grid {grid.shape}")
    cells = grid.metres2cell(pts)
    inside = grid.contains(pts) & _cells_in_grid(cells, grid.shape)
    ix = np.clip(cells[..., 0], 0, grid.shape[0] - 1)
    iy = np.clip(cells[..., 1], 0, grid.shape[1] - 1)
    return np.where(inside, field[ix, iy], 0.0)


def segment_cells(grid: GridSpec, a_m: FloatArray, b_m: FloatArray) -> IntArray:
    """The cells (K, 2) whose closed square the segment a-b touches, in the order it reaches them.

    A supercover: passing exactly through a grid corner includes all four cells around it, and a
    segment running along a grid line includes the cells on both sides. Cells outside the grid are
    left out. Coordinates within ``GEOMETRY_EPS_CELLS`` of a grid line count as on it (the safe
    side).
    """
    a = np.asarray(a_m, dtype=np.float64).reshape(1, 2)
    b = np.asarray(b_m, dtype=np.float64).reshape(1, 2)
    _, t, cells = _touch_events(grid, a, b)
    order = np.argsort(np.repeat(t, 4), kind="stable")
    flat = cells.reshape(-1, 2)[order]
    flat = flat[_cells_in_grid(flat, grid.shape)]
    if len(flat) == 0:
        return np.zeros((0, 2), dtype=np.int64)
    _, first = np.unique(flat, axis=0, return_index=True)
    return np.asarray(flat[np.sort(first)], dtype=np.int64)


def segments_free(
    blocked: BoolArray, grid: GridSpec, a_m: FloatArray, b_m: FloatArray
) -> BoolArray:
    """For each segment a_m[i]-b_m[i] ((N, 2) each), True if it touches no blocked cell's square.

    A segment with an end outside the map is not free. Vectorised over segments and their grid-line
    crossings; work is split into batches of about ``SEGMENT_BATCH_EVENTS`` crossings.
    """
    mask = np.asarray(blocked, dtype=np.bool_)
    if mask.shape != grid.shape:
        raise ValueError(f"blocked shape {mask.shape} does not match grid {grid.shape}")
    a = np.asarray(a_m, dtype=np.float64).reshape(-1, 2)
    b = np.asarray(b_m, dtype=np.float64).reshape(-1, 2)
    if a.shape != b.shape:
        raise ValueError(f"a_m and b_m must have the same shape, got {a.shape} and {b.shape}")
    n = len(a)
    free = grid.contains(a) & grid.contains(b)
    if n == 0:
        return free
    span = np.abs((b - a) / grid.resolution_m).sum(axis=1) + 4.0
    # Segments with an end outside the map are already answered (and may be huge): skip them.
    cumulative = np.cumsum(np.where(free, span, 0.0))
    start = 0
    while start < n:
        base = cumulative[start - 1] if start > 0 else 0.0
        stop = int(np.searchsorted(cumulative, base + SEGMENT_BATCH_EVENTS, side="right"))
        stop = max(stop, start + 1)
        idx = np.arange(start, stop)
        idx = idx[free[idx]]
        if len(idx):
            seg, _, cells = _touch_events(grid, a[idx], b[idx])
            hit = _blocked_at(mask, cells).any(axis=1)
            hit_count = np.bincount(seg[hit], minlength=len(idx))
            free[idx] = hit_count == 0
        start = stop
    return free


def line_of_sight(blocked: BoolArray, grid: GridSpec, a_m: FloatArray, b_m: FloatArray) -> bool:
    """True if the segment a-b stays inside the map and touches no blocked cell's square."""
    a = np.asarray(a_m, dtype=np.float64).reshape(1, 2)
    b = np.asarray(b_m, dtype=np.float64).reshape(1, 2)
    return bool(segments_free(blocked, grid, a, b)[0])


def _cells_in_grid(cells: IntArray, shape: tuple[int, int]) -> BoolArray:
    return np.asarray(
        (cells[..., 0] >= 0)
        & (cells[..., 0] < shape[0])
        & (cells[..., 1] >= 0)
        & (cells[..., 1] < shape[1]),
        dtype=np.bool_,
    )


def _blocked_at(mask: BoolArray, cells: IntArray) -> BoolArray:
    """``mask`` at each cell (..., 2); cells outside the grid are not blocked."""
    inside = _cells_in_grid(cells, (mask.shape[0], mask.shape[1]))
    ix = np.clip(cells[..., 0], 0, mask.shape[0] - 1)
    iy = np.clip(cells[..., 1], 0, mask.shape[1] - 1)
    return np.asarray(inside & mask[ix, iy], dtype=np.bool_)


def _axis_crossings(u0: FloatArray, u1: FloatArray) -> tuple[IntArray, FloatArray, FloatArray]:
    """Every integer grid line k crossed along one axis: (segment id, line k, parameter t)."""
    lo = np.minimum(u0, u1)
    hi = np.maximum(u0, u1)
    du = u1 - u0
    first = np.ceil(lo)
    count = np.floor(hi) - first + 1.0
    # A segment parallel to the lines crosses none; lying on one is caught by the other axis.
    count = np.where(np.abs(du) > GEOMETRY_EPS_CELLS, np.maximum(count, 0.0), 0.0)
    counts = count.astype(np.int64)
    seg = np.repeat(np.arange(len(u0)), counts)
    offsets = np.concatenate([[0], np.cumsum(counts)[:-1]]) if len(counts) else counts
    k = first[seg] + (np.arange(len(seg)) - offsets[seg])
    t = (k - u0[seg]) / du[seg]
    return seg, k, np.clip(t, 0.0, 1.0)


def _touch_events(
    grid: GridSpec, a_m: FloatArray, b_m: FloatArray
) -> tuple[IntArray, FloatArray, IntArray]:
    """Event points of each segment (its ends and every grid-line crossing) and their cells.

    The cells touched by a segment are exactly the closed squares holding one of its event points:
    between two consecutive events the segment stays inside one cell (or on one cell edge), and that
    cell holds both events. Returns (segment id (E,), parameter t (E,), cells (E, 4, 2)).
    """
    origin = np.asarray(grid.origin_m, dtype=np.float64)
    ua = (a_m - origin) / grid.resolution_m
    ub = (b_m - origin) / grid.resolution_m
    n = len(ua)
    ends_seg = np.concatenate([np.arange(n), np.arange(n)])
    ends_t = np.concatenate([np.zeros(n), np.ones(n)])
    ends_u = np.concatenate([ua, ub])

    seg_x, kx, tx = _axis_crossings(ua[:, 0], ub[:, 0])
    ux_at_x = np.column_stack([kx, ua[seg_x, 1] + tx * (ub[seg_x, 1] - ua[seg_x, 1])])
    seg_y, ky, ty = _axis_crossings(ua[:, 1], ub[:, 1])
    uy_at_y = np.column_stack([ua[seg_y, 0] + ty * (ub[seg_y, 0] - ua[seg_y, 0]), ky])

    seg = np.concatenate([ends_seg, seg_x, seg_y])
    t = np.concatenate([ends_t, tx, ty])
    u = np.concatenate([ends_u, ux_at_x, uy_at_y])

    nearest = np.round(u)
    on_line = np.abs(u - nearest) <= GEOMETRY_EPS_CELLS
    floor = np.floor(u)
    # On a grid line k the point belongs to cells k-1 and k; elsewhere only to floor(u).
    low = np.where(on_line, nearest - 1.0, floor).astype(np.int64)
    high = np.where(on_line, nearest, floor).astype(np.int64)
    cells = np.stack(
        [
            np.column_stack([low[:, 0], low[:, 1]]),
            np.column_stack([low[:, 0], high[:, 1]]),
            np.column_stack([high[:, 0], low[:, 1]]),
            np.column_stack([high[:, 0], high[:, 1]]),
        ],
        axis=1,
    )
    return seg, t, cells
