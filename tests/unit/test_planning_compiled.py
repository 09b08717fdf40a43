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
