"""Exact any-angle shortest paths on blocked squares: A* over the tangent visibility graph.

The free space is the map minus the closed blocked squares (the supercover rule of
:func:`~scoutgcs.planning.geometry.segments_free`: touching a square is a collision, so a diagonal
squeeze between two squares that share only a corner is closed). A Euclidean shortest path in such
a polygonal domain is a polyline that bends only at convex obstacle vertices: grid vertices with
exactly one of their four squares blocked. Its infimum is not attained (it touches the squares), so
bends are placed ``EXACT_CORNER_OFFSET_M`` outward along the corner's diagonal; the excess over the
infimum is at most that offset times the path's total turning, far below the 0.2 % the planner
promises.

Search (ENLSVG's ideas, compiled with numba in :mod:`~scoutgcs.planning.path2d.kernels`):

* **Candidates** are the corners inside the ellipse ``|s - c| + |c - t| <= bound`` (``bound`` is
  any known path length, e.g. the grid planner's, or infinite): no shorter path uses another.
* **Taut edges only.** An edge must be tangent to the obstacle at each corner end, and at a corner
  the path must turn around that corner's square (the square on the inside of the turn); a shortest
  path has no other edges.
* **Neighbours by rings.** A corner meets its candidates ring by ring around its vertex while the
  blocked squares it passes hide their directions; once every taut direction is hidden nothing
  farther is visible, and past ``EXACT_RING_RADIUS_CELLS`` only the blocks of vertices that reach
  into a direction still in view are read (groups of 8 x 8 blocks first, so a group out of the
  ellipse or out of view costs one test). A candidate in a hidden direction needs no sight line;
  the others are walked in order and stop at the first blocked square, which grows into a blocked
  rectangle; the most recent rectangles settle later sight lines through them without a walk.
* **Partial expansion:** a node first checks the candidates whose f (via it) is at most halfway
  from the search frontier to the bound; the rest wait in the heap under their least f and are
  checked only if the frontier reaches it, which for most never happens.

A* with the Euclidean heuristic (consistent) pops every node at its exact distance, so the target
is popped at the exact length. The map's corners are found once per map and cached
(:func:`map_corners`). Above ``EXACT_ASTAR_MAX_CANDIDATES`` corners in reach the graph is built in
bulk instead (:mod:`~scoutgcs.planning.path2d.tautgraph`), after a pass over the corners near a
guide path that tightens the bound.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import time
from collections import OrderedDict
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from scoutgcs.config import (
    EXACT_ASTAR_MAX_CANDIDATES,
    EXACT_BLOCK_CELLS,
    EXACT_BULK_MAX_WORK,
    EXACT_CORNER_OFFSET_M,
    EXACT_GUIDE_TUBE_CELLS,
    EXACT_MAP_CACHE_SIZE,
    EXACT_MAX_CANDIDATES,
    EXACT_RING_RADIUS_CELLS,
    EXACT_SHADOW_SECTORS,
    EXACT_TOL_M,
    GEOMETRY_EPS_CELLS,
)
from scoutgcs.planning.geometry import segment_cells, segments_free
from scoutgcs.planning.path2d.kernels import sight_free, taut_astar, to_cell_units
from scoutgcs.planning.path2d.tautgraph import WorkBudget, WorkBudgetExceeded, taut_graph_path
from scoutgcs.trajectory import FloatArray, GridSpec, IntArray

BoolArray = NDArray[np.bool_]


@dataclass(frozen=True)
class Corners:
    """Convex corners of the blocked set: where shortest paths may bend.

    ``vertex_cells`` are the grid vertices in cell units (integers), ``towards`` the diagonal
    (+/-1, +/-1) from each vertex into its one blocked square, ``bend_m`` the bend points in metres
    (the vertex moved ``EXACT_CORNER_OFFSET_M`` away from that square, into free space).
    """

    vertex_cells: IntArray
    towards: IntArray
    bend_m: FloatArray


def convex_corners(
    blocked: BoolArray, grid: GridSpec, window: tuple[int, int, int, int] | None = None
) -> Corners:
    """Grid vertices with exactly one of their four squares blocked, optionally in a cell window.

    ``window`` = (x0, y0, x1, y1) in cells limits the vertices to ``x0 < i < x1``, ``y0 < j < y1``
    (vertices on the map edge never count: the map's outside is not an obstacle to bend around,
    and an edge vertex has at most one free square in the map, a 90 degree wedge no path bends in).
    """
    nx, ny = grid.shape
    x0, y0, x1, y1 = window if window is not None else (0, 0, nx, ny)
    x0, y0 = max(0, x0), max(0, y0)
    x1, y1 = min(nx, x1), min(ny, y1)
    sub = np.asarray(blocked[x0:x1, y0:y1], dtype=np.int8)
    if sub.shape[0] < 2 or sub.shape[1] < 2:
        empty = np.zeros((0, 2), dtype=np.int64)
        return Corners(empty, empty.copy(), np.zeros((0, 2)))
    ll, lh, hl, hh = sub[:-1, :-1], sub[:-1, 1:], sub[1:, :-1], sub[1:, 1:]
    count = ll + lh + hl + hh
    found = np.argwhere(count == 1)
    fx, fy = found[:, 0], found[:, 1]
    # The blocked square is on the high side in x when it is hl or hh, in y when lh or hh.
    sx = np.where((hl[fx, fy] + hh[fx, fy]) > 0, 1, -1)
    sy = np.where((lh[fx, fy] + hh[fx, fy]) > 0, 1, -1)
    vertex = found + np.array([x0 + 1, y0 + 1])
    towards = np.column_stack([sx, sy]).astype(np.int64)
    offset_cells = EXACT_CORNER_OFFSET_M / grid.resolution_m
    bend = np.asarray(grid.origin_m) + grid.resolution_m * (vertex - offset_cells * towards)
    return Corners(vertex.astype(np.int64), towards, np.asarray(bend, dtype=np.float64))


@dataclass(frozen=True)
class ExactResult:
    """Waypoints (start and target included) of a shortest path, its length and search counts."""

    points_m: FloatArray
    length_m: float
    expansions: int
    candidates: int
    proven: bool = True
    """False when the search ran out of its work budget and this is the best path it proved
    collision-free, not the proven shortest."""
    preprocess_s: float = 0.0
    """Time this call spent on the map's per-map index (0 when a cached one was reused)."""


