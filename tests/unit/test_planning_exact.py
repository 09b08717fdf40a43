"""The exact any-angle search: checked against a brute-force oracle and a GEOS visibility graph."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import sparse
from scipy.sparse import csgraph
from shapely.geometry import LineString, box

from scoutgcs.config import EXACT_CORNER_OFFSET_M
from scoutgcs.planning.geometry import clearance_field_m, segments_free
from scoutgcs.planning.path2d.base import PlanningProblem, PlanStatus
from scoutgcs.planning.path2d.default import DefaultPlanner
from scoutgcs.planning.path2d.sight import sight_lines
from scoutgcs.planning.path2d.visgraph import convex_corners, shortest_path
from scoutgcs.trajectory import GridSpec
from tests.exact_oracle import oracle_length_cells
from tests.strategies import planning_problems, quarter_points
from tests.unit.test_planner_conformance import WALL, rows_problem

FLOAT_NOISE_M = 1e-6
EXACT_FACTOR = 1.002


def test_wall_detour_has_the_analytic_shortest_length() -> None:
    # Around the top of the wall (squares x in [4, 5], y in [1, 6]): over its two top corners.
    problem = rows_problem(WALL, (2.5, 4.5), (7.5, 4.5))
    result = DefaultPlanner().plan(problem)
    assert result.status is PlanStatus.REACHED and result.path is not None
    infimum_m = math.hypot(1.5, 1.5) + 1.0 + math.hypot(2.5, 1.5)
    assert infimum_m <= result.path.length_m <= infimum_m + 4 * EXACT_CORNER_OFFSET_M
    assert len(result.path.points_m) == 4  # start, the two corners, target: no extra vertex


def test_convex_corners_of_a_lone_square_point_away_from_it() -> None:
    blocked = np.zeros((4, 4), dtype=bool)
    blocked[1, 2] = True
    corners = convex_corners(blocked, GridSpec(blocked.shape, 2.0))
    got = {tuple(v): tuple(d) for v, d in zip(corners.vertex_cells, corners.towards, strict=True)}
    assert got == {(1, 2): (1, 1), (1, 3): (1, -1), (2, 2): (-1, 1), (2, 3): (-1, -1)}
    # Bends sit in free space next to the corner, not on it.
    vertex_m = corners.vertex_cells * 2.0
    gap_m = np.linalg.norm(corners.bend_m - vertex_m, axis=1)
    assert np.allclose(gap_m, EXACT_CORNER_OFFSET_M * math.sqrt(2.0))
    grid = GridSpec(blocked.shape, 2.0)
    assert segments_free(blocked, grid, corners.bend_m, corners.bend_m).all()


def test_a_diagonal_squeeze_is_no_corner_and_no_passage() -> None:
    blocked = np.zeros((2, 2), dtype=bool)
    blocked[0, 0] = blocked[1, 1] = True
    assert len(convex_corners(blocked, GridSpec(blocked.shape, 1.0)).vertex_cells) == 0
    problem = PlanningProblem(
        GridSpec((2, 2), 1.0), blocked, clearance_field_m(blocked, 1.0), (0.25, 1.75), (1.75, 0.25)
    )
    assert DefaultPlanner().plan(problem).status is PlanStatus.UNREACHABLE


def test_a_bound_below_the_optimum_finds_nothing() -> None:
    problem = rows_problem(WALL, (2.5, 4.5), (7.5, 4.5))
    args = (problem.blocked, problem.grid, problem.start_m, problem.target_m)
    assert shortest_path(*args, bound_m=6.0) is None
    found = shortest_path(*args, bound_m=6.1)
    assert found is not None and found.length_m < 6.1


def test_too_many_corners_keeps_the_grid_planners_safe_path() -> None:
    problem = rows_problem(WALL, (2.5, 4.5), (7.5, 4.5))
    result = DefaultPlanner(exact_max_candidates=0).plan(problem)
    assert result.status is PlanStatus.REACHED and result.path is not None
    assert result.stats["exact"] == 0.0
    pts = result.path.points_m
    assert segments_free(problem.blocked, problem.grid, pts[:-1], pts[1:]).all()


@settings(max_examples=60, deadline=None)
@given(problem=planning_problems())
def test_default_is_within_0_2_percent_of_the_oracle_and_never_shorter(
    problem: PlanningProblem,
) -> None:
    result = DefaultPlanner().plan(problem)
    if result.status in (PlanStatus.INVALID_START, PlanStatus.INVALID_TARGET):
        return
    oracle_m = oracle_length_cells(problem.blocked, problem.start_m, problem.target_m)
    if not math.isfinite(oracle_m):
        assert result.status is PlanStatus.UNREACHABLE
        return
    assert result.status is PlanStatus.REACHED and result.path is not None
    assert result.stats["exact"] == 1.0
    length_m = result.path.length_m
    assert oracle_m - FLOAT_NOISE_M <= length_m <= EXACT_FACTOR * oracle_m + FLOAT_NOISE_M


@settings(max_examples=40, deadline=None)
@given(
    problem=planning_problems(max_side=10),
    ends=st.lists(quarter_points(0.0, 10.0), min_size=1, max_size=12),
)
def test_batched_sight_lines_agree_with_segments_free(
    problem: PlanningProblem, ends: list[tuple[float, float]]
) -> None:
    a = np.asarray(problem.start_m)
    b = np.asarray(ends, dtype=np.float64)
    expected = segments_free(problem.blocked, problem.grid, np.broadcast_to(a, b.shape), b)
    assert np.array_equal(sight_lines(problem.blocked, problem.grid, a, b), expected)


@st.composite
def separated_boxes(draw: st.DrawFn) -> tuple[np.ndarray, list[tuple[int, int, int, int]]]:
    """A 16 x 16 map of up to 5 axis-aligned boxes that keep a free cell between each other and
    the map edge (disjoint simple polygons)."""
    blocked = np.zeros((16, 16), dtype=bool)
    boxes: list[tuple[int, int, int, int]] = []
    for _ in range(draw(st.integers(1, 5))):
        x0, y0 = draw(st.integers(1, 12)), draw(st.integers(1, 12))
        x1 = min(15, x0 + draw(st.integers(1, 6)))
        y1 = min(15, y0 + draw(st.integers(1, 6)))
        if blocked[x0 - 1 : x1 + 1, y0 - 1 : y1 + 1].any():
            continue
        blocked[x0:x1, y0:y1] = True
        boxes.append((x0, y0, x1, y1))
    return blocked, boxes


def geos_shortest_m(
    boxes: list[tuple[int, int, int, int]], a: tuple[float, float], b: tuple[float, float]
) -> float:
    """Euclidean shortest path among closed boxes by the visibility-graph theorem (the shortest
    path bends only at obstacle corners), every sight line judged by GEOS (shapely): a segment
    is blocked when its interior meets a box's interior. Shares nothing with the planner."""
    polygons = [box(x0, y0, x1, y1) for x0, y0, x1, y1 in boxes]
    nodes = [
        a,
        b,
        *(
            (float(x), float(y))
            for x0, y0, x1, y1 in boxes
            for x, y in ((x0, y0), (x0, y1), (x1, y0), (x1, y1))
        ),
    ]
    n = len(nodes)
    weights = np.zeros((n, n))
    for i in range(n):
        for j in range(i + 1, n):
            segment = LineString([nodes[i], nodes[j]])
            if not any(segment.relate_pattern(p, "T********") for p in polygons):
                weights[i, j] = weights[j, i] = math.dist(nodes[i], nodes[j]) or FLOAT_NOISE_M
    lengths = csgraph.dijkstra(sparse.csr_matrix(weights), directed=False, indices=0)
    return float(lengths[1])


