"""The default planner: complete, any-angle, few waypoints, clearance preference."""

from __future__ import annotations

import heapq
import itertools
import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import ndimage

from scoutgcs.planning.geometry import clearance_field_m, inflate, segments_free
from scoutgcs.planning.path2d.base import PlanningProblem, PlanStatus
from scoutgcs.planning.path2d.default import DefaultPlanner, _CornersNear, corner_cells
from scoutgcs.planning.path2d.endpoints import check_endpoints
from scoutgcs.planning.path2d.reference import any_angle_reference_length
from scoutgcs.trajectory import GridSpec
from tests.strategies import planning_problems


def dijkstra8_length_m(problem: PlanningProblem) -> float:
    """Brute-force 8-connected shortest path (no corner squeezing), exact start and target."""
    free = ~problem.blocked
    nx, ny = free.shape
    grid = problem.grid
    (sx, sy), (tx, ty) = (
        tuple(int(v) for v in c)
        for c in grid.metres2cell(np.array([problem.start_m, problem.target_m]))
    )
    best = {(sx, sy): 0.0}
    heap = [(0.0, sx, sy)]
    while heap:
        d, x, y = heapq.heappop(heap)
        if d > best[(x, y)]:
            continue
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                u, v = x + dx, y + dy
                if (dx, dy) == (0, 0) or not (0 <= u < nx and 0 <= v < ny) or not free[u, v]:
                    continue
                if dx and dy and not (free[x + dx, y] and free[x, y + dy]):
                    continue
                nd = d + math.hypot(dx, dy)
                if nd < best.get((u, v), math.inf):
                    best[(u, v)] = nd
                    heapq.heappush(heap, (nd, u, v))
    if (tx, ty) not in best:
        return math.inf
    centres = grid.cell2metres(np.array([[sx, sy], [tx, ty]]))
    return float(
        np.linalg.norm(centres[0] - problem.start_m)
        + best[(tx, ty)]
        + np.linalg.norm(centres[1] - problem.target_m)
    )


def connected(problem: PlanningProblem) -> bool:
    labels, _ = ndimage.label(~problem.blocked)
    cells = problem.grid.metres2cell(np.array([problem.start_m, problem.target_m]))
    return bool(labels[cells[0, 0], cells[0, 1]] == labels[cells[1, 0], cells[1, 1]])


@settings(max_examples=60)
@given(problem=planning_problems())
def test_default_reaches_whenever_connected_and_beats_the_8_connected_grid(
    problem: PlanningProblem,
) -> None:
    if check_endpoints(problem) is not None:
        return
    result = DefaultPlanner().plan(problem)
    if not connected(problem):
        assert result.status is PlanStatus.UNREACHABLE
        return
    assert result.status is PlanStatus.REACHED
    assert result.path is not None
    pts = result.path.points_m
    assert segments_free(problem.blocked, problem.grid, pts[:-1], pts[1:]).all()
    straight_m = float(np.hypot(*np.subtract(problem.target_m, problem.start_m)))
    assert straight_m - 1e-9 <= result.path.length_m <= dijkstra8_length_m(problem) + 1e-9


@settings(max_examples=30)
@given(problem=planning_problems())
def test_coarse_corridor_never_costs_completeness(problem: PlanningProblem) -> None:
    """Blocks forced on tiny maps often mislead the corridor; the fallback must still reach."""
    if check_endpoints(problem) is not None or not connected(problem):
        return
    result = DefaultPlanner(coarse_target_cells=4).plan(problem)
    assert result.status is PlanStatus.REACHED
    assert result.path is not None
    pts = result.path.points_m
    assert segments_free(problem.blocked, problem.grid, pts[:-1], pts[1:]).all()


def city(side_cells: int, seed: int) -> np.ndarray:
    """Rectangular blocks on a 50 m street grid (a stand-in city footprint)."""
    rng = np.random.default_rng(seed)
    occ = np.zeros((side_cells, side_cells), dtype=bool)
    for bx in range(0, side_cells, 50):
        for by in range(0, side_cells, 50):
            w, h = rng.integers(15, 38, size=2)
            occ[bx + 5 : bx + 5 + w, by + 5 : by + 5 + h] = True
    return occ


def city_problem(side_cells: int, **kw: object) -> PlanningProblem:
    occ = city(side_cells, seed=1)
    grid = GridSpec((side_cells, side_cells), 1.0)
    return PlanningProblem(
        grid,
        inflate(occ, 1.0, 2.0),
        clearance_field_m(occ, 1.0),
        (2.5, 2.5),
        (side_cells - 3.3, side_cells - 2.1),
        **kw,  # type: ignore[arg-type]
    )


