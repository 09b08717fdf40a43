"""Blocks to launch sites and vehicles: balanced time, short transits, no shared airspace.

Each block goes to its nearest launch site, so a site's blocks (and the straight transits to
them) lie in that site's Voronoi cell: vehicles of different sites work apart. The vehicles are
shared over the sites by their work; at one site each vehicle flies its own altitude band
(``FLEET_ALT_SEPARATION_M`` apart, the lowest at the scouting height) and takes off from its own
spot ``FLEET_LAUNCH_SPACING_M`` from the others, on free ground (nothing standing within the
vehicle radius: a vertical take-off beside a wall would hit it). A site's blocks go to its
vehicles longest first, each to the vehicle with the least work so far (LPT), and each vehicle
flies its blocks nearest first, one sortie after another with ``CAMPAIGN_TURNAROUND_S`` between
them.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from scoutgcs.campaign.blocks import Block
from scoutgcs.config import (
    CAMPAIGN_TURNAROUND_S,
    FLEET_ALT_SEPARATION_M,
    FLEET_LAUNCH_SPACING_M,
)
from scoutgcs.errors import ConfigError

__all__ = ["Assignment", "VehiclePlan", "assign_blocks"]


@dataclass(frozen=True)
class VehiclePlan:
    """One vehicle of the campaign: its site, take-off spot, band, and blocks in flight order."""

    vehicle: int
    site: int
    launch_m: tuple[float, float]
    scout_height_m: float
    blocks: tuple[int, ...]
    estimated_s: float


@dataclass(frozen=True)
class Assignment:
    vehicles: tuple[VehiclePlan, ...]

    def owner(self, block_id: int) -> tuple[VehiclePlan, int]:
        """The vehicle flying ``block_id`` and its place in that vehicle's order."""
        for v in self.vehicles:
            if block_id in v.blocks:
                return v, v.blocks.index(block_id)
        raise KeyError(block_id)


def _share_vehicles(work_s: Sequence[float], vehicles: int) -> list[int]:
    """Vehicles per site by largest remainder of their work, at least one per site with work."""
    busy = [k for k, w in enumerate(work_s) if w > 0]
    counts = [0] * len(work_s)
    for k in busy:
        counts[k] = 1
    spare = vehicles - len(busy)
    total = sum(work_s)
    if spare > 0 and total > 0:
        ideal = [vehicles * w / total for w in work_s]
        for _ in range(spare):
            k = max(busy, key=lambda s: (ideal[s] - counts[s], -s))
            counts[k] += 1
    return counts


def assign_blocks(
    blocks: Sequence[Block],
    block_s: Sequence[float],
    sites_m: Sequence[tuple[float, float]],
    vehicles: int,
    scout_height_m: float,
    ceiling_m: float,
    usable: Callable[[np.ndarray], np.ndarray] | None = None,
) -> Assignment:
    """Every block to one vehicle; see the module docstring for the rules. ``usable`` says
    which take-off spots (K, 2) stand on free ground (None: all do)."""
    from scoutgcs.fleet.assign import spread_launch_points

    if vehicles < 1:
        raise ConfigError(f"--vehicles {vehicles}: expected at least 1")
    centres = np.array([b.centre_m for b in blocks], dtype=np.float64).reshape(-1, 2)
    sites = np.asarray(sites_m, dtype=np.float64).reshape(-1, 2)
    dist = np.linalg.norm(centres[:, None, :] - sites[None, :, :], axis=2)
    site_of = np.argmin(dist, axis=1)
    work = [
        float(sum(block_s[int(i)] for i in np.flatnonzero(site_of == k))) for k in range(len(sites))
    ]
    busy = sum(1 for w in work if w > 0)
    if vehicles < busy:
        raise ConfigError(
            f"--vehicles {vehicles}: the area is nearest to {busy} launch sites; give at least "
            "one vehicle per site (or fewer --launch sites)"
        )
    counts = _share_vehicles(work, vehicles)
    top = scout_height_m + (max(counts) - 1) * FLEET_ALT_SEPARATION_M
    if top > ceiling_m:
        raise ConfigError(
            f"--vehicles {vehicles}: {max(counts)} vehicles at one launch site need altitude bands "
            f"up to {top:g} m, above the ceiling --max-alt {ceiling_m:g} m; add --launch sites or "
            "lower --height"
        )
    plans: list[VehiclePlan] = []
    for k in range(len(sites)):
        if counts[k] == 0:
            continue
        spots = spread_launch_points(
            (float(sites[k, 0]), float(sites[k, 1])),
            counts[k],
            FLEET_LAUNCH_SPACING_M,
            usable or (lambda p: np.ones(len(p), dtype=bool)),
        )
        mine = [int(i) for i in np.flatnonzero(site_of == k)]
        loads = [0.0] * counts[k]
        owned: list[list[int]] = [[] for _ in range(counts[k])]
        for i in sorted(mine, key=lambda i: (-block_s[i], i)):
            r = min(range(counts[k]), key=lambda r: (loads[r], r))
            owned[r].append(i)
            loads[r] += block_s[i] + CAMPAIGN_TURNAROUND_S
        for r in range(counts[k]):
            order = sorted(owned[r], key=lambda i: (round(float(dist[i, k]), 3), i))
            plans.append(
                VehiclePlan(
                    vehicle=len(plans),
                    site=k,
                    launch_m=spots[r],
                    scout_height_m=scout_height_m + r * FLEET_ALT_SEPARATION_M,
                    blocks=tuple(blocks[i].block_id for i in order),
                    estimated_s=loads[r],
                )
            )
    return Assignment(tuple(plans))