@settings(max_examples=30, deadline=None)
@given(world=separated_boxes(), a=quarter_points(0.25, 15.75), b=quarter_points(0.25, 15.75))
def test_default_agrees_with_a_geos_visibility_graph(
    world: tuple[np.ndarray, list[tuple[int, int, int, int]]],
    a: tuple[float, float],
    b: tuple[float, float],
) -> None:
    blocked, boxes = world
    problem = PlanningProblem(
        GridSpec(blocked.shape, 1.0), blocked, clearance_field_m(blocked, 1.0), a, b
    )
    result = DefaultPlanner().plan(problem)
    if result.status is not PlanStatus.REACHED:
        return  # an end touching a box: invalid here (touching is a collision)
    assert result.path is not None
    reference_m = geos_shortest_m(boxes, a, b)
    assert math.isfinite(reference_m)
    length_m = result.path.length_m
    assert reference_m - FLOAT_NOISE_M <= length_m <= EXACT_FACTOR * reference_m + FLOAT_NOISE_M


def test_geos_reference_goes_round_a_box_by_its_corners() -> None:
    # From (0, 2) to (4, 2) past the box [1, 3] x [1, 3]: over the corners (1, 3) and (3, 3).
    expected_m = 2 * math.hypot(1.0, 1.0) + 2.0
    assert geos_shortest_m([(1, 1, 3, 3)], (0.0, 2.0), (4.0, 2.0)) == pytest.approx(expected_m)
    assert geos_shortest_m([], (0.0, 0.0), (3.0, 4.0)) == pytest.approx(5.0)


@settings(max_examples=25, deadline=None)
@given(problem=planning_problems(), via=quarter_points(0.0, 14.0))
def test_a_via_point_gives_the_sum_of_two_exact_legs(
    problem: PlanningProblem, via: tuple[float, float]
) -> None:
    with_via = PlanningProblem(
        problem.grid,
        problem.blocked,
        problem.clearance_m,
        problem.start_m,
        problem.target_m,
        via_m=(via,),
    )
    result = DefaultPlanner().plan(with_via)
    if result.status is not PlanStatus.REACHED:
        return
    assert result.path is not None
    legs_m = oracle_length_cells(problem.blocked, problem.start_m, via) + oracle_length_cells(
        problem.blocked, via, problem.target_m
    )
    length_m = result.path.length_m
    assert legs_m - FLOAT_NOISE_M <= length_m <= EXACT_FACTOR * legs_m + FLOAT_NOISE_M
    assert any(np.array_equal(p, np.asarray(via)) for p in result.path.points_m)
