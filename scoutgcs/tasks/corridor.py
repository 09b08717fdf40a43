"""Plan a corridor scan: lanes that follow a centre line, cut around what is too tall to overfly.

Rows are the centre line offset to each side at the side-overlap spacing: as few as cover the
width with the footprint, rounded up to an even count so the scan ends where it began. Each row
is cut where it meets the inflated footprint, so every piece is a run of straight, free legs.
Rows are flown back and forth, turning at the ends; the pieces are joined by the planner
(:func:`scoutgcs.tasks.route.join_stops`), which flies around what cuts them. Coverage is the
survey's: cells of the corridor inside some piece's swath, tall obstacles named.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import shapely
from numpy.typing import NDArray
from shapely.geometry import LineString, Polygon

from scoutgcs.config import (
    CORRIDOR_PIECE_M,
    SURVEY_FRONT_OVERLAP,
    SURVEY_MIN_LANE_M,
    SURVEY_SIDE_OVERLAP,
    TASK_EDGE_MARGIN_M,
    PlannerSettings,
    VehicleLimits,
)
from scoutgcs.errors import ConfigError, PlanningError
from scoutgcs.tasks.camera import Camera, check_overlap, lane_spacing_m, trigger_distance_m
from scoutgcs.tasks.coverage import CoverageReport, coverage_report
from scoutgcs.trajectory import GridSpec

if TYPE_CHECKING:
    from scoutgcs.maps.base import ObstacleMap

Point2 = tuple[float, float]


@dataclass(frozen=True)
class CorridorRequest:
    """The centre line (local metres), the corridor's full width, the camera and its overlaps."""

    centre_m: tuple[Point2, ...]
    width_m: float
    start_m: Point2
    camera: Camera = field(default_factory=Camera)
    front_overlap: float = SURVEY_FRONT_OVERLAP
    side_overlap: float = SURVEY_SIDE_OVERLAP

    def __post_init__(self) -> None:
        if len(self.centre_m) < 2:
            raise ConfigError(f"--path: a line needs at least 2 points, got {len(self.centre_m)}")
        if not (math.isfinite(self.width_m) and self.width_m > 0):
            raise ConfigError(f"--width {self.width_m}: expected a width > 0 m")
        check_overlap(self.front_overlap, "front overlap")
        check_overlap(self.side_overlap, "side overlap")

    @property
    def area(self) -> Polygon:
        return LineString(self.centre_m).buffer(self.width_m / 2, cap_style="flat")  # type: ignore[no-any-return]


@dataclass(frozen=True)
class CorridorLayout:
    """The lane pieces in flight order, each a polyline of straight free legs."""

    request: CorridorRequest
    pieces: tuple[tuple[Point2, ...], ...]
    spacing_m: float
    trigger_distance_m: float
    footprint_m: tuple[float, float]
    row_count: int
    too_tall: NDArray[np.bool_] = field(repr=False)
    edge_margin_m: float

    @property
    def lane_length_m(self) -> float:
        return float(sum(LineString(p).length for p in self.pieces))

    def coverage(self, ks: Sequence[int] | None = None) -> CoverageReport:
        """Coverage of the corridor by the pieces at ``ks`` (all by default)."""
        chosen = range(len(self.pieces)) if ks is None else ks
        half = self.footprint_m[0] / 2
        strips = [LineString(self.pieces[k]).buffer(half, cap_style="flat") for k in chosen]
        seen = shapely.union_all(strips) if strips else Polygon()
        assert self.grid is not None
        return coverage_report(
            self.request.area, self.grid, self.too_tall, seen, self.edge_margin_m
        )

    grid: GridSpec | None = field(default=None, repr=False)


