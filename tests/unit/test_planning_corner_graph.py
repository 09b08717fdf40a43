"""The per-map taut visibility graph and its one-call query, against the general exact search, the
brute-force oracle and the vectorised collision rule."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from scoutgcs.config import EXACT_CORNER_OFFSET_M
from scoutgcs.planning.geometry import clearance_field_m, segments_free
from scoutgcs.planning.path2d import corner_graph as cg
from scoutgcs.planning.path2d.base import PlanningProblem, PlanStatus
from scoutgcs.planning.path2d.default import DefaultPlanner
from scoutgcs.planning.path2d.endpoints import check_endpoints
from scoutgcs.planning.path2d.visgraph import shortest_path
from scoutgcs.trajectory import GridSpec
from tests.exact_oracle import oracle_length_cells
from tests.strategies import planning_problems
from tests.unit.test_planner_conformance import ENCLOSED, WALL, rows_problem

REL_TOL = 1e-6


def _length_m(points_m: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(points_m, axis=0), axis=1).sum())


@st.composite
def scaled_problems(draw: st.DrawFn) -> PlanningProblem:
    """A small random problem on cells of 0.5, 1 or 2 m with the map's origin moved."""
    base = draw(planning_problems(max_side=16))
    assert isinstance(base, PlanningProblem)
    res = draw(st.sampled_from([0.5, 1.0, 2.0]))
    origin = (draw(st.sampled_from([0.0, -3.25, 7.5])), draw(st.sampled_from([0.0, 12.75])))
    grid = GridSpec(base.grid.shape, res, origin)

    def moved(p: tuple[float, float]) -> tuple[float, float]:
        return (origin[0] + res * p[0], origin[1] + res * p[1])

    return PlanningProblem(
        grid,
        base.blocked,
        clearance_field_m(base.blocked, res),
        moved(base.start_m),
        moved(base.target_m),
    )


@settings(max_examples=80, deadline=None)
@given(problem=scaled_problems())
def test_graph_query_matches_the_general_exact_search_and_is_collision_free(
    problem: PlanningProblem,
) -> None:
    if check_endpoints(problem) is not None:
        return
    graph = cg.build_corner_graph(problem.blocked, problem.grid)
    assert graph is not None
    found = cg.graph_path(graph, problem.blocked, problem.grid, problem.start_m, problem.target_m)
    general = shortest_path(
        problem.blocked, problem.grid, problem.start_m, problem.target_m, math.inf
    )
    reachable = cg.same_component(graph, problem.grid, problem.start_m, problem.target_m)
    if general is None:
        assert found is None and not reachable
        return
    assert found is not None and reachable
    pts = found.points_m
    assert tuple(pts[0]) == problem.start_m and tuple(pts[-1]) == problem.target_m
    length_m = _length_m(pts)
    assert abs(length_m - general.length_m) <= REL_TOL * general.length_m + 1e-9
    assert segments_free(problem.blocked, problem.grid, pts[:-1], pts[1:]).all()


@settings(max_examples=60, deadline=None)
@given(problem=planning_problems(max_side=14))
def test_planner_through_the_graph_is_the_oracles_length(problem: PlanningProblem) -> None:
    result = DefaultPlanner().plan(problem)
    if result.status in (PlanStatus.INVALID_START, PlanStatus.INVALID_TARGET):
        return
    oracle_m = oracle_length_cells(problem.blocked, problem.start_m, problem.target_m)
    if not math.isfinite(oracle_m):
        assert result.status is PlanStatus.UNREACHABLE
        return
    assert result.status is PlanStatus.REACHED and result.path is not None
    assert result.stats["exact"] == 1.0
    pts = result.path.points_m
    # Bends sit EXACT_CORNER_OFFSET_M off the corners the oracle's infimum touches.
    turns = max(len(pts) - 2, 0)
    slack_m = REL_TOL * oracle_m + 4.0 * EXACT_CORNER_OFFSET_M * turns + 1e-9
    assert oracle_m - 1e-6 <= result.path.length_m <= oracle_m + slack_m
    assert segments_free(problem.blocked, problem.grid, pts[:-1], pts[1:]).all()


def test_graph_is_built_once_per_map_and_rebuilt_for_a_changed_one() -> None:
    problem = rows_problem(WALL, (2.5, 4.5), (7.5, 4.5))
    cg._GRAPH_CACHE.clear()
    first, built_s = cg.corner_graph(problem.blocked, problem.grid)
    again, again_s = cg.corner_graph(problem.blocked.copy(), problem.grid)
    assert first is not None and built_s > 0.0
    assert again is first and again_s == 0.0
    changed = problem.blocked.copy()
    changed[1, 1] = True  # inflation or an edit: one more blocked cell
    other, other_s = cg.corner_graph(changed, problem.grid)
    assert other is not None and other is not first and other_s > 0.0
    assert len(other.uxy) > len(first.uxy)
    coarser, _ = cg.corner_graph(problem.blocked, GridSpec(problem.grid.shape, 2.0))
    assert coarser is not None and coarser is not first


