"""The default 2D planner: global, complete, any-angle, with few waypoints.

Algorithm (chosen by measurement on the 1 km city, 1M cells; numbers in bench/RESULTS.md):

1. **Reachability first.** ``scipy.ndimage.label`` (4-connected, a few ms on 1M cells) decides
   whether the target can be reached at all. Under the supercover rule of :func:`segments_free` two
   free cells are joined by a collision-free path exactly when they are 4-connected, so a mismatch
   proves UNREACHABLE and no search runs.
2. **Coarse corridor.** The start's component is pooled into blocks of ``k`` x ``k`` cells (``k``
   chosen so the coarse grid has about ``DEFAULT_COARSE_TARGET_CELLS`` cells) and searched with
   scipy's compiled Dijkstra on a 16-connected graph. The blocks of that path, widened by
   ``DEFAULT_CORRIDOR_HALF_WIDTH_BLOCKS``, form a corridor. On large maps the corridor is refined
   by nested searches with blocks ``DEFAULT_REFINE_RATIO`` times smaller, down to
   ``DEFAULT_FINE_BLOCK_CELLS``, each inside the previous corridor, so the fine corridor's width in
   cells does not grow with the map (4 km city: blocks of 20 then 5 cells). The corridors are
   kept as their blocks (:mod:`~scoutgcs.planning.path2d.corridor`), so no step pays for the
   whole map a diagonal corridor spans.
3. **Fine search.** 16-connected Dijkstra (moves up to knight steps, each edge only when its
   centre-to-centre segment is free, so the metric is within about 3 % of Euclidean rather than the
   8 % of 8-connected grids) inside the corridor; if the corridor happens to cut the way, the
   wider corridors around it are searched, then the whole component, which keeps the planner
   complete.
4. **Any-angle refinement.** Greedy line-of-sight shortening of the cell path, then a local
   relocation of each vertex onto nearby convex obstacle-corner cells (where taut paths bend) while
   it shortens the path; both steps only accept legs that :func:`segments_free` passes.
5. **Fewest vertices.** A hop-count DP over legs that skip up to ``DEFAULT_SKIP_WINDOW`` vertices
   keeps the fewest vertices whose legs are all free (never longer, by the triangle inequality),
   then relocation runs once more.
00. **Per-map graph.** Without a clearance preference, on a map whose taut visibility graph fits
   its budget (:mod:`~scoutgcs.planning.path2d.corner_graph`: built once per map and cached, at
   the first query on small maps and at a repeated one on large maps), each leg is one compiled
   A* over that graph, reachability a lookup of the components built with it, and the stops are
   checked by the compiled endpoint rule; everything below runs only when there is no graph.
0. **Exact at once.** Without a clearance preference, on a map with few corners
   (``EXACT_DIRECT_MAX_CORNERS``), each leg is the exact shortest path straight from the compiled
   A* (no bound needed), and the steps below run only if that fails.
6. **Exact optimum.** Without a clearance preference, each leg between stops is replaced by the
   exact Euclidean shortest path (:mod:`~scoutgcs.planning.path2d.visgraph`: A* over the taut
   visibility graph of convex corners, or above ``EXACT_ASTAR_MAX_CANDIDATES`` corners the bulk
   graph of :mod:`~scoutgcs.planning.path2d.tautgraph`), with the refined grid path's length as
   the bound that limits the corners it considers and the path itself as a guide. Past the bulk
   search's work budget ``EXACT_BULK_MAX_WORK`` (long open streets of a regular city at coarse
   cells) the leg is the best path the search proved free, the tube pass's; past the memory guard
   ``EXACT_MAX_CANDIDATES`` the grid path stays. ``stats["exact"]`` is 1 only for proven optima.

Why not the alternatives: a pure-Python Theta* or A* over 1M cells takes seconds (per-node heap
work); a full-resolution compiled Dijkstra costs about 0.2 s for the search plus graph construction
and still needs the refinement; scikit-image's MCP is an 8-connected cost-distance search (a
benchmark baseline, not a runtime dependency). The corridor keeps the compiled search at tens of
milliseconds.

Clearance preference: with ``clearance_weight`` w > 0 every metre costs
``1 + w * exp(-clearance / DEFAULT_CLEARANCE_DECAY_M)`` (the paper's w2 * occupancy term, made
smooth and distance-based); shortcuts are accepted only when they do not raise that cost.
"""

