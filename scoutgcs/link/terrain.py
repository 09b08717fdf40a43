"""The MAVLink terrain protocol, ground side: answer TERRAIN_REQUEST with TERRAIN_DATA.

An ArduPilot vehicle flying terrain-frame items asks the ground station for the heights it lacks:
a TERRAIN_REQUEST names the south-west corner of a block, the grid spacing and a 56-bit mask of
the 4 x 4 grids it wants (8 east x 7 north, row major). Each grid is answered with one
TERRAIN_DATA: 16 heights AMSL in whole metres, point ``i`` at ``i // 4`` spacings north and
``i % 4`` spacings east of the grid's corner, which is itself ``bit % 8`` grids east and
``bit // 8`` grids north of the block's corner (the layout Mission Planner and MAVProxy serve).
The heights come from a plain callable, so the link never touches the planner or the map.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from scoutgcs.config import (
    TERRAIN_GRID_POINTS,
    TERRAIN_GRIDS_EAST,
    TERRAIN_GRIDS_NORTH,
    TERRAIN_SERVE_IDLE_S,
    TERRAIN_SERVE_MAX_S,
)
from scoutgcs.mission.geo import GeoOrigin, enu2geodetic
from scoutgcs.trajectory import FloatArray

__all__ = [
    "HeightAt",
    "TerrainBlock",
    "TerrainResponder",
    "grid_points_deg",
    "serve_terrain",
    "terrain_blocks",
]

HeightAt = Callable[[FloatArray, FloatArray], FloatArray]
"""(lat_deg, lon_deg) arrays -> ground height AMSL in metres, NaN where unknown."""

GRID_BITS = TERRAIN_GRIDS_EAST * TERRAIN_GRIDS_NORTH
INT16_RANGE = (-32768, 32767)
MAX_LAT_E7 = 900_000_000
MAX_LON_E7 = 1_800_000_000
SHORTEST_DEG_LAT_M = 110_574.0
"""Metres in one degree of latitude at the equator (the shortest): bounds a block's extent."""


@dataclass(frozen=True)
class TerrainBlock:
    """One TERRAIN_DATA message: the request's corner and spacing, the grid bit, 16 heights."""

    lat_e7: int
    lon_e7: int
    spacing_m: int
    gridbit: int
    heights_m: tuple[int, ...]


def grid_points_deg(
    lat_e7: int, lon_e7: int, spacing_m: float, gridbit: int
) -> tuple[FloatArray, FloatArray]:
    """WGS84 (lat, lon) of the 16 points of grid ``gridbit`` of the block at (lat_e7, lon_e7)."""
    i = np.arange(TERRAIN_GRID_POINTS * TERRAIN_GRID_POINTS)
    north = gridbit // TERRAIN_GRIDS_EAST * TERRAIN_GRID_POINTS + i // TERRAIN_GRID_POINTS
    east = gridbit % TERRAIN_GRIDS_EAST * TERRAIN_GRID_POINTS + i % TERRAIN_GRID_POINTS
    enu = np.stack([east * spacing_m, north * spacing_m, np.zeros(len(i))], axis=-1)
    lat, lon, _ = enu2geodetic(enu.astype(np.float64), GeoOrigin(lat_e7 * 1e-7, lon_e7 * 1e-7))
    return np.asarray(lat, dtype=np.float64), np.asarray(lon, dtype=np.float64)


def terrain_blocks(
    lat_e7: int, lon_e7: int, spacing_m: int, mask: int, height_at: HeightAt
) -> tuple[list[TerrainBlock], list[int]]:
    """The answers to one request, and the requested bits the heights do not cover."""
    bits = [b for b in range(GRID_BITS) if mask >> b & 1]
    if not bits or spacing_m <= 0 or not _on_earth(lat_e7, lon_e7, spacing_m):
        return [], bits  # a corrupt or hostile request gets no answer, never an exception
    lats, lons = zip(*(grid_points_deg(lat_e7, lon_e7, spacing_m, b) for b in bits), strict=True)
    heights = np.asarray(height_at(np.concatenate(lats), np.concatenate(lons)), dtype=np.float64)
    per_grid = heights.reshape(len(bits), TERRAIN_GRID_POINTS * TERRAIN_GRID_POINTS)
    answered: list[TerrainBlock] = []
    unknown: list[int] = []
    for bit, values in zip(bits, per_grid, strict=True):
        if not np.all(np.isfinite(values)):
            unknown.append(bit)
            continue
        clipped = np.clip(np.round(values), *INT16_RANGE).astype(int)
        answered.append(TerrainBlock(lat_e7, lon_e7, spacing_m, bit, tuple(clipped.tolist())))
    return answered, unknown


def _on_earth(lat_e7: int, lon_e7: int, spacing_m: int) -> bool:
    """The whole block (28 x 32 spacings north and east of its corner) lies on the globe."""
    span_m = spacing_m * TERRAIN_GRID_POINTS * max(TERRAIN_GRIDS_EAST, TERRAIN_GRIDS_NORTH)
    span_e7 = span_m / SHORTEST_DEG_LAT_M * 1e7
    return abs(lat_e7) + span_e7 < MAX_LAT_E7 and abs(lon_e7) <= MAX_LON_E7


@dataclass
class TerrainResponder:
    """Answers every TERRAIN_REQUEST the vehicle sends while the link is held (a connection
    listener: it gets each raw message and the pymavlink encoder to answer with)."""

    height_at: HeightAt
    requests: int = 0
    blocks_sent: int = 0
    unknown_bits: int = 0
    last_request_s: float | None = None
    corners: set[tuple[int, int]] = field(default_factory=set)

    def __call__(self, raw: Any, mav: Any) -> None:
        if raw.get_type() != "TERRAIN_REQUEST":
            return
        self.requests += 1
        self.last_request_s = time.monotonic()
        self.corners.add((int(raw.lat), int(raw.lon)))
        blocks, unknown = terrain_blocks(
            int(raw.lat), int(raw.lon), int(raw.grid_spacing), int(raw.mask), self.height_at
        )
        self.unknown_bits += len(unknown)
        for b in blocks:
            mav.terrain_data_send(b.lat_e7, b.lon_e7, b.spacing_m, b.gridbit, list(b.heights_m))
            self.blocks_sent += 1


def serve_terrain(
    conn: Any,
    responder: TerrainResponder,
    *,
    idle_s: float = TERRAIN_SERVE_IDLE_S,
    max_s: float = TERRAIN_SERVE_MAX_S,
) -> None:
    """Keep reading the link (the responder answers) until the vehicle has asked nothing for
    ``idle_s`` seconds, or ``max_s`` have passed: a vehicle loads its terrain after the upload."""
    started_s = time.monotonic()
    while True:
        now_s = time.monotonic()
        last_s = responder.last_request_s if responder.last_request_s is not None else started_s
        if now_s - max(last_s, started_s) >= idle_s or now_s - started_s >= max_s:
            return
        conn.recv(min(idle_s, 0.2))
