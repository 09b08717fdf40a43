"""Share a task over a fleet: contiguous runs of the task order, balanced, one altitude band each.

Each vehicle flies its own contiguous run of the task order (survey lanes of neighbouring cells,
or consecutive sites of the best tour), chosen so the longest share is as short as possible. The
vehicles' transits may still cross, so each one also flies its own altitude band, vehicle k at
``FLEET_ALT_SEPARATION_M`` x k above the scouting height (higher means a wider footprint, so
the lane spacing laid for the lowest vehicle still covers).
"""

from __future__ import annotations

from scoutgcs.config import FLEET_ALT_SEPARATION_M
from scoutgcs.errors import ConfigError
from scoutgcs.tasks.split import PieceCost, balanced_pieces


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
