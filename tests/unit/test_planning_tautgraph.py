"""The bulk taut-graph search: the oracle on small maps, the A* on dense ones, many corners."""

from __future__ import annotations

import itertools
import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from scoutgcs.config import EXACT_CORNER_OFFSET_M, EXACT_MAX_CANDIDATES
from scoutgcs.planning.geometry import clearance_field_m, segments_free
from scoutgcs.planning.path2d.base import PlanningProblem, PlanStatus
from scoutgcs.planning.path2d.default import DefaultPlanner
from scoutgcs.planning.path2d.tautgraph import taut_graph_path
from scoutgcs.planning.path2d.visgraph import convex_corners, shortest_path
from scoutgcs.trajectory import GridSpec
from tests.exact_oracle import oracle_length_cells
from tests.strategies import planning_problems

FLOAT_NOISE_M = 1e-6
OLD_CAP_CANDIDATES = 8_000
"""Above this many corners in reach the planner used to keep its grid path."""


def _bulk_length_m(
    blocked: np.ndarray, grid: GridSpec, s: np.ndarray, t: np.ndarray
) -> tuple[float, int]:
    """Length of the bulk search over every corner of the map (``inf`` when it finds none), and
    its number of bends."""
    corners = convex_corners(blocked, grid)
    bound_m = 4.0 * blocked.size * grid.resolution_m
    pts = taut_graph_path(
        blocked, grid, s, t, bound_m, corners.vertex_cells, corners.towards, corners.bend_m
    )
    if pts is None:
        return math.inf, 0
    assert segments_free(blocked, grid, pts[:-1], pts[1:]).all()
    assert np.array_equal(pts[0], s) and np.array_equal(pts[-1], t)
    return float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum()), len(pts) - 2


@settings(max_examples=150, deadline=None)
@given(
    problem=planning_problems(max_side=16),
    resolution_m=st.sampled_from([1.0, 0.5, 2.5]),
    origin_m=st.sampled_from([(0.0, 0.0), (-7.25, 3.5)]),
)
def test_bulk_graph_matches_the_brute_force_oracle(
    problem: PlanningProblem, resolution_m: float, origin_m: tuple[float, float]
) -> None:
    blocked = problem.blocked
    grid = GridSpec(blocked.shape, resolution_m, origin_m)
    origin = np.asarray(origin_m)
    s = origin + resolution_m * np.asarray(problem.start_m)
    t = origin + resolution_m * np.asarray(problem.target_m)
    if not segments_free(blocked, grid, np.stack([s, t]), np.stack([s, t])).all():
        return  # an end touching a blocked square: no planner starts there
    if segments_free(blocked, grid, s[None], t[None])[0]:
        return  # the caller answers a straight line itself
    oracle_m = resolution_m * oracle_length_cells(blocked, problem.start_m, problem.target_m)
    length_m, bends = _bulk_length_m(blocked, grid, s, t)
    if not math.isfinite(oracle_m):
        assert not math.isfinite(length_m)
        return
    # Each bend sits EXACT_CORNER_OFFSET_M off its corner: at most twice that longer per bend,
    # which on a path of a metre or two is more than the relative tolerance.
    slack_m = 2 * EXACT_CORNER_OFFSET_M * bends + FLOAT_NOISE_M
    assert oracle_m - FLOAT_NOISE_M <= length_m <= 1.002 * oracle_m + slack_m


def test_bulk_graph_and_astar_agree_on_dense_random_maps() -> None:
    # 25 % scattered cells: every corner has many near neighbours and a few long sight lines.
    for seed in range(6):
        rng = np.random.default_rng(seed)
        blocked = rng.random((40, 40)) < 0.25
        blocked[:2, :2] = blocked[-2:, -2:] = False
        grid = GridSpec(blocked.shape, 1.0)
        s, t = np.array([0.5, 0.5]), np.array([39.5, 39.5])
        astar = shortest_path(blocked, grid, (0.5, 0.5), (39.5, 39.5), 80.0)
        bulk_m, _ = _bulk_length_m(blocked, grid, s, t)
        if astar is None:
            assert not math.isfinite(bulk_m)
            continue
        assert astar.candidates < 2_000  # the A* answered, not the bulk search
        assert math.isclose(bulk_m, astar.length_m, rel_tol=1e-12)