def test_city_path_is_within_one_percent_of_the_any_angle_reference_with_few_waypoints() -> None:
    problem = city_problem(300)
    result = DefaultPlanner().plan(problem)
    assert result.status is PlanStatus.REACHED and result.path is not None
    reference_m = any_angle_reference_length(problem, result.path.length_m)
    assert result.path.length_m <= 1.01 * reference_m
    assert len(result.path) <= 20


def test_enclosed_target_is_reported_unreachable_before_any_search() -> None:
    blocked = np.zeros((40, 40), dtype=bool)
    blocked[20:30, 20] = blocked[20:30, 29] = blocked[20, 20:30] = blocked[29, 20:30] = True
    problem = PlanningProblem(
        GridSpec((40, 40), 1.0), blocked, clearance_field_m(blocked, 1.0), (1.5, 1.5), (25.5, 25.5)
    )
    result = DefaultPlanner().plan(problem)
    assert result.status is PlanStatus.UNREACHABLE
    assert "(25.50, 25.50)" in result.message
    assert "grid_vertices" not in result.stats  # decided by the component labels alone


def test_u_trap_is_escaped_around_its_arms() -> None:
    blocked = np.zeros((60, 40), dtype=bool)
    blocked[30, 5:35] = True  # the bottom of the U faces the start
    blocked[10:31, 5] = blocked[10:31, 34] = True
    problem = PlanningProblem(
        GridSpec((60, 40), 1.0),
        blocked,
        clearance_field_m(blocked, 1.0),
        (20.5, 20.5),
        (50.5, 20.5),
    )
    result = DefaultPlanner().plan(problem)
    assert result.status is PlanStatus.REACHED and result.path is not None
    pts = result.path.points_m
    assert segments_free(problem.blocked, problem.grid, pts[:-1], pts[1:]).all()
    # Out of the U's mouth and round an arm: at most a handful of legs.
    assert len(pts) <= 8
    assert result.path.length_m <= 1.01 * any_angle_reference_length(problem)


def min_clearance_m(problem: PlanningProblem, pts: np.ndarray) -> float:
    t = np.linspace(0.0, 1.0, 50)[:, None]
    samples = np.concatenate([a + t * (b - a) for a, b in itertools.pairwise(pts)])
    cells = problem.grid.metres2cell(samples)
    return float(problem.clearance_m[cells[:, 0], cells[:, 1]].min())


def test_clearance_weight_trades_length_for_distance_from_obstacles() -> None:
    occ = np.zeros((80, 60), dtype=bool)
    occ[35:45, 0:40] = True  # a wall to go around; its end is a corner the shortest path hugs
    grid = GridSpec((80, 60), 1.0)
    base = dict(
        grid=grid,
        blocked=inflate(occ, 1.0, 1.0),
        clearance_m=clearance_field_m(occ, 1.0),
        start_m=(10.5, 10.5),
        target_m=(70.5, 10.5),
    )
    shortest = DefaultPlanner().plan(PlanningProblem(**base))  # type: ignore[arg-type]
    careful = DefaultPlanner().plan(PlanningProblem(**base, clearance_weight=5.0))  # type: ignore[arg-type]
    assert shortest.path is not None and careful.path is not None
    assert careful.status is PlanStatus.REACHED
    pts = careful.path.points_m
    assert segments_free(base["blocked"], grid, pts[:-1], pts[1:]).all()  # type: ignore[arg-type]
    problem = PlanningProblem(**base)  # type: ignore[arg-type]
    assert min_clearance_m(problem, pts) > min_clearance_m(problem, shortest.path.points_m) + 1.0
    assert careful.path.length_m > shortest.path.length_m


def test_start_on_a_cell_centre_keeps_the_exact_endpoints() -> None:
    problem = city_problem(120)
    problem = PlanningProblem(
        problem.grid, problem.blocked, problem.clearance_m, (2.5, 2.5), (47.5, 117.5)
    )
    result = DefaultPlanner().plan(problem)
    assert result.status is PlanStatus.REACHED and result.path is not None
    assert tuple(result.path.points_m[0]) == (2.5, 2.5)
    assert tuple(result.path.points_m[-1]) == (47.5, 117.5)