from __future__ import annotations

import itertools
import math
import time

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from scoutgcs.config import (
    DEFAULT_CLEARANCE_DECAY_M,
    DEFAULT_COARSE_TARGET_CELLS,
    DEFAULT_FINE_BLOCK_CELLS,
    DEFAULT_IMPROVE_TOL_M,
    DEFAULT_REFINE_RATIO,
    DEFAULT_RELOCATE_MAX_ROUNDS,
    DEFAULT_RELOCATE_RADIUS_CELLS,
    DEFAULT_SKIP_WINDOW,
    EXACT_DIRECT_MAX_CORNERS,
    EXACT_MAX_CANDIDATES,
    GEOMETRY_EPS_CELLS,
)
from scoutgcs.deadline import check_deadline
from scoutgcs.planning.geometry import segments_free
from scoutgcs.planning.path2d.base import PlanningProblem, PlanResult, PlanStatus
from scoutgcs.planning.path2d.corner_graph import (
    corner_graph,
    graph_path,
    points_usable,
    same_component,
)
from scoutgcs.planning.path2d.corridor import Corridor, search_mask
from scoutgcs.planning.path2d.endpoints import check_endpoints
from scoutgcs.planning.path2d.kernels import sight_free
from scoutgcs.planning.path2d.visgraph import map_corners, shortest_path
from scoutgcs.trajectory import FloatArray, GridSpec, IntArray, Path2D

BoolArray = NDArray[np.bool_]


def clearance_cost_per_m(problem: PlanningProblem) -> FloatArray | None:
    """Cost of one metre in each cell for the clearance preference; None when the weight is 0."""
    weight = float(problem.clearance_weight)
    if weight <= 0.0:
        return None
    clearance = np.asarray(problem.clearance_m, dtype=np.float64)
    return np.asarray(1.0 + weight * np.exp(-clearance / DEFAULT_CLEARANCE_DECAY_M))


def corner_cells(blocked: BoolArray) -> BoolArray:
    """Free cells touching a convex corner of the blocked set diagonally (where taut paths bend)."""
    b = np.pad(np.asarray(blocked, dtype=np.bool_), 1, constant_values=False)
    free = ~b
    nx, ny = blocked.shape
    out = np.zeros((nx, ny), dtype=np.bool_)
    centre = free[1 : nx + 1, 1 : ny + 1]
    for sx in (-1, 1):
        for sy in (-1, 1):
            diag = b[1 + sx : nx + 1 + sx, 1 + sy : ny + 1 + sy]
            side_x = free[1 + sx : nx + 1 + sx, 1 : ny + 1]
            side_y = free[1 : nx + 1, 1 + sy : ny + 1 + sy]
            out |= centre & diag & side_x & side_y
    return out


class _Legs:
    """Leg checks and costs on one problem: line of sight plus the clearance-weighted cost."""

    def __init__(self, problem: PlanningProblem, cost_per_m: FloatArray | None) -> None:
        self.problem = problem
        self.cost_per_m = cost_per_m

    def free(self, a_m: FloatArray, b_m: FloatArray) -> BoolArray:
        a = np.asarray(a_m, dtype=np.float64).reshape(-1, 2)
        b = np.asarray(b_m, dtype=np.float64).reshape(-1, 2)
        a, b = np.broadcast_arrays(a, b)
        return sight_free(self.problem.blocked, self.problem.grid, a, b)

    def cost(self, a_m: FloatArray, b_m: FloatArray) -> FloatArray:
        """Cost of each leg: its length, times the mean cost per metre along it when weighted."""
        a = np.asarray(a_m, dtype=np.float64).reshape(-1, 2)
        b = np.asarray(b_m, dtype=np.float64).reshape(-1, 2)
        a, b = np.broadcast_arrays(a, b)
        length_m = np.linalg.norm(b - a, axis=1)
        if self.cost_per_m is None or len(a) == 0:
            return np.asarray(length_m)
        grid = self.problem.grid
        samples = np.maximum(2, np.ceil(length_m / grid.resolution_m).astype(np.int64) + 1)
        seg = np.repeat(np.arange(len(a)), samples)
        first = np.concatenate([[0], np.cumsum(samples)[:-1]])
        t = (np.arange(len(seg)) - first[seg]) / (samples[seg] - 1)
        pts = a[seg] + t[:, None] * (b[seg] - a[seg])
        cells = grid.metres2cell(pts)
        ix = np.clip(cells[:, 0], 0, grid.shape[0] - 1)
        iy = np.clip(cells[:, 1], 0, grid.shape[1] - 1)
        mean_cost = np.bincount(seg, weights=self.cost_per_m[ix, iy], minlength=len(a)) / samples
        return np.asarray(length_m * mean_cost)


