"""The final check of a flown 3D path against the ORIGINAL map (not the planner's inflated grid).

The vehicle flies straight legs between waypoints with altitude linear along each leg. The legs are
sampled at ``VERIFY_SAMPLES_PER_CELL`` points per cell; at each sample, every cell whose square lies
closer than the vehicle radius must be clear vertically by the vertical clearance: in a 3D occupancy
grid no occupied (or unknown) voxel within that band, in a height map the top below
``z - vertical_clearance``; a 2D map's obstacles are walls of unbounded height. Climb slope,
ceiling, ground clearance, the floor above the ground (``--min-agl``) and map bounds are checked
too. The result is a value; the pipeline raises.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from scoutgcs.config import (
    FREE_P,
    GEOMETRY_TOL_M,
    QP_CONSTRAINT_TOL_M,
    VERIFY_CLEARANCE_CHUNK,
    VERIFY_CLEARANCE_GROUPS,
    VERIFY_CLEARANCE_WINDOW_CELLS,
    VERIFY_SAMPLES_PER_CELL,
    VehicleLimits,
)
from scoutgcs.maps.base import ObstacleMap
from scoutgcs.trajectory import FloatArray, GridSpec, Path3D

__all__ = ["VerifyFailure", "VerifyReport", "sample_legs", "verify_path"]

_NEAREST_CELLS = 8


@dataclass(frozen=True)
class VerifyFailure:
    """Where the path first fails: leg index (0 = first leg), the point, and what is wrong."""

    leg: int
    point_m: tuple[float, float, float]
    what: str

    def __str__(self) -> str:
        x, y, z = self.point_m
        return f"leg {self.leg} at ({x:.2f}, {y:.2f}, {z:.2f}) m: {self.what}"


@dataclass(frozen=True)
class VerifyReport:
    """The outcome of :func:`verify_path`; ``ok`` is True when nothing failed."""

    ok: bool
    min_clearance_m: float
    """Horizontal clearance: distance from the path to the nearest obstacle column it is not
    above by the vertical clearance, i.e. one it flies beside (height-map reading; inf if no
    obstacle reaches the flight height)."""
    min_height_above_obstacles_m: float
    """Smallest height of the path above the highest obstacle top (or ground) within the radius."""
    max_climb_slope: float
    max_alt_m: float
    samples: int
    failure: VerifyFailure | None = None
    min_vertical_clearance_m: float = math.inf
    """Vertical clearance: smallest height of the path above a roof it flies over (an obstacle
    top within the radius horizontally; inf if it flies over none)."""
    min_height_above_ground_m: float = math.nan
    """Lowest height of the flown legs above the ground beneath (the DTM over terrain), at every
    sample of every leg (sub-cell)."""
    max_height_above_ground_m: float = math.nan
    min_agl_floor_m: float = math.nan
    """The floor above the ground the legs were held to (``--min-agl``; NaN: none checked)."""


def sample_legs(points_m: FloatArray, spacing_m: float) -> tuple[FloatArray, np.ndarray]:
    """Points (K, 3) along each straight leg at most ``spacing_m`` apart, with each one's leg index.

    Both ends of each leg are included, so every waypoint is checked.
    """
    pts = np.asarray(points_m, dtype=np.float64)
    if len(pts) == 1:
        return pts.copy(), np.zeros(1, dtype=np.int64)
    horiz = np.linalg.norm(np.diff(pts[:, :2], axis=0), axis=1)
    counts = np.maximum(1, np.ceil(horiz / spacing_m - 1e-9).astype(np.int64)) + 1
    leg = np.repeat(np.arange(len(pts) - 1), counts)
    offsets = np.concatenate([[0], np.cumsum(counts)[:-1]])
    t = (np.arange(counts.sum()) - np.repeat(offsets, counts)) / np.repeat(counts - 1, counts)
    a, b = pts[:-1][leg], pts[1:][leg]
    # (1 - t) a + t b hits both ends exactly, so every waypoint itself is checked.
    return (1.0 - t[:, None]) * a + t[:, None] * b, leg


def _square_distance(points_xy: FloatArray, cells: np.ndarray, grid: GridSpec) -> FloatArray:
    lo = cells * grid.resolution_m + np.asarray(grid.origin_m)
    gap = np.maximum(np.maximum(lo - points_xy, points_xy - (lo + grid.resolution_m)), 0.0)
    return np.asarray(np.hypot(gap[..., 0], gap[..., 1]))


def _solid_below(m: ObstacleMap) -> np.ndarray | None:
    """For 3D maps, ``below[ix, iy, k]``: solid voxels under layer k (a prefix sum along z)."""
    occ = m.occupancy
    if occ is None or occ.ndim != 3 or not m.z_resolution_m:
        return None
    solid = occ > FREE_P  # occupied or unknown: the safe reading
    zeros = np.zeros((*occ.shape[:2], 1), dtype=np.int64)
    return np.concatenate([zeros, np.cumsum(solid, axis=2)], axis=2)


def _column_conflicts(
    m: ObstacleMap,
    below: np.ndarray | None,
    cells: np.ndarray | None,
    tops: FloatArray,
    z_m: FloatArray,
    vertical_clearance_m: float,
) -> np.ndarray:
    """True where a column (``tops``: its height-map top) holds obstacle within vc of altitude z."""
    if below is not None and cells is not None and m.z_resolution_m:
        ix, iy = cells[:, 0], cells[:, 1]
        zr = float(m.z_resolution_m)
        nz = below.shape[2] - 1
        # Voxel k spans [k*zr, (k+1)*zr]; it conflicts when it overlaps (z - vc, z + vc).
        lo = np.clip(np.floor((z_m - vertical_clearance_m) / zr + 1e-12), 0, nz).astype(np.int64)
        hi = np.clip(np.ceil((z_m + vertical_clearance_m) / zr - 1e-12), 0, nz).astype(np.int64)
        hits = below[ix, iy, hi] - below[ix, iy, lo] > 0
        return np.asarray(hits | (tops == np.inf))
    return np.asarray((tops > 0) & (tops > z_m - vertical_clearance_m + QP_CONSTRAINT_TOL_M))


def _clearance_thresholds(samples: FloatArray, vertical_clearance_m: float) -> FloatArray:
    """Per sample, the top a column must exceed to count as beside the path (not flown over).

    With too many distinct altitudes each threshold is rounded down to a group edge: a lower
    threshold counts more columns as obstacles, so the reported clearance can only be smaller.
    """
    thresholds = samples[:, 2] - vertical_clearance_m
    levels = np.unique(thresholds)
    if len(levels) > VERIFY_CLEARANCE_GROUPS:
        edges = np.quantile(levels, np.linspace(0.0, 1.0, VERIFY_CLEARANCE_GROUPS))
        thresholds = edges[np.searchsorted(edges, thresholds, side="right") - 1]
    return np.asarray(thresholds, dtype=np.float64)


def _clearance_tops(m: ObstacleMap) -> FloatArray | None:
    """Column tops in the path's altitude frame; None when no column stands above the ground."""
    tops = m.heightmap_m
    if not np.any(tops > 0):
        return None
    if m.has_terrain:
        # Obstacles stand on the ground: compare their absolute tops with the path's altitude.
        tops = np.where(tops > 0, tops + m.ground, -np.inf)
    return np.asarray(tops, dtype=np.float64)


