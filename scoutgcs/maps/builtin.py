"""Procedural maps that need no file: ``builtin:city-block`` and ``builtin:random``.

Both come from ``numpy.random.default_rng(seed)`` alone, so the same name and options always give
the same map. Options follow the name as ``?key=value&key=value``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from scoutgcs.config import (
    CITY_ALLEY_M,
    CITY_BLOCK_M,
    CITY_EMPTY_LOT_P,
    CITY_HEIGHT_RANGE_M,
    CITY_SIZE_M,
    CITY_STREET_M,
    CITY_TOWER_HEIGHT_RANGE_M,
    CITY_TOWER_P,
    DEFAULT_MAP_RESOLUTION_M,
    RANDOM_FILL,
    RANDOM_MAX_RECT_FRACTION,
    RANDOM_MIN_RECT_CELLS,
    RANDOM_SIZE_M,
)
from scoutgcs.errors import MapError
from scoutgcs.maps.base import UNBOUNDED_HEIGHT_M, ObstacleMap
from scoutgcs.maps.registry import parse_options, register_scheme
from scoutgcs.trajectory import GridSpec


@dataclass(frozen=True)
class _Options:
    size_m: float
    seed: int
    resolution_m: float
    fill: float


_OPTION_NAMES: dict[str, tuple[str, ...]] = {
    "city-block": ("size", "seed", "resolution"),
    "random": ("size", "seed", "resolution", "fill"),
}


def city_block(
    size_m: float = CITY_SIZE_M, seed: int = 0, resolution_m: float = DEFAULT_MAP_RESOLUTION_M
) -> ObstacleMap:
    """A square city: a regular street grid around blocks of box buildings of varied heights.

    Streets (``CITY_STREET_M`` wide) run along every block and around the map edge, so every street
    cell is connected to every other even after inflating the buildings by a few metres. Each block
    is split by two alleys into four lots; a lot is empty (a plaza) with ``CITY_EMPTY_LOT_P``,
    a tower of ``CITY_TOWER_HEIGHT_RANGE_M`` with ``CITY_TOWER_P``, and otherwise a building of
    ``CITY_HEIGHT_RANGE_M``. Vectorised over cells: 4 km at 1 m (16 M cells) takes about a second.
    """
    rng = np.random.default_rng(seed)
    n = max(1, round(size_m / resolution_m))
    period_m = CITY_BLOCK_M + CITY_STREET_M
    n_blocks = max(0, math.floor((size_m - CITY_STREET_M) / period_m))
    # Per block: where the alleys split it (as a fraction of the block), per lot: height.
    split = rng.uniform(0.3, 0.7, size=(2, max(n_blocks, 1), max(n_blocks, 1)))
    lot_h = rng.uniform(*CITY_HEIGHT_RANGE_M, size=(max(n_blocks, 1), max(n_blocks, 1), 2, 2))
    kind = rng.random(size=lot_h.shape)
    tower_h = rng.uniform(*CITY_TOWER_HEIGHT_RANGE_M, size=lot_h.shape)
    lot_h = np.where(kind < CITY_TOWER_P, tower_h, lot_h)
    lot_h = np.where(kind > 1.0 - CITY_EMPTY_LOT_P, 0.0, lot_h)
    lot_h = np.round(lot_h)  # whole metres read better in reports and pictures

    centres_m = (np.arange(n) + 0.5) * resolution_m
    block_idx, local_m = np.divmod(centres_m - CITY_STREET_M, period_m)
    block_idx = block_idx.astype(np.int64)
    in_block = (centres_m >= CITY_STREET_M) & (local_m < CITY_BLOCK_M) & (block_idx < n_blocks)
    block_idx = np.clip(block_idx, 0, max(n_blocks - 1, 0))
    bx, by = block_idx[:, None], block_idx[None, :]
    split_x = split[0][bx, by] * CITY_BLOCK_M
    split_y = split[1][bx, by] * CITY_BLOCK_M
    lx, ly = local_m[:, None], local_m[None, :]
    half_alley = CITY_ALLEY_M / 2
    in_alley = (np.abs(lx - split_x) < half_alley) | (np.abs(ly - split_y) < half_alley)
    lot_x = (lx > split_x).astype(np.int64)
    lot_y = (ly > split_y).astype(np.int64)
    heights = lot_h[bx, by, lot_x, lot_y]
    built = in_block[:, None] & in_block[None, :] & ~in_alley
    heightmap = np.where(built, heights, 0.0)
    grid = GridSpec((n, n), resolution_m)
    return ObstacleMap(grid, heightmap, source=_source("city-block", size_m, seed, resolution_m))


def random_grid(
    size_m: float = RANDOM_SIZE_M,
    seed: int = 0,
    resolution_m: float = DEFAULT_MAP_RESOLUTION_M,
    fill: float = RANDOM_FILL,
) -> ObstacleMap:
    """The paper's random 2D occupancy grid: random rectangles until ``fill`` of it is blocked.

    Rectangle sides are drawn between ``RANDOM_MIN_RECT_CELLS`` and ``RANDOM_MAX_RECT_FRACTION`` of
    the map side; the last rectangle stops the fill as soon as the target is reached, so the blocked
    fraction is ``fill`` to within one rectangle. Obstacles are of unbounded height (a 2D map).
    """
    rng = np.random.default_rng(seed)
    n = max(1, round(size_m / resolution_m))
    blocked = np.zeros((n, n), dtype=bool)
    target = fill * n * n
    max_side = max(RANDOM_MIN_RECT_CELLS, round(RANDOM_MAX_RECT_FRACTION * n))
    covered = 0
    # One slice per rectangle (a hundred or so), never a loop over cells.
    while covered < target:
        wx, wy = rng.integers(RANDOM_MIN_RECT_CELLS, max_side + 1, size=2)
        x0 = int(rng.integers(0, max(1, n - wx + 1)))
        y0 = int(rng.integers(0, max(1, n - wy + 1)))
        patch = blocked[x0 : x0 + wx, y0 : y0 + wy]
        covered += int(patch.size - np.count_nonzero(patch))
        patch[:] = True
    heights = np.where(blocked, UNBOUNDED_HEIGHT_M, 0.0)
    return ObstacleMap(
        GridSpec((n, n), resolution_m),
        heights,
        occupancy=blocked.astype(np.float64),
        unknown=np.zeros((n, n), dtype=bool),
        has_heights=False,
        source=_source("random", size_m, seed, resolution_m, fill),
    )


_BUILDERS: dict[str, Callable[[_Options], ObstacleMap]] = {
    "city-block": lambda o: city_block(o.size_m, o.seed, o.resolution_m),
    "random": lambda o: random_grid(o.size_m, o.seed, o.resolution_m, o.fill),
}

_DEFAULT_SIZES_M = {"city-block": CITY_SIZE_M, "random": RANDOM_SIZE_M}


def load_builtin(spec: str, resolution_m: float | None) -> ObstacleMap:
    """Build ``NAME[?key=value&...]`` (the text after ``builtin:``)."""
    name, _, query = spec.partition("?")
    where = f"builtin:{spec}"
    if name not in _BUILDERS:
        raise MapError(
            f"{where}: unknown built-in map {name!r}; expected one of {sorted(_BUILDERS)}"
        )
    raw = parse_options(query, where)
    allowed = _OPTION_NAMES[name]
    unknown = sorted(set(raw) - set(allowed))
    if unknown:
        raise MapError(f"{where}: unknown option {unknown[0]!r}; {name} takes {', '.join(allowed)}")
    res = _float_option(raw, "resolution", where, resolution_m or DEFAULT_MAP_RESOLUTION_M)
    size = _float_option(raw, "size", where, _DEFAULT_SIZES_M[name])
    fill = _float_option(raw, "fill", where, RANDOM_FILL, upper=1.0)
    seed_text = raw.get("seed", "0")
    try:
        seed = int(seed_text)
    except ValueError:
        raise MapError(f"{where}: option seed must be a whole number, got {seed_text!r}") from None
    if seed < 0:
        raise MapError(f"{where}: option seed must be >= 0, got {seed}")
    if size < res:
        raise MapError(f"{where}: option size ({size} m) is smaller than one cell ({res} m)")
    return _BUILDERS[name](_Options(size, seed, res, fill))


def _float_option(
    raw: dict[str, str], key: str, where: str, default: float, upper: float = math.inf
) -> float:
    if key not in raw:
        return default
    try:
        value = float(raw[key])
    except ValueError:
        raise MapError(f"{where}: option {key} must be a number, got {raw[key]!r}") from None
    if not (math.isfinite(value) and 0 < value <= upper):
        bound = f"in (0, {upper}]" if math.isfinite(upper) else "> 0"
        raise MapError(f"{where}: option {key} must be {bound}, got {raw[key]}")
    return value


def _source(
    name: str, size_m: float, seed: int, resolution_m: float, fill: float | None = None
) -> str:
    text = f"builtin:{name}?size={size_m:g}&seed={seed}&resolution={resolution_m:g}"
    return text if fill is None else f"{text}&fill={fill:g}"


register_scheme("builtin", load_builtin)
