"""The final check of a flown 3D path against the ORIGINAL map (not the planner's inflated grid).

The vehicle flies straight legs between waypoints with altitude linear along each leg. The legs are
sampled at ``VERIFY_SAMPLES_PER_CELL`` points per cell; at each sample, every cell whose square lies
closer than the vehicle radius must be clear vertically by the vertical clearance: in a 3D occupancy
grid no occupied (or unknown) voxel within that band, in a height map the top below
``z - vertical_clearance``; a 2D map's obstacles are walls of unbounded height. Climb slope,
ceiling, ground clearance and map bounds are checked too. The result is a value; the pipeline
raises.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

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
    """Lowest height of the flown legs above the ground beneath (the DTM over terrain)."""
    max_height_above_ground_m: float = math.nan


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
    cells: np.ndarray,
    z_m: FloatArray,
    vertical_clearance_m: float,
) -> np.ndarray:
    """True where a column holds obstacle within ``vertical_clearance_m`` of altitude z."""
    ix, iy = cells[:, 0], cells[:, 1]
    if below is not None and m.z_resolution_m:
        zr = float(m.z_resolution_m)
        nz = below.shape[2] - 1
        # Voxel k spans [k*zr, (k+1)*zr]; it conflicts when it overlaps (z - vc, z + vc).
        lo = np.clip(np.floor((z_m - vertical_clearance_m) / zr + 1e-12), 0, nz).astype(np.int64)
        hi = np.clip(np.ceil((z_m + vertical_clearance_m) / zr - 1e-12), 0, nz).astype(np.int64)
        hits = below[ix, iy, hi] - below[ix, iy, lo] > 0
        return np.asarray(hits | (m.heightmap_m[ix, iy] == np.inf))
    tops = m.heightmap_m[ix, iy]
    return np.asarray((tops > 0) & (tops > z_m - vertical_clearance_m + QP_CONSTRAINT_TOL_M))


def _min_clearance_m(m: ObstacleMap, samples: FloatArray, vertical_clearance_m: float) -> float:
    """Horizontal distance to the nearest column not cleared vertically (height-map reading).

    Consecutive samples are taken in chunks; each chunk searches a window around its bounding box
    that doubles until the nearest obstacle found is inside it, so the answer equals a search of
    the whole map while large maps only pay for the cells near the path.
    """
    tops = m.heightmap_m
    if not np.any(tops > 0):
        return math.inf
    if m.has_terrain:
        # Obstacles stand on the ground: compare their absolute tops with the path's altitude.
        tops = np.where(tops > 0, tops + m.ground, -np.inf)
    thresholds = samples[:, 2] - vertical_clearance_m
    levels = np.unique(thresholds)
    if len(levels) > VERIFY_CLEARANCE_GROUPS:
        # Too many distinct altitudes: round each threshold down to a group edge. A lower threshold
        # counts more columns as obstacles, so the reported clearance can only be smaller.
        edges = np.quantile(levels, np.linspace(0.0, 1.0, VERIFY_CLEARANCE_GROUPS))
        thresholds = edges[np.searchsorted(edges, thresholds, side="right") - 1]
    grid = m.grid
    res = grid.resolution_m
    origin = np.asarray(grid.origin_m)
    shape = np.array(grid.shape)
    best = math.inf
    for first in range(0, len(samples), VERIFY_CLEARANCE_CHUNK):
        pts = samples[first : first + VERIFY_CLEARANCE_CHUNK, :2]
        level = thresholds[first : first + VERIFY_CLEARANCE_CHUNK]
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


def verify_path(path: Path3D, m: ObstacleMap, vehicle: VehicleLimits) -> VerifyReport:
    """Check ``path`` against the original map ``m``; the first failure along the path is kept."""
    grid = m.grid
    pts = path.points_m
    spacing_m = grid.resolution_m / VERIFY_SAMPLES_PER_CELL
    samples, leg = sample_legs(pts, spacing_m)
    fail_at = np.full(len(samples), "", dtype=object)

    def flag(mask: np.ndarray, what: str) -> None:
        fresh = mask & (fail_at == "")
        fail_at[fresh] = what

    inside = grid.contains(samples[:, :2])
    flag(~inside, "outside the map")
    ground_floor_m = max(vehicle.min_alt_m, vehicle.vertical_clearance_m)
    terrain = m.has_terrain
    ground = m.ground
    # Over terrain, heights are above the ground beneath: the ground under each sample is its
    # cell's, and the ground floor holds over the highest ground within the radius (found below).
    ground_own = m.ground_at_m(samples[:, :2]) if terrain else np.zeros(len(samples))
    ground_near = ground_own.copy()
    if not terrain:
        flag(
            samples[:, 2] < ground_floor_m - QP_CONSTRAINT_TOL_M,
            f"below the ground clearance {ground_floor_m:.2f} m",
        )
    flag(
        samples[:, 2] - ground_own > vehicle.max_alt_m + QP_CONSTRAINT_TOL_M,
        f"above the ceiling {vehicle.max_alt_m:g} m" + (" above ground" if terrain else ""),
    )

    # Every cell whose square is closer than the radius, around each sample.
    res = grid.resolution_m
    reach = math.ceil(vehicle.radius_m / res) + 1
    base = np.floor((samples[:, :2] - np.asarray(grid.origin_m)) / res).astype(np.int64)
    below = _solid_below(m)
    top_near = ground_own.copy()
    over_roof_m = np.full(len(samples), math.inf)
    conflict = np.zeros(len(samples), dtype=bool)
    for dx in range(-reach, reach + 1):
        for dy in range(-reach, reach + 1):
            cells = base + np.array([dx, dy])
            valid = inside & np.all((cells >= 0) & (cells < np.array(grid.shape)), axis=1)
            if not valid.any():
                continue
            k = np.nonzero(valid)[0]
            d = _square_distance(samples[k, :2], cells[k], grid)
            near = d < vehicle.radius_m - GEOMETRY_TOL_M
            k, c = k[near], cells[k][near]
            if len(k) == 0:
                continue
            g = ground[c[:, 0], c[:, 1]]
            tops = m.heightmap_m[c[:, 0], c[:, 1]]
            top_near[k] = np.maximum(top_near[k], g + tops)
            ground_near[k] = np.maximum(ground_near[k], g)
            # Finite tops above the ground are roofs (a 2D map's walls are never flown over).
            roof = (tops > 0) & np.isfinite(tops)
            over_roof_m[k[roof]] = np.minimum(
                over_roof_m[k[roof]], samples[k[roof], 2] - (g + tops)[roof]
            )
            hit = _column_conflicts(m, below, c, samples[k, 2] - g, vehicle.vertical_clearance_m)
            conflict[k[hit]] = True
    if terrain:
        flag(
            samples[:, 2] - ground_near < ground_floor_m - QP_CONSTRAINT_TOL_M,
            f"below the ground clearance {ground_floor_m:.2f} m above the terrain within "
            f"{vehicle.radius_m:g} m",
        )
    flag(
        conflict,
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
        flag(steep[leg] & (fail_at == ""), f"climb slope above {slope:.3f} m/m")

    failure = None
    bad = np.nonzero(fail_at != "")[0]
    if len(bad):
        i = int(bad[0])
        x, y, z = (float(v) for v in samples[i])
        what = str(fail_at[i])
        if what.startswith("climb"):
            what = f"climb slope {leg_slope[leg[i]]:.3f} m/m above {slope:.3f} m/m"
        failure = VerifyFailure(int(leg[i]), (x, y, z), what)
    return VerifyReport(
        ok=failure is None,
        min_clearance_m=_min_clearance_m(m, samples, vehicle.vertical_clearance_m),
        min_height_above_obstacles_m=float(np.min(samples[:, 2] - top_near)),
        min_vertical_clearance_m=float(over_roof_m.min()),
        max_climb_slope=max_slope,
        max_alt_m=float(samples[:, 2].max()),
        samples=len(samples),
        failure=failure,
        min_height_above_ground_m=float(np.min(samples[:, 2] - ground_own)),
        max_height_above_ground_m=float(np.max(samples[:, 2] - ground_own)),
    )