@dataclass(frozen=True)
class MapCorners:
    """The per-map part of the exact search: every convex corner of one inflated grid.

    Sites, surveys and campaigns plan hundreds of legs on one map, so it is built once and reused
    (see :func:`map_corners`); ``built_s`` is what building it cost.
    """

    corners: Corners
    node_at: NDArray[np.int32]
    """Corner index at each grid vertex ((nx + 1, ny + 1), -1 where there is none)."""
    built_s: float


def vertex_index(corners: Corners, shape: tuple[int, int]) -> NDArray[np.int32]:
    """The corner index at each grid vertex, -1 elsewhere."""
    node_at = np.full((shape[0] + 1, shape[1] + 1), -1, dtype=np.int32)
    v = corners.vertex_cells
    node_at[v[:, 0], v[:, 1]] = np.arange(len(v), dtype=np.int32)
    return node_at


_MAP_CACHE: OrderedDict[tuple[object, ...], MapCorners] = OrderedDict()


def map_corners(blocked: BoolArray, grid: GridSpec) -> MapCorners:
    """The convex corners of the whole map, from a cache keyed by the grid and a hash of the
    blocked mask (a few ms on 4M cells, far below the extraction it saves); the
    ``EXACT_MAP_CACHE_SIZE`` most recently used maps are kept."""
    mask = np.ascontiguousarray(blocked, dtype=np.bool_)
    digest = hashlib.blake2b(np.packbits(mask).tobytes(), digest_size=16).digest()
    key = (grid.shape, float(grid.resolution_m), tuple(map(float, grid.origin_m)), digest)
    found = _MAP_CACHE.get(key)
    if found is not None:
        _MAP_CACHE.move_to_end(key)
        return MapCorners(found.corners, found.node_at, 0.0)
    started = time.perf_counter()
    corners = convex_corners(mask, grid)
    built = MapCorners(corners, vertex_index(corners, grid.shape), time.perf_counter() - started)
    _MAP_CACHE[key] = built
    while len(_MAP_CACHE) > EXACT_MAP_CACHE_SIZE:
        _MAP_CACHE.popitem(last=False)
    return built


