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

import math

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from scoutgcs.config import (
    CLEARANCE_SHIFT_MAX_OFFSETS,
    GEOMETRY_EPS_CELLS,
    INFLATE_DILATION_MAX_CELLS,
    OCCUPIED_P,
    SEGMENT_BATCH_EVENTS,
)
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
    *,
    unknown_is_free: bool = False,
) -> BoolArray:
    """The 2D mask of columns the vehicle may not cross horizontally.

    ``all`` blocks every column with anything in it (``heightmap_m > 0``). ``band`` blocks only
    columns whose obstacle top plus ``vertical_clearance_m`` exceeds ``band_top_m`` (the highest the
    vehicle may fly there); lower obstacles are flown over and become altitude floors. Ground
    (height 0) is never blocked. A 2D map has no heights, so every occupied column is blocked in
    either projection. Unknown cells count as occupied unless ``unknown_is_free``.
    """
    if projection not in PROJECTIONS:
        raise ConfigError(f"projection {projection!r} is not one of {', '.join(PROJECTIONS)}")
    heights = _heights_without_unknown(m) if unknown_is_free else m.heightmap_m
    occupied = np.asarray(heights > 0, dtype=np.bool_)
    if projection == "all" or not m.has_heights:
        return occupied
    reaches_band = (heights + vertical_clearance_m) > band_top_m
    return np.asarray(occupied & reaches_band, dtype=np.bool_)


def _heights_without_unknown(m: ObstacleMap) -> FloatArray:
    """The map's heights if unknown cells (FREE_P < p < OCCUPIED_P) were free."""
    if m.occupancy is None or m.unknown is None or not m.unknown.any():
        return m.heightmap_m
    solid = m.occupancy >= OCCUPIED_P
    if solid.ndim == 2:
        return np.where(solid, m.heightmap_m, 0.0)
    z_res = m.z_resolution_m if m.z_resolution_m is not None else m.resolution_m
    top = solid.shape[2] - np.argmax(solid[:, :, ::-1], axis=2)
    return np.where(solid.any(axis=2), top * z_res, 0.0)


def clearance_field_m(
    blocked: BoolArray, resolution_m: float, max_m: float = math.inf
) -> FloatArray:
    """Distance in metres from each cell's square to the nearest blocked cell's square.

    This is the smallest distance from ANY point of the cell to any point of any blocked cell, so it
    is a lower bound on the clearance of every point inside the cell (the cell centre's own
    clearance is between this value + 0.5 * res and + 0.71 * res). Blocked cells and their 8
    neighbours get 0 (their squares touch a blocked square). A mask with no blocked cell gives
    ``inf`` everywhere. The map edge is not an obstacle here: leaving the map is checked apart.

    With a finite ``max_m`` every distance at or beyond it reads ``max_m`` (still a lower bound):
    a small cap is computed from a few shifted copies of the mask instead of a map-wide distance
    transform, which is what callers that only need the near field should ask for.
    """
    mask = np.asarray(blocked, dtype=np.bool_)
    if mask.ndim != 2:
        raise ValueError(f"blocked must be a 2D [ix, iy] mask, got shape {mask.shape}")
    if resolution_m <= 0:
        raise ValueError(f"resolution_m must be > 0, got {resolution_m}")
    if not max_m >= 0:
        raise ValueError(f"max_m must be >= 0, got {max_m}")
    if not np.any(mask):
        return np.full(mask.shape, max_m)
    grown = _dilate_rows(mask, {-1: 1, 0: 1, 1: 1})
    levels = _offset_levels(resolution_m, max_m)
    if levels is None:
        # EDT measures the distance to the nearest zero, so the obstacles must be the zeros.
        dist_cells = ndimage.distance_transform_edt(~grown)
        field = np.asarray(dist_cells, dtype=np.float64) * resolution_m
        return np.minimum(field, max_m) if math.isfinite(max_m) else field
    out = np.where(grown, 0.0, max_m)
    reached = grown.copy()
    for level_m, offsets in levels:
        wider = reached.copy()
        for dx, dy in offsets:
            _shift_or(wider, grown, dx, dy)
        out[wider & ~reached] = level_m
        reached = wider
    return out


