"""Share a task over a fleet: contiguous runs of the task order, balanced, one altitude band each,
and one take-off and landing point each.

Each vehicle flies its own contiguous run of the task order (survey lanes of neighbouring cells,
or consecutive sites of the best tour), chosen so the longest share is as short as possible. The
vehicles' transits may still cross, so each one also flies its own altitude band, vehicle k at
``FLEET_ALT_SEPARATION_M`` x k above the scouting height (higher means a wider footprint, so
the lane spacing laid for the lowest vehicle still covers). On the ground the bands do not
separate them, so each vehicle also takes off from and lands on its own point.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import NDArray

from scoutgcs.config import FLEET_ALT_SEPARATION_M
from scoutgcs.errors import ConfigError
from scoutgcs.tasks.split import PieceCost, balanced_pieces
from scoutgcs.trajectory import FloatArray

LAUNCH_SEARCH_RINGS = 40
"""How many lattice rings around --start are searched for free launch points."""


def fleet_shares(n_units: int, vehicles: int, cost: PieceCost) -> list[tuple[int, int]]:
    """Contiguous (start, stop) runs of units per vehicle, the largest estimated cost least."""
    if vehicles < 1:
        raise ConfigError(f"--vehicles {vehicles}: expected at least 1")
    if vehicles > n_units:
        raise ConfigError(
            f"--vehicles {vehicles}: the task has only {n_units} units of work to share"
        )
    return balanced_pieces(n_units, vehicles, cost)


def fleet_heights_m(scout_height_m: float, vehicles: int) -> list[float]:
    """The altitude band of each vehicle (its scouting height)."""
    return [scout_height_m + k * FLEET_ALT_SEPARATION_M for k in range(vehicles)]


def spread_launch_points(
    start_xy_m: tuple[float, float],
    vehicles: int,
    spacing_m: float,
    usable: Callable[[FloatArray], NDArray[np.bool_]],
) -> list[tuple[float, float]]:
    """``vehicles`` take-off points around ``start_xy_m``, each at least ``spacing_m`` from every
    other: the first at the start itself, the others the nearest usable points of a triangular
    lattice of that spacing (any two lattice points are at least one spacing apart).

    ``usable`` says which candidate points (K, 2) a vehicle may stand on (on the map, free).
    """
    sx, sy = float(start_xy_m[0]), float(start_xy_m[1])
    if vehicles <= 1:
        return [(sx, sy)]
    r = LAUNCH_SEARCH_RINGS
    steps = np.arange(-r, r + 1, dtype=np.float64)
    gi, gj = np.meshgrid(steps, steps, indexing="ij")
    i, j = gi.ravel(), gj.ravel()
    dx = spacing_m * (i + j / 2.0)
    dy = spacing_m * (j * math.sqrt(3.0) / 2.0)
    # Nearest first; equal distances in order of angle, so the choice is reproducible.
    order = np.lexsort((np.round(np.arctan2(dy, dx), 9), np.round(np.hypot(dx, dy), 6)))
    candidates = np.column_stack([sx + dx[order], sy + dy[order]])
    ok = np.asarray(usable(candidates[1:]), dtype=bool)
    chosen = [(sx, sy), *((float(x), float(y)) for x, y in candidates[1:][ok][: vehicles - 1])]
    if len(chosen) < vehicles:
        raise ConfigError(
            f"--vehicles {vehicles}: no room for {vehicles} launch points {spacing_m:g} m apart "
            "around --start; give --launch X,Y once per vehicle"
        )
    return chosen


def check_launch_points(points_m: Sequence[tuple[float, float]], spacing_m: float) -> None:
    """Refuse given launch points closer than ``spacing_m`` to each other."""
    for a in range(len(points_m)):
        for b in range(a + 1, len(points_m)):
            d = math.dist(points_m[a], points_m[b])
            if d < spacing_m:
                raise ConfigError(
                    f"--launch {a + 1} and {b + 1} are {d:.1f} m apart: each vehicle needs its "
                    f"own take-off and landing point, at least {spacing_m:g} m from the others"
                )
