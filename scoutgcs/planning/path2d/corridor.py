"""Nested block corridors for the grid stage of the default planner, kept as blocks, not masks.

A corridor is the start's 4-connected component cut down by nested selections of blocks (the
coarse path's blocks, widened), coarsest first. Holding it as those selections rather than as a
cell mask matters on large maps: a diagonal path's corridor has the whole map as its bounding box,
so every mask step (the corridor itself, the next level's pooling, the fine graph's node index)
was a pass over all 16M cells of the 4 km city for a corridor of under 200,000. Here each step
reads only the cells of the blocks in the corridor, and the fine graph finds a cell's node through
the finest selection's block index.

The fine graph is the same as :func:`~scoutgcs.planning.path2d.gridgraph.build_graph` of the
corridor's mask (same nodes in the same order, same edges and weights), so the path is too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import NDArray
from scipy import ndimage, sparse
from scipy.sparse import csgraph

from scoutgcs.config import DEFAULT_CORRIDOR_HALF_WIDTH_BLOCKS, DEFAULT_NEIGHBOURHOOD
from scoutgcs.planning.path2d.gridgraph import build_graph, moves, shortest_cell_path
from scoutgcs.trajectory import FloatArray, GridSpec, IntArray

BoolArray = NDArray[np.bool_]


def search_mask(
    mask: BoolArray,
    grid: GridSpec,
    start_cell: IntArray,
    target_cell: IntArray,
    cost_per_m: FloatArray | None,
) -> IntArray | None:
    """Least-cost cell path inside ``mask``, cropped to its bounding box to keep the graph small."""
    rows = np.flatnonzero(mask.any(axis=1))
    cols = np.flatnonzero(mask.any(axis=0))
    if len(rows) == 0:
        return None
    x0, x1, y0, y1 = int(rows[0]), int(rows[-1]) + 1, int(cols[0]), int(cols[-1]) + 1
    sub = mask[x0:x1, y0:y1]
    sub_cost = None if cost_per_m is None else cost_per_m[x0:x1, y0:y1]
    for cell in (start_cell, target_cell):
        if not (x0 <= int(cell[0]) < x1 and y0 <= int(cell[1]) < y1):
            return None  # outside the mask (a negative index would wrap round)
    graph = build_graph(sub, grid.resolution_m, DEFAULT_NEIGHBOURHOOD, sub_cost)
    s = graph.node(int(start_cell[0]) - x0, int(start_cell[1]) - y0)
    t = graph.node(int(target_cell[0]) - x0, int(target_cell[1]) - y0)
    if s < 0 or t < 0:
        return None
    found = shortest_cell_path(graph, s, t)
    if found is None:
        return None
    return np.asarray(found[0] + np.array([x0, y0]), dtype=np.int64)


@dataclass(frozen=True)
class Corridor:
    """Cells of ``component`` whose block of each level is selected (``levels``: block size in
    cells and the selected blocks, coarsest first; none: the whole component)."""

    component: BoolArray
    levels: tuple[tuple[int, BoolArray], ...] = ()

    def contains(self, x: IntArray, y: IntArray) -> BoolArray:
        """Whether each cell (x, y) lies in the corridor (cells off the map never do)."""
        nx, ny = self.component.shape
        out = np.zeros(len(x), dtype=np.bool_)
        on = np.flatnonzero((x >= 0) & (x < nx) & (y >= 0) & (y < ny))
        xs, ys = x[on], y[on]
        keep = self.component[xs, ys]
        for k, selected in self.levels:
            keep &= selected[xs // k, ys // k]
        out[on] = keep
        return out

    def block_cells(self, blocks: IntArray, k: int) -> tuple[IntArray, IntArray]:
        """The cells (x, y), each (M, k * k), of blocks (M, 2) of ``k`` cells, row-major inside."""
        i, j = np.divmod(np.arange(k * k), k)
        return blocks[:, :1] * k + i[None, :], blocks[:, 1:] * k + j[None, :]

    def candidate_blocks(self, k: int) -> IntArray:
        """Blocks of ``k`` cells that may hold corridor cells: those meeting the finest level's
        selected blocks (every block of the map when there is no level)."""
        nx, ny = self.component.shape
        bx, by = math.ceil(nx / k), math.ceil(ny / k)
        if not self.levels:
            return np.argwhere(np.ones((bx, by), dtype=np.bool_))
        kf, selected = self.levels[-1]
        sel = np.argwhere(selected)
        span = kf // k + 2
        marked = np.zeros((bx, by), dtype=np.bool_)
        off = np.arange(span)
        lo_x, hi_x = sel[:, 0] * kf // k, np.minimum(((sel[:, 0] + 1) * kf - 1) // k, bx - 1)
        lo_y, hi_y = sel[:, 1] * kf // k, np.minimum(((sel[:, 1] + 1) * kf - 1) // k, by - 1)
        xs = lo_x[:, None, None] + off[None, :, None]
        ys = lo_y[:, None, None] + off[None, None, :]
        ok = (xs <= hi_x[:, None, None]) & (ys <= hi_y[:, None, None])
        xs, ys = np.broadcast_arrays(xs, ys)
        marked[xs[ok], ys[ok]] = True
        return np.argwhere(marked)

    def refine(
        self,
        grid: GridSpec,
        start_cell: IntArray,
        target_cell: IntArray,
        cost_per_m: FloatArray | None,
        k: int,
    ) -> Corridor | None:
        """This corridor cut down to the blocks of ``k`` cells within a few blocks of the
        least-cost path on the block grid (blocks usable where they hold a corridor cell)."""
        nx, ny = self.component.shape
        bx, by = math.ceil(nx / k), math.ceil(ny / k)
        usable = np.zeros((bx, by), dtype=np.bool_)
        block_cost = None if cost_per_m is None else np.zeros((bx, by))
        if not self.levels and k > 0:
            # The first level pools the whole component in one pass over the padded block view.
            padded = np.zeros((bx * k, by * k), dtype=np.bool_)
            padded[:nx, :ny] = self.component
            usable = np.asarray(padded.reshape(bx, k, by, k).any(axis=(1, 3)), dtype=np.bool_)
            if cost_per_m is not None:
                cost = np.zeros((bx * k, by * k))
                cost[:nx, :ny] = np.where(self.component, cost_per_m, 0.0)
                count = padded.reshape(bx, k, by, k).sum(axis=(1, 3))
                block_cost = cost.reshape(bx, k, by, k).sum(axis=(1, 3)) / np.maximum(count, 1)
        else:
            blocks = self.candidate_blocks(k)
            xs, ys = self.block_cells(blocks, k)
            inside = self.contains(xs.ravel(), ys.ravel()).reshape(xs.shape)
            usable[blocks[:, 0], blocks[:, 1]] = inside.any(axis=1)
            if cost_per_m is not None and block_cost is not None:
                cx = np.clip(xs, 0, nx - 1)
                cy = np.clip(ys, 0, ny - 1)
                total = np.where(inside, cost_per_m[cx, cy], 0.0).sum(axis=1)
                block_cost[blocks[:, 0], blocks[:, 1]] = total / np.maximum(inside.sum(axis=1), 1)
        coarse_grid = GridSpec((bx, by), grid.resolution_m * k, grid.origin_m)
        path = search_mask(usable, coarse_grid, start_cell // k, target_cell // k, block_cost)
        if path is None:
            return None
        chosen = np.zeros((bx, by), dtype=np.bool_)
        chosen[path[:, 0], path[:, 1]] = True
        chosen = ndimage.binary_dilation(
            chosen,
            structure=np.ones((3, 3), dtype=np.bool_),
            iterations=DEFAULT_CORRIDOR_HALF_WIDTH_BLOCKS,
        )
        return Corridor(self.component, (*self.levels, (k, chosen)))

    def search(
        self,
        grid: GridSpec,
        start_cell: IntArray,
        target_cell: IntArray,
        cost_per_m: FloatArray | None,
    ) -> IntArray | None:
        """Least-cost cell path inside the corridor (the 16-connected graph of its cells)."""
        if not self.levels:
            return search_mask(self.component, grid, start_cell, target_cell, cost_per_m)
        nx, ny = self.component.shape
        k, selected = self.levels[-1]
        blocks = np.argwhere(selected)
        xs, ys = self.block_cells(blocks, k)
        xs, ys = xs.ravel(), ys.ravel()
        member = self.contains(xs, ys)
        # Node ids in row-major cell order, as build_graph numbers a mask's cells.
        slots = np.flatnonzero(member)
        order = slots[np.lexsort((ys[slots], xs[slots]))]
        n = len(order)
        node_of_slot = np.full(len(xs), -1, dtype=np.int64)
        node_of_slot[order] = np.arange(n)
        block_pos = np.full(selected.shape, -1, dtype=np.int64)
        block_pos[blocks[:, 0], blocks[:, 1]] = np.arange(len(blocks))
        cx, cy = xs[order], ys[order]
        all_moves = moves(DEFAULT_NEIGHBOURHOOD)
        n_side = max(len(mv.side_cells) for mv in all_moves)
        step = np.zeros((len(all_moves), 1 + n_side, 2), dtype=np.int64)
        sides = np.zeros(len(all_moves), dtype=np.int64)
        for j, mv in enumerate(all_moves):
            step[j, 0] = (mv.dx, mv.dy)
            for e, side in enumerate(mv.side_cells):
                step[j, 1 + e] = side
            sides[j] = len(mv.side_cells)
        ends = np.asarray([start_cell[:2], target_cell[:2]], dtype=np.int64)
        ok, nbr, st = _edges(
            blocks, slots, ends, block_pos, node_of_slot, k, nx, ny, step, sides, n
        )
        s, t = int(st[0]), int(st[1])
        if s < 0 or t < 0:
            return None
        node_cost = None if cost_per_m is None else np.asarray(cost_per_m)[cx, cy]
        weight = np.empty((n, len(all_moves)), dtype=np.float64)
        for j, mv in enumerate(all_moves):
            step_m = mv.length_cells * grid.resolution_m
            if node_cost is None:
                weight[:, j] = step_m
            else:
                end_cost = node_cost[np.where(ok[:, j], nbr[:, j], 0)]
                weight[:, j] = step_m * 0.5 * (node_cost + end_cost)
        indptr = np.concatenate([[0], np.cumsum(np.count_nonzero(ok, axis=1))]).astype(np.int64)
        matrix = sparse.csr_matrix((weight[ok], nbr[ok], indptr), shape=(n, n))
        dist, pred = csgraph.dijkstra(matrix, directed=True, indices=s, return_predecessors=True)
        if not math.isfinite(float(dist[t])):
            return None
        chain = [t]
        while chain[-1] != s:
            chain.append(int(pred[chain[-1]]))
        idx = np.asarray(chain[::-1], dtype=np.int64)
        return np.asarray(np.column_stack([cx[idx], cy[idx]]), dtype=np.int64)


@njit(cache=True, inline="always")
def _node(
    x: int,
    y: int,
    block_pos: np.ndarray,
    node_of_slot: np.ndarray,
    k: int,
    nx: int,
    ny: int,
) -> int:
    if x < 0 or y < 0 or x >= nx or y >= ny:
        return -1
    pos = block_pos[x // k, y // k]
    if pos < 0:
        return -1
    return int(node_of_slot[pos * k * k + (x % k) * k + y % k])


_WINDOW_PAD = 2
"""Cells of neighbouring blocks each block's window holds: the longest move's reach."""


@njit(cache=True)
def _edges(
    blocks: np.ndarray,
    slots: np.ndarray,
    ends: np.ndarray,
    block_pos: np.ndarray,
    node_of_slot: np.ndarray,
    k: int,
    nx: int,
    ny: int,
    step: np.ndarray,
    sides: np.ndarray,
    n: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per node and move: whether the move is an edge (its end and side cells in the corridor)
    and the end's node; and the nodes of the two ``ends`` cells (-1 outside the corridor).

    Each block first gathers the nodes of its cells and of a margin of its neighbours' into one
    small window, so the moves of its cells are local lookups (block by block, the slots' order).
    """
    pad = _WINDOW_PAD
    side = k + 2 * pad
    window = np.empty((side, side), dtype=np.int64)
    m = len(sides)
    ok = np.zeros((n, m), dtype=np.bool_)
    nbr = np.full((n, m), -1, dtype=np.int32)
    kk = k * k
    current = -1
    for slot in slots:
        pos = slot // kk
        if pos != current:
            current = pos
            x0 = blocks[pos, 0] * k - pad
            y0 = blocks[pos, 1] * k - pad
            for a in range(side):
                for b in range(side):
                    window[a, b] = _node(x0 + a, y0 + b, block_pos, node_of_slot, k, nx, ny)
        i = node_of_slot[slot]
        la = (slot % kk) // k + pad
        lb = slot % k + pad
        for j in range(m):
            w = window[la + step[j, 0, 0], lb + step[j, 0, 1]]
            nbr[i, j] = w
            if w < 0:
                continue
            good = True
            for e in range(sides[j]):
                if window[la + step[j, 1 + e, 0], lb + step[j, 1 + e, 1]] < 0:
                    good = False
                    break
            ok[i, j] = good
    found = np.empty(2, dtype=np.int64)
    for e in range(2):
        found[e] = _node(ends[e, 0], ends[e, 1], block_pos, node_of_slot, k, nx, ny)
    return ok, nbr, found