def inflate(blocked: BoolArray, resolution_m: float, radius_m: float) -> BoolArray:
    """Blocked cells grown by ``radius_m``.

    Guarantee: every point of a cell left free is at distance >= ``radius_m`` from every point of
    every blocked cell (square-to-square distance, see :func:`clearance_field_m`). With
    ``radius_m <= 0`` nothing grows. Monotone: a larger radius never frees a cell.

    Equal to ``clearance_field_m(blocked, resolution_m) < radius_m``. A radius of up to
    ``INFLATE_DILATION_MAX_CELLS`` cells is a dilation by exactly the cells closer than the radius,
    done row by row (a few passes over the mask); larger radii use the distance transform.
    """
    mask = np.asarray(blocked, dtype=np.bool_)
    if resolution_m <= 0:
        raise ValueError(f"resolution_m must be > 0, got {resolution_m}")
    if radius_m <= 0 or not np.any(mask):
        return mask.copy()
    if radius_m / resolution_m > INFLATE_DILATION_MAX_CELLS:
        return np.asarray(clearance_field_m(mask, resolution_m) < radius_m, dtype=np.bool_)
    return _dilate_rows(mask, _row_half_widths(resolution_m, radius_m))


def inflate_with_clearance(
    blocked: BoolArray, resolution_m: float, radius_m: float, clearance_max_m: float = math.inf
) -> tuple[BoolArray, FloatArray]:
    """:func:`inflate` and :func:`clearance_field_m` (capped at ``clearance_max_m``, never below
    the radius) from one computation, since the inflated mask is the field below the radius."""
    cap_m = max(float(clearance_max_m), float(radius_m), 0.0)
    mask = np.asarray(blocked, dtype=np.bool_)
    field = clearance_field_m(mask, resolution_m, max_m=cap_m)
    if radius_m <= 0:
        return mask.copy(), field
    return np.asarray(field < radius_m, dtype=np.bool_), field


def _row_half_widths(resolution_m: float, radius_m: float) -> dict[int, int]:
    """For each row offset dx, the largest |dy| of a cell whose square is closer than the radius.

    The square-to-square distance of offset (dx, dy) is ``res * hypot(max(|dx|-1, 0),
    max(|dy|-1, 0))``, computed as the distance transform does (sqrt of an integer sum, then times
    res) so both inflation paths agree to the last bit.
    """
    widths: dict[int, int] = {}
    reach = math.ceil(radius_m / resolution_m) + 1
    for dx in range(reach + 1):
        a = max(dx - 1, 0)
        if math.sqrt(float(a * a)) * resolution_m >= radius_m:
            break
        b = 0
        while math.sqrt(float(a * a + (b + 1) ** 2)) * resolution_m < radius_m:
            b += 1
        widths[dx] = widths[-dx] = b + 1
    return widths


def _offset_levels(
    resolution_m: float, max_m: float
) -> list[tuple[float, list[tuple[int, int]]]] | None:
    """Offsets from the 3x3-grown mask closer than ``max_m``, grouped by distance (ascending).

    None when there are more than ``CLEARANCE_SHIFT_MAX_OFFSETS`` of them (a distance transform is
    then cheaper), or the cap is infinite.
    """
    if not math.isfinite(max_m):
        return None
    reach = math.ceil(max_m / resolution_m)
    if (2 * reach + 1) ** 2 > 4 * CLEARANCE_SHIFT_MAX_OFFSETS:
        return None
    by_level: dict[float, list[tuple[int, int]]] = {}
    count = 0
    for dx in range(-reach, reach + 1):
        for dy in range(-reach, reach + 1):
            if dx == 0 and dy == 0:
                continue
            d_m = math.sqrt(float(dx * dx + dy * dy)) * resolution_m
            if d_m < max_m:
                by_level.setdefault(d_m, []).append((dx, dy))
                count += 1
    if count > CLEARANCE_SHIFT_MAX_OFFSETS:
        return None
    return sorted(by_level.items())


def _shift_or(dst: BoolArray, src: BoolArray, dx: int, dy: int) -> None:
    """``dst[i, j] |= src[i - dx, j - dy]`` wherever both are inside the array (in place)."""
    nx, ny = src.shape
    if abs(dx) >= nx or abs(dy) >= ny:
        return
    dst[max(dx, 0) : nx + min(dx, 0), max(dy, 0) : ny + min(dy, 0)] |= src[
        max(-dx, 0) : nx + min(-dx, 0), max(-dy, 0) : ny + min(-dy, 0)
    ]