def _wall_in_a_field() -> tuple[PlanningProblem, float]:
    """A 300 x 130 field of 25 % scattered cells with a wall across it, kept clear 2 m around the
    analytic shortest path over the wall's top: that path's length is the exact optimum (more
    obstacles never shorten it, and none touches it)."""
    rng = np.random.default_rng(5)
    blocked = rng.random((300, 130)) < 0.25
    path = np.array([(100.5, 50.5), (150.0, 100.0), (151.0, 100.0), (200.5, 50.5)])
    centres = np.argwhere(blocked) + 0.5
    gap = np.full(len(centres), np.inf)
    for a, b in itertools.pairwise(path):
        d = b - a
        along = np.clip((centres - a) @ d / (d @ d), 0.0, 1.0)
        gap = np.minimum(gap, np.linalg.norm(centres - (a + along[:, None] * d), axis=1))
    cells = np.argwhere(blocked)[gap < 2.0]
    blocked[cells[:, 0], cells[:, 1]] = False
    blocked[150, :100] = True
    grid = GridSpec(blocked.shape, 1.0)
    problem = PlanningProblem(
        grid, blocked, clearance_field_m(blocked, 1.0), (100.5, 50.5), (200.5, 50.5)
    )
    infimum_m = float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())
    return problem, infimum_m


def test_more_corners_than_the_old_cap_still_give_the_exact_length() -> None:
    problem, infimum_m = _wall_in_a_field()
    found = shortest_path(
        problem.blocked, problem.grid, problem.start_m, problem.target_m, 1.35 * infimum_m
    )
    assert found is not None
    assert OLD_CAP_CANDIDATES < found.candidates <= EXACT_MAX_CANDIDATES
    assert infimum_m <= found.length_m <= infimum_m + 4 * EXACT_CORNER_OFFSET_M
    assert len(found.points_m) == 4  # start, the wall's two top corners, target
    pts = found.points_m
    assert segments_free(problem.blocked, problem.grid, pts[:-1], pts[1:]).all()


def test_the_planner_is_exact_on_the_wall_in_a_field() -> None:
    problem, infimum_m = _wall_in_a_field()
    result = DefaultPlanner().plan(problem)
    assert result.status is PlanStatus.REACHED and result.path is not None
    assert result.stats["exact"] == 1.0
    assert infimum_m <= result.path.length_m <= infimum_m + 4 * EXACT_CORNER_OFFSET_M


def _street_grid(blocks: int, block_cells: int = 4, street_cells: int = 2) -> np.ndarray:
    """A regular city of square blocks: long open streets keep the bulk search's sectors open."""
    period = block_cells + street_cells
    side = blocks * period + street_cells
    blocked = np.zeros((side, side), dtype=bool)
    for i in range(blocks):
        for j in range(blocks):
            x0, y0 = street_cells + i * period, street_cells + j * period
            blocked[x0 : x0 + block_cells, y0 : y0 + block_cells] = True
    blocked[street_cells + 2 * period : street_cells + 3 * period, : side - 4] = True  # a long wall
    return blocked


def test_the_compiled_astar_proves_the_street_grid_the_bulk_search_runs_out_on() -> None:
    blocked = _street_grid(30)
    grid = GridSpec(blocked.shape, 1.0)
    side = blocked.shape[0]
    s, t = (1.0, 1.0), (side - 1.0, side - 1.0)
    bound_m = 2.0 * math.dist(s, t)
    found = shortest_path(blocked, grid, s, t, bound_m, max_work=1e5)
    assert found is not None and found.proven and found.expansions > 0
    pts = found.points_m
    assert segments_free(blocked, grid, pts[:-1], pts[1:]).all()
    unlimited = shortest_path(
        blocked, grid, s, t, bound_m, max_work=math.inf, astar_max_candidates=0
    )
    assert unlimited is not None and unlimited.proven and unlimited.expansions == 0
    assert math.isclose(found.length_m, unlimited.length_m, rel_tol=1e-12)


def test_past_its_work_budget_the_bulk_search_keeps_a_free_path_and_says_it_is_unproven() -> None:
    blocked = _street_grid(30)
    grid = GridSpec(blocked.shape, 1.0)
    side = blocked.shape[0]
    s, t = (1.0, 1.0), (side - 1.0, side - 1.0)
    problem = PlanningProblem(grid, blocked, clearance_field_m(blocked, 1.0), s, t)
    grid_path = DefaultPlanner(exact_max_candidates=0).plan(problem).path
    assert grid_path is not None
    bound_m = grid_path.length_m
    proven = shortest_path(blocked, grid, s, t, bound_m, guide_m=grid_path.points_m)
    assert proven is not None and proven.proven
    bulk = {"guide_m": grid_path.points_m, "astar_max_candidates": 0}
    # Room for the tube pass but not for the full one: the tube's path, checked, not proven.
    spent = shortest_path(blocked, grid, s, t, bound_m, max_work=1e8, **bulk)  # type: ignore[arg-type]
    assert spent is not None and not spent.proven
    pts = spent.points_m
    assert segments_free(blocked, grid, pts[:-1], pts[1:]).all()
    assert proven.length_m - FLOAT_NOISE_M <= spent.length_m <= bound_m + FLOAT_NOISE_M
    # No room even for the tube: nothing, so the caller keeps its grid path.
    assert (
        shortest_path(blocked, grid, s, t, bound_m, max_work=1e5, **bulk)  # type: ignore[arg-type]
        is None
    )
