"""Cut an ordered task into pieces: sorties within the endurance, or shares for a fleet.

A task is a sequence of units (survey lanes, sites) in flight order. A piece is a contiguous run
of units, flown from the take-off point and back. Pieces are cut on cost estimates first, then
each is planned; a planned sortie over the limit gives its last unit to the next sortie.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TypeVar

from scoutgcs.errors import PlanningError

T = TypeVar("T")

PieceCost = Callable[[int, int], float]
"""Estimated cost (metres or seconds) of flying units [i, j) from take-off and back."""


def balanced_pieces(n_units: int, n_pieces: int, cost: PieceCost) -> list[tuple[int, int]]:
    """``n_pieces`` contiguous runs covering every unit, minimising the largest run's cost.

    Linear partition by dynamic programming over (units, pieces): exact for the estimate, and
    cheap for the tens to hundreds of units a task has.
    """
    if n_pieces < 1:
        raise ValueError(f"need at least one piece, got {n_pieces}")
    k = min(n_pieces, n_units)
    inf = float("inf")
    # best[p][j]: least largest cost splitting units [0, j) into p runs; cut[p][j] its last cut.
    best = [[inf] * (n_units + 1) for _ in range(k + 1)]
    cut = [[0] * (n_units + 1) for _ in range(k + 1)]
    best[0][0] = 0.0
    for p in range(1, k + 1):
        for j in range(p, n_units + 1):
            for i in range(p - 1, j):
                value = max(best[p - 1][i], cost(i, j))
                if value < best[p][j]:
                    best[p][j], cut[p][j] = value, i
    pieces: list[tuple[int, int]] = []
    j = n_units
    for p in range(k, 0, -1):
        i = cut[p][j]
        pieces.append((i, j))
        j = i
    return pieces[::-1]


def sorties(
    n_units: int,
    fits: Callable[[int, int], bool],
    plan: Callable[[int, int], T],
    planned_fits: Callable[[T], bool],
    too_big: Callable[[int, T], str],
) -> list[T]:
    """Plan the task as few sorties as the estimate allows, each one fitting when planned.

    ``fits(i, j)`` judges the estimate for units [i, j), ``planned_fits`` the planned flight;
    a unit that does not fit even alone raises PlanningError with ``too_big(i, flight)``.
    """
    flights: list[T] = []
    i = 0
    while i < n_units:
        j = i + 1
        while j < n_units and fits(i, j + 1):
            j += 1
        while True:
            flight = plan(i, j)
            if planned_fits(flight):
                break
            if j == i + 1:
                raise PlanningError(too_big(i, flight))
            j -= 1
        flights.append(flight)
        i = j
    return flights
