"""Survey lanes: parallel lines across an area, cut around blocked ground, grouped into cells.

Lanes run along the direction ``angle_deg`` (degrees counter-clockwise from east) at a fixed
spacing, centred across the area. Each lane is clipped to the area and cut wherever it meets the
inflated footprint (obstacles too tall to overfly, plus the vehicle radius), so every lane piece is
a straight, collision-free leg. Pieces are grouped into boustrophedon cells: a piece continues the
cell of the piece on the previous lane when each is the other's only overlapping neighbour; an
obstacle that splits or merges the lanes starts new cells (the critical events of a boustrophedon
decomposition). Inside a cell the vehicle flies the lanes back and forth.

The area may be several polygons, with holes: lanes are clipped to all of it, so they skip the
holes and every polygon gets its lanes. Lanes are evenly spaced unless row offsets are given
(:func:`surface_row_offsets`: closer where overflown roofs rise, so the side overlap holds on them).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import shapely
from numpy.typing import NDArray
from shapely.geometry import LineString, MultiPolygon, Polygon, box
from shapely.geometry.base import BaseGeometry

from scoutgcs.config import SURVEY_ANGLE_SHORTLIST, SURVEY_MIN_LANE_M, SURVEY_SAMPLES_PER_CELL
from scoutgcs.deadline import check_deadline
from scoutgcs.errors import InputError
from scoutgcs.planning.geometry import segments_free
from scoutgcs.trajectory import FloatArray, GridSpec

BoolArray = NDArray[np.bool_]


@dataclass(frozen=True)
class Lane:
    """A straight lane piece from ``a_m`` to ``b_m`` (local ENU metres, a before b along track)."""

    a_m: tuple[float, float]
    b_m: tuple[float, float]
    row: int
    """Which parallel line it lies on (0 at the lowest offset across track)."""
    cell: int

    @property
    def length_m(self) -> float:
        return math.dist(self.a_m, self.b_m)


@dataclass(frozen=True)
class LaneLayout:
    """The lanes of one direction, and the cells they form."""

    angle_deg: float
    spacing_m: float
    lanes: tuple[Lane, ...]
    cells: tuple[tuple[int, ...], ...]
    """Indices into ``lanes`` per cell, in row order."""
    region: Polygon | MultiPolygon
    """Where lanes may lie: the area inside the map less the edge margin."""
    row_offsets_m: tuple[float, ...] = ()
    """Across-track offset of each row (index = ``Lane.row``)."""

    def side_gap_m(self, lane_index: int) -> float:
        """The larger distance from a lane's row to a neighbouring row (the worse side)."""
        row = self.lanes[lane_index].row
        offsets = self.row_offsets_m
        gaps = [abs(offsets[r] - offsets[row]) for r in (row - 1, row + 1) if 0 <= r < len(offsets)]
        return max(gaps) if gaps else self.spacing_m

    @property
    def length_m(self) -> float:
        return float(sum(lane.length_m for lane in self.lanes))


def axes(angle_deg: float) -> tuple[FloatArray, FloatArray]:
    """Unit vectors along track and across track (to the left) for lanes at ``angle_deg``."""
    t = math.radians(angle_deg)
    return np.array([math.cos(t), math.sin(t)]), np.array([-math.sin(t), math.cos(t)])


def lane_region(
    area: Polygon | MultiPolygon, grid: GridSpec, edge_margin_m: float
) -> Polygon | MultiPolygon:
    """The part of ``area`` that lies inside the map, ``edge_margin_m`` in from its edge (every
    polygon of it, holes kept)."""
    x0, y0, x1, y1 = grid.bounds_m
    inner = box(x0 + edge_margin_m, y0 + edge_margin_m, x1 - edge_margin_m, y1 - edge_margin_m)
    region = area.intersection(inner)
    polys = [g for g in getattr(region, "geoms", [region]) if isinstance(g, Polygon)]
    if not polys or sum(p.area for p in polys) <= 0:
        b = area.bounds
        raise InputError(
            f"area ({b[0]:.0f}, {b[1]:.0f})-({b[2]:.0f}, {b[3]:.0f}) m does not overlap the map "
            f"({x0:.0f}, {y0:.0f})-({x1:.0f}, {y1:.0f}) m less its {edge_margin_m:g} m edge margin"
        )
    if len(polys) == 1:
        return polys[0]
    merged = shapely.union_all(polys)
    if isinstance(merged, (Polygon, MultiPolygon)):
        return merged
    return MultiPolygon(polys)


def outline_coords(region: BaseGeometry) -> FloatArray:
    """The vertices of every outer ring of ``region`` (a Polygon or MultiPolygon), stacked."""
    parts = getattr(region, "geoms", [region])
    return np.vstack([np.asarray(p.exterior.coords, dtype=np.float64) for p in parts])


def _lines(geom: BaseGeometry) -> list[LineString]:
    if isinstance(geom, LineString):
        return [geom] if geom.length > 0 else []
    return [g for part in getattr(geom, "geoms", []) for g in _lines(part)]


