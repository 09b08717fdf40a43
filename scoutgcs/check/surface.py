"""What the check asks of a map: the ground beneath a point and the tallest thing near it.

A :class:`Surface` answers for many points at once (the densely sampled flown line), each with the
ground (DTM, AMSL) beneath it and, within a horizontal radius, the highest obstacle top and the
highest surface (ground or obstacle). Cells count when their square footprint comes within the
radius of the point (the exact distance from a point to a cell), so a leg is judged against the
same inflated obstacles as an exact segment-versus-box test. Sources: an in-memory local map
(:mod:`.grid_surface`), GeoTIFF rasters read by window (:mod:`.raster_surface`), or none.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from scoutgcs.config import (
    CHECK_CHUNK_ELEMENTS,
    CHECK_CHUNK_JUMP_CELLS,
    CHECK_CHUNK_SAMPLES,
    CHECK_RADIUS_TOL_M,
)
from scoutgcs.trajectory import FloatArray

BoolArray = NDArray[np.bool_]
IndexArray = NDArray[np.int64]


@dataclass(frozen=True)
class SurfaceSamples:
    """The map at each sampled point, all AMSL metres; shape (N,) each."""

    ground_amsl_m: FloatArray
    """The ground beneath the point (bilinear); NaN where the map does not know it."""
    top_amsl_m: FloatArray
    """The highest obstacle top within the radius; -inf where there is none."""
    surface_amsl_m: FloatArray
    """The highest surface (ground or obstacle top) within the radius; -inf where unknown."""
    unknown: BoolArray
    """Some cell within the radius is off the map or of unknown content (nodata)."""

    @staticmethod
    def concat(parts: list[SurfaceSamples]) -> SurfaceSamples:
        if not parts:
            empty = np.zeros(0)
            return SurfaceSamples(empty, empty, empty, np.zeros(0, dtype=bool))
        return SurfaceSamples(
            np.concatenate([p.ground_amsl_m for p in parts]),
            np.concatenate([p.top_amsl_m for p in parts]),
            np.concatenate([p.surface_amsl_m for p in parts]),
            np.concatenate([p.unknown for p in parts]),
        )


class Surface(Protocol):
    """A map as the check reads it."""

    @property
    def description(self) -> str:
        """The map's source, for the report."""
        ...

    @property
    def cell_m(self) -> float:
        """The map's cell size in metres (sets the sample spacing); inf for no map."""
        ...

    def sample(self, lat_deg: FloatArray, lon_deg: FloatArray, radius_m: float) -> SurfaceSamples:
        """The map at each point, looking ``radius_m`` around it horizontally."""
        ...


@dataclass(frozen=True)
class Discs:
    """For each point, the cells whose footprint lies within the radius: (N, K) candidates."""

    col: IndexArray
    row: IndexArray
    within: BoolArray


def disc_cells(
    col_f: FloatArray, row_f: FloatArray, col_m: float, row_m: float, radius_m: float
) -> Discs:
    """The cells near points given in fractional cell coordinates (cell ``c`` spans ``[c, c+1)``),
    for cells ``col_m`` by ``row_m`` metres: every cell whose rectangle comes within ``radius_m``
    of the point, less ``CHECK_RADIUS_TOL_M`` (the cell holding it always does)."""
    kc = math.ceil(radius_m / col_m) + 1
    kr = math.ceil(radius_m / row_m) + 1
    grid_c, grid_r = np.meshgrid(np.arange(-kc, kc + 1), np.arange(-kr, kr + 1), indexing="ij")
    dc, dr = grid_c.ravel(), grid_r.ravel()
    base_c = np.floor(col_f).astype(np.int64)
    base_r = np.floor(row_f).astype(np.int64)
    col = base_c[:, None] + dc[None, :]
    row = base_r[:, None] + dr[None, :]
    gap_c = np.maximum(np.maximum(col - col_f[:, None], col_f[:, None] - (col + 1)), 0.0) * col_m
    gap_r = np.maximum(np.maximum(row - row_f[:, None], row_f[:, None] - (row + 1)), 0.0) * row_m
    gap2 = gap_c * gap_c + gap_r * gap_r
    reach_m = max(radius_m - CHECK_RADIUS_TOL_M, 0.0)
    within = (gap2 < reach_m * reach_m) | (gap2 <= 0.0)
    return Discs(col, row, within)


def neighbours_per_point(col_m: float, row_m: float, radius_m: float) -> int:
    """How many candidate cells :func:`disc_cells` weighs per point (sets the chunk size)."""
    kc = math.ceil(radius_m / col_m) + 1
    kr = math.ceil(radius_m / row_m) + 1
    return (2 * kc + 1) * (2 * kr + 1)


def in_chunks(
    col_f: FloatArray,
    row_f: FloatArray,
    per_point: int,
    sample: Callable[[slice], SurfaceSamples],
) -> SurfaceSamples:
    """``sample`` over consecutive slices of the points (fractional cell coordinates), each of
    bounded work and compact: a slice ends after ``CHECK_CHUNK_SAMPLES`` points, or where the
    next point jumps more than ``CHECK_CHUNK_JUMP_CELLS`` away (the take-off and landing spots
    of a long flight are far apart), so every window read is small."""
    count = len(col_f)
    step = min(max(16, CHECK_CHUNK_ELEMENTS // max(per_point, 1)), CHECK_CHUNK_SAMPLES)
    jumps = np.flatnonzero(
        np.maximum(np.abs(np.diff(col_f)), np.abs(np.diff(row_f))) > CHECK_CHUNK_JUMP_CELLS
    )
    cuts = sorted({0, count, *range(0, count, step), *(int(j) + 1 for j in jumps)})
    parts: list[SurfaceSamples] = []
    for lo, hi in itertools.pairwise(cuts):
        for start in range(lo, hi, step):
            parts.append(sample(slice(start, min(start + step, hi))))
    return SurfaceSamples.concat(parts)


@dataclass(frozen=True)
class NoSurface:
    """No map: the ground is level at home's altitude, nothing stands on it."""

    ground_amsl_m: float
    description: str = "no map (the ground is taken as level with home)"
    cell_m: float = math.inf

    def sample(self, lat_deg: FloatArray, lon_deg: FloatArray, radius_m: float) -> SurfaceSamples:
        n = len(np.asarray(lat_deg))
        return SurfaceSamples(
            np.full(n, self.ground_amsl_m),
            np.full(n, -np.inf),
            np.full(n, self.ground_amsl_m),
            np.zeros(n, dtype=bool),
        )