def _coarse_factor(shape: tuple[int, int], target_cells: int) -> int:
    return max(1, math.ceil(math.sqrt(shape[0] * shape[1] / max(1, target_cells))))


def _block_factors(k: int) -> list[int]:
    """Block sizes of the nested corridor searches, coarsest first, ending near the fine size.

    Each level searches only the previous level's corridor, so the fine corridor stays about
    ``DEFAULT_FINE_BLOCK_CELLS`` blocks wide whatever the map size (the work grows with the path
    length, not with the map's area).
    """
    levels = [k]
    while levels[-1] > DEFAULT_FINE_BLOCK_CELLS:
        levels.append(max(DEFAULT_FINE_BLOCK_CELLS, math.ceil(levels[-1] / DEFAULT_REFINE_RATIO)))
    return levels


def _corridor_search(
    component: BoolArray,
    grid: GridSpec,
    start_cell: IntArray,
    target_cell: IntArray,
    cost_per_m: FloatArray | None,
    k: int,
    stats: dict[str, float],
) -> IntArray | None:
    """The cell path inside the nested corridors; None when even the coarsest one cuts the way.

    Blocks that hold a free cell need not join their free cells, so a fine corridor can cut the
    way (two in ten pairs of a 2048^2 street grid of 10-cell blocks on 5-cell streets). The
    previous, wider corridor is searched then, and coarser ones after it: each costs a small
    fraction of the whole component's search (seconds on 4M cells), which the caller is left
    with only when every corridor fails. ``stats["corridor_retries"]`` counts the wider tries.
    """
    corridors: list[Corridor] = []
    corridor: Corridor | None = Corridor(component)
    for kk in _block_factors(k):
        if corridor is None:
            break
        corridor = corridor.refine(grid, start_cell, target_cell, cost_per_m, kk)
        if corridor is not None:
            corridors.append(corridor)
    for tries, wider in enumerate(reversed(corridors)):
        if tries:
            stats["corridor_retries"] = stats.get("corridor_retries", 0.0) + 1.0
        cells = wider.search(grid, start_cell, target_cell, cost_per_m)
        if cells is not None:
            return cells
    return None


def _shorten(points_m: FloatArray, fixed: BoolArray, legs: _Legs) -> tuple[FloatArray, BoolArray]:
    """Greedy string pulling: from each kept vertex jump to the farthest one still in sight.

    Probes at doubling distances go in one vectorised call, then a bisection pins the farthest jump.
    Fixed vertices (start, via points, target) are never skipped.
    """
    n = len(points_m)
    step_cost = legs.cost(points_m[:-1], points_m[1:])
    prefix = np.concatenate([[0.0], np.cumsum(step_cost)])

    def ok(i: int, js: IntArray) -> BoolArray:
        good = legs.free(points_m[i], points_m[js])
        if legs.cost_per_m is not None:
            direct = legs.cost(points_m[i], points_m[js])
            good &= direct <= prefix[js] - prefix[i] + DEFAULT_IMPROVE_TOL_M
        return good

    fixed_idx = np.flatnonzero(fixed)
    keep = [0]
    i = 0
    while i < n - 1:
        stop = int(fixed_idx[np.searchsorted(fixed_idx, i, side="right")])
        probes: list[int] = []
        d = 2
        while i + d < stop:
            probes.append(i + d)
            d *= 2
        probes.append(stop)
        probe_arr = np.asarray(probes, dtype=np.int64)
        good = ok(i, probe_arr)
        best = i + 1
        upper = None
        if good.any():
            last = int(np.flatnonzero(good)[-1])
            best = max(best, probes[last])
            upper = probes[last + 1] if last + 1 < len(probes) else None
        else:
            upper = probes[0]
        if upper is not None:
            lo, hi = best, upper
            while hi - lo > 1:
                mid = (lo + hi) // 2
                if bool(ok(i, np.array([mid]))[0]):
                    lo = mid
                else:
                    hi = mid
            best = lo
        keep.append(best)
        i = best
    idx = np.asarray(keep, dtype=np.int64)
    return points_m[idx], fixed[idx]


