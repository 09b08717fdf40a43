"""Cut the region into blocks, each sized to one sortie under the flight-time model.

The campaign works in one ENU frame at the region's centre (:class:`CampaignFrame`). Each block
is sized for its own sortie, not for the region's worst one (:func:`cut_fitted_blocks`): a coarse
grid of the largest block that fits with no transit at all is laid over the region, and a cell
whose estimated sortie (take-off, its own transit from its nearest launch site and back, the
lanes at the side-overlap spacing, landing) is over ``CAMPAIGN_BLOCK_FILL`` of
``--max-flight-time`` is split in four, again, until each piece fits. Blocks near a site stay
large and only the far ones shrink, so the work per km² does not grow with the region. Slivers
left by the clipping join their neighbour, so no sortie is spent on a corner.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from scoutgcs.config import CAMPAIGN_BLOCK_FILL, CAMPAIGN_MIN_BLOCK_M
from scoutgcs.errors import ConfigError
from scoutgcs.flight_time import FlightTimeModel
from scoutgcs.geodata.georef import EnuFrame

if TYPE_CHECKING:
    from shapely.geometry import Polygon
    from shapely.geometry.base import BaseGeometry

__all__ = [
    "Block",
    "CampaignFrame",
    "block_side_m",
    "cut_blocks",
    "cut_fitted_blocks",
    "estimated_sortie_s",
]

SLIVER_FRACTION = 0.15
"""A clipped piece smaller than this share of a full block joins its neighbour."""


@dataclass(frozen=True)
class CampaignFrame:
    """The campaign's one local frame: ENU metres at the region's centre."""

    enu: EnuFrame

    def to_m(self, geom_lonlat: BaseGeometry) -> BaseGeometry:
        import shapely

        def f(lonlat: np.ndarray) -> np.ndarray:
            return self.enu.lonlat2enu(lonlat[:, 0], lonlat[:, 1])[:, :2]

        return shapely.transform(geom_lonlat, f)

    def to_lonlat(self, geom_m: BaseGeometry) -> BaseGeometry:
        import shapely

        def f(xy: np.ndarray) -> np.ndarray:
            lon, lat, _ = self.enu.enu2lonlat(xy)
            return np.stack([lon, lat], axis=-1)

        return shapely.transform(geom_m, f)

    def point_m(self, lon: float, lat: float) -> tuple[float, float]:
        p = self.enu.lonlat2enu(np.array([lon]), np.array([lat]))[0]
        return float(p[0]), float(p[1])

    def point_lonlat(self, x: float, y: float) -> tuple[float, float]:
        lon, lat, _ = self.enu.enu2lonlat(np.array([[x, y]]))
        return float(lon[0]), float(lat[0])


@dataclass(frozen=True)
class Block:
    """One block: a piece of the region in the campaign frame, planned as one task."""

    block_id: int
    polygon_m: Polygon
    row: int
    col: int

    @property
    def area_m2(self) -> float:
        return float(self.polygon_m.area)

    @property
    def centre_m(self) -> tuple[float, float]:
        c = self.polygon_m.representative_point()
        return float(c.x), float(c.y)


def estimated_sortie_s(
    model: FlightTimeModel,
    area_m2: float,
    side_m: float,
    spacing_m: float,
    transit_m: float,
    height_m: float,
) -> float:
    """A block's sortie before it is planned: lanes of ``area / spacing`` metres, one hop of
    ``side_m`` between them, ``transit_m`` out and back, the climb and the landing."""
    flown_m = area_m2 / spacing_m + side_m + 2.0 * transit_m
    return model.takeoff_s(height_m) + flown_m / model.cruise_speed_m_s + model.landing_s(height_m)


def block_side_m(
    model: FlightTimeModel,
    max_flight_time_s: float,
    spacing_m: float,
    transit_m: float,
    height_m: float,
) -> float:
    """The largest square side whose estimated sortie fits ``CAMPAIGN_BLOCK_FILL`` of the limit."""
    budget_s = CAMPAIGN_BLOCK_FILL * max_flight_time_s
    fixed_s = model.takeoff_s(height_m) + model.landing_s(height_m)
    d_m = (budget_s - fixed_s) * model.cruise_speed_m_s - 2.0 * transit_m
    # side^2 / spacing + side = d  ->  side = spacing * (sqrt(1 + 4 d / spacing) - 1) / 2
    side = spacing_m * (math.sqrt(1.0 + 4.0 * d_m / spacing_m) - 1.0) / 2.0 if d_m > 0 else 0.0
    if side < CAMPAIGN_MIN_BLOCK_M:
        raise ConfigError(
            f"--max-flight-time {max_flight_time_s:g} s: a sortie to the farthest block "
            f"({transit_m:.0f} m from its launch site) and back leaves room for no block of "
            f"{CAMPAIGN_MIN_BLOCK_M:g} m; add --launch sites nearer the area or allow longer "
            "sorties"
        )
    return side


def cut_fitted_blocks(
    region_m: BaseGeometry,
    sites_m: Sequence[tuple[float, float]],
    model: FlightTimeModel,
    max_flight_time_s: float,
    spacing_m: float,
    height_m: float,
) -> tuple[list[Block], float]:
    """Blocks each sized to its own sortie (see the module docstring); and the coarse side."""
    from shapely.geometry import Point, box

    side0 = block_side_m(model, max_flight_time_s, spacing_m, 0.0, height_m)
    budget_s = CAMPAIGN_BLOCK_FILL * max_flight_time_s
    sites = [Point(s) for s in sites_m]
    x0, y0, x1, y1 = region_m.bounds
    cols = max(1, math.ceil((x1 - x0) / side0 - 1e-9))
    rows = max(1, math.ceil((y1 - y0) / side0 - 1e-9))
    ox = x0 - (cols * side0 - (x1 - x0)) / 2.0
    oy = y0 - (rows * side0 - (y1 - y0)) / 2.0
    pieces: list[tuple[int, int, Polygon, float]] = []
    todo = [(ox + c * side0, oy + r * side0, side0) for r in range(rows) for c in range(cols)]
    while todo:
        cx, cy, side = todo.pop()
        cell = box(cx, cy, cx + side, cy + side)
        part = region_m.intersection(cell)
        polys = _polygons(part)
        if not polys:
            continue
        transit_m = max(min(p.distance(s) for s in sites) for p in polys)
        area_m2 = sum(p.area for p in polys)
        if estimated_sortie_s(model, area_m2, side, spacing_m, transit_m, height_m) <= budget_s:
            r, c = round((cy - oy) / CAMPAIGN_MIN_BLOCK_M), round((cx - ox) / CAMPAIGN_MIN_BLOCK_M)
            pieces.extend((r, c, p, side) for p in polys)
            continue
        if side / 2.0 < CAMPAIGN_MIN_BLOCK_M:
            raise ConfigError(
                f"--max-flight-time {max_flight_time_s:g} s: a sortie to the block "
                f"{transit_m:.0f} m from its nearest launch site and back leaves room for no "
                f"block of {CAMPAIGN_MIN_BLOCK_M:g} m; add --launch sites nearer the area or "
                "allow longer sorties"
            )
        h = side / 2.0
        todo.extend([(cx, cy, h), (cx + h, cy, h), (cx, cy + h, h), (cx + h, cy + h, h)])
    return _merge_slivers_sized(pieces), side0


def _merge_slivers_sized(pieces: Sequence[tuple[int, int, Polygon, float]]) -> list[Block]:
    """Each piece smaller than its own cell's sliver share joins a neighbour."""
    big = [(r, c, p) for r, c, p, side in pieces if p.area >= SLIVER_FRACTION * side * side]
    small = [(r, c, p) for r, c, p, side in pieces if p.area < SLIVER_FRACTION * side * side]
    return _merge_pieces(big, small)