def shortest_path(
    blocked: BoolArray,
    grid: GridSpec,
    start_m: tuple[float, float],
    target_m: tuple[float, float],
    bound_m: float,
    corners: Corners | None = None,
    max_candidates: int = EXACT_MAX_CANDIDATES,
    guide_m: FloatArray | None = None,
    max_work: float = EXACT_BULK_MAX_WORK,
    astar_max_candidates: int = EXACT_ASTAR_MAX_CANDIDATES,
) -> ExactResult | None:
    """The shortest collision-free polyline from start to target no longer than ``bound_m``.

    None when no such path exists within the bound, or when more than ``max_candidates`` corners
    lie inside the bound's ellipse (the caller keeps its own path then). ``corners`` may be given
    to share one extraction between legs. ``guide_m``, a known path of length at most the bound,
    lets a search over many corners first tighten the bound in a tube around it. Past
    ``max_work`` (see ``EXACT_BULK_MAX_WORK``) the result is the tube pass's path with
    ``proven=False``, or None. Up to ``astar_max_candidates`` corners in reach the compiled A*
    answers (no budget: it is exact), above it the bulk graph.
    """
    s = np.asarray(start_m, dtype=np.float64)
    t = np.asarray(target_m, dtype=np.float64)
    direct = float(np.linalg.norm(t - s))
    if bool(sight_free(blocked, grid, s[None], t[None])[0]):
        return ExactResult(np.stack([s, t]), direct, 0, 0)
    bound = float(bound_m) + EXACT_TOL_M
    preprocess_s = 0.0
    if corners is None:
        index = map_corners(blocked, grid)
        corners, node_at, preprocess_s = index.corners, index.node_at, index.built_s
    else:
        node_at = vertex_index(corners, grid.shape)
    bend = corners.bend_m
    inside = np.linalg.norm(bend - s, axis=1) + np.linalg.norm(bend - t, axis=1) <= bound
    count = int(inside.sum())
    if count > max_candidates:
        return None
    # The bulk graph's certificates take the bend point to lie in the free square opposite its
    # corner's: true while the offset is a small part of a cell (cells over 4 cm).
    if count > astar_max_candidates and 0.025 * grid.resolution_m > EXACT_CORNER_OFFSET_M:
        found = _bulk_path(blocked, grid, s, t, bound, corners, inside, guide_m, max_work)
        if found is None or preprocess_s == 0.0:
            return found
        return dataclasses.replace(found, preprocess_s=preprocess_s)
    res = grid.resolution_m
    origin = np.asarray(grid.origin_m, dtype=np.float64)
    xy = np.ascontiguousarray(np.vstack([s, t, bend[inside]]))
    # Tangency and turns are judged on the exact vertices (integers in cell units); the start and
    # target stand for themselves.
    vert = np.ascontiguousarray(
        np.vstack([(s - origin) / res, (t - origin) / res, corners.vertex_cells[inside]]),
        dtype=np.float64,
    )
    towards = np.ascontiguousarray(
        np.vstack([np.zeros((2, 2), dtype=np.int64), corners.towards[inside]])
    )
    # The blocks that hold candidates lie in their bounding box (the bound's ellipse).
    held = corners.vertex_cells[inside]
    vertex_lo = held.min(axis=0) if count else np.zeros(2, dtype=np.int64)
    vertex_hi = held.max(axis=0) if count else np.full(2, -1, dtype=np.int64)
    block_lo, block_hi = vertex_lo // EXACT_BLOCK_CELLS, vertex_hi // EXACT_BLOCK_CELLS
    local = np.full(len(corners.vertex_cells), -1, dtype=np.int64)
    local[np.flatnonzero(inside)] = np.arange(2, count + 2)
    eps_cells = EXACT_CORNER_OFFSET_M / res
    g, parent, expansions = taut_astar(
        np.ascontiguousarray(blocked, dtype=np.bool_),
        to_cell_units(grid, xy),
        xy,
        vert,
        towards,
        node_at,
        local,
        _direction_table(EXACT_RING_RADIUS_CELLS, eps_cells),
        _taut_sector_table(EXACT_SHADOW_SECTORS, eps_cells),
        *_vertex_blocks(corners.vertex_cells[inside], grid.shape),
        EXACT_BLOCK_CELLS,
        block_lo,
        block_hi,
        vertex_lo,
        vertex_hi,
        float(origin[0]),
        float(origin[1]),
        float(res),
        bound,
        EXACT_TOL_M,
        GEOMETRY_EPS_CELLS,
    )
    if not math.isfinite(float(g[1])):
        return None
    chain = [1]
    while chain[-1] != 0:
        chain.append(int(parent[chain[-1]]))
    pts = xy[np.asarray(chain[::-1], dtype=np.int64)]
    pts = drop_straight_vertices(blocked, grid, pts)
    length_m = float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())
    return ExactResult(pts, length_m, int(expansions), len(xy) - 2, preprocess_s=preprocess_s)