def _free_runs(
    line: LineString, blocked: BoolArray, grid: GridSpec
) -> list[tuple[FloatArray, FloatArray]]:
    """The pieces of ``line`` whose samples all lie in free cells, as (start, end) points."""
    a = np.asarray(line.coords[0], dtype=np.float64)
    b = np.asarray(line.coords[-1], dtype=np.float64)
    length_m = float(np.linalg.norm(b - a))
    n = max(2, math.ceil(length_m * SURVEY_SAMPLES_PER_CELL / grid.resolution_m) + 1)
    t = np.linspace(0.0, 1.0, n)
    pts = a + t[:, None] * (b - a)
    # A sample on a grid line touches the cells on both sides (as segments_free counts it).
    eps_m = 1e-6 * grid.resolution_m
    free = np.ones(len(pts), dtype=np.bool_)
    for dx, dy in ((-eps_m, -eps_m), (-eps_m, eps_m), (eps_m, -eps_m), (eps_m, eps_m)):
        cells = grid.metres2cell(pts + np.array([dx, dy]))
        inside = (
            (cells[:, 0] >= 0)
            & (cells[:, 0] < grid.shape[0])
            & (cells[:, 1] >= 0)
            & (cells[:, 1] < grid.shape[1])
        )
        free &= inside
        free[inside] &= ~blocked[cells[inside, 0], cells[inside, 1]]
    edges = np.diff(np.concatenate([[0], free.astype(np.int8), [0]]))
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
    return [(pts[i], pts[j]) for i, j in zip(starts, stops, strict=True) if j > i]


def even_row_offsets(region: BaseGeometry, spacing_m: float, angle_deg: float) -> list[float]:
    """Rows ``spacing_m`` apart across ``region``, centred (the margins at both sides equal)."""
    v = outline_coords(region) @ axes(angle_deg % 180.0)[1]
    width_m = float(v.max() - v.min())
    n_rows = max(1, math.ceil(width_m / spacing_m))
    first = float(v.min()) + (width_m - (n_rows - 1) * spacing_m) / 2
    return [first + row * spacing_m for row in range(n_rows)]


def surface_row_offsets(
    region: BaseGeometry,
    top_m: FloatArray,
    grid: GridSpec,
    angle_deg: float,
    spacing_for_top: Callable[[float], float],
) -> list[float]:
    """Rows across ``region`` each as far from the previous as the highest overflown top
    (``top_m`` per cell) in the strip between them allows: ``spacing_for_top(top)``."""
    across = axes(angle_deg % 180.0)[1]
    v_all = outline_coords(region) @ across
    v_lo, v_hi = float(v_all.min()), float(v_all.max())
    ix, iy = np.nonzero(top_m > 0)
    centres = grid.cell2metres(np.column_stack([ix, iy])) if ix.size else np.zeros((0, 2))
    keep = shapely.contains_xy(region.buffer(grid.resolution_m), centres[:, 0], centres[:, 1])
    v_cells = centres[keep] @ across
    order = np.argsort(v_cells)
    v_sorted, tops = v_cells[order], top_m[ix[keep], iy[keep]][order]

    def highest(lo: float, hi: float) -> float:
        a, b = np.searchsorted(v_sorted, [lo, hi])
        return float(tops[a:b].max()) if b > a else 0.0

    # A cell a lane crosses counts for it: the strip reaches one cell beyond both lanes.
    res = grid.resolution_m

    def gap(at: float) -> float:
        step = spacing_for_top(0.0)
        for _ in range(3):  # the strip shrinks as the step does; keep the smallest step seen
            step = min(step, spacing_for_top(highest(at - res, at + step + res)))
        return step

    offsets = [v_lo + gap(v_lo) / 2]
    while offsets[-1] + gap(offsets[-1]) / 2 < v_hi:
        offsets.append(offsets[-1] + gap(offsets[-1]))
    return offsets


def lane_top_m(lane: Lane, top_m: FloatArray, grid: GridSpec) -> float:
    """The highest obstacle top (``top_m`` per cell) right under a lane."""
    a, b = np.asarray(lane.a_m), np.asarray(lane.b_m)
    n = max(2, math.ceil(lane.length_m * SURVEY_SAMPLES_PER_CELL / grid.resolution_m) + 1)
    pts = a + np.linspace(0.0, 1.0, n)[:, None] * (b - a)
    cells = grid.metres2cell(pts)
    ix = np.clip(cells[:, 0], 0, grid.shape[0] - 1)
    iy = np.clip(cells[:, 1], 0, grid.shape[1] - 1)
    return float(top_m[ix, iy].max())