def lay_corridor(
    m: ObstacleMap, request: CorridorRequest, *, vehicle: VehicleLimits, settings: PlannerSettings
) -> CorridorLayout:
    """Rows along the centre line at the side-overlap spacing, cut around the footprint."""
    from scoutgcs.planning.geometry import segments_free
    from scoutgcs.planning.problem import blocked_footprint

    height_m = settings.scout_height_m
    spacing = lane_spacing_m(request.camera, height_m, request.side_overlap)
    trigger = trigger_distance_m(request.camera, height_m, request.front_overlap)
    raw, blocked = blocked_footprint(m, vehicle, settings)
    margin_m = max(TASK_EDGE_MARGIN_M, vehicle.radius_m)
    grid = m.grid
    x0, y0, x1, y1 = grid.bounds_m
    inner = shapely.box(x0 + margin_m, y0 + margin_m, x1 - margin_m, y1 - margin_m)
    # As few rows as cover the width: (n - 1) spacings plus one footprint.
    across_m = request.camera.footprint_m(height_m)[0]
    n_rows = max(1, math.ceil((request.width_m - across_m) / spacing - 1e-9) + 1)
    # An even count ends the scan where it began (the way back is a row, not a transit), and
    # the second row sees beside what cuts the first.
    n_rows += n_rows % 2
    offsets = [(k - (n_rows - 1) / 2) * spacing for k in range(n_rows)]
    centre = LineString(request.centre_m)
    area = request.area
    blocked_poly = _cells_polygon(blocked, grid, area.buffer(spacing))
    pieces: list[tuple[Point2, ...]] = []
    for row, off in enumerate(offsets):
        line = centre if off == 0 else centre.offset_curve(off, join_style="round", quad_segs=2)
        free = line.intersection(inner)
        if blocked_poly is not None:
            free = free.difference(blocked_poly.buffer(0.25 * grid.resolution_m))  # type: ignore[attr-defined]
        parts = [g for g in _lines(free) if g.length >= SURVEY_MIN_LANE_M]
        parts.sort(key=lambda g: centre.project(shapely.Point(g.coords[0])))
        row_pieces: list[tuple[Point2, ...]] = []
        for part in parts:
            pts = np.asarray(part.coords, dtype=np.float64)
            if centre.project(shapely.Point(pts[0])) > centre.project(shapely.Point(pts[-1])):
                pts = pts[::-1]
            ok = segments_free(blocked, grid, pts[:-1], pts[1:])
            run: list[Point2] = [(float(pts[0, 0]), float(pts[0, 1]))]
            for j, good in enumerate(ok):
                nxt = (float(pts[j + 1, 0]), float(pts[j + 1, 1]))
                if good:
                    run.append(nxt)
                    continue
                if len(run) > 1:
                    row_pieces.append(tuple(run))
                run = [nxt]
            if len(run) > 1:
                row_pieces.append(tuple(run))
        if row % 2:  # back and forth: odd rows flown from the far end
            row_pieces = [tuple(reversed(p)) for p in reversed(row_pieces)]
        pieces.extend(q for p in row_pieces for q in _chunks(p, CORRIDOR_PIECE_M))
    if not pieces:
        raise PlanningError(
            "corridor: no lane fits (all inside obstacles too tall to overfly, or off the map)"
        )
    return CorridorLayout(
        request=request,
        pieces=tuple(pieces),
        spacing_m=spacing,
        trigger_distance_m=trigger,
        footprint_m=request.camera.footprint_m(height_m),
        row_count=n_rows,
        too_tall=raw,
        edge_margin_m=margin_m,
        grid=grid,
    )


def _chunks(piece: tuple[Point2, ...], most_m: float) -> list[tuple[Point2, ...]]:
    """``piece`` cut into runs of at most ``most_m`` (each ends where the next begins)."""
    from shapely.ops import substring

    line = LineString(piece)
    n = max(1, math.ceil(line.length / most_m - 1e-9))
    if n == 1:
        return [piece]
    out = []
    for k in range(n):
        part = substring(line, k * line.length / n, (k + 1) * line.length / n)
        out.append(tuple((float(x), float(y)) for x, y in part.coords))
    return out


def _lines(geom: object) -> list[LineString]:
    if isinstance(geom, LineString):
        return [geom] if geom.length > 0 else []
    return [g for part in getattr(geom, "geoms", []) for g in _lines(part)]


def _cells_polygon(mask: NDArray[np.bool_], grid: GridSpec, window: Polygon) -> object | None:
    """The blocked cells near ``window`` as one geometry (their squares joined)."""
    res = grid.resolution_m
    ox, oy = grid.origin_m
    bx0, by0, bx1, by1 = window.bounds
    i0, j0 = (max(0, int((bx0 - ox) / res)), max(0, int((by0 - oy) / res)))
    i1 = min(grid.shape[0], int((bx1 - ox) / res) + 1)
    j1 = min(grid.shape[1], int((by1 - oy) / res) + 1)
    ix, iy = np.nonzero(mask[i0:i1, j0:j1])
    if not len(ix):
        return None
    ix, iy = ix + i0, iy + j0
    cx, cy = ox + (ix + 0.5) * res, oy + (iy + 0.5) * res
    near = shapely.contains_xy(window, cx, cy)
    ix, iy = ix[near], iy[near]
    if not len(ix):
        return None
    boxes = shapely.box(ox + ix * res, oy + iy * res, ox + (ix + 1) * res, oy + (iy + 1) * res)
    joined: object = shapely.union_all(boxes)
    return joined