_TYPES = np.array([[-1, -1], [-1, 1], [1, -1], [1, 1]], dtype=np.float64)
"""Corner types as the compiled search numbers them: 2 (x > 0) + (y > 0) of the diagonal."""


def _vertex_blocks(vertex_cells: IntArray, shape: tuple[int, int]) -> tuple[IntArray, IntArray]:
    """The candidates (node ids from 2) grouped by block of ``EXACT_BLOCK_CELLS`` vertices:
    (start of each block's run, plus the end; node ids in block order)."""
    size = EXACT_BLOCK_CELLS
    n_by = (shape[1] + 1 + size - 1) // size
    n_bx = (shape[0] + 1 + size - 1) // size
    block = (vertex_cells[:, 0] // size) * n_by + vertex_cells[:, 1] // size
    order = np.argsort(block, kind="stable")
    counts = np.bincount(block, minlength=n_bx * n_by)
    start = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    return start, (order + 2).astype(np.int64)


@lru_cache(maxsize=8)
def _direction_table(radius: int, eps_cells: float) -> FloatArray:
    """(4, 2r + 1, 2r + 1): direction (radians) of each grid point at offset (dx, dy) from a
    corner's vertex, seen from the corner's bend point, per corner type."""
    span = np.arange(-radius, radius + 1, dtype=np.float64)
    dx, dy = np.meshgrid(span, span, indexing="ij")
    out = np.empty((4, len(span), len(span)))
    for kind, t in enumerate(_TYPES):
        out[kind] = np.arctan2(dy + eps_cells * t[1], dx + eps_cells * t[0])
    return out


@lru_cache(maxsize=8)
def _taut_sector_table(n_sectors: int, eps_cells: float) -> BoolArray:
    """(4, S): sectors holding a direction an edge tangent at a corner of each type may take.

    Tangency is judged on the vertices (d_x d_y q <= 0, q the type's sign product); bend points
    are at most ``2 sqrt(2) eps`` off that direction over one cell or more: the margin.
    """
    width = 2.0 * math.pi / n_sectors
    a = -math.pi + width * np.arange(n_sectors)
    b = a + width
    margin = math.asin(min(1.0, 3.0 * eps_cells)) + 1e-9
    out = np.zeros((4, n_sectors), dtype=np.bool_)
    for kind, t in enumerate(_TYPES):
        quads = [(math.pi / 2, math.pi), (-math.pi / 2, 0.0)]
        if t[0] * t[1] < 0:
            quads = [(0.0, math.pi / 2), (-math.pi, -math.pi / 2)]
        for q_lo, q_hi in quads:
            out[kind] |= (a <= q_hi + margin) & (b >= q_lo - margin)
    out[:, 0] = out[:, -1] = True  # the -pi / pi seam, where a margin wraps round
    return out


def _bulk_path(
    blocked: BoolArray,
    grid: GridSpec,
    s: FloatArray,
    t: FloatArray,
    bound: float,
    corners: Corners,
    inside: BoolArray,
    guide_m: FloatArray | None,
    max_work: float,
) -> ExactResult | None:
    """The taut-graph search over the corners ``inside``, after an optional tube pass.

    The tube pass (corners within ``EXACT_GUIDE_TUBE_CELLS`` of the guide) is cheap and its path,
    a real one, is usually within a fraction of a percent of the optimum; the ellipse of that
    length holds about half the corners of the guide's own, which the full pass then searches.
    """
    count = int(inside.sum())
    first: FloatArray | None = None
    if guide_m is not None and len(guide_m) >= 2:
        near = inside & _near_polyline(grid, corners.vertex_cells, guide_m, EXACT_GUIDE_TUBE_CELLS)
        if int(near.sum()) < count:
            tube_budget = WorkBudget(max_work)
            try:
                first = taut_graph_path(
                    blocked,
                    grid,
                    s,
                    t,
                    bound,
                    corners.vertex_cells[near],
                    corners.towards[near],
                    corners.bend_m[near],
                    tube_budget,
                )
            except WorkBudgetExceeded:
                return None  # not even the tube fits the budget: the grid path stands
            if first is not None:
                tight = float(np.linalg.norm(np.diff(first, axis=0), axis=1).sum()) + EXACT_TOL_M
                bend = corners.bend_m
                inside = inside & (
                    np.linalg.norm(bend - s, axis=1) + np.linalg.norm(bend - t, axis=1) <= tight
                )
                bound = min(bound, tight)
            # The full pass meets the same kind of streets with more corners: the tube's work
            # per corner predicts its cost (within a few % on scattered cells and street grids).
            predicted = tube_budget.spent * int(inside.sum()) / max(int(near.sum()), 1)
            if predicted > max_work:
                return _unproven(blocked, grid, first, count)
    try:
        found = taut_graph_path(
            blocked,
            grid,
            s,
            t,
            bound,
            corners.vertex_cells[inside],
            corners.towards[inside],
            corners.bend_m[inside],
            WorkBudget(max_work),
        )
    except WorkBudgetExceeded:
        return _unproven(blocked, grid, first, count)
    if found is None:
        return None
    pts = drop_straight_vertices(blocked, grid, found)
    if not bool(segments_free(blocked, grid, pts[:-1], pts[1:]).all()):
        return None  # a stencil disagreeing with segments_free: the caller keeps its path
    length_m = float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())
    return ExactResult(pts, length_m, 0, count)


