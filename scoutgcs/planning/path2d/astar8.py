"""8-connected grid A*: the textbook baseline the default planner is measured against.

Moves join cell centres; a diagonal move needs both side cells free (the segment through a shared
corner touches all four cells), so every returned leg is collision-free. The path is left as the raw
cell chain, start and target exact, with no shortening: it shows what a plain grid search gives.
Pure Python (one heap operation per cell), so it is only meant for benchmarks and small maps.
"""

from __future__ import annotations

import heapq
import math

import numpy as np

from scoutgcs.planning.path2d.base import PlanningProblem, PlanResult, PlanStatus
from scoutgcs.planning.path2d.endpoints import check_endpoints
from scoutgcs.trajectory import Path2D

_SQRT2 = math.sqrt(2.0)
_MOVES = (
    (1, 0, 1.0),
    (-1, 0, 1.0),
    (0, 1, 1.0),
    (0, -1, 1.0),
    (1, 1, _SQRT2),
    (1, -1, _SQRT2),
    (-1, 1, _SQRT2),
    (-1, -1, _SQRT2),
)


def _octile_cells(ax: int, ay: int, bx: int, by: int) -> float:
    """Exact 8-connected distance between two cells on an empty grid (an admissible heuristic)."""
    dx, dy = abs(ax - bx), abs(ay - by)
    return max(dx, dy) + (_SQRT2 - 1.0) * min(dx, dy)


def _astar_cells(
    free_list: list[list[bool]], a: tuple[int, int], b: tuple[int, int]
) -> tuple[list[tuple[int, int]] | None, int]:
    """A shortest 8-connected cell path from ``a`` to ``b`` (None if none), and cells expanded."""
    nx, ny = len(free_list), len(free_list[0])
    (sx, sy), (tx, ty) = a, b
    g: dict[tuple[int, int], float] = {a: 0.0}
    parent: dict[tuple[int, int], tuple[int, int]] = {}
    heap = [(_octile_cells(sx, sy, tx, ty), 0.0, sx, sy)]
    closed: set[tuple[int, int]] = set()
    while heap:
        _, gc, cx, cy = heapq.heappop(heap)
        if (cx, cy) in closed:
            continue
        closed.add((cx, cy))
        if (cx, cy) == b:
            break
        for dx, dy, step in _MOVES:
            x, y = cx + dx, cy + dy
            if not (0 <= x < nx and 0 <= y < ny) or not free_list[x][y]:
                continue
            if dx and dy and not (free_list[cx + dx][cy] and free_list[cx][cy + dy]):
                continue
            cand = gc + step
            if cand < g.get((x, y), math.inf):
                g[(x, y)] = cand
                parent[(x, y)] = (cx, cy)
                heapq.heappush(heap, (cand + _octile_cells(x, y, tx, ty), cand, x, y))
    if b not in closed:
        return None, len(closed)
    chain = [b]
    while chain[-1] != a:
        chain.append(parent[chain[-1]])
    chain.reverse()
    return chain, len(closed)


class AStar8Planner:
    """8-connected A* with the octile heuristic; complete, optimal on the 8-connected graph."""

    name = "astar8"

    def plan(self, problem: PlanningProblem) -> PlanResult:
        bad = check_endpoints(problem)
        if bad is not None:
            return bad
        grid = problem.grid
        # Python lists index far faster than numpy scalars in the search loop.
        free_list = (~np.asarray(problem.blocked, dtype=np.bool_)).tolist()
        stops = [problem.start_m, *problem.via_m, problem.target_m]
        cells = grid.metres2cell(np.asarray(stops, dtype=np.float64))
        pieces = [np.asarray([stops[0]], dtype=np.float64)]
        expanded = 0
        for leg in range(len(stops) - 1):
            a = (int(cells[leg, 0]), int(cells[leg, 1]))
            b = (int(cells[leg + 1, 0]), int(cells[leg + 1, 1]))
            chain, count = _astar_cells(free_list, a, b)
            expanded += count
            if chain is None:
                x_m, y_m = stops[leg + 1]
                return PlanResult(
                    PlanStatus.UNREACHABLE,
                    None,
                    f"({x_m:.2f}, {y_m:.2f}) m cannot be reached on the 8-connected grid",
                    {"expanded_cells": float(expanded)},
                )
            centres = grid.cell2metres(np.asarray(chain, dtype=np.int64))
            pieces.append(np.vstack([centres, np.asarray([stops[leg + 1]], dtype=np.float64)]))
        pts = np.vstack(pieces)
        keep = np.ones(len(pts), dtype=np.bool_)
        keep[1:] = np.any(np.diff(pts, axis=0) != 0.0, axis=1)
        return PlanResult(
            PlanStatus.REACHED, Path2D(pts[keep]), "", {"expanded_cells": float(expanded)}
        )
