"""The any-angle reference length the benchmark compares planners with (slow; not a planner).

What it computes: the shortest path over a visibility graph whose vertices are the start, the target
and every convex obstacle-corner cell centre (see
:func:`~scoutgcs.planning.path2d.default.corner_cells`), whose edges are the pairs that
:func:`segments_free` passes. Taut paths among cell obstacles bend only at such corners, so this is
the any-angle optimum up to cell-centre placement of the bends.

Two prunings keep it tractable on 1M-cell maps, both stated so the figure can be judged:

* only corners whose 16-connected distances from the start and to the target add up to at most
  ``REFERENCE_REGION_FACTOR`` x an upper bound (the default planner's length) are kept; 16-connected
  distances exceed Euclidean ones by at most ~3 %, so corners of any shorter path stay in;
* an edge is kept only if it is tangent to the obstacle at each corner end (a shortest path never
  bends around a corner it does not wrap), and only if a lower bound through it is below the bound.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage, sparse
from scipy.sparse import csgraph

from scoutgcs.config import REFERENCE_EDGE_BATCH, REFERENCE_REGION_FACTOR
from scoutgcs.planning.geometry import segments_free
from scoutgcs.planning.path2d.base import PlanningProblem
from scoutgcs.planning.path2d.default import DefaultPlanner, corner_cells
from scoutgcs.planning.path2d.gridgraph import build_graph
from scoutgcs.trajectory import FloatArray, IntArray


def _corner_directions(blocked: np.ndarray, cells: IntArray) -> np.ndarray:
    """(M, 4) flags: which of the diagonals (+,+), (+,-), (-,+), (-,-) holds the wrapped corner."""
    b = np.pad(np.asarray(blocked, dtype=np.bool_), 1, constant_values=False)
    cx, cy = cells[:, 0] + 1, cells[:, 1] + 1
    out = np.zeros((len(cells), 4), dtype=np.bool_)
    for j, (sx, sy) in enumerate(((1, 1), (1, -1), (-1, 1), (-1, -1))):
        out[:, j] = b[cx + sx, cy + sy] & ~b[cx + sx, cy] & ~b[cx, cy + sy]
    return out


def _tangent(dirs: np.ndarray, d: FloatArray) -> np.ndarray:
    """True where a line of direction ``d`` (K, 2) is tangent to one of its corners ``dirs``."""
    signs = np.array([1.0, -1.0, -1.0, 1.0])  # sx * sy for the four diagonals
    along = (d[:, 0] * d[:, 1])[:, None] * signs[None, :] <= 0.0
    return np.asarray((dirs & along).any(axis=1))


def any_angle_reference_length(
    problem: PlanningProblem, upper_bound_m: float | None = None, max_corners: int | None = None
) -> float:
    """Length in metres of the reference path from start to target (``inf`` if unreachable).

    ``upper_bound_m`` defaults to the default planner's length. Via points are ignored. With
    ``max_corners``, returns NaN instead of building a graph on more corners than that (maps of
    scattered cells have a corner at nearly every cell, and the all-pairs check is quadratic).
    """
    grid = problem.grid
    res = grid.resolution_m
    blocked = np.asarray(problem.blocked, dtype=np.bool_)
    start = np.asarray(problem.start_m, dtype=np.float64)
    target = np.asarray(problem.target_m, dtype=np.float64)
    if upper_bound_m is None:
        plain = PlanningProblem(
            grid, blocked, problem.clearance_m, problem.start_m, problem.target_m
        )
        result = DefaultPlanner().plan(plain)
        if result.path is None or not result.status:
            return math.inf
        upper_bound_m = result.path.length_m
    if bool(segments_free(blocked, grid, start[None], target[None])[0]):
        return float(np.linalg.norm(target - start))

    labels, _ = ndimage.label(~blocked)
    ends = grid.metres2cell(np.stack([start, target]))
    component = labels == labels[ends[0, 0], ends[0, 1]]
    graph = build_graph(component, res, "16")
    sources = [
        int(graph.node_of[ends[0, 0], ends[0, 1]]),
        int(graph.node_of[ends[1, 0], ends[1, 1]]),
    ]
    dist = csgraph.dijkstra(graph.matrix, directed=True, indices=sources)
    from_start = np.full(blocked.shape, np.inf)
    to_target = np.full(blocked.shape, np.inf)
    from_start[component] = dist[0][graph.node_of[component]]
    to_target[component] = dist[1][graph.node_of[component]]
    slack_m = 2.0 * res * math.sqrt(2.0)
    region = from_start + to_target <= REFERENCE_REGION_FACTOR * upper_bound_m + slack_m
    cells = np.argwhere(corner_cells(blocked) & region & component)
    if max_corners is not None and len(cells) > max_corners:
        return math.nan
    dirs = _corner_directions(blocked, cells)

    xy = np.vstack([start, target, grid.cell2metres(cells)])
    # Lower bounds on the distance from the start / to the target, for pruning edges.
    lo_s = np.concatenate(
        [[0.0, np.inf], from_start[cells[:, 0], cells[:, 1]] / REFERENCE_REGION_FACTOR - slack_m]
    )
    lo_t = np.concatenate(
        [[np.inf, 0.0], to_target[cells[:, 0], cells[:, 1]] / REFERENCE_REGION_FACTOR - slack_m]
    )
    lo_s = np.maximum(lo_s, np.linalg.norm(xy - start, axis=1))
    lo_t = np.maximum(lo_t, np.linalg.norm(xy - target, axis=1))
    all_dirs = np.vstack([np.ones((2, 4), dtype=np.bool_), dirs])
    n = len(xy)
    rows: list[IntArray] = []
    cols: list[IntArray] = []
    weights: list[FloatArray] = []
    for i in range(n - 1):
        j = np.arange(i + 1, n)
        d = xy[j] - xy[i]
        length = np.linalg.norm(d, axis=1)
        keep = _tangent(np.broadcast_to(all_dirs[i], (len(j), 4)), d) & _tangent(all_dirs[j], d)
        bound = np.minimum(lo_s[i] + lo_t[j], lo_s[j] + lo_t[i]) + length
        keep &= bound <= upper_bound_m + 1e-9
        j, length = j[keep], length[keep]
        for lo in range(0, len(j), REFERENCE_EDGE_BATCH):
            jj = j[lo : lo + REFERENCE_EDGE_BATCH]
            ok = segments_free(blocked, grid, np.broadcast_to(xy[i], (len(jj), 2)), xy[jj])
            rows.append(np.full(int(ok.sum()), i))
            cols.append(jj[ok])
            weights.append(length[lo : lo + REFERENCE_EDGE_BATCH][ok])
    if not rows:
        return math.inf
    matrix = sparse.coo_matrix(
        (np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n)
    ).tocsr()
    best = csgraph.dijkstra(matrix, directed=False, indices=0)
    return float(best[1])