def _unproven(
    blocked: BoolArray, grid: GridSpec, points_m: FloatArray | None, candidates: int
) -> ExactResult | None:
    """The tube pass's path as a result that is collision-free but not proven shortest."""
    if points_m is None:
        return None
    pts = drop_straight_vertices(blocked, grid, points_m)
    if not bool(segments_free(blocked, grid, pts[:-1], pts[1:]).all()):
        return None
    length_m = float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())
    return ExactResult(pts, length_m, 0, candidates, proven=False)


def _near_polyline(
    grid: GridSpec, vertex_cells: IntArray, points_m: FloatArray, width_cells: int
) -> BoolArray:
    """Vertices within about ``width_cells`` (L-infinity) of the cells a polyline touches."""
    cells = segment_cells(grid, points_m[:-1], points_m[1:])
    if len(cells) == 0:
        return np.zeros(len(vertex_cells), dtype=np.bool_)
    pad = width_cells + 1
    lo = cells.min(axis=0) - pad
    hi = cells.max(axis=0) + pad + 1
    mask = np.zeros(tuple(int(v) for v in hi - lo), dtype=np.bool_)
    mask[cells[:, 0] - lo[0], cells[:, 1] - lo[1]] = True
    mask = ndimage.maximum_filter(mask, size=2 * width_cells + 2)
    rel = vertex_cells - lo
    ok = (rel >= 0).all(axis=1) & (rel < np.asarray(mask.shape)).all(axis=1)
    out = np.zeros(len(vertex_cells), dtype=np.bool_)
    out[ok] = mask[rel[ok, 0], rel[ok, 1]]
    return out


def drop_straight_vertices(blocked: BoolArray, grid: GridSpec, points_m: FloatArray) -> FloatArray:
    """Remove interior vertices whose neighbours see each other without a longer path.

    On a shortest path that only happens where the path runs straight through a corner, so the
    length stays the same and the waypoint count drops to the fewest for that length.
    """
    pts = [np.asarray(p, dtype=np.float64) for p in points_m]
    i = 1
    while i < len(pts) - 1:
        a, b, c = pts[i - 1], pts[i], pts[i + 1]
        via = float(np.linalg.norm(b - a) + np.linalg.norm(c - b))
        if float(np.linalg.norm(c - a)) <= via + EXACT_TOL_M and bool(
            sight_free(blocked, grid, a[None], c[None])[0]
        ):
            del pts[i]
            i = max(1, i - 1)
        else:
            i += 1
    return np.asarray(pts)


def _ellipse_window(
    grid: GridSpec, s: FloatArray, t: FloatArray, bound_m: float
) -> tuple[int, int, int, int]:
    """Cells of the bounding box of the ellipse |p - s| + |p - t| <= bound (plus one cell)."""
    centre = 0.5 * (s + t)
    half = 0.5 * bound_m
    lo = (centre - half - np.asarray(grid.origin_m)) / grid.resolution_m
    hi = (centre + half - np.asarray(grid.origin_m)) / grid.resolution_m
    return (
        math.floor(lo[0]) - 1,
        math.floor(lo[1]) - 1,
        math.ceil(hi[0]) + 2,
        math.ceil(hi[1]) + 2,
    )