def test_a_changed_map_is_never_planned_on_the_old_graph() -> None:
    open_map = ["." * 10 for _ in range(8)]
    before = rows_problem(open_map, (2.5, 4.5), (7.5, 4.5))
    after = rows_problem(WALL, (2.5, 4.5), (7.5, 4.5))
    planner = DefaultPlanner()
    straight = planner.plan(before)
    detour = planner.plan(after)
    assert straight.path is not None and len(straight.path.points_m) == 2
    assert detour.path is not None and len(detour.path.points_m) == 4
    pts = detour.path.points_m
    assert segments_free(after.blocked, after.grid, pts[:-1], pts[1:]).all()


def test_enclosed_target_is_unreachable_from_the_graphs_components() -> None:
    problem = rows_problem(ENCLOSED, (1.5, 1.5), (4.5, 2.5))
    graph, _ = cg.corner_graph(problem.blocked, problem.grid)
    assert graph is not None
    assert not cg.same_component(graph, problem.grid, problem.start_m, problem.target_m)
    result = DefaultPlanner().plan(problem)
    assert result.status is PlanStatus.UNREACHABLE
    assert "cannot be reached" in result.message and "exact" not in result.stats


def test_bad_endpoints_keep_their_one_line_messages() -> None:
    problem = rows_problem(WALL, (4.5, 4.5), (7.5, 4.5))  # the start is inside the wall
    result = DefaultPlanner().plan(problem)
    expected = check_endpoints(problem)
    assert expected is not None and result.status is PlanStatus.INVALID_START
    assert result.message == expected.message and "\n" not in result.message


def test_large_maps_wait_for_repeated_queries_before_building(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    problem = rows_problem(WALL, (2.5, 4.5), (7.5, 4.5))
    monkeypatch.setattr(cg, "CORNER_GRAPH_EAGER_CORNERS", 0)
    monkeypatch.setattr(cg, "CORNER_GRAPH_LAZY_QUERIES", 3)
    cg._GRAPH_CACHE.clear()
    planner = DefaultPlanner()
    lengths = []
    for _ in range(3):
        result = planner.plan(problem)
        assert result.path is not None and result.stats["exact"] == 1.0
        lengths.append(result.path.length_m)
    graph, _ = cg.corner_graph(problem.blocked, problem.grid)
    assert graph is not None  # built by the third query
    assert max(lengths) - min(lengths) <= 1e-9


def test_over_budget_maps_keep_the_general_exact_search(monkeypatch: pytest.MonkeyPatch) -> None:
    problem = rows_problem(WALL, (2.5, 4.5), (7.5, 4.5))
    fast = DefaultPlanner().plan(problem)
    monkeypatch.setattr(cg, "CORNER_GRAPH_MAX_CELLS", 0)
    slow = DefaultPlanner().plan(problem)
    assert cg.corner_graph(problem.blocked, problem.grid) == (None, 0.0)
    assert fast.path is not None and slow.path is not None and slow.stats["exact"] == 1.0
    assert abs(fast.path.length_m - slow.path.length_m) <= REL_TOL * slow.path.length_m


def test_edge_budget_refuses_a_graph_it_cannot_hold() -> None:
    problem = rows_problem(WALL, (2.5, 4.5), (7.5, 4.5))
    assert cg.build_corner_graph(problem.blocked, problem.grid, max_edges=0) is None
    graph = cg.build_corner_graph(problem.blocked, problem.grid)
    assert graph is not None and len(graph.targets) > 0


def test_via_points_join_exact_legs() -> None:
    problem = rows_problem(WALL, (2.5, 4.5), (7.5, 4.5), via_m=((2.5, 0.5),))
    result = DefaultPlanner().plan(problem)
    assert result.path is not None and result.stats["exact"] == 1.0
    pts = result.path.points_m
    assert any(np.allclose(p, (2.5, 0.5)) for p in pts)
    legs = [
        shortest_path(problem.blocked, problem.grid, a, b, math.inf)
        for a, b in (((2.5, 4.5), (2.5, 0.5)), ((2.5, 0.5), (7.5, 4.5)))
    ]
    expected_m = sum(leg.length_m for leg in legs if leg is not None)
    assert abs(result.path.length_m - expected_m) <= REL_TOL * expected_m


@pytest.mark.parametrize(("radius", "max_far"), [(2, 256), (3, 0), (32, 0)])
@settings(max_examples=40, deadline=None)
@given(problem=scaled_problems())
def test_short_rings_and_scanned_starts_still_find_every_taut_neighbour(
    radius: int, max_far: int, problem: PlanningProblem
) -> None:
    """Rings shorter than the map send corners to the block scan and the far list, and no far
    list makes the start scan: the answers must not change."""
    if check_endpoints(problem) is not None:
        return
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(cg, "CORNER_GRAPH_RING_RADIUS_CELLS", radius)
        patch.setattr(cg, "CORNER_GRAPH_MAX_FAR", max_far)
        graph = cg.build_corner_graph(problem.blocked, problem.grid)
        assert graph is not None
        found = cg.graph_path(
            graph, problem.blocked, problem.grid, problem.start_m, problem.target_m
        )
    general = shortest_path(
        problem.blocked, problem.grid, problem.start_m, problem.target_m, math.inf
    )
    if general is None:
        assert found is None
        return
    assert found is not None
    pts = found.points_m
    assert abs(_length_m(pts) - general.length_m) <= REL_TOL * general.length_m + 1e-9
    assert segments_free(problem.blocked, problem.grid, pts[:-1], pts[1:]).all()
