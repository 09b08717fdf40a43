"""The paper's seed method: it reaches open targets, and reports STUCK / COLLIDED honestly."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from scoutgcs.config import PAPER_STEP_CELLS
from scoutgcs.planning.geometry import clearance_field_m, inflate, segments_free
from scoutgcs.planning.path2d.base import PlanningProblem, PlanStatus
from scoutgcs.planning.path2d.seed import SeedPlanner, reduce_path, target_weight
from scoutgcs.trajectory import GridSpec

RADIUS_M = 1.0


def _problem(
    raw: np.ndarray,
    start: tuple[float, float],
    target: tuple[float, float],
    via: tuple[tuple[float, float], ...] = (),
    resolution_m: float = 1.0,
) -> PlanningProblem:
    grid = GridSpec(raw.shape, resolution_m)  # type: ignore[arg-type]
    blocked = inflate(raw, resolution_m, RADIUS_M)
    return PlanningProblem(
        grid, blocked, clearance_field_m(raw, resolution_m), start, target, via_m=via
    )


def _steps_within_limit(points: np.ndarray, resolution_m: float = 1.0) -> bool:
    steps = np.linalg.norm(np.diff(points, axis=0), axis=1)
    return bool(np.all(steps <= PAPER_STEP_CELLS * resolution_m + 1e-6))


def test_open_field_reaches_target_exactly_in_short_steps() -> None:
    raw = np.zeros((40, 40), dtype=bool)
    result = SeedPlanner(reduce=False).plan(_problem(raw, (2.0, 3.0), (37.5, 31.0)))
    assert result.status is PlanStatus.REACHED and result.status
    assert result.path is not None
    pts = result.path.points_m
    assert pts[0].tolist() == [2.0, 3.0] and pts[-1].tolist() == [37.5, 31.0]
    assert _steps_within_limit(pts)
    straight = math.hypot(35.5, 28.0)
    assert result.path.length_m == pytest.approx(straight, rel=1e-3)


def test_slides_around_an_obstacle_met_at_an_angle() -> None:
    raw = np.zeros((60, 60), dtype=bool)
    raw[25:35, 10:40] = True
    result = SeedPlanner(reduce=False).plan(_problem(raw, (5.5, 50.5), (50.0, 5.0)))
    assert result.status is PlanStatus.REACHED
    assert result.path is not None
    pts = result.path.points_m
    assert _steps_within_limit(pts)
    problem = _problem(raw, (5.5, 50.5), (50.0, 5.0))
    assert segments_free(problem.blocked, problem.grid, pts[:-1], pts[1:]).all()


def test_wall_met_head_on_is_stuck_and_says_where() -> None:
    raw = np.zeros((60, 60), dtype=bool)
    raw[25:35, 10:40] = True
    result = SeedPlanner().plan(_problem(raw, (5.0, 25.0), (55.0, 25.0)))
    assert result.status is PlanStatus.STUCK and not result.status
    assert result.path is not None
    end = result.path.points_m[-1]
    assert end[0] < 24.0  # stopped in front of the inflated wall, not through it
    assert f"stuck at ({end[0]:.2f}, {end[1]:.2f}) m" in result.message
    assert "55.00, 25.00" in result.message


def test_weak_occupancy_weight_collides_and_names_the_first_bad_leg() -> None:
    raw = np.zeros((40, 30), dtype=bool)
    raw[18:22, :22] = True  # reachable round the far end, but the weak weight goes straight on
    problem = _problem(raw, (5.0, 10.0), (35.0, 10.0))
    result = SeedPlanner(occ_weight=0.01).plan(problem)
    assert result.status is PlanStatus.COLLIDED
    assert result.path is not None
    pts = result.path.points_m
    free = segments_free(problem.blocked, problem.grid, pts[:-1], pts[1:])
    first = int(np.argmin(free))
    assert free[:first].all() and not free[first]
    assert f"leg {first} from ({pts[first, 0]:.2f}, {pts[first, 1]:.2f})" in result.message


def test_via_points_are_visited_in_order() -> None:
    raw = np.zeros((40, 40), dtype=bool)
    via = ((30.0, 5.0), (30.0, 30.0))
    result = SeedPlanner().plan(_problem(raw, (3.0, 3.0), (5.0, 35.0), via))
    assert result.status is PlanStatus.REACHED
    assert result.path is not None
    pts = [tuple(p) for p in result.path.points_m.tolist()]
    assert pts.index(via[0]) < pts.index(via[1]) < len(pts) - 1


def test_invalid_start_is_reported_not_planned() -> None:
    raw = np.zeros((20, 20), dtype=bool)
    raw[5, 5] = True
    result = SeedPlanner().plan(_problem(raw, (5.5, 5.5), (15.0, 15.0)))
    assert result.status is PlanStatus.INVALID_START
    assert "start (5.50, 5.50)" in result.message


def test_step_length_scales_with_resolution() -> None:
    raw = np.zeros((40, 40), dtype=bool)
    result = SeedPlanner(reduce=False).plan(
        _problem(raw, (1.0, 1.0), (18.0, 2.0), resolution_m=0.5)
    )
    assert result.status is PlanStatus.REACHED
    assert result.path is not None
    assert _steps_within_limit(result.path.points_m, resolution_m=0.5)
    assert len(result.path) >= math.ceil(17.03 / (PAPER_STEP_CELLS * 0.5))


def test_target_weight_grows_as_the_vehicle_nears_the_target() -> None:
    distances = [500.0, 100.0, 20.0, 5.0, 1.0, 0.0]
    weights = [target_weight(d, PAPER_STEP_CELLS) for d in distances]
    assert weights == sorted(weights)
    assert weights[0] < weights[-1]


@settings(max_examples=15)
@given(st.integers(0, 2**32 - 1))
def test_outcome_is_reported_honestly_on_random_grids(seed: int) -> None:
    rng = np.random.default_rng(seed)
    raw = rng.random((24, 24)) < 0.06
    raw[:3, :3] = False
    raw[-3:, -3:] = False
    problem = _problem(raw, (0.5, 0.5), (23.5, 23.5))
    result = SeedPlanner(reduce=False).plan(problem)
    if result.status is PlanStatus.UNREACHABLE:  # the walls close the target off: no walk at all
        assert result.path is None and "cannot be reached" in result.message
        return
    assert result.status in (PlanStatus.REACHED, PlanStatus.STUCK, PlanStatus.COLLIDED)
    assert result.path is not None
    pts = result.path.points_m
    assert pts[0].tolist() == [0.5, 0.5]
    assert _steps_within_limit(pts)
    free = segments_free(problem.blocked, problem.grid, pts[:-1], pts[1:])
    if result.status is PlanStatus.REACHED:
        assert pts[-1].tolist() == [23.5, 23.5] and free.all()
    elif result.status is PlanStatus.COLLIDED:
        assert not free.all() and pts[-1].tolist() == [23.5, 23.5]
    else:
        assert pts[-1].tolist() != [23.5, 23.5] and result.message


def test_target_behind_a_full_wall_is_unreachable_before_any_step() -> None:
    raw = np.zeros((40, 30), dtype=bool)
    raw[20, :] = True  # a wall across the whole map: the far side is another free region
    result = SeedPlanner().plan(_problem(raw, (5.0, 15.0), (35.0, 15.0)))
    assert result.status is PlanStatus.UNREACHABLE
    assert result.path is None
    assert "target (35.00, 15.00) m cannot be reached from start (5.00, 15.00) m" in result.message


def test_via_point_in_another_free_region_names_that_leg() -> None:
    raw = np.zeros((40, 30), dtype=bool)
    raw[20, :] = True
    problem = _problem(raw, (5.0, 5.0), (5.0, 25.0), via=((35.0, 15.0),))
    result = SeedPlanner().plan(problem)
    assert result.status is PlanStatus.UNREACHABLE
    assert result.message.startswith("via point 0 (35.00, 15.00) m cannot be reached from start")


def _distance_to_polyline_m(points: np.ndarray, line: np.ndarray) -> np.ndarray:
    a, b = line[:-1], line[1:]
    ab = b - a
    t = np.einsum("pkd,kd->pk", points[:, None, :] - a[None], ab) / np.maximum(
        np.einsum("kd,kd->k", ab, ab), 1e-18
    )
    nearest = a[None] + np.clip(t, 0.0, 1.0)[..., None] * ab[None]
    return np.asarray(np.linalg.norm(points[:, None, :] - nearest, axis=2).min(axis=1))


@settings(max_examples=15)
@given(st.integers(0, 2**32 - 1))
def test_a_reached_seed_plan_is_reduced_free_near_the_steps_and_without_repeats(seed: int) -> None:
    rng = np.random.default_rng(seed)
    raw = rng.random((24, 24)) < 0.06
    raw[:3, :3] = False
    raw[-3:, -3:] = False
    problem = _problem(raw, (0.5, 0.5), (23.5, 23.5))
    stepwise = SeedPlanner(reduce=False).plan(problem)
    if stepwise.status is not PlanStatus.REACHED:
        return
    reduced = SeedPlanner().plan(problem)
    assert reduced.status is PlanStatus.REACHED and reduced.path is not None
    assert stepwise.path is not None
    steps, pts = stepwise.path.points_m, reduced.path.points_m
    assert pts[0].tolist() == [0.5, 0.5] and pts[-1].tolist() == [23.5, 23.5]
    assert len(pts) <= len(steps)
    assert segments_free(problem.blocked, problem.grid, pts[:-1], pts[1:]).all()
    assert np.all(np.any(np.diff(pts, axis=0) != 0.0, axis=1))  # no repeated waypoint
    # Every step of the published walk stays within half a cell of the reduced path.
    assert _distance_to_polyline_m(steps, pts).max() <= 0.5 + 1e-9


def test_reduction_drops_the_repeats_of_a_creeping_walk() -> None:
    grid = GridSpec((20, 20), 1.0)
    blocked = np.zeros((20, 20), dtype=bool)
    creeping = np.array([[1.0, 1.0]] * 13 + [[2.0, 2.0]] * 13 + [[15.0, 15.0]])
    reduced = reduce_path(creeping, blocked, grid)
    assert reduced.tolist() == [[1.0, 1.0], [15.0, 15.0]]


def test_reduction_keeps_the_corner_that_a_straight_leg_would_cut() -> None:
    grid = GridSpec((20, 20), 1.0)
    blocked = np.zeros((20, 20), dtype=bool)
    blocked[10, 5] = True  # the square x 10..11, y 5..6
    # A walk that dips 0.4 m under the square: within tolerance, but the chord crosses it.
    walk = np.array([[0.5, 5.2], [10.0, 4.8], [19.5, 5.2]])
    assert not segments_free(blocked, grid, walk[:1], walk[2:]).any()
    reduced = reduce_path(walk, blocked, grid)
    assert segments_free(blocked, grid, reduced[:-1], reduced[1:]).all()
    assert len(reduced) == 3