def cut_blocks(region_m: BaseGeometry, side_m: float) -> list[Block]:
    """Squares of ``side_m`` over the region, clipped to it; slivers join a neighbour."""
    from shapely.geometry import box

    x0, y0, x1, y1 = region_m.bounds
    cols = max(1, math.ceil((x1 - x0) / side_m - 1e-9))
    rows = max(1, math.ceil((y1 - y0) / side_m - 1e-9))
    # Centre the grid on the region so the clipped edge pieces come out even.
    ox = x0 - (cols * side_m - (x1 - x0)) / 2.0
    oy = y0 - (rows * side_m - (y1 - y0)) / 2.0
    pieces: list[tuple[int, int, Polygon]] = []
    for r in range(rows):
        for c in range(cols):
            cell = box(
                ox + c * side_m, oy + r * side_m, ox + (c + 1) * side_m, oy + (r + 1) * side_m
            )
            part = region_m.intersection(cell)
            for poly in _polygons(part):
                pieces.append((r, c, poly))
    return _merge_slivers(pieces, SLIVER_FRACTION * side_m * side_m)


def _polygons(geom: BaseGeometry) -> list[Polygon]:
    if geom.is_empty:
        return []
    if geom.geom_type == "Polygon":
        return [geom] if geom.area > 0 else []  # type: ignore[list-item]
    return [g for g in getattr(geom, "geoms", []) for g in _polygons(g)]


@dataclass
class _Piece:
    row: int
    col: int
    polygon: Polygon


def _merge_slivers(pieces: Sequence[tuple[int, int, Polygon]], least_m2: float) -> list[Block]:
    return _merge_pieces(
        [p for p in pieces if p[2].area >= least_m2], [p for p in pieces if p[2].area < least_m2]
    )


def _merge_pieces(
    big_pieces: Sequence[tuple[int, int, Polygon]], small: Sequence[tuple[int, int, Polygon]]
) -> list[Block]:
    big: list[_Piece] = [_Piece(*p) for p in big_pieces]
    if not big:  # the whole region is smaller than one block's sliver: it is one block
        big = [_Piece(*p) for p in small]
        small = []
    for r, c, poly in sorted(small, key=lambda p: -p[2].area):
        shared = [float(poly.boundary.intersection(b.polygon.boundary).length) for b in big]
        k = (
            int(np.argmax(shared))
            if max(shared) > 0
            else int(np.argmin([poly.distance(b.polygon) for b in big]))
        )
        merged = big[k].polygon.union(poly)
        if merged.geom_type == "Polygon":
            big[k].polygon = merged
        else:  # touches at a point only: it stays its own block
            big.append(_Piece(r, c, poly))
    big.sort(key=lambda b: (b.row, b.col, b.polygon.bounds))
    return [Block(i, b.polygon, b.row, b.col) for i, b in enumerate(big)]