def _dilate_rows(mask: BoolArray, half_widths: dict[int, int]) -> BoolArray:
    """Dilation by the symmetric shape {(dx, dy): |dy| <= half_widths[dx]}.

    Each distinct width is a run of shifted ORs along y, reused by every row offset that needs
    it, so the cost is about (rows + widest width) passes over the mask.
    """
    along_y: dict[int, BoolArray] = {}
    current = mask.copy()
    for w in range(1, max(half_widths.values()) + 1):
        _shift_or(current, mask, 0, w)
        _shift_or(current, mask, 0, -w)
        if w in half_widths.values():
            along_y[w] = current.copy()
    along_y[0] = mask
    out = along_y[half_widths.get(0, 0)].copy()
    for dx, w in half_widths.items():
        if dx != 0:
            _shift_or(out, along_y[w], dx, 0)
    return out


def clearance_at_m(clearance_field: FloatArray, grid: GridSpec, points_m: FloatArray) -> FloatArray:
    """Look up :func:`clearance_field_m` at points (..., 2); points outside the map get 0.

    The value is that of the cell holding the point, hence a lower bound on the point's clearance.
    """
    pts = np.asarray(points_m, dtype=np.float64)
    field = np.asarray(clearance_field, dtype=np.float64)
    if field.shape != grid.shape:
        raise ValueError(f"clearance field shape {field.shape} does not match grid {grid.shape}")
    cells = grid.metres2cell(pts)
    inside = (
        grid.contains(pts)
        & (cells[..., 0] >= 0)
        & (cells[..., 0] < grid.shape[0])
        & (cells[..., 1] >= 0)
        & (cells[..., 1] < grid.shape[1])
    )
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
    ua, ub = _to_cell_units(grid, a_m, b_m)
    _, t, low, high = touch_events(ua, ub)
    cells = np.stack(
        [
            np.column_stack([low[:, 0], low[:, 1]]),
            np.column_stack([low[:, 0], high[:, 1]]),
            np.column_stack([high[:, 0], low[:, 1]]),
            np.column_stack([high[:, 0], high[:, 1]]),
        ],
        axis=1,
    ).reshape(-1, 2)
    cells = cells[np.argsort(np.repeat(t, 4), kind="stable")]
    inside = (
        (cells[:, 0] >= 0)
        & (cells[:, 0] < grid.shape[0])
        & (cells[:, 1] >= 0)
        & (cells[:, 1] < grid.shape[1])
    )
    cells = cells[inside]
    if len(cells) == 0:
        return np.zeros((0, 2), dtype=np.int64)
    _, first = np.unique(cells, axis=0, return_index=True)
    return np.asarray(cells[np.sort(first)], dtype=np.int64)


def segments_free(
    blocked: BoolArray, grid: GridSpec, a_m: FloatArray, b_m: FloatArray
) -> BoolArray:
    """For each segment a_m[i]-b_m[i] ((N, 2) each), True if it touches no blocked cell's square.

    A segment with an end outside the map (or NaN) is not free. Vectorised over segments and their
    grid-line crossings; long batches are split into chunks of about ``SEGMENT_BATCH_EVENTS``
    crossings to bound memory.
    """
    mask = np.asarray(blocked, dtype=np.bool_)
    if mask.shape != grid.shape:
        raise ValueError(f"blocked shape {mask.shape} does not match grid {grid.shape}")
    ua, ub = _to_cell_units(grid, a_m, b_m)
    if ua.shape != ub.shape:
        raise ValueError(f"a_m and b_m must have the same shape, got {ua.shape} and {ub.shape}")
    limit = np.array(grid.shape, dtype=np.float64) + GEOMETRY_EPS_CELLS
    inside = (
        (ua >= -GEOMETRY_EPS_CELLS) & (ua <= limit) & (ub >= -GEOMETRY_EPS_CELLS) & (ub <= limit)
    )
    free: BoolArray = np.asarray(inside[:, 0] & inside[:, 1], dtype=np.bool_)
    n = len(ua)
    if n == 0 or not free.any():
        return free
    span = np.where(free, np.abs(ub - ua).sum(axis=1) + 4.0, 0.0)
    flat_mask = mask.ravel()
    cumulative = np.cumsum(span)
    if cumulative[-1] <= SEGMENT_BATCH_EVENTS:
        free[free] = _free_in_map(flat_mask, grid.shape, ua[free], ub[free])
        return free
    start = 0
    while start < n:
        base = cumulative[start - 1] if start > 0 else 0.0
        stop = int(np.searchsorted(cumulative, base + SEGMENT_BATCH_EVENTS, side="right"))
        stop = max(stop, start + 1)
        idx = np.arange(start, stop)[free[start:stop]]
        if len(idx):
            free[idx] = _free_in_map(flat_mask, grid.shape, ua[idx], ub[idx])
        start = stop
    return free


