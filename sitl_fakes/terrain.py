"""The vehicle side of the MAVLink terrain protocol, as ArduPilot's AP_Terrain behaves.

After a mission with terrain-frame items is stored, the fake needs the ground under each of
them. Like ArduPilot it works in blocks of 28 x 32 points (north x east) at ``spacing_m``, laid
on a lattice counted from the whole-degree corner south-west of the point, 24 x 28 points apart
(neighbouring blocks overlap, so a point inside a block can always be interpolated). It sends a
TERRAIN_REQUEST for every block with grids missing (mask of 56 bits), again every
``rerequest_s`` until complete, and checks each TERRAIN_DATA: a corner and spacing it asked for,
a grid bit it still lacks, 16 heights. What it stores can be read back with :meth:`height_at`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from scoutgcs.mission.geo import GeoOrigin, enu2geodetic, geodetic2enu

__all__ = ["TerrainBlockStore", "VehicleTerrain"]

BLOCK_POINTS_NORTH = 28
BLOCK_POINTS_EAST = 32
BLOCK_STEP_NORTH = 24
BLOCK_STEP_EAST = 28
"""Points per block, and the lattice step between block corners (AP_Terrain's numbers)."""
GRID_BITS = 56
"""8 x 7 grids of 4 x 4 points per block, as the protocol defines them (kept apart from the
ground station's code on purpose: the fake checks it, it does not share it)."""
FULL_MASK = (1 << GRID_BITS) - 1


@dataclass
class TerrainBlockStore:
    """One block: its corner (degE7), the heights received so far, and which grids arrived."""

    lat_e7: int
    lon_e7: int
    heights_m: np.ndarray = field(
        default_factory=lambda: np.full((BLOCK_POINTS_NORTH, BLOCK_POINTS_EAST), np.nan)
    )
    received: int = 0

    @property
    def complete(self) -> bool:
        return self.received == FULL_MASK


@dataclass
class VehicleTerrain:
    """Terrain the fake vehicle wants and holds; counters say what the ground station sent."""

    spacing_m: int = 100
    rerequest_s: float = 0.5
    blocks: dict[tuple[int, int], TerrainBlockStore] = field(default_factory=dict)
    requests_sent: int = 0
    data_accepted: int = 0
    data_rejected: list[str] = field(default_factory=list)
    _next_request_s: float = 0.0

    def _corner_e7(self, lat_deg: float, lon_deg: float) -> tuple[int, int]:
        base = GeoOrigin(math.floor(lat_deg), math.floor(lon_deg))
        east, north, _ = (float(v) for v in geodetic2enu(lat_deg, lon_deg, 0.0, base))
        n = math.floor(north / (BLOCK_STEP_NORTH * self.spacing_m))
        e = math.floor(east / (BLOCK_STEP_EAST * self.spacing_m))
        lat, lon, _ = enu2geodetic(
            np.array(
                [e * BLOCK_STEP_EAST * self.spacing_m, n * BLOCK_STEP_NORTH * self.spacing_m, 0.0]
            ),
            base,
        )
        return round(float(lat) * 1e7), round(float(lon) * 1e7)

    def want(self, points_deg: list[tuple[float, float]]) -> None:
        """Ask for the blocks under these (lat, lon) points (and send requests at once)."""
        for lat, lon in points_deg:
            key = self._corner_e7(lat, lon)
            self.blocks.setdefault(key, TerrainBlockStore(*key))
        self._next_request_s = 0.0

    @property
    def complete(self) -> bool:
        return bool(self.blocks) and all(b.complete for b in self.blocks.values())

    def due_requests(self, now_s: float) -> list[tuple[int, int, int, int]]:
        """(lat_e7, lon_e7, spacing, mask) of every incomplete block, when a request is due."""
        if now_s < self._next_request_s:
            return []
        self._next_request_s = now_s + self.rerequest_s
        out = [
            (b.lat_e7, b.lon_e7, self.spacing_m, FULL_MASK & ~b.received)
            for b in self.blocks.values()
            if not b.complete
        ]
        self.requests_sent += len(out)
        return out

    def on_data(
        self, lat_e7: int, lon_e7: int, spacing_m: int, gridbit: int, data: list[int]
    ) -> bool:
        """Store one TERRAIN_DATA if it answers an outstanding request; False (and a reason in
        ``data_rejected``) otherwise."""
        block = self.blocks.get((lat_e7, lon_e7))
        problem = None
        if block is None:
            problem = f"corner {lat_e7},{lon_e7} was never requested"
        elif spacing_m != self.spacing_m:
            problem = f"spacing {spacing_m} m, asked for {self.spacing_m} m"
        elif not 0 <= gridbit < GRID_BITS:
            problem = f"grid bit {gridbit} outside 0..{GRID_BITS - 1}"
        elif len(data) != 16:
            problem = f"{len(data)} heights, expected 16"
        if problem is not None or block is None:
            self.data_rejected.append(problem or "unknown block")
            return False
        north0 = gridbit // 8 * 4
        east0 = gridbit % 8 * 4
        for i, h in enumerate(data):
            block.heights_m[north0 + i // 4, east0 + i % 4] = float(h)
        block.received |= 1 << gridbit
        self.data_accepted += 1
        return True

    def height_at(self, lat_deg: float, lon_deg: float) -> float:
        """Bilinear ground height AMSL from the received grids (NaN where they are missing)."""
        for block in self.blocks.values():
            origin = GeoOrigin(block.lat_e7 * 1e-7, block.lon_e7 * 1e-7)
            east, north, _ = (float(v) for v in geodetic2enu(lat_deg, lon_deg, 0.0, origin))
            fn, fe = north / self.spacing_m, east / self.spacing_m
            if not (0 <= fn < BLOCK_POINTS_NORTH - 1 and 0 <= fe < BLOCK_POINTS_EAST - 1):
                continue
            i, j = int(fn), int(fe)
            tn, te = fn - i, fe - j
            h = block.heights_m
            return float(
                (1 - tn) * ((1 - te) * h[i, j] + te * h[i, j + 1])
                + tn * ((1 - te) * h[i + 1, j] + te * h[i + 1, j + 1])
            )
        return math.nan