def _min_clearance_m(m: ObstacleMap, samples: FloatArray, vertical_clearance_m: float) -> float:
    """Horizontal distance to the nearest column not cleared vertically (height-map reading).

    Exact, and equal to :func:`_min_clearance_windowed` over every sample, but only the samples
    that could hold the minimum are searched. One chessboard distance transform of the columns
    taller than the LOWEST threshold (the most columns any sample counts) bounds each sample's
    cell centre's Euclidean distance D to them from below; every square a sample counts is then at
    least ``D - |sample - its centre| - half a cell diagonal`` away. For a radius T, the samples
    bounded below T are checked against every square that can lie within T of their cell; a
    minimum found below T is the answer (no other sample or square can come closer), otherwise T
    doubles. Radii too wide for that hand over to the windowed search on the samples below them.
    D is counted only out to ``_CLEARANCE_STEPS_CAP_CELLS`` (a smaller bound is still a bound),
    around the samples' cells alone: a whole-map distance transform cost a third of a second on
    16M cells for a path that touches a few thousand of them.
    """
    tops = _clearance_tops(m)
    if tops is None or len(samples) == 0:
        return math.inf
    thresholds = _clearance_thresholds(samples, vertical_clearance_m)
    counted = tops > float(thresholds.min()) + QP_CONSTRAINT_TOL_M
    if not counted.any():
        return math.inf
    grid = m.grid
    res = grid.resolution_m
    cells = np.floor((samples[:, :2] - np.asarray(grid.origin_m)) / res).astype(np.int64)
    on_map = np.all((cells >= 0) & (cells < np.array(grid.shape)), axis=1)
    ix = np.where(on_map, cells[:, 0], 0)
    iy = np.where(on_map, cells[:, 1], 0)
    steps = chessboard_steps(counted, np.column_stack([ix, iy]), _CLEARANCE_STEPS_CAP_CELLS)
    off_centre_m = np.hypot(*(samples[:, :2] - grid.cell2metres(np.column_stack([ix, iy]))).T)
    # The slack absorbs rounding in the centres (far below a micrometre).
    slack_m = res * math.sqrt(0.5) + 1e-9 * max(1.0, res)
    bound = np.where(on_map, steps * res - off_centre_m - slack_m, -math.inf)
    near_m = bound[on_map]
    radius_m = max(float(near_m.min()) if len(near_m) else 0.0, 0.0) + 2.0 * slack_m
    while True:
        within = bound < radius_m
        offsets = near_offsets(radius_m, res, max(grid.shape))
        if len(offsets) > _CLEARANCE_MAX_OFFSETS:
            break
        best = _nearest_by_offsets(
            tops, grid, samples[within], cells[within], thresholds[within], offsets
        )
        if best < radius_m:
            return best
        radius_m *= 2.0
    # A wide radius: the windowed search on the samples below it, then on any below its answer.
    best = _min_clearance_windowed(tops, grid, samples[within], thresholds[within])
    if best > radius_m:
        more = ~within & (bound < best)
        best = min(best, _min_clearance_windowed(tops, grid, samples[more], thresholds[more]))
    return best