def _relocate(
    points_m: FloatArray,
    fixed: BoolArray,
    legs: _Legs,
    corners: _CornersNear,
    radius_m: float,
) -> tuple[FloatArray, BoolArray]:
    """Drop vertices that are no longer needed and slide the rest onto nearby corner cells.

    A worklist revisits the neighbours of every vertex that changed; each change lowers the path
    cost by more than ``DEFAULT_IMPROVE_TOL_M``, so the loop ends.
    """
    pts = [np.asarray(p, dtype=np.float64) for p in points_m]
    fix = [bool(f) for f in fixed]
    work = list(range(1, len(pts) - 1))
    rounds = 0
    limit = DEFAULT_RELOCATE_MAX_ROUNDS * max(1, len(pts))
    while work and rounds < limit:
        rounds += 1
        i = work.pop()
        if i <= 0 or i >= len(pts) - 1 or fix[i]:
            continue
        prev, cur, nxt = pts[i - 1], pts[i], pts[i + 1]
        here = float(legs.cost(prev, cur)[0] + legs.cost(cur, nxt)[0])
        direct = float(legs.cost(prev, nxt)[0])
        if direct <= here + DEFAULT_IMPROVE_TOL_M and bool(legs.free(prev, nxt)[0]):
            del pts[i]
            del fix[i]
            work = [j - 1 if j > i else j for j in work if j != i]
            work.extend(j for j in (i - 1, i) if 0 < j < len(pts) - 1)
            continue
        cand = corners.near(cur, radius_m)
        if len(cand) == 0:
            continue
        total = legs.cost(prev, cand) + legs.cost(cand, nxt)
        better = np.flatnonzero(total < here - DEFAULT_IMPROVE_TOL_M)
        if len(better) == 0:
            continue
        better = better[np.argsort(total[better])]
        c = cand[better]
        free_in = legs.free(prev, c)
        free_out = legs.free(c, nxt)
        valid = np.flatnonzero(free_in & free_out)
        if len(valid) == 0:
            continue
        pts[i] = c[valid[0]]
        work.extend(j for j in (i - 1, i, i + 1) if 0 < j < len(pts) - 1)
    return np.asarray(pts), np.asarray(fix, dtype=np.bool_)


