"""The grid graph: every edge is a collision-free segment, and the neighbourhoods are complete."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings

from scoutgcs.planning.geometry import segments_free
from scoutgcs.planning.path2d.gridgraph import build_graph, moves, shortest_cell_path
from scoutgcs.trajectory import GridSpec
from tests.strategies import blocked_masks


def test_neighbourhoods_are_the_8_king_moves_and_those_plus_the_8_knight_moves() -> None:
    king = {(dx, dy) for dx in (-1, 0, 1) for dy in (-1, 0, 1)} - {(0, 0)}
    knight = {(sx * a, sy * b) for a, b in ((1, 2), (2, 1)) for sx in (-1, 1) for sy in (-1, 1)}
    eight, sixteen = [(m.dx, m.dy) for m in moves("8")], [(m.dx, m.dy) for m in moves("16")]
    assert len(eight) == 8 and set(eight) == king
    assert len(sixteen) == 16 and set(sixteen) == king | knight


@settings(max_examples=40)
@given(blocked=blocked_masks(max_side=9))
def test_every_edge_joins_two_cell_centres_by_a_free_segment(blocked: np.ndarray) -> None:
    grid = GridSpec(blocked.shape, 1.0)
    graph = build_graph(~blocked, 1.0, "16")
    coo = graph.matrix.tocoo()
    a = grid.cell2metres(graph.cells[coo.row])
    b = grid.cell2metres(graph.cells[coo.col])
    assert segments_free(blocked, grid, a, b).all()
    assert np.allclose(coo.data, np.linalg.norm(b - a, axis=1))


def test_a_diagonal_squeeze_between_two_blocked_cells_is_not_an_edge() -> None:
    blocked = np.array([[False, True], [True, False]])
    graph = build_graph(~blocked, 1.0, "16")
    assert graph.matrix.nnz == 0
    assert shortest_cell_path(graph, 0, 1) is None