def lay_lanes(
    region: Polygon | MultiPolygon,
    blocked: BoolArray,
    grid: GridSpec,
    spacing_m: float,
    angle_deg: float,
    row_offsets_m: Sequence[float] | None = None,
) -> LaneLayout:
    """Lanes at ``spacing_m`` along ``angle_deg`` over ``region``, cut around ``blocked`` cells
    (or on the rows at ``row_offsets_m`` across track, when given)."""
    if not (math.isfinite(spacing_m) and spacing_m > 0):
        raise InputError(f"lane spacing must be > 0 m, got {spacing_m}")
    # Lanes at 180 + a degrees are the lanes at a: one direction names them (a in [0, 180)).
    angle_deg = angle_deg % 180.0
    along, across = axes(angle_deg)
    u = outline_coords(region) @ along
    offsets = (
        list(row_offsets_m)
        if row_offsets_m is not None
        else even_row_offsets(region, spacing_m, angle_deg)
    )
    u_lo, u_hi = float(u.min()) - 1.0, float(u.max()) + 1.0
    pieces: list[tuple[int, FloatArray, FloatArray]] = []
    for row, offset in enumerate(offsets):
        check_deadline("laying lane rows")
        line = LineString([offset * across + u_lo * along, offset * across + u_hi * along])
        for part in _lines(region.intersection(line)):
            for a, b in _free_runs(part, blocked, grid):
                if np.linalg.norm(b - a) >= SURVEY_MIN_LANE_M:
                    a, b = (a, b) if a @ along <= b @ along else (b, a)
                    pieces.append((row, a, b))
    if pieces:
        ok = segments_free(
            blocked, grid, np.array([p[1] for p in pieces]), np.array([p[2] for p in pieces])
        )
        pieces = [p for p, good in zip(pieces, ok, strict=True) if good]
    cell_of = _cells([(r, float(a @ along), float(b @ along)) for r, a, b in pieces])
    lanes = tuple(
        Lane((float(a[0]), float(a[1])), (float(b[0]), float(b[1])), row, cell)
        for (row, a, b), cell in zip(pieces, cell_of, strict=True)
    )
    n_cells = max(cell_of, default=-1) + 1
    cells = tuple(tuple(i for i, c in enumerate(cell_of) if c == k) for k in range(n_cells))
    return LaneLayout(angle_deg, spacing_m, lanes, cells, region, tuple(offsets))


def _cells(spans: list[tuple[int, float, float]]) -> list[int]:
    """Cell number of each (row, u_start, u_end) span, by the one-to-one overlap rule."""

    def overlaps(i: int, j: int) -> bool:
        return spans[i][1] <= spans[j][2] and spans[j][1] <= spans[i][2]

    by_row: dict[int, list[int]] = {}
    for i, (row, _, _) in enumerate(spans):
        by_row.setdefault(row, []).append(i)
    cell_of = [-1] * len(spans)
    next_cell = 0
    for row in sorted(by_row):
        previous = by_row.get(row - 1, [])
        for i in by_row[row]:
            preds = [p for p in previous if overlaps(p, i)]
            if len(preds) == 1:
                succs = [s for s in by_row[row] if overlaps(preds[0], s)]
                if succs == [i]:
                    cell_of[i] = cell_of[preds[0]]
                    continue
            cell_of[i] = next_cell
            next_cell += 1
    return cell_of


def candidate_angles_deg(region: Polygon | MultiPolygon, count: int) -> list[float]:
    """Directions worth trying for the fewest lanes: evenly spread, plus the area's own edges."""
    coords = np.asarray(region.minimum_rotated_rectangle.exterior.coords, dtype=np.float64)
    hull = np.asarray(region.convex_hull.exterior.coords, dtype=np.float64)
    edges = np.diff(np.vstack([coords, hull]), axis=0)
    edges = edges[np.linalg.norm(edges, axis=1) > 0]
    own = np.degrees(np.arctan2(edges[:, 1], edges[:, 0])) % 180.0
    spread = np.arange(count) * 180.0 / count
    return sorted({round(float(a), 6) for a in np.concatenate([spread, own])})


def fewest_turns_layout(
    region: Polygon | MultiPolygon, blocked: BoolArray, grid: GridSpec, spacing_m: float, count: int
) -> LaneLayout:
    """The layout with the fewest lane pieces (each one a turn) over the candidate directions;
    ties go to fewer cells, then the shorter total lane length."""
    coords = outline_coords(region)

    def rows(angle: float) -> int:
        across = axes(angle)[1]
        return math.ceil(float(np.ptp(coords @ across)) / spacing_m)

    # The area's width across the lanes sets the row count; obstacles only add pieces, so only
    # the directions with the fewest rows are laid out in full.
    ranked = sorted(candidate_angles_deg(region, count), key=rows)
    fewest = rows(ranked[0])
    layouts = [
        lay_lanes(region, blocked, grid, spacing_m, angle)
        for angle in ranked[:SURVEY_ANGLE_SHORTLIST]
        if rows(angle) <= fewest + 1
    ]
    return min(layouts, key=lambda lay: (len(lay.lanes), len(lay.cells), lay.length_m))
