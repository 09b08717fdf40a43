"""Many sites in the best order: distance fields on the planner's footprint, then the order.

Each site gets one distance field: a Dijkstra over the free cells of the inflated footprint (the
same grid moves as the default planner, on a grid pooled to about ``SITES_FIELD_CELLS`` cells so
that large maps stay fast), so the costs are flown distances around obstacles, not straight
lines. The order is exact (Held-Karp dynamic programming) up to ``SITES_EXACT_MAX`` sites; beyond
that nearest neighbour, then 2-opt and Or-opt moves until none improves, restarted from
random double-bridge kicks of the best order so far (iterated local search). The flight itself is
then planned and verified through :mod:`scoutgcs.tasks.route`.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from scoutgcs.config import SITES_EXACT_MAX, SITES_FIELD_CELLS, SITES_KICKS, SITES_LOCAL_ROUNDS
from scoutgcs.errors import UnreachableError
from scoutgcs.trajectory import FloatArray, GridSpec
from scoutgcs.wording import position_text

Point = tuple[float, float]


@dataclass(frozen=True)
class DistanceTable:
    """Flown distances (metres) between the nodes: 0 = start, 1..k = sites, k + 1 = end."""

    nodes_m: FloatArray
    metres: FloatArray

    @property
    def site_count(self) -> int:
        return len(self.nodes_m) - 2


def _pooled(blocked: NDArray[np.bool_], target_cells: int) -> tuple[int, NDArray[np.bool_]]:
    """Block factor and the pooled free mask (a block is free when most of its cells are)."""
    nx, ny = blocked.shape
    k = max(1, math.ceil(math.sqrt(nx * ny / target_cells)))
    px, py = math.ceil(nx / k) * k, math.ceil(ny / k) * k
    padded = np.ones((px, py), dtype=np.float64)
    padded[:nx, :ny] = blocked
    share = padded.reshape(px // k, k, py // k, k).mean(axis=(1, 3))
    return k, share < 0.5


def distance_table(
    blocked: NDArray[np.bool_],
    grid: GridSpec,
    start_m: Point,
    sites_m: Sequence[Point],
    end_m: Point,
    *,
    target_cells: int = SITES_FIELD_CELLS,
) -> DistanceTable:
    """Flown distances between start, sites and end, one Dijkstra field per node.

    Raises UnreachableError naming the first site no free corridor joins to the start.
    """
    from scipy.sparse import csgraph

    from scoutgcs.planning.path2d.gridgraph import build_graph

    nodes = np.asarray([start_m, *sites_m, end_m], dtype=np.float64)
    k, free = _pooled(np.asarray(blocked, dtype=np.bool_), target_cells)
    cells = np.clip(grid.metres2cell(nodes) // k, 0, np.array(free.shape) - 1)
    free = free.copy()
    free[cells[:, 0], cells[:, 1]] = True  # the nodes themselves are checked free on the fine grid
    graph = build_graph(free, grid.resolution_m * k)
    ids = graph.node_of[cells[:, 0], cells[:, 1]]
    # The graph holds both directions of every move, so the directed search is exact (and
    # skips the symmetrised copy an undirected one makes).
    fields = csgraph.dijkstra(graph.matrix, directed=True, indices=ids)
    table = fields[:, ids]
    # Within a pooled cell the field is 0: fall back to the straight line there, and never use
    # less than it anywhere (a flight is never shorter than the straight line).
    straight = np.linalg.norm(nodes[:, None, :] - nodes[None, :, :], axis=2)
    table = np.maximum(table, straight)
    unreachable = np.flatnonzero(~np.isfinite(table[0]))
    if unreachable.size:
        n = int(unreachable[0])
        name = "the end" if n == len(nodes) - 1 else f"site {n}"
        x, y = nodes[n]
        raise UnreachableError(
            f"{name} {position_text(x, y)} cannot be reached from the start: no free corridor"
        )
    table = np.minimum(table, table.T)
    return DistanceTable(nodes, table)


def route_length_m(table: FloatArray, order: Sequence[int]) -> float:
    """Length of start -> sites in ``order`` (1-based site nodes) -> end."""
    path = [0, *order, len(table) - 1]
    return float(sum(table[a, b] for a, b in itertools.pairwise(path)))


def exact_order(table: FloatArray) -> list[int]:
    """Held-Karp: the shortest start -> every site once -> end, by DP over subsets."""
    k = len(table) - 2
    if k == 0:
        return []
    full = 1 << k
    inf = math.inf
    cost = np.full((full, k), inf)
    parent = np.full((full, k), -1, dtype=np.int64)
    for j in range(k):
        cost[1 << j, j] = table[0, j + 1]
    site = table[1 : k + 1, 1 : k + 1]
    for mask in range(1, full):
        row = cost[mask]
        if not np.isfinite(row).any():
            continue
        # Extend every end j in mask to every site n not in mask, vectorised over (j, n).
        outside = np.array([(mask >> n) & 1 == 0 for n in range(k)])
        if not outside.any():
            continue
        ext = row[:, None] + site
        best_j = np.argmin(ext, axis=0)
        best = ext[best_j, np.arange(k)]
        for n in np.flatnonzero(outside):
            new = mask | (1 << int(n))
            if best[n] < cost[new, n]:
                cost[new, n] = best[n]
                parent[new, n] = best_j[n]
    last = cost[full - 1] + table[1 : k + 1, k + 1]
    j = int(np.argmin(last))
    order = []
    mask = full - 1
    while j >= 0:
        order.append(j + 1)
        prev = int(parent[mask, j])
        mask &= ~(1 << j)
        j = prev
    return order[::-1]


def _nearest_neighbour(table: FloatArray) -> list[int]:
    k = len(table) - 2
    left = set(range(1, k + 1))
    order: list[int] = []
    here = 0
    while left:
        nxt = min(left, key=lambda n: (table[here, n], n))
        order.append(nxt)
        left.discard(nxt)
        here = nxt
    return order


def local_search(
    table: FloatArray, order: list[int], rounds: int = SITES_LOCAL_ROUNDS
) -> list[int]:
    """2-opt and Or-opt (moving runs of 1-3 sites, either way round) until neither improves."""
    end = len(table) - 1
    for _ in range(rounds):
        improved = False
        path = [0, *order, end]
        n = len(path)
        # 2-opt: reverse path[i..j] (interior only).
        for i in range(1, n - 2):
            a, b = path[i - 1], path[i]
            cj = np.array(path[i + 1 : n - 1])
            dj = np.array(path[i + 2 : n])
            gain = table[a, b] + table[cj, dj] - table[a, cj] - table[b, dj]
            if gain.size and gain.max() > 1e-9:
                j = i + 1 + int(np.argmax(gain))
                path[i : j + 1] = path[i : j + 1][::-1]
                improved = True
        for run in (1, 2, 3):
            i = 1
            while i + run <= len(path) - 1:
                seg = path[i : i + run]
                prev, nxt = path[i - 1], path[i + run]
                rest = path[:i] + path[i + run :]
                removed = table[prev, seg[0]] + table[seg[-1], nxt] - table[prev, nxt]
                p = np.array(rest[:-1])
                q = np.array(rest[1:])
                best_gain, best_at, best_seg = 1e-9, -1, seg
                for cand in (seg, seg[::-1]):
                    added = table[p, cand[0]] + table[cand[-1], q] - table[p, q]
                    at = int(np.argmin(added))
                    if removed - added[at] > best_gain:
                        best_gain, best_at, best_seg = removed - float(added[at]), at + 1, cand
                if best_at > 0:
                    path = rest[:best_at] + best_seg + rest[best_at:]
                    improved = True
                i += 1
        order = path[1:-1]
        if not improved:
            break
    return order


def heuristic_order(
    table: FloatArray, rng: np.random.Generator | None = None, kicks: int = SITES_KICKS
) -> list[int]:
    """Iterated local search: nearest neighbour, then :func:`local_search`; ``kicks`` times a
    double-bridge move (three random cuts, middle pieces swapped) and local search again, kept
    when shorter. Randomness only from ``rng`` (seeded by default, so results repeat)."""
    gen = rng if rng is not None else np.random.default_rng(0)
    best = local_search(table, _nearest_neighbour(table))
    best_m = route_length_m(table, best)
    k = len(best)
    if k < 8:
        return best
    for _ in range(kicks):
        a, b, c = sorted(int(v) for v in gen.choice(np.arange(1, k), size=3, replace=False))
        kicked = best[:a] + best[b:c] + best[a:b] + best[c:]
        cand = local_search(table, kicked)
        cand_m = route_length_m(table, cand)
        if cand_m < best_m - 1e-9:
            best, best_m = cand, cand_m
    return best


def best_order(table: FloatArray, rng: np.random.Generator | None = None) -> list[int]:
    """Exact up to ``SITES_EXACT_MAX`` sites, the iterated local search beyond."""
    if len(table) - 2 <= SITES_EXACT_MAX:
        return exact_order(table)
    return heuristic_order(table, rng)
