"""Free cells as a weighted graph, searched with scipy's compiled Dijkstra.

A move between two cell centres is an edge only if the straight segment joining them touches no
blocked square (the supercover rule of :func:`~scoutgcs.planning.geometry.segments_free`), so every
grid path found here is already a collision-free polyline. Diagonal moves therefore need both side
cells free (no corner squeezing), and knight moves need the two cells the segment passes through.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy import sparse
from scipy.sparse import csgraph

from scoutgcs.trajectory import FloatArray, IntArray

BoolArray = NDArray[np.bool_]

# A base move (dx, dy) >= 0 and the cells, besides its two ends, that its centre-to-centre segment
# touches. Mirror images are generated from these.
_BASE_MOVES: dict[str, tuple[tuple[int, int, tuple[tuple[int, int], ...]], ...]] = {
    "8": (
        (1, 0, ()),
        (0, 1, ()),
        (1, 1, ((1, 0), (0, 1))),
    ),
    "16": (
        (1, 0, ()),
        (0, 1, ()),
        (1, 1, ((1, 0), (0, 1))),
        (2, 1, ((1, 0), (1, 1))),
        (1, 2, ((0, 1), (1, 1))),
    ),
}

_PAD_CELLS = 2
"""Padding around the mask so that every move of the largest neighbourhood stays in the array."""


@dataclass(frozen=True)
class Move:
    """One neighbourhood move in cells, its length in cells and the side cells it must find free."""

    dx: int
    dy: int
    length_cells: float
    side_cells: tuple[tuple[int, int], ...]


def moves(neighbourhood: str) -> tuple[Move, ...]:
    """All moves of an ``"8"`` or ``"16"`` neighbourhood, mirrored into every quadrant."""
    if neighbourhood not in _BASE_MOVES:
        known = sorted(_BASE_MOVES)
        raise ValueError(f"neighbourhood must be one of {known}, got {neighbourhood!r}")
    seen: dict[tuple[int, int], Move] = {}
    for dx, dy, sides in _BASE_MOVES[neighbourhood]:
        for sx in (1, -1):
            for sy in (1, -1):
                key = (sx * dx, sy * dy)
                if key in seen:
                    continue
                mirrored = tuple((sx * ex, sy * ey) for ex, ey in sides)
                seen[key] = Move(key[0], key[1], math.hypot(dx, dy), mirrored)
    return tuple(seen.values())


@dataclass(frozen=True)
class CellGraph:
    """The free cells of a mask (``cells[k]`` is node k) and their edges in CSR form."""

    cells: IntArray
    ids_plus_one: NDArray[np.int32] = field(repr=False)
    """Node id + 1 of each cell of the (unpadded) mask, 0 where the cell is not a node: zero is
    the untouched state of fresh memory, so a large sparse mask costs no fill."""
    matrix: sparse.csr_matrix

    @property
    def node_of(self) -> NDArray[np.int32]:
        """Node id of each cell of the mask, -1 where the cell is not a node (a new array)."""
        return np.asarray(self.ids_plus_one - 1, dtype=np.int32)

    def node(self, ix: int, iy: int) -> int:
        """Node id of cell (ix, iy), -1 where it is not a node."""
        return int(self.ids_plus_one[ix, iy]) - 1


def build_graph(
    free: BoolArray,
    resolution_m: float,
    neighbourhood: str = "16",
    cost_per_m: FloatArray | None = None,
) -> CellGraph:
    """The graph of ``free`` cells; edge weight = metres x mean ``cost_per_m`` of its two ends.

    Vectorised over nodes: one pass per move on flat indices into the padded mask (cheaper than
    2D fancy indexing), 32-bit node ids, and constant weights per move when there is no cost.
    """
    mask = np.asarray(free, dtype=np.bool_)
    nx, ny = mask.shape
    p = _PAD_CELLS
    pny = ny + 2 * p
    padded = np.zeros((nx + 2 * p, pny), dtype=np.bool_)
    padded[p : p + nx, p : p + ny] = mask
    flat_free = padded.ravel()
    cells = np.argwhere(mask).astype(np.int64)
    n = len(cells)
    node_pad = np.zeros(padded.shape, dtype=np.int32)  # id + 1; zeros are free to allocate
    node_pad[p : p + nx, p : p + ny][mask] = np.arange(1, n + 1, dtype=np.int32)
    flat_node = node_pad.ravel()
    here = (cells[:, 0] + p) * pny + (cells[:, 1] + p)
    node_cost = None if cost_per_m is None else np.asarray(cost_per_m, dtype=np.float64)[mask]

    all_moves = moves(neighbourhood)
    ok = np.empty((n, len(all_moves)), dtype=np.bool_)
    nbr = np.empty((n, len(all_moves)), dtype=np.int32)
    weight = np.empty((n, len(all_moves)), dtype=np.float64)
    for j, mv in enumerate(all_moves):
        there = here + (mv.dx * pny + mv.dy)
        valid = flat_free[there]
        for ex, ey in mv.side_cells:
            valid &= flat_free[here + (ex * pny + ey)]
        target = flat_node[there] - 1
        ok[:, j] = valid
        nbr[:, j] = target
        step_m = mv.length_cells * resolution_m
        if node_cost is None:
            weight[:, j] = step_m
        else:
            end_cost = node_cost[np.where(valid, target, 0)]
            weight[:, j] = step_m * 0.5 * (node_cost + end_cost)
    counts = ok.sum(axis=1)
    indptr = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    matrix = sparse.csr_matrix((weight[ok], nbr[ok], indptr), shape=(n, n))
    return CellGraph(cells=cells, ids_plus_one=node_pad[p : p + nx, p : p + ny], matrix=matrix)


def shortest_cell_path(graph: CellGraph, source: int, target: int) -> tuple[IntArray, float] | None:
    """Cells (K, 2) of a least-cost path from node ``source`` to node ``target``, and its cost.

    None when ``target`` cannot be reached inside this graph.
    """
    dist, pred = csgraph.dijkstra(
        graph.matrix, directed=True, indices=source, return_predecessors=True
    )
    cost = float(dist[target])
    if not math.isfinite(cost):
        return None
    chain = [target]
    node = target
    while node != source:
        node = int(pred[node])
        chain.append(node)
    chain.reverse()
    return graph.cells[np.asarray(chain, dtype=np.int64)], cost