def _fewest_vertices(
    points_m: FloatArray, fixed: BoolArray, legs: _Legs
) -> tuple[FloatArray, BoolArray]:
    """Fewest vertices of the path (fixed ones kept) whose legs are all free: a hop-count DP.

    A leg may skip up to ``DEFAULT_SKIP_WINDOW`` vertices; every candidate leg is checked in one
    vectorised call. Dropping vertices never lengthens a polyline (triangle inequality); with a
    clearance preference a skip is taken only when it does not raise the cost. Ties in hop count
    go to the cheaper path.
    """
    n = len(points_m)
    if n <= 2:
        return points_m, fixed
    step_cost = legs.cost(points_m[:-1], points_m[1:])
    prefix = np.concatenate([[0.0], np.cumsum(step_cost)])
    fixed_idx = np.flatnonzero(fixed)
    # The next fixed vertex at or after i + 1: a leg from i may not jump past it.
    limit = fixed_idx[
        np.searchsorted(fixed_idx, np.arange(n), side="right").clip(max=len(fixed_idx) - 1)
    ]
    src_list: list[IntArray] = []
    dst_list: list[IntArray] = []
    for skip in range(2, DEFAULT_SKIP_WINDOW + 2):
        i = np.arange(n - skip)
        j = i + skip
        keep = j <= limit[i]
        src_list.append(i[keep])
        dst_list.append(j[keep])
    src = np.concatenate(src_list)
    dst = np.concatenate(dst_list)
    ok = legs.free(points_m[src], points_m[dst])
    if legs.cost_per_m is not None and len(src):
        direct = legs.cost(points_m[src], points_m[dst])
        ok &= direct <= prefix[dst] - prefix[src] + DEFAULT_IMPROVE_TOL_M
    src, dst = src[ok], dst[ok]
    leg_cost = legs.cost(points_m[src], points_m[dst]) if len(src) else np.zeros(0)
    into: list[list[tuple[int, float]]] = [[] for _ in range(n)]
    for a, b, c in zip(src.tolist(), dst.tolist(), leg_cost.tolist(), strict=True):
        into[b].append((a, c))
    hops = [0] * n
    cost = [0.0] * n
    back = [0] * n
    for b in range(1, n):
        best = (hops[b - 1] + 1, cost[b - 1] + float(step_cost[b - 1]), b - 1)
        for a, c in into[b]:
            cand = (hops[a] + 1, cost[a] + c, a)
            if cand[:2] < best[:2]:
                best = cand
        hops[b], cost[b], back[b] = best
    chain = [n - 1]
    while chain[-1] != 0:
        chain.append(back[chain[-1]])
    idx = np.asarray(chain[::-1], dtype=np.int64)
    return points_m[idx], fixed[idx]


def _dedupe(points_m: FloatArray, fixed: BoolArray) -> tuple[FloatArray, BoolArray]:
    """Merge consecutive repeated vertices (a start exactly on its cell centre, say); fixed wins."""
    pts = np.asarray(points_m, dtype=np.float64)
    repeat = np.concatenate([[False], (pts[1:] == pts[:-1]).all(axis=1)])
    group = np.cumsum(~repeat) - 1
    flags = np.zeros(int(group[-1]) + 1, dtype=np.bool_)
    np.logical_or.at(flags, group, np.asarray(fixed, dtype=np.bool_))
    return pts[~repeat], flags