def line_of_sight(blocked: BoolArray, grid: GridSpec, a_m: FloatArray, b_m: FloatArray) -> bool:
    """True if the segment a-b stays inside the map and touches no blocked cell's square."""
    return bool(segments_free(blocked, grid, a_m, b_m)[0])


def _to_cell_units(
    grid: GridSpec, a_m: FloatArray, b_m: FloatArray
) -> tuple[FloatArray, FloatArray]:
    origin = np.asarray(grid.origin_m, dtype=np.float64)
    ua = (np.asarray(a_m, dtype=np.float64).reshape(-1, 2) - origin) / grid.resolution_m
    ub = (np.asarray(b_m, dtype=np.float64).reshape(-1, 2) - origin) / grid.resolution_m
    return ua, ub


def _free_in_map(
    flat_mask: BoolArray, shape: tuple[int, int], ua: FloatArray, ub: FloatArray
) -> BoolArray:
    """Segments with both ends in the map (cell units): True where no touched cell is blocked."""
    seg, _, low, high = touch_events(ua, ub)
    # Ends are inside the map, so an index of -1 or n only arises on the map's edge line, where its
    # partner cell (0 or n - 1) is touched too: clipping onto the partner is exact.
    upper = np.array(shape, dtype=np.int64) - 1
    low = np.minimum(np.maximum(low, 0), upper)
    high = np.minimum(np.maximum(high, 0), upper)
    ny = shape[1]
    lx, ly, hx, hy = low[:, 0] * ny, low[:, 1], high[:, 0] * ny, high[:, 1]
    hit = flat_mask[lx + ly] | flat_mask[lx + hy] | flat_mask[hx + ly] | flat_mask[hx + hy]
    return np.asarray(np.bincount(seg[hit], minlength=len(ua)) == 0, dtype=np.bool_)


def touch_events(ua: FloatArray, ub: FloatArray) -> tuple[IntArray, FloatArray, IntArray, IntArray]:
    """Event points of each segment (its ends and every grid-line crossing) and their cells.

    The cells touched by a segment are exactly the closed squares holding one of its event points:
    between two consecutive events the segment stays inside one cell (or on one cell edge), and that
    cell holds both events. A point on grid line k belongs to cells k - 1 and k along that axis,
    otherwise to floor(u) only. Returns (segment id, parameter t, low cell, high cell) per event;
    the four cells (low/high x, low/high y) are the ones holding it. Inputs are in cell units.
    """
    n = len(ua)
    du = ub - ua
    first = np.ceil(np.minimum(ua, ub))
    count = np.floor(np.maximum(ua, ub)) - first + 1.0
    # A segment parallel to the lines of an axis crosses none; lying on one is caught by the
    # other axis's crossings and the ends.
    count = np.where(np.abs(du) > GEOMETRY_EPS_CELLS, np.maximum(count, 0.0), 0.0)
    counts = count.astype(np.int64).ravel()  # (seg 0 x, seg 0 y, seg 1 x, ...)
    total = int(counts.sum())
    if total:
        owner = np.repeat(np.arange(2 * n), counts)
        offsets = np.cumsum(counts) - counts
        k = first.ravel()[owner] + (np.arange(total) - offsets[owner])
        seg_c = owner >> 1
        axis = owner & 1
        t_c = (k - ua.ravel()[owner]) / du.ravel()[owner]
        pts_c = ua[seg_c] + t_c[:, None] * du[seg_c]
        pts_c[np.arange(total), axis] = k  # exactly on the line it crosses
        seg = np.concatenate([np.arange(n), np.arange(n), seg_c])
        t = np.concatenate([np.zeros(n), np.ones(n), t_c])
        pts = np.concatenate([ua, ub, pts_c])
    else:
        seg = np.concatenate([np.arange(n), np.arange(n)])
        t = np.concatenate([np.zeros(n), np.ones(n)])
        pts = np.concatenate([ua, ub])
    nearest = np.rint(pts)
    on_line = np.abs(pts - nearest) <= GEOMETRY_EPS_CELLS
    floor = np.floor(pts)
    low = np.where(on_line, nearest - 1.0, floor).astype(np.int64)
    high = np.where(on_line, nearest, floor).astype(np.int64)
    return seg, t, low, high
