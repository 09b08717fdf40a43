"""A slow, simple, obviously correct Euclidean shortest-path solver on blocked squares (tests only).

It shares nothing with the planner but the obstacle model: the free space is the map minus the
CLOSED blocked squares. Candidate bends are ALL convex corners (grid vertices with exactly one of
their four squares blocked), nudged ``NUDGE_CELLS`` diagonally into free space so that the
supercover rule (touching is a collision) holds strictly; the visibility graph over them, the start
and the target has every pair whose segment misses every closed blocked square, tested square by
square with exact slab clipping; Dijkstra on it gives the length. The nudge is so small that the
answer is the infimum to float noise.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import sparse
from scipy.sparse import csgraph

NUDGE_CELLS = 1e-7


def convex_corner_points(blocked: np.ndarray) -> np.ndarray:
    """Every interior grid vertex with exactly one blocked square of four, nudged off it."""
    nx, ny = blocked.shape
    points = []
    for i in range(1, nx):
        for j in range(1, ny):
            around = {
                (-1, -1): blocked[i - 1, j - 1],
                (-1, 1): blocked[i - 1, j],
                (1, -1): blocked[i, j - 1],
                (1, 1): blocked[i, j],
            }
            hits = [d for d, b in around.items() if b]
            if len(hits) == 1:
                sx, sy = hits[0]
                points.append((i - NUDGE_CELLS * sx, j - NUDGE_CELLS * sy))
    return np.asarray(points, dtype=np.float64).reshape(-1, 2)


def segment_touches_square(a: np.ndarray, b: np.ndarray, lo: np.ndarray) -> np.ndarray:
    """For squares with lower corners ``lo`` (K, 2): True where segment a-b meets the closed one."""
    d = b - a
    t0 = np.zeros(len(lo))
    t1 = np.ones(len(lo))
    hit = np.ones(len(lo), dtype=bool)
    for axis in range(2):
        low, high = lo[:, axis], lo[:, axis] + 1.0
        if d[axis] == 0.0:
            hit &= (a[axis] >= low) & (a[axis] <= high)
            continue
        ta = (low - a[axis]) / d[axis]
        tb = (high - a[axis]) / d[axis]
        t0 = np.maximum(t0, np.minimum(ta, tb))
        t1 = np.minimum(t1, np.maximum(ta, tb))
    return hit & (t0 <= t1)


def oracle_length_cells(
    blocked: np.ndarray,
    start: tuple[float, float],
    target: tuple[float, float],
    bound_cells: float = math.inf,
) -> float:
    """Shortest path length in cell units (``inf`` if none); the map is [0, nx] x [0, ny].

    With ``bound_cells`` (the length of some known path at least as long as the shortest), only
    what a path of that length can reach is looked at: corners ``c`` with ``|s c| + |c t|`` within
    the bound (a path bending at ``c`` is at least that long), and blocked squares meeting the
    disc of radius bound / 2 about the midpoint, which holds every such path. With a bound at or
    above the shortest length the answer is the same (below it, never shorter); the work shrinks
    from the whole map to the ellipse, so large maps stay cheap.
    """
    squares = np.argwhere(blocked).astype(np.float64)
    ends = np.asarray([start, target], dtype=np.float64)
    corners = convex_corner_points(blocked)
    if math.isfinite(bound_cells):
        reach = bound_cells * (1.0 + 1e-9) + 1e-6
        via = np.linalg.norm(corners - ends[0], axis=1) + np.linalg.norm(corners - ends[1], axis=1)
        corners = corners[via <= reach]
        centre = ends.mean(axis=0)
        near = (squares + 1.0 >= centre - reach / 2) & (squares <= centre + reach / 2)
        squares = squares[near.all(axis=1)]
    nodes = np.vstack([ends, corners])
    n = len(nodes)
    rows, cols, lengths = [], [], []
    for i in range(n):
        for j in range(i + 1, n):
            if len(squares) and segment_touches_square(nodes[i], nodes[j], squares).any():
                continue
            rows.append(i)
            cols.append(j)
            lengths.append(math.dist(nodes[i], nodes[j]))
    # A sparse matrix keeps explicit zero-length edges (coincident start and target) as edges.
    graph = sparse.csr_matrix((lengths, (rows, cols)), shape=(n, n))
    dist = csgraph.dijkstra(graph, directed=False, indices=0)
    return float(dist[1])