class DefaultPlanner:
    """Global, complete planner on the inflated grid (see the module docstring for the method)."""

    name = "default"

    def __init__(
        self,
        coarse_target_cells: int = DEFAULT_COARSE_TARGET_CELLS,
        *,
        exact: bool = True,
        exact_max_candidates: int = EXACT_MAX_CANDIDATES,
    ) -> None:
        self.coarse_target_cells = coarse_target_cells
        self.exact = exact
        self.exact_max_candidates = exact_max_candidates

    def plan(self, problem: PlanningProblem) -> PlanResult:
        started = time.perf_counter()
        if self.exact and float(problem.clearance_weight) <= 0.0:
            fast = _graph_plan(problem, self.exact_max_candidates, self.coarse_target_cells)
            if fast is not None:
                fast.stats["time_s"] = time.perf_counter() - started
                return fast
        bad = check_endpoints(problem)
        if bad is not None:
            return bad
        grid = problem.grid
        blocked = np.asarray(problem.blocked, dtype=np.bool_)
        labels, _ = ndimage.label(~blocked)
        stops = [problem.start_m, *problem.via_m, problem.target_m]
        names = ["start", *(f"via point {i}" for i in range(len(problem.via_m))), "target"]
        stop_cells = grid.metres2cell(np.asarray(stops, dtype=np.float64))
        cost_per_m = clearance_cost_per_m(problem)
        k = _coarse_factor(grid.shape, self.coarse_target_cells)
        stats: dict[str, float] = {"coarse_factor": float(k), "fallbacks": 0.0}

        if cost_per_m is None and self.exact:
            for leg in range(len(stops) - 1):
                a_cell, b_cell = stop_cells[leg], stop_cells[leg + 1]
                if labels[a_cell[0], a_cell[1]] != labels[b_cell[0], b_cell[1]]:
                    return PlanResult(
                        PlanStatus.UNREACHABLE,
                        None,
                        f"{names[leg + 1]} {_fmt(stops[leg + 1])} m cannot be reached from "
                        f"{names[leg]} {_fmt(stops[leg])} m: no free corridor joins them",
                        stats,
                    )
            direct = _direct_exact(problem, stops, self.exact_max_candidates, stats)
            if direct is not None:
                stats["time_s"] = time.perf_counter() - started
                stats["waypoints"] = float(len(direct))
                return PlanResult(PlanStatus.REACHED, Path2D(direct), "", stats)

        pieces: list[FloatArray] = [np.asarray([stops[0]], dtype=np.float64)]
        fixed_parts: list[BoolArray] = [np.array([True])]
        for leg in range(len(stops) - 1):
            check_deadline("planning a leg")
            a_cell, b_cell = stop_cells[leg], stop_cells[leg + 1]
            label = labels[a_cell[0], a_cell[1]]
            if labels[b_cell[0], b_cell[1]] != label:
                return PlanResult(
                    PlanStatus.UNREACHABLE,
                    None,
                    f"{names[leg + 1]} {_fmt(stops[leg + 1])} m cannot be reached from "
                    f"{names[leg]} {_fmt(stops[leg])} m: no free corridor joins them",
                    stats,
                )
            component = np.asarray(labels == label, dtype=np.bool_)
            cells = None
            if k > 1:
                cells = _corridor_search(component, grid, a_cell, b_cell, cost_per_m, k, stats)
            if cells is None:
                stats["fallbacks"] += 1.0
                cells = search_mask(component, grid, a_cell, b_cell, cost_per_m)
            if cells is None:  # 4-connected cells are always joined by orthogonal moves
                return PlanResult(PlanStatus.UNREACHABLE, None, "grid search found no path", stats)
            centres = grid.cell2metres(cells)
            pieces.append(np.vstack([centres, np.asarray([stops[leg + 1]], dtype=np.float64)]))
            flags = np.zeros(len(centres) + 1, dtype=np.bool_)
            flags[-1] = True
            fixed_parts.append(flags)

        raw = np.vstack(pieces)
        raw_fixed = np.concatenate(fixed_parts)
        raw, raw_fixed = _dedupe(raw, raw_fixed)
        stats["grid_vertices"] = float(len(raw))
        legs = _Legs(problem, cost_per_m)
        pts, fixed = _shorten(raw, raw_fixed, legs)
        stats["shortened_vertices"] = float(len(pts))
        corners = _CornersNear(problem.blocked, grid)
        radius_m = DEFAULT_RELOCATE_RADIUS_CELLS * grid.resolution_m
        pts, fixed = _relocate(pts, fixed, legs, corners, radius_m)
        relocated = len(pts)
        pts, fixed = _fewest_vertices(pts, fixed, legs)
        if len(pts) < relocated:
            # Fewer vertices can open new corner moves; relocation only ever lowers the cost.
            pts, fixed = _relocate(pts, fixed, legs, corners, radius_m)
        stats["relocated_vertices"] = float(relocated)
        if cost_per_m is None and self.exact:
            pts, fixed = _exact_legs(problem, pts, fixed, self.exact_max_candidates, stats)

        # The final word is the vectorised check, which shares no code with the compiled one.
        if not bool(np.all(segments_free(problem.blocked, grid, pts[:-1], pts[1:]))):
            # Refinement only accepts checked legs, so this is a defect; the raw grid path is safe.
            pts = raw
            if not bool(np.all(segments_free(problem.blocked, grid, pts[:-1], pts[1:]))):
                return PlanResult(
                    PlanStatus.COLLIDED, Path2D(pts), "a leg crosses an inflated obstacle", stats
                )
        stats["time_s"] = time.perf_counter() - started
        stats["waypoints"] = float(len(pts))
        return PlanResult(PlanStatus.REACHED, Path2D(pts), "", stats)


