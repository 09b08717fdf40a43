"""The compiled hot path: sight lines that answer as segments_free does, and the compiled A*."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from scoutgcs.planning.geometry import segments_free
from scoutgcs.planning.path2d.kernels import sight_free
from scoutgcs.planning.path2d.visgraph import map_corners, shortest_path
from scoutgcs.trajectory import GridSpec
from tests.strategies import blocked_masks, quarter_points


@settings(max_examples=80, deadline=None)
@given(
    blocked=blocked_masks(max_side=14),
    ends=st.lists(
        st.tuples(quarter_points(-1.0, 15.0), quarter_points(-1.0, 15.0)), min_size=1, max_size=20
    ),
    res_m=st.sampled_from([0.5, 1.0, 2.5]),
    origin_m=st.tuples(st.sampled_from([0.0, -3.25, 100.0]), st.sampled_from([0.0, 7.5])),
)
def test_compiled_sight_lines_agree_with_segments_free_on_lattice_points(
    blocked: np.ndarray,
    ends: list[tuple[tuple[float, float], tuple[float, float]]],
    res_m: float,
    origin_m: tuple[float, float],
) -> None:
    # Quarter-cell ends hit grid lines and grid points exactly, where the supercover rule bites;
    # some lie off the map, which is never free.
    grid = GridSpec(blocked.shape, res_m, origin_m)
    cells = np.asarray(ends, dtype=np.float64)
    a = np.asarray(origin_m) + res_m * cells[:, 0]
    b = np.asarray(origin_m) + res_m * cells[:, 1]
    expected = segments_free(blocked, grid, a, b)
    assert np.array_equal(sight_free(blocked, grid, a, b), expected)


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), density=st.sampled_from([0.05, 0.2, 0.4]))
def test_compiled_sight_lines_agree_with_segments_free_on_random_segments(
    seed: int, density: float
) -> None:
    rng = np.random.default_rng(seed)
    nx, ny = (int(v) for v in rng.integers(2, 60, size=2))
    blocked = rng.random((nx, ny)) < density
    grid = GridSpec((nx, ny), 0.7, (-5.0, 3.0))
    span = np.array([nx, ny]) * 0.7
    a = np.asarray(grid.origin_m) + rng.random((400, 2)) * span
    b = np.asarray(grid.origin_m) + rng.random((400, 2)) * span
    b[:100] = a[:100] + rng.normal(scale=0.7, size=(100, 2))  # short ones, some leaving the map
    expected = segments_free(blocked, grid, a, b)
    assert np.array_equal(sight_free(blocked, grid, a, b), expected)


@settings(max_examples=4, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_compiled_astar_matches_the_bulk_graph_on_dense_maps_past_its_rings(seed: int) -> None:
    # 90 cells a side: corners meet neighbours in their rings (16 cells), and some see farther,
    # which the block scan answers; the bulk graph is an independent construction.
    rng = np.random.default_rng(seed)
    blocked = rng.random((90, 90)) < 0.2
    blocked[:2, :2] = blocked[-2:, -2:] = False
    grid = GridSpec(blocked.shape, 1.0)
    s, t = (0.5, 0.5), (89.5, 89.5)
    bound_m = 1.3 * math.dist(s, t)
    astar = shortest_path(blocked, grid, s, t, bound_m)
    bulk = shortest_path(blocked, grid, s, t, bound_m, max_work=math.inf, astar_max_candidates=0)
    if astar is None:
        assert bulk is None
        return
    assert bulk is not None and astar.expansions > 0 and bulk.expansions == 0
    assert math.isclose(astar.length_m, bulk.length_m, rel_tol=1e-9)
    pts = astar.points_m
    assert segments_free(blocked, grid, pts[:-1], pts[1:]).all()


def test_repeated_queries_on_one_map_reuse_its_corner_index() -> None:
    rng = np.random.default_rng(11)
    blocked = rng.random((64, 64)) < 0.2
    blocked[:2, :2] = blocked[-2:, -2:] = False
    grid = GridSpec(blocked.shape, 1.0, (12.0, -3.0))  # an origin no other test uses
    s, t = (12.5, -2.5), (75.5, 60.5)
    first = shortest_path(blocked, grid, s, t, 200.0)
    again = shortest_path(blocked.copy(), grid, s, t, 200.0)  # an equal mask, another array
    assert first is not None and again is not None
    assert first.preprocess_s > 0.0 and again.preprocess_s == 0.0
    assert np.array_equal(first.points_m, again.points_m)
    other = blocked.copy()
    other[30, 30] = not other[30, 30]
    assert map_corners(other, grid).built_s > 0.0  # a changed map is indexed anew


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), density=st.sampled_from([0.05, 0.3, 0.6]))
def test_the_first_blocked_square_is_blocked_and_only_free_segments_have_none(
    seed: int, density: float
) -> None:
    from scoutgcs.config import GEOMETRY_EPS_CELLS
    from scoutgcs.planning.path2d.kernels import first_blocked

    rng = np.random.default_rng(seed)
    nx, ny = (int(v) for v in rng.integers(2, 40, size=2))
    blocked = rng.random((nx, ny)) < density
    grid = GridSpec((nx, ny), 1.0)
    a = rng.random((200, 2)) * [nx + 2, ny + 2] - 1.0  # some leave the map
    b = rng.random((200, 2)) * [nx + 2, ny + 2] - 1.0
    free = segments_free(blocked, grid, a, b)
    for k in range(len(a)):
        hit = first_blocked(blocked, a[k, 0], a[k, 1], b[k, 0], b[k, 1], GEOMETRY_EPS_CELLS)
        assert (hit == -1) == bool(free[k])
        if hit >= 0:
            assert blocked[hit // ny, hit % ny]


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_a_segment_through_a_grown_blocked_rectangle_is_never_free(seed: int) -> None:
    # The compiled A* settles sight lines by the blocked rectangles it has met: each must be
    # blocked throughout, and any segment it catches must fail the vectorised check.
    from scoutgcs.planning.path2d.kernels import _grow_box, _hits_box

    rng = np.random.default_rng(seed)
    nx, ny = (int(v) for v in rng.integers(2, 50, size=2))
    blocked = rng.random((nx, ny)) < 0.15
    for _ in range(4):  # some buildings, so rectangles grow past one square
        x0, y0 = rng.integers(0, nx), rng.integers(0, ny)
        w, h = rng.integers(1, 12, size=2)
        blocked[x0 : x0 + w, y0 : y0 + h] = True
    grid = GridSpec((nx, ny), 1.0)
    cells = np.argwhere(blocked)
    boxes = np.empty((1, 4))
    caught = 0
    for cx, cy in cells[rng.integers(len(cells), size=10)]:
        _grow_box(blocked, int(cx * ny + cy), boxes, 0)
        x0, y0, x1, y1 = boxes[0]
        assert x0 < cx + 0.5 < x1 and y0 < cy + 0.5 < y1
        assert blocked[round(x0) : round(x1), round(y0) : round(y1)].all()
        a = rng.random((200, 2)) * [nx, ny]
        b = rng.random((200, 2)) * [nx, ny]
        hits = np.array([_hits_box(*p, *q, boxes[0]) for p, q in zip(a, b, strict=True)])
        assert not segments_free(blocked, grid, a[hits], b[hits]).any()
        caught += int(hits.sum())
    assert caught > 0


@settings(max_examples=4, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_compiled_astar_matches_the_bulk_graph_on_a_street_grid(seed: int) -> None:
    # 400 cells a side: the scan past the rings reads groups of blocks of the ellipse's box and
    # settles sight lines down the streets by the blocked rectangles it met.
    from tests.strategies import street_blocks

    blocked = street_blocks(400, 5)
    grid = GridSpec(blocked.shape, 1.0)
    rng = np.random.default_rng(seed)
    free = np.argwhere(~blocked)
    s, t = ((float(c[0]) + 0.5, float(c[1]) + 0.5) for c in free[rng.integers(len(free), size=2)])
    bound_m = 1.2 * math.dist(s, t) + 30.0
    astar = shortest_path(blocked, grid, s, t, bound_m)
    bulk = shortest_path(blocked, grid, s, t, bound_m, max_work=math.inf, astar_max_candidates=0)
    if astar is None:
        assert bulk is None
        return
    assert bulk is not None
    assert math.isclose(astar.length_m, bulk.length_m, rel_tol=1e-9)
    pts = astar.points_m
    assert segments_free(blocked, grid, pts[:-1], pts[1:]).all()
