"""Site ordering on flown distances, and cutting an ordered task into sorties and shares."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from scoutgcs.errors import PlanningError, UnreachableError
from scoutgcs.fleet.assign import fleet_heights_m, fleet_shares
from scoutgcs.tasks.sites import (
    best_order,
    distance_table,
    exact_order,
    heuristic_order,
    route_length_m,
)
from scoutgcs.tasks.split import balanced_pieces, sorties
from scoutgcs.trajectory import GridSpec


def _points_table(points: np.ndarray) -> np.ndarray:
    return np.linalg.norm(points[:, None, :] - points[None, :, :], axis=2)


@st.composite
def _tables(draw: st.DrawFn, max_sites: int = 7) -> np.ndarray:
    k = draw(st.integers(0, max_sites))
    coords = draw(
        st.lists(
            st.tuples(st.integers(0, 100), st.integers(0, 100)), min_size=k + 2, max_size=k + 2
        )
    )
    return _points_table(np.asarray(coords, dtype=float))


def _brute_force_m(table: np.ndarray) -> float:
    k = len(table) - 2
    return min(route_length_m(table, list(p)) for p in itertools.permutations(range(1, k + 1)))


@settings(max_examples=60, deadline=None)
@given(_tables())
def test_exact_order_is_as_short_as_every_permutation(table: np.ndarray) -> None:
    order = exact_order(table)
    assert sorted(order) == list(range(1, len(table) - 1))
    assert route_length_m(table, order) == pytest.approx(_brute_force_m(table), abs=1e-9)


@settings(max_examples=40, deadline=None)
@given(_tables(max_sites=7))
def test_local_search_visits_every_site_once_and_never_beats_the_exact_order(
    table: np.ndarray,
) -> None:
    order = heuristic_order(table)
    assert sorted(order) == list(range(1, len(table) - 1))
    assert route_length_m(table, order) >= route_length_m(table, exact_order(table)) - 1e-9


def test_local_search_undoes_a_crossing_on_a_circle() -> None:
    angles = np.linspace(0, 2 * np.pi, 31)[:-1]
    ring = np.column_stack([np.cos(angles), np.sin(angles)]) * 100
    rng = np.random.default_rng(3)
    pts = np.vstack([[0.0, -100.0], ring[rng.permutation(30)], [0.0, -100.0]])
    table = _points_table(pts)
    order = best_order(table)  # 30 sites: the local search
    circumference = 2 * np.pi * 100
    # The best tour goes round the ring once (plus the short hop from the start point on it).
    assert route_length_m(table, order) < circumference * 1.05


def test_distance_table_goes_around_a_wall_and_names_an_enclosed_site() -> None:
    grid = GridSpec((60, 60), 1.0)
    blocked = np.zeros(grid.shape, bool)
    blocked[30, 0:55] = True  # a wall with a gap at the north end
    table = distance_table(blocked, grid, (10.0, 10.0), [(50.0, 10.0)], (10.0, 10.0))
    # The shortest way is over the wall's end at (30.5, 55): two straight pieces.
    around_m = np.hypot(20.5, 45.0) + np.hypot(19.5, 45.0)
    assert around_m - 1.0 <= table.metres[0, 1] <= around_m * 1.05
    assert np.allclose(table.metres, table.metres.T)
    blocked[40:50, 40] = blocked[40:50, 50] = blocked[40, 40:51] = blocked[50, 40:51] = True
    with pytest.raises(UnreachableError, match=r"site 2 \(45.00, 45.00\) m"):
        distance_table(blocked, grid, (10.0, 10.0), [(50.0, 10.0), (45.0, 45.0)], (10.0, 10.0))


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(0.1, 100.0), min_size=1, max_size=9), st.integers(1, 4))
def test_balanced_pieces_minimise_the_largest_share(costs: list[float], n: int) -> None:
    prefix = np.concatenate([[0.0], np.cumsum(costs)])

    def cost(i: int, j: int) -> float:
        return float(prefix[j] - prefix[i]) + 5.0

    pieces = balanced_pieces(len(costs), n, cost)
    assert pieces[0][0] == 0 and pieces[-1][1] == len(costs)
    assert all(a[1] == b[0] for a, b in itertools.pairwise(pieces))
    k = min(n, len(costs))
    best = min(
        max(cost(i, j) for i, j in itertools.pairwise([0, *cuts, len(costs)]))
        for cuts in itertools.combinations(range(1, len(costs)), k - 1)
    )
    assert max(cost(i, j) for i, j in pieces) == pytest.approx(best)


def test_sorties_each_fit_and_a_unit_too_big_alone_is_named() -> None:
    sizes = [3.0, 4.0, 2.0, 6.0, 1.0]

    def plan(i: int, j: int) -> list[int]:
        return list(range(i, j))

    def total(f: list[int]) -> float:
        return sum(sizes[k] for k in f)

    flights = sorties(
        len(sizes),
        lambda i, j: sum(sizes[i:j]) <= 7.0,
        plan,
        lambda f: total(f) <= 7.0,
        lambda i, f: f"unit {i}",
    )
    assert [k for f in flights for k in f] == list(range(5))
    assert all(total(f) <= 7.0 for f in flights) and len(flights) == 3
    with pytest.raises(PlanningError, match="unit 3"):
        sorties(5, lambda i, j: False, plan, lambda f: total(f) <= 5.0, lambda i, f: f"unit {i}")


def test_fleet_shares_refuse_more_vehicles_than_work_and_stack_altitude_bands() -> None:
    with pytest.raises(Exception, match="only 2 units"):
        fleet_shares(2, 3, lambda i, j: float(j - i))
    heights = fleet_heights_m(35.0, 3)
    assert heights[0] == 35.0 and np.all(np.diff(heights) > 0)