class _CornersNear:
    """Corner cells (:func:`corner_cells`) near a point, from tiles extracted on first use.

    Relocation asks around the path's vertices only: tiles along the path cost far less than the
    corners of the path's whole bounding box on a large map (the whole map for a diagonal path),
    and repeated questions in the same place (the worklist revisits vertices) cost a lookup.
    """

    TILE_CELLS = 32

    def __init__(self, blocked: BoolArray, grid: GridSpec) -> None:
        self.blocked = np.asarray(blocked, dtype=np.bool_)
        self.grid = grid
        self.tiles: dict[tuple[int, int], FloatArray] = {}

    def _tile(self, tx: int, ty: int) -> FloatArray:
        found = self.tiles.get((tx, ty))
        if found is None:
            n = self.TILE_CELLS
            nx, ny = self.grid.shape
            # One cell of halo so the tile's own edge never decides a corner (inside the map;
            # the map's edge is padded as free, as corner_cells does for the whole map).
            x0, y0 = max(0, tx * n - 1), max(0, ty * n - 1)
            x1, y1 = min(nx, (tx + 1) * n + 1), min(ny, (ty + 1) * n + 1)
            cells = np.argwhere(corner_cells(self.blocked[x0:x1, y0:y1])) + np.array([x0, y0])
            own = (cells // n == np.array([tx, ty])).all(axis=1)
            found = self.grid.cell2metres(cells[own]).reshape(-1, 2)
            self.tiles[(tx, ty)] = found
        return found

    def near(self, point_m: FloatArray, radius_m: float) -> FloatArray:
        """Centres (K, 2) of the corner cells within ``radius_m`` of ``point_m``."""
        grid = self.grid
        point = np.asarray(point_m, dtype=np.float64)
        reach = radius_m / grid.resolution_m + 1.0
        rel = (point - np.asarray(grid.origin_m)) / grid.resolution_m
        n = self.TILE_CELLS
        tx0, ty0 = (max(0, math.floor(v - reach)) // n for v in rel)
        tx1 = min(grid.shape[0] - 1, math.floor(rel[0] + reach)) // n
        ty1 = min(grid.shape[1] - 1, math.floor(rel[1] + reach)) // n
        parts = [self._tile(tx, ty) for tx in range(tx0, tx1 + 1) for ty in range(ty0, ty1 + 1)]
        xy = np.concatenate(parts) if len(parts) > 1 else parts[0]
        d = xy - point
        return np.asarray(xy[d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1] <= radius_m * radius_m])


def _exact_legs(
    problem: PlanningProblem,
    points_m: FloatArray,
    fixed: BoolArray,
    max_candidates: int,
    stats: dict[str, float],
) -> tuple[FloatArray, BoolArray]:
    """Replace each leg between fixed stops by the exact shortest path (the grid path bounds it).

    A leg whose exact search gives up (too many corners in reach) keeps the refined grid path;
    ``stats["exact"]`` is 1 only when every leg is exact.
    """
    stops = np.flatnonzero(fixed)
    pieces: list[FloatArray] = [points_m[:1]]
    flags: list[BoolArray] = [np.array([True])]
    exact_all = True
    expansions = candidates = 0.0
    for a, b in itertools.pairwise(stops.tolist()):
        leg = points_m[a : b + 1]
        bound_m = float(np.linalg.norm(np.diff(leg, axis=0), axis=1).sum())
        found = shortest_path(
            problem.blocked,
            problem.grid,
            (float(leg[0, 0]), float(leg[0, 1])),
            (float(leg[-1, 0]), float(leg[-1, 1])),
            bound_m,
            max_candidates=max_candidates,
            guide_m=leg,
        )
        if found is not None and found.length_m <= bound_m:
            expansions += found.expansions
            candidates += found.candidates
            leg = found.points_m
            exact_all &= found.proven
        else:
            exact_all = False
        pieces.append(leg[1:])
        leg_flags = np.zeros(len(leg) - 1, dtype=np.bool_)
        leg_flags[-1] = True
        flags.append(leg_flags)
    stats["exact"] = 1.0 if exact_all else 0.0
    stats["exact_expansions"] = expansions
    stats["exact_candidates"] = candidates
    return np.vstack(pieces), np.concatenate(flags)


def _direct_exact(
    problem: PlanningProblem,
    stops: list[tuple[float, float]],
    max_candidates: int,
    stats: dict[str, float],
) -> FloatArray | None:
    """The exact path through the stops straight from the compiled A*, without a grid path.

    Why: the A* with the Euclidean heuristic needs no bound to be exact, and on a map with few
    corners (``EXACT_DIRECT_MAX_CORNERS``) it answers faster than the grid stages that would only
    give it one; on larger maps the bound's ellipse saves more than those stages cost. None (the
    grid stages run) when the map has more corners, or a leg finds nothing, or the path fails the
    vectorised check.
    """
    index = map_corners(problem.blocked, problem.grid)
    if len(index.corners.vertex_cells) > min(max_candidates, EXACT_DIRECT_MAX_CORNERS):
        return None
    pieces: list[FloatArray] = [np.asarray([stops[0]], dtype=np.float64)]
    expansions = candidates = 0.0
    for a, b in itertools.pairwise(stops):
        found = shortest_path(problem.blocked, problem.grid, a, b, math.inf)
        if found is None or not found.proven:
            return None
        expansions += found.expansions
        candidates += found.candidates
        pieces.append(found.points_m[1:])
    pts = np.vstack(pieces)
    if not bool(np.all(segments_free(problem.blocked, problem.grid, pts[:-1], pts[1:]))):
        return None
    stats["exact"] = 1.0
    stats["exact_expansions"] = expansions
    stats["exact_candidates"] = candidates
    stats["exact_preprocess_s"] = index.built_s
    return np.asarray(pts)


def _graph_plan(
    problem: PlanningProblem, max_candidates: int, coarse_target_cells: int
) -> PlanResult | None:
    """The exact plan from the map's taut visibility graph (:mod:`.corner_graph`), or None when
    the map has none (over budget, or not yet built) or anything needs the general stages.

    Why: on maps the graph fits, a query is one compiled call per leg and a lookup of the
    cells' free components, instead of milliseconds of labelling, arrays and checks. The stops
    are checked with the compiled form of the endpoint rule; any stop it does not pass goes
    the general way, whose checks name what is wrong. Reachability comes from the components
    built with the graph, so an unreachable stop is reported before any search.
    """
    grid = problem.grid
    check_deadline("planning a leg")
    graph, built_s = corner_graph(problem.blocked, grid)
    if graph is None or len(graph.uxy) > max_candidates:
        return None
    mask = np.ascontiguousarray(problem.blocked, dtype=np.bool_)
    stops = [problem.start_m, *problem.via_m, problem.target_m]
    res = grid.resolution_m
    ox, oy = float(grid.origin_m[0]), float(grid.origin_m[1])
    ux = np.array([(float(p[0]) - ox) / res for p in stops])
    uy = np.array([(float(p[1]) - oy) / res for p in stops])
    if not points_usable(mask, ux, uy, GEOMETRY_EPS_CELLS):
        return None
    names = ["start", *(f"via point {i}" for i in range(len(problem.via_m))), "target"]
    k = _coarse_factor(grid.shape, coarse_target_cells)
    stats: dict[str, float] = {"coarse_factor": float(k), "fallbacks": 0.0}
    for leg in range(len(stops) - 1):
        if not same_component(graph, grid, stops[leg], stops[leg + 1]):
            return PlanResult(
                PlanStatus.UNREACHABLE,
                None,
                f"{names[leg + 1]} {_fmt(stops[leg + 1])} m cannot be reached from "
                f"{names[leg]} {_fmt(stops[leg])} m: no free corridor joins them",
                stats,
            )
    pieces: list[FloatArray] = []
    expansions = 0
    for leg in range(len(stops) - 1):
        check_deadline("planning a leg")
        found = graph_path(graph, mask, grid, stops[leg], stops[leg + 1])
        if found is None:
            return None  # components said reachable: a defect, and the general stages decide
        pieces.append(found.points_m if leg == 0 else found.points_m[1:])
        expansions += found.expansions
    pts = pieces[0] if len(pieces) == 1 else np.vstack(pieces)
    stats["exact"] = 1.0
    stats["exact_expansions"] = float(expansions)
    stats["exact_candidates"] = float(len(graph.uxy))
    stats["exact_preprocess_s"] = built_s
    stats["waypoints"] = float(len(pts))
    return PlanResult(PlanStatus.REACHED, Path2D(pts), "", stats)


def _fmt(point_m: tuple[float, float]) -> str:
    return f"({float(point_m[0]):.2f}, {float(point_m[1]):.2f})"