_CLEARANCE_STEPS_CAP_CELLS = 16
"""Farthest chessboard distance :func:`chessboard_steps` counts for the clearance bound: twice
the radius (about 8 cells) past which the bound's search hands over to the windowed one."""


def chessboard_steps(
    marked: NDArray[np.bool_], cells: np.ndarray, cap: int, whole_map: bool | None = None
) -> np.ndarray:
    """Per cell (N, 2, on the map), the chessboard distance to the nearest ``marked`` cell, or
    ``cap`` when none is nearer (what ``distance_transform_cdt`` gives, clipped at ``cap``).

    Square rings around each distinct cell, in one gather per ring, stop at the first marked one;
    work is the path's cells times the rings they need, not the map's area (a path with many
    cells for its map's size takes scipy's whole-map transform instead; ``whole_map`` forces
    either way).
    """
    nx, ny = marked.shape
    flat = np.asarray(marked, dtype=np.bool_).ravel()
    code = cells[:, 0] * ny + cells[:, 1]
    unique, back = np.unique(code, return_inverse=True)
    cx, cy = unique // ny, unique % ny
    if whole_map is None:
        whole_map = len(unique) * _RINGS_PER_MAP_CELL > flat.size
    if whole_map:
        # A long path over a small map: one transform of the whole map costs less.
        from scipy import ndimage

        if not flat.any():
            return np.full(len(cells), cap, dtype=np.int64)
        whole = ndimage.distance_transform_cdt(~marked, metric="chessboard")
        return np.asarray(np.minimum(whole[cells[:, 0], cells[:, 1]], cap), dtype=np.int64)
    out = np.full(len(unique), cap, dtype=np.int64)
    # Blocks of ``cap`` cells that hold a marked cell: a cell none of whose blocks within one
    # block holds one is at least ``cap`` away (most of a path's cells, where marks are sparse).
    bx, by = -(-nx // cap), -(-ny // cap)
    padded = np.zeros((bx * cap, by * cap), dtype=np.bool_)
    padded[:nx, :ny] = marked
    pooled = np.pad(padded.reshape(bx, cap, by, cap).any(axis=(1, 3)), 1)
    near = np.zeros(len(unique), dtype=np.bool_)
    for dx in (0, 1, 2):
        for dy in (0, 1, 2):
            near |= pooled[cx // cap + dx, cy // cap + dy]
    todo = np.flatnonzero(near)
    for r in range(cap):
        if not len(todo):
            break
        if r == 0:
            ring = np.zeros((1, 2), dtype=np.int64)
        else:
            span = np.arange(-r, r + 1)
            ring = np.concatenate(
                [
                    np.column_stack([span, np.full(len(span), -r)]),
                    np.column_stack([span, np.full(len(span), r)]),
                    np.column_stack([np.full(len(span) - 2, -r), span[1:-1]]),
                    np.column_stack([np.full(len(span) - 2, r), span[1:-1]]),
                ]
            )
        rx = cx[todo, None] + ring[None, :, 0]
        ry = cy[todo, None] + ring[None, :, 1]
        on_map = (rx >= 0) & (rx < nx) & (ry >= 0) & (ry < ny)
        hit = np.zeros(rx.shape, dtype=np.bool_)
        hit[on_map] = flat[rx[on_map] * ny + ry[on_map]]
        found = hit.any(axis=1)
        out[todo[found]] = r
        todo = todo[~found]
    return np.asarray(out[back.ravel()])


_RINGS_PER_MAP_CELL = 256
"""The ring search of :func:`chessboard_steps` runs while the path's distinct cells times this
stay under the map's cells (a ring search near columns costs a few hundred times a cell of
scipy's whole-map transform); past it, the whole-map transform does."""

_GATHERS_PER_MAP_CELL = 4
"""The same switch for the reach filter: gathers (distinct cells x offsets) against this many
times the map's cells, past which one whole-map dilation does."""


_CLEARANCE_MAX_OFFSETS = 225
"""Most cell offsets the clearance bound visits per sample (a radius of about 8 cells)."""


def _nearest_by_offsets(
    tops: FloatArray,
    grid: GridSpec,
    samples: FloatArray,
    cells: np.ndarray,
    thresholds: FloatArray,
    offsets: list[tuple[int, int]],
) -> float:
    """Smallest distance from ``samples`` (in ``cells``) to a square at one of the ``offsets``
    whose column is taller than the sample's threshold; inf if there is none."""
    nx, ny = grid.shape
    flat_tops = tops.ravel()
    pts = samples[:, :2]
    best = math.inf
    for dx, dy in offsets:
        ix, iy = cells[:, 0] + dx, cells[:, 1] + dy
        k = np.flatnonzero((ix >= 0) & (ix < nx) & (iy >= 0) & (iy < ny))
        k = k[flat_tops[ix[k] * ny + iy[k]] > thresholds[k] + QP_CONSTRAINT_TOL_M]
        if len(k):
            d = _square_distance(pts[k], np.column_stack([ix[k], iy[k]]), grid)
            best = min(best, float(d.min()))
    return best


def _min_clearance_windowed(
    tops: FloatArray, grid: GridSpec, samples: FloatArray, thresholds: FloatArray
) -> float:
    """Exact smallest distance from ``samples`` to the squares of columns above their threshold.

    Samples are searched in groups of nearby ones (tiles of the map, then chunks); each group
    searches a window around its bounding box that doubles until the nearest obstacle found is
    inside it, so the answer equals a search of the whole map while large maps only pay for the
    cells near the path.
    """
    if len(samples) == 0:
        return math.inf
    res = grid.resolution_m
    origin = np.asarray(grid.origin_m)
    shape = np.array(grid.shape)
    tile = np.floor((samples[:, :2] - origin) / (VERIFY_CLEARANCE_WINDOW_CELLS * res))
    _, group = np.unique(tile, axis=0, return_inverse=True)
    order = np.argsort(group.ravel(), kind="stable")
    bounds = np.flatnonzero(np.diff(group.ravel()[order])) + 1
    best = math.inf
    for members in np.split(order, bounds):
        for first in range(0, len(members), VERIFY_CLEARANCE_CHUNK):
            chunk = members[first : first + VERIFY_CLEARANCE_CHUNK]
            pts = samples[chunk, :2]
            level = thresholds[chunk]
            window_m = VERIFY_CLEARANCE_WINDOW_CELLS * res
            while True:
                lo = np.clip(np.floor((pts.min(axis=0) - window_m - origin) / res), 0, shape)
                hi = np.clip(np.floor((pts.max(axis=0) + window_m - origin) / res) + 1, 0, shape)
                i0, j0 = (int(v) for v in lo)
                i1, j1 = (int(v) for v in hi)
                found = _nearest_in_window(tops[i0:i1, j0:j1], (i0, j0), pts, level, grid)
                whole_map = i0 == 0 and j0 == 0 and i1 == shape[0] and j1 == shape[1]
                if found <= window_m or whole_map:
                    best = min(best, found)
                    break
                window_m *= 2.0
    return best


def _nearest_in_window(
    tops: FloatArray,
    offset: tuple[int, int],
    pts: FloatArray,
    level: FloatArray,
    grid: GridSpec,
) -> float:
    """Smallest point-to-square distance from ``pts`` to the window's cells taller than their level.

    The k nearest centres give a candidate distance D per point; every square closer than D has its
    centre within D + half a cell diagonal, so when no more than k centres lie that close the
    candidate is exact, and otherwise k grows.
    """
    from scipy.spatial import cKDTree

    half_diag_m = grid.resolution_m * math.sqrt(0.5)
    best = math.inf
    for value in np.unique(level):
        cells = np.argwhere(tops > value + QP_CONSTRAINT_TOL_M)
        if len(cells) == 0:
            continue
        cells = cells + np.asarray(offset)
        tree = cKDTree(grid.cell2metres(cells))
        query = pts[level == value]
        k = _NEAREST_CELLS
        while len(query):
            kk = int(min(k, len(cells)))
            _, idx = tree.query(query, k=kk)
            near = cells[np.asarray(idx).reshape(len(query), kk)]
            d = _square_distance(query[:, None, :], near, grid).min(axis=1)
            crowd = np.asarray(tree.query_ball_point(query, d + half_diag_m, return_length=True))
            exact = (crowd <= kk) | (kk == len(cells))
            best = min(best, float(d[exact].min())) if exact.any() else best
            query = query[~exact]
            k *= 4
    return best


def near_offsets(radius_m: float, resolution_m: float, max_cells: int) -> list[tuple[int, int]]:
    """Cell offsets from a point's own cell to the cells whose square can lie within the radius.

    A point anywhere in its cell is at least ``max(|d| - 1, 0)`` cells from a square ``d`` cells
    away on each axis, so offsets at least the radius away from every point of the cell never
    count and are not visited. Offsets beyond the map's size never land on it: a radius of 1e6 m
    must not mean 4e12 loops.
    """
    reach = min(math.ceil(radius_m / resolution_m) + 1, max_cells)
    out = []
    for dx in range(-reach, reach + 1):
        for dy in range(-reach, reach + 1):
            gap_m = math.hypot(max(abs(dx) - 1, 0), max(abs(dy) - 1, 0)) * resolution_m
            if gap_m < radius_m:
                out.append((dx, dy))
    return out


def verify_path(
    path: Path3D, m: ObstacleMap, vehicle: VehicleLimits, *, min_agl_m: float | None = None
) -> VerifyReport:
    """Check ``path`` against the original map ``m``; the first failure along the path is kept.

    ``min_agl_m`` (``--min-agl``; None: the vehicle's own ``min_agl_m``, or no floor beyond the
    ground clearance) is the hard floor of height above the ground beneath, at every sample of
    every flown leg.
    """
    grid = m.grid
    pts = path.points_m
    spacing_m = grid.resolution_m / VERIFY_SAMPLES_PER_CELL
    samples, leg = sample_legs(pts, spacing_m)
    # Per sample, the index + 1 in ``reasons`` of its first failure (0: none yet).
    fail_at = np.zeros(len(samples), dtype=np.int16)
    reasons: list[str] = []

    def flag(mask: np.ndarray, what: str) -> None:
        reasons.append(what)
        fail_at[mask & (fail_at == 0)] = len(reasons)

    inside = grid.contains(samples[:, :2])
    flag(~inside, "outside the map")
    ground_floor_m = max(vehicle.min_alt_m, vehicle.vertical_clearance_m)
    terrain = m.has_terrain
    # Over terrain, heights are above the ground beneath: the ground under each sample is its
    # cell's, and the ground floor holds over the highest ground within the radius (found below).
    ground_own = m.ground_at_m(samples[:, :2]) if terrain else np.zeros(len(samples))
    agl_m = samples[:, 2] - ground_own
    floor_m = vehicle.min_agl_m if min_agl_m is None else min_agl_m
    if not terrain:
        flag(
            samples[:, 2] < ground_floor_m - QP_CONSTRAINT_TOL_M,
            f"below the ground clearance {ground_floor_m:.2f} m",
        )
    if floor_m is not None:
        flag(agl_m < floor_m - QP_CONSTRAINT_TOL_M, f"below --min-agl {floor_m:g} m")
    flag(
        agl_m > vehicle.max_alt_m + QP_CONSTRAINT_TOL_M,
        f"above the ceiling {vehicle.max_alt_m:g} m" + (" above ground" if terrain else ""),
    )
    near = _near_columns(m, samples, inside, ground_own, vehicle)
    if terrain:
        flag(
            samples[:, 2] - near.ground_m < ground_floor_m - QP_CONSTRAINT_TOL_M,
            f"below the ground clearance {ground_floor_m:.2f} m above the terrain within "
            f"{vehicle.radius_m:g} m",
        )
    flag(
        near.conflict,
        f"an obstacle within {vehicle.radius_m:g} m horizontally and "
        f"{vehicle.vertical_clearance_m:g} m vertically",
    )

    slope = vehicle.max_climb_slope
    max_slope = 0.0
    if len(pts) > 1:
        horiz = np.linalg.norm(np.diff(pts[:, :2], axis=0), axis=1)
        rise = np.abs(np.diff(pts[:, 2]))
        with np.errstate(divide="ignore", invalid="ignore"):
            leg_slope = np.where(rise > QP_CONSTRAINT_TOL_M, rise / horiz, 0.0)
        max_slope = float(leg_slope.max())
        steep = leg_slope > slope + QP_CONSTRAINT_TOL_M
        flag(steep[leg], f"climb slope above {slope:.3f} m/m")

    failure = None
    bad = np.flatnonzero(fail_at)
    if len(bad):
        i = int(bad[0])
        x, y, z = (float(v) for v in samples[i])
        what = reasons[int(fail_at[i]) - 1]
        if what.startswith("climb"):
            what = f"climb slope {leg_slope[leg[i]]:.3f} m/m above {slope:.3f} m/m"
        elif what.startswith("below --min-agl"):
            what = f"{agl_m[i]:.2f} m above the ground, {what}"
        failure = VerifyFailure(int(leg[i]), (x, y, z), what)
    return VerifyReport(
        ok=failure is None,
        min_clearance_m=_min_clearance_m(m, samples, vehicle.vertical_clearance_m),
        min_height_above_obstacles_m=float(np.min(samples[:, 2] - near.top_m)),
        min_vertical_clearance_m=float(near.over_roof_m.min()),
        max_climb_slope=max_slope,
        max_alt_m=float(samples[:, 2].max()),
        samples=len(samples),
        failure=failure,
        min_height_above_ground_m=float(np.min(agl_m)),
        max_height_above_ground_m=float(np.max(agl_m)),
        min_agl_floor_m=math.nan if floor_m is None else float(floor_m),
    )


@dataclass(frozen=True)
class _NearColumns:
    """Per sample, what the columns whose square lies within the radius hold."""

    top_m: FloatArray
    """Highest obstacle top (or ground) within the radius."""
    ground_m: FloatArray
    """Highest ground within the radius (the sample's own where no cell is near)."""
    over_roof_m: FloatArray
    """Smallest height above a finite roof within the radius (inf: none)."""
    conflict: NDArray[np.bool_]
    """An obstacle within the radius and the vertical clearance."""


def _near_columns(
    m: ObstacleMap,
    samples: FloatArray,
    inside: NDArray[np.bool_],
    ground_own: FloatArray,
    vehicle: VehicleLimits,
) -> _NearColumns:
    """Visit every cell whose square is closer than the radius to each sample on the map.

    On a flat height map a sample with nothing but bare ground (top 0) in reach keeps the
    starting values (ground 0, no roof, no conflict), so only the samples that have some column
    in reach are visited.
    """
    grid = m.grid
    res = grid.resolution_m
    nx, ny = grid.shape
    origin = np.asarray(grid.origin_m)
    terrain = m.has_terrain
    below = _solid_below(m)
    # A body of zero radius still occupies its point: the squares it touches are in reach (the
    # supercover rule, as in planning), so a point vehicle cannot verify through a tower.
    reach_m = max(vehicle.radius_m - GEOMETRY_TOL_M, GEOMETRY_TOL_M)
    offsets = near_offsets(reach_m, res, max(grid.shape))
    top_near = ground_own.copy()
    ground_near = ground_own.copy()
    over_roof_m = np.full(len(samples), math.inf)
    conflict = np.zeros(len(samples), dtype=bool)
    base = np.floor((samples[:, :2] - origin) / res).astype(np.int64)
    todo = inside.copy()
    if not terrain and below is None and len(offsets) <= _PREFILTER_MAX_OFFSETS:
        todo &= _columns_in_reach(m.heightmap_m, offsets, base)
    k_all = np.flatnonzero(todo)
    pts, cell = samples[k_all], base[k_all]
    z = pts[:, 2]
    # The gap to a square along each axis, as _square_distance computes it.
    gaps = [
        {d: _axis_gap(pts[:, axis], cell[:, axis] + d, res, float(origin[axis])) for d in steps}
        for axis, steps in enumerate(({o[0] for o in offsets}, {o[1] for o in offsets}))
    ]
    flat_tops = m.heightmap_m.ravel()
    flat_ground = m.ground.ravel()
    for dx, dy in offsets:
        ix, iy = cell[:, 0] + dx, cell[:, 1] + dy
        on_map = (ix >= 0) & (ix < nx) & (iy >= 0) & (iy < ny)
        close = on_map & (np.hypot(gaps[0][dx], gaps[1][dy]) < reach_m)
        j = np.flatnonzero(close)
        if len(j) == 0:
            continue
        k = k_all[j]
        flat = ix[j] * ny + iy[j]
        tops = flat_tops[flat]
        if terrain:
            g = flat_ground[flat]
            top_near[k] = np.maximum(top_near[k], g + tops)
            ground_near[k] = np.maximum(ground_near[k], g)
        else:  # the ground is 0 everywhere: no ground to raise
            g = np.zeros(len(k))
            top_near[k] = np.maximum(top_near[k], tops)
        # Finite tops above the ground are roofs (a 2D map's walls are never flown over).
        roof = (tops > 0) & np.isfinite(tops)
        over_roof_m[k[roof]] = np.minimum(over_roof_m[k[roof]], z[j[roof]] - (g + tops)[roof])
        c = np.column_stack([ix[j], iy[j]]) if below is not None else None
        hit = _column_conflicts(m, below, c, tops, z[j] - g, vehicle.vertical_clearance_m)
        conflict[k[hit]] = True
    return _NearColumns(top_near, ground_near, over_roof_m, conflict)


_PREFILTER_MAX_OFFSETS = 121
"""Radii up to about five cells: beyond that the reach filter costs more than it saves."""


def _columns_in_reach(
    tops: FloatArray,
    offsets: list[tuple[int, int]],
    base: np.ndarray,
    whole_map: bool | None = None,
) -> NDArray[np.bool_]:
    """Per sample (by its cell), whether any column in reach has a top other than bare ground.

    A cell off the map (a sample on the far edge) always counts. Each distinct cell of the
    samples looks at its offsets (a dilation of the whole map cost a third of a second on 16M
    cells for a path over a few thousand), unless the path's cells are so many for the map's
    size that one dilation of the whole map costs less (a survey's lanes over its map;
    ``whole_map`` forces either way).
    """
    nx, ny = tops.shape
    on_map = (base[:, 0] >= 0) & (base[:, 0] < nx) & (base[:, 1] >= 0) & (base[:, 1] < ny)
    if not offsets:  # a zero radius: no column is within reach of any sample
        return np.asarray(~on_map, dtype=np.bool_)
    flat = tops.ravel()
    k = np.flatnonzero(on_map)
    unique, back = np.unique(base[k, 0] * ny + base[k, 1], return_inverse=True)
    out = np.ones(len(base), dtype=bool)
    if whole_map is None:
        whole_map = len(unique) * len(offsets) > _GATHERS_PER_MAP_CELL * flat.size
    if whole_map:
        # A long path over a small map: one dilation of the whole map costs less.
        from scipy import ndimage

        reach = max(max(abs(dx), abs(dy)) for dx, dy in offsets)
        shape = np.zeros((2 * reach + 1, 2 * reach + 1), dtype=bool)
        for dx, dy in offsets:
            shape[reach + dx, reach + dy] = True
        # The offsets are symmetric: dilating by them marks every cell with a column in reach.
        marked = ndimage.binary_dilation(tops != 0, structure=shape)
        out[on_map] = marked[base[on_map, 0], base[on_map, 1]]
        return out
    cx, cy = unique // ny, unique % ny
    near = np.zeros(len(unique), dtype=np.bool_)
    for dx, dy in offsets:
        ix, iy = cx + dx, cy + dy
        j = np.flatnonzero(~near & (ix >= 0) & (ix < nx) & (iy >= 0) & (iy < ny))
        near[j] = flat[ix[j] * ny + iy[j]] != 0
    out[k] = near[back.ravel()]
    return out


def _axis_gap(p: FloatArray, cell: np.ndarray, res: float, origin: float) -> FloatArray:
    lo = cell * res + origin
    return np.asarray(np.maximum(np.maximum(lo - p, p - (lo + res)), 0.0))
