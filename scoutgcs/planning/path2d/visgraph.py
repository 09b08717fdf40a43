"""Exact any-angle shortest paths on blocked squares: A* over the tangent visibility graph.

The free space is the map minus the closed blocked squares (the supercover rule of
:func:`~scoutgcs.planning.geometry.segments_free`: touching a square is a collision, so a diagonal
squeeze between two squares that share only a corner is closed). A Euclidean shortest path in such
a polygonal domain is a polyline that bends only at convex obstacle vertices: grid vertices with
exactly one of their four squares blocked. Its infimum is not attained (it touches the squares), so
bends are placed ``EXACT_CORNER_OFFSET_M`` outward along the corner's diagonal; the excess over the
infimum is at most that offset times the path's total turning, far below the 0.2 % the planner
promises.

Search (ENLSVG's ideas, vectorised with numpy rather than a per-node heap):

* **Candidates** are the corners inside the ellipse ``|s - c| + |c - t| <= bound`` (``bound`` is
  any known path length, e.g. the grid planner's): no shorter path can use another corner.
* **Taut edges only.** An edge must be tangent to the obstacle at each corner end, and at a corner
  the path must turn around that corner's square (the square on the inside of the turn); a shortest
  path has no other edges.
* **Sight lines in batches**, only to the candidates an expansion would improve, marched outwards
  piece by piece so a blocked line costs the distance to its first obstacle (:func:`sight_lines`).
  Partial expansion: a node first checks the candidates whose f (via it) is at most halfway from
  the search frontier to the bound; the rest wait under a key (their least f) in the open set and
  are checked only if the frontier reaches it, which for most never happens. (Checking lazily,
  when a node is popped, was measured slower on dense maps: most optimistic parents fail and each
  failure re-derives a parent.)

A* with the Euclidean heuristic (consistent) pops every node at its exact distance, so the target
is popped at the exact length. The open set is a masked ``argmin`` over the candidate arrays,
which for a few thousand candidates beats a Python heap fed thousands of pushes per expansion.

Each expansion still costs work in proportion to the candidates, so the whole search grows as
their square. Above ``EXACT_ASTAR_MAX_CANDIDATES`` corners in reach the graph is built in bulk
instead (:mod:`~scoutgcs.planning.path2d.tautgraph`, work per corner set by its neighbourhood),
after a pass over the corners near a guide path that tightens the bound.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from scoutgcs.config import (
    EXACT_ASTAR_MAX_CANDIDATES,
    EXACT_BULK_MAX_WORK,
    EXACT_CORNER_OFFSET_M,
    EXACT_GUIDE_TUBE_CELLS,
    EXACT_MAX_CANDIDATES,
    EXACT_TOL_M,
)
from scoutgcs.planning.geometry import segment_cells, segments_free
from scoutgcs.planning.path2d.sight import sight_lines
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
) -> ExactResult | None:
    """The shortest collision-free polyline from start to target no longer than ``bound_m``.

    None when no such path exists within the bound, or when more than ``max_candidates`` corners
    lie inside the bound's ellipse (the caller keeps its own path then). ``corners`` may be given
    to share one extraction between legs. ``guide_m``, a known path of length at most the bound,
    lets a search over many corners first tighten the bound in a tube around it. Past
    ``max_work`` (see ``EXACT_BULK_MAX_WORK``) the result is the tube pass's path with
    ``proven=False``, or None.
    """
    s = np.asarray(start_m, dtype=np.float64)
    t = np.asarray(target_m, dtype=np.float64)
    direct = float(np.linalg.norm(t - s))
    if bool(segments_free(blocked, grid, s[None], t[None])[0]):
        return ExactResult(np.stack([s, t]), direct, 0, 0)
    bound = float(bound_m) + EXACT_TOL_M
    if corners is None:
        corners = convex_corners(blocked, grid, _ellipse_window(grid, s, t, bound))
    bend = corners.bend_m
    inside = np.linalg.norm(bend - s, axis=1) + np.linalg.norm(bend - t, axis=1) <= bound
    count = int(inside.sum())
    if count > max_candidates:
        return None
    # The bulk graph's certificates take the bend point to lie in the free square opposite its
    # corner's: true while the offset is a small part of a cell (cells over 4 cm).
    if count > EXACT_ASTAR_MAX_CANDIDATES and 0.025 * grid.resolution_m > EXACT_CORNER_OFFSET_M:
        return _bulk_path(blocked, grid, s, t, bound, corners, inside, guide_m, max_work)
    res = grid.resolution_m
    origin = np.asarray(grid.origin_m, dtype=np.float64)
    xy = np.vstack([s, t, bend[inside]])
    # Tangency and turns are judged on the exact vertices (integers in cell units); the start and
    # target stand for themselves.
    vert = np.vstack([(s - origin) / res, (t - origin) / res, corners.vertex_cells[inside]])
    towards = np.vstack([np.zeros((2, 2), dtype=np.int64), corners.towards[inside]])
    q_sign = towards[:, 0] * towards[:, 1]
    n = len(xy)
    h = np.linalg.norm(xy - t, axis=1)
    g = np.full(n, np.inf)
    parent = np.full(n, -1, dtype=np.int64)
    closed = np.zeros(n, dtype=np.bool_)
    g[0] = 0.0
    is_corner = np.ones(n, dtype=np.bool_)
    is_corner[:2] = False
    expansions = 0
    # Partial expansion: a closed node relaxes its candidates in batches of rising f, the rest
    # wait under the key ``resume[u]`` (their smallest f) until the search frontier reaches it.
    resume = np.full(n, np.inf)
    waiting: dict[int, tuple[IntArray, FloatArray]] = {}

    def relax(u: int, idx: IntArray, frontier: float) -> None:
        """Check sight lines from ``u`` to the waiting candidates ``idx`` with f up to halfway
        between the frontier and the bound; keep the rest waiting."""
        limit = min(bound, float(g[1]) + EXACT_TOL_M)  # nothing longer than a known path helps
        new_g = g[u] + np.linalg.norm(xy[idx] - xy[u], axis=1)
        f_via = new_g + h[idx]
        keep = ~closed[idx] & (new_g < g[idx] - EXACT_TOL_M) & (f_via <= limit)
        idx, new_g, f_via = idx[keep], new_g[keep], f_via[keep]
        now = f_via <= frontier + 0.5 * (limit - frontier) + EXACT_TOL_M
        if (~now).any():
            waiting[u] = (idx[~now], f_via[~now])
            resume[u] = float(f_via[~now].min())
        else:
            waiting.pop(u, None)
            resume[u] = np.inf
        idx, new_g = idx[now], new_g[now]
        if len(idx) == 0:
            return
        seen = sight_lines(blocked, grid, xy[u], xy[idx])
        g[idx[seen]] = new_g[seen]
        parent[idx[seen]] = u

    while True:
        f = np.where(closed, np.inf, g + h)
        u = int(np.argmin(f))
        r = int(np.argmin(resume))
        if resume[r] < f[u]:
            relax(r, waiting[r][0], float(resume[r]))
            continue
        if not math.isfinite(float(f[u])) or f[u] > bound:
            return None
        closed[u] = True
        expansions += 1
        if u == 1:
            break
        d_vec = vert - vert[u]
        ok = ~closed.copy()
        # Tangent at the far corner: the line does not enter its square there.
        ok &= ~is_corner | (q_sign * d_vec[:, 0] * d_vec[:, 1] <= 0)
        if is_corner[u]:
            # Tangent here too, and turning around this corner's square (square inside the turn).
            ok &= q_sign[u] * d_vec[:, 0] * d_vec[:, 1] <= 0
            a = vert[u] - vert[parent[u]]
            turn = a[0] * d_vec[:, 1] - a[1] * d_vec[:, 0]
            side = a[0] * towards[u, 1] - a[1] * towards[u, 0]
            ok &= turn * side >= 0
        relax(u, np.flatnonzero(ok), float(f[u]))

    chain = [1]
    while chain[-1] != 0:
        chain.append(int(parent[chain[-1]]))
    pts = xy[np.asarray(chain[::-1], dtype=np.int64)]
    pts = drop_straight_vertices(blocked, grid, pts)
    length_m = float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())
    return ExactResult(pts, length_m, expansions, n - 2)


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
            segments_free(blocked, grid, a[None], c[None])[0]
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
