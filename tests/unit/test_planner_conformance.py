"""The contract every Planner2D keeps (OMPL's PlannerTest idea): one suite, every planner.

A planner may fail to reach (the stepwise seed method can stall), but it must never claim REACHED
on a path that leaves the inflated free space, and it must agree on the outcome for bad input.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from scoutgcs.planning.geometry import clearance_field_m, segments_free
from scoutgcs.planning.path2d.astar8 import AStar8Planner
from scoutgcs.planning.path2d.base import Planner2D, PlanningProblem, PlanStatus
from scoutgcs.planning.path2d.default import DefaultPlanner
from scoutgcs.planning.path2d.seed import SeedPlanner
from scoutgcs.trajectory import GridSpec
from tests.strategies import planning_problems

PLANNERS: list[Planner2D] = [DefaultPlanner(), AStar8Planner(), SeedPlanner()]
"""Every planner the suite checks; a new planner adds itself here."""

COMPLETE = {"default", "astar8"}
"""Planners that promise to reach whenever a path exists (the rest may report STUCK)."""


def rows_problem(
    rows: list[str], start_m: tuple[float, float], target_m: tuple[float, float], **kw: object
) -> PlanningProblem:
    """A problem from a text map: '#' blocked, '.' free; first row = north edge; 1 m cells."""
    mask = np.array([[c == "#" for c in row] for row in rows], dtype=bool)
    blocked = np.ascontiguousarray(mask[::-1].T)  # rows run north to south, arrays are [ix, iy]
    grid = GridSpec(blocked.shape, 1.0)
    return PlanningProblem(
        grid,
        blocked,
        clearance_field_m(blocked, 1.0),
        start_m,
        target_m,
        **kw,  # type: ignore[arg-type]
    )


WALL = [
    "..........",
    "..........",
    "....#.....",
    "....#.....",
    "....#.....",
    "....#.....",
    "....#.....",
    "..........",
]

ENCLOSED = [
    "..........",
    "..#####...",
    "..#...#...",
    "..#...#...",
    "..#####...",
    "..........",
]


def assert_valid_path(problem: PlanningProblem, points: np.ndarray) -> None:
    assert np.array_equal(points[0], np.asarray(problem.start_m))
    assert np.array_equal(points[-1], np.asarray(problem.target_m))
    assert segments_free(problem.blocked, problem.grid, points[:-1], points[1:]).all()


@pytest.fixture(params=PLANNERS, ids=lambda p: p.name)
def planner(request: pytest.FixtureRequest) -> Planner2D:
    return request.param  # type: ignore[no-any-return]


def test_path_starts_and_ends_exactly_at_the_endpoints(planner: Planner2D) -> None:
    problem = rows_problem(WALL, (1.3, 3.7), (8.9, 4.1))
    result = planner.plan(problem)
    if planner.name in COMPLETE:
        assert result.status is PlanStatus.REACHED
    if result.status is PlanStatus.REACHED:
        assert result.path is not None
        assert_valid_path(problem, result.path.points_m)


def test_every_leg_is_free_and_not_shorter_than_the_straight_line(planner: Planner2D) -> None:
    problem = rows_problem(WALL, (2.5, 4.5), (7.5, 4.5))
    result = planner.plan(problem)
    if planner.name in COMPLETE:  # so the checks below run at least for these
        assert result.status is PlanStatus.REACHED
    if result.status is PlanStatus.REACHED:
        assert result.path is not None
        assert_valid_path(problem, result.path.points_m)
        assert result.path.length_m >= 5.0 - 1e-9
        # The wall is in the way, so the straight line is not possible.
        assert result.path.length_m > 5.0 + 0.1


def test_enclosed_target_is_unreachable(planner: Planner2D) -> None:
    problem = rows_problem(ENCLOSED, (0.5, 0.5), (4.5, 3.5))
    result = planner.plan(problem)
    assert result.status is not PlanStatus.REACHED
    if planner.name in COMPLETE:
        assert result.status is PlanStatus.UNREACHABLE


def test_start_in_an_obstacle_is_invalid_start(planner: Planner2D) -> None:
    problem = rows_problem(WALL, (4.5, 4.5), (8.5, 1.5))
    result = planner.plan(problem)
    assert result.status is PlanStatus.INVALID_START
    assert "(4.50, 4.50)" in result.message and "clearance" in result.message


def test_target_outside_the_map_is_invalid_target(planner: Planner2D) -> None:
    problem = rows_problem(WALL, (0.5, 0.5), (10.5, 1.5))
    result = planner.plan(problem)
    assert result.status is PlanStatus.INVALID_TARGET
    assert "(10.50, 1.50)" in result.message and "outside" in result.message


def test_via_points_are_visited_in_order(planner: Planner2D) -> None:
    via = ((8.5, 7.5), (0.5, 7.5))
    problem = rows_problem(WALL, (0.5, 0.5), (9.5, 0.5), via_m=via)
    result = planner.plan(problem)
    if planner.name in COMPLETE:
        assert result.status is PlanStatus.REACHED
    if result.status is PlanStatus.REACHED:
        assert result.path is not None
        pts = [tuple(p) for p in result.path.points_m]
        assert_valid_path(problem, result.path.points_m)
        assert pts.index(via[0]) < pts.index(via[1])


@settings(max_examples=25)
@given(problem=planning_problems(), index=st.integers(0, len(PLANNERS) - 1))
def test_no_planner_claims_reached_on_a_colliding_path(
    problem: PlanningProblem, index: int
) -> None:
    result = PLANNERS[index].plan(problem)
    if result.status is PlanStatus.REACHED:
        assert result.path is not None
        assert_valid_path(problem, result.path.points_m)
        straight_m = float(np.hypot(*np.subtract(problem.target_m, problem.start_m)))
        assert result.path.length_m >= straight_m - 1e-9