def test_corner_cells_are_the_diagonal_neighbours_of_a_lone_obstacle() -> None:
    blocked = np.zeros((5, 5), dtype=bool)
    blocked[2, 2] = True
    assert {tuple(c) for c in np.argwhere(corner_cells(blocked))} == {
        (1, 1),
        (1, 3),
        (3, 1),
        (3, 3),
    }


def test_corner_cells_skip_the_inside_of_a_wall() -> None:
    blocked = np.zeros((7, 3), dtype=bool)
    blocked[1:6, 1] = True
    corners = {tuple(c) for c in np.argwhere(corner_cells(blocked))}
    assert corners == {(0, 0), (0, 2), (6, 0), (6, 2)}


@settings(max_examples=60)
@given(problem=planning_problems(max_side=20))
def test_no_waypoint_of_a_default_path_can_be_dropped(problem: PlanningProblem) -> None:
    """The fewest-vertex pass leaves no interior vertex whose two legs could be merged."""
    if check_endpoints(problem) is not None or not connected(problem):
        return
    result = DefaultPlanner().plan(problem)
    assert result.path is not None
    pts = result.path.points_m
    if len(pts) > 2:
        skips = segments_free(problem.blocked, problem.grid, pts[:-2], pts[2:])
        assert not skips.any()


def test_nested_corridors_keep_a_large_block_factor_within_one_percent_of_the_full_search() -> None:
    problem = city_problem(400)
    nested = DefaultPlanner(coarse_target_cells=16)  # blocks of 100, 25, 7 and 5 cells
    full = DefaultPlanner(coarse_target_cells=10**9)  # one block per cell: no corridor at all
    got, exact = nested.plan(problem), full.plan(problem)
    assert got.status is PlanStatus.REACHED and exact.status is PlanStatus.REACHED
    assert got.path is not None and exact.path is not None
    assert got.stats["coarse_factor"] == 100.0 and got.stats["fallbacks"] == 0.0
    assert got.path.length_m <= 1.01 * exact.path.length_m
    pts = got.path.points_m
    assert segments_free(problem.blocked, problem.grid, pts[:-1], pts[1:]).all()


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    shape=st.tuples(st.integers(1, 90), st.integers(1, 90)),
    fill=st.sampled_from([0.05, 0.25, 0.5]),
    resolution_m=st.sampled_from([1.0, 2.0]),
    radius_cells=st.sampled_from([1.5, 4.0, 40.0]),
)
def test_tiled_corner_lookup_finds_what_the_whole_map_has(
    seed: int, shape: tuple[int, int], fill: float, resolution_m: float, radius_cells: float
) -> None:
    rng = np.random.default_rng(seed)
    blocked = rng.random(shape) < fill
    grid = GridSpec(shape, resolution_m, (3.0, -2.0))
    every = grid.cell2metres(np.argwhere(corner_cells(blocked))).reshape(-1, 2)
    lookup = _CornersNear(blocked, grid)
    radius_m = radius_cells * resolution_m
    for point in rng.random((5, 2)) * np.asarray(grid.extent_m) + np.asarray(grid.origin_m):
        want = every[np.linalg.norm(every - point, axis=1) <= radius_m]
        got = lookup.near(point, radius_m)
        assert sorted(map(tuple, got.tolist())) == sorted(map(tuple, want.tolist()))


def test_a_corridor_that_cuts_the_way_is_widened_before_the_whole_map_is_searched() -> None:
    # On this street grid the 5-cell corridor of the pair holds blocks whose free cells do not
    # join; the 12-cell corridor around it holds the way, so the whole map is never searched.
    from scoutgcs.planning.path2d.visgraph import shortest_path
    from tests.strategies import street_blocks

    blocked = street_blocks(600, 3)
    grid = GridSpec(blocked.shape, 1.0)
    s, t = (230.5, 378.5), (151.5, 117.5)
    problem = PlanningProblem(grid, blocked, clearance_field_m(blocked, 1.0), s, t)
    result = DefaultPlanner(coarse_target_cells=2975).plan(problem)
    assert result.status is PlanStatus.REACHED and result.path is not None
    assert result.stats["corridor_retries"] == 1.0 and result.stats["fallbacks"] == 0.0
    assert result.stats["exact"] == 1.0
    pts = result.path.points_m
    assert segments_free(blocked, grid, pts[:-1], pts[1:]).all()
    oracle = shortest_path(
        blocked, grid, s, t, result.path.length_m + 1e-6, max_work=math.inf, astar_max_candidates=0
    )
    assert oracle is not None
    assert math.isclose(result.path.length_m, oracle.length_m, rel_tol=1e-9)
