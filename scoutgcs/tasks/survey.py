"""Plan a survey: lanes over an area, flown cell by cell, joined into one verified flight.

Flow: footprint (what is too tall to overfly) -> ground no vehicle can reach from the take-off
point (courtyards enclosed by it) set aside -> lanes at the side-overlap spacing, cut around the
footprint and grouped into cells (:mod:`scoutgcs.tasks.lanes`) -> cells ordered greedily from the
take-off point, each flown back and forth from the nearest of its four corners
(:func:`lay_survey`) -> some or all lanes joined by the pipeline's planner, altitude QP and 3D
verification (:func:`fly_survey`, :mod:`scoutgcs.tasks.route`) -> the pictures the autopilot
takes along them (:mod:`scoutgcs.tasks.photos`) -> coverage and overlap of those pictures
(:meth:`SurveyLayout.coverage_of`).

Overlaps are kept on the ground by default (one spacing, one trigger distance). With
``overlap_at="surface"`` they are kept on the highest overflown roof: rows close up where roofs
rise, and each lane triggers at the distance its highest roof needs.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray
from shapely.geometry import MultiPolygon, Polygon

from scoutgcs.config import (
    SURVEY_ANGLE_CANDIDATES,
    SURVEY_FRONT_OVERLAP,
    SURVEY_SIDE_OVERLAP,
    TASK_EDGE_MARGIN_M,
    PlannerSettings,
    VehicleLimits,
)
from scoutgcs.errors import ConfigError, PlanningError
from scoutgcs.tasks.camera import Camera, lane_spacing_m, trigger_distance_m
from scoutgcs.tasks.coverage import (
    CoverageReport,
    coverage_report,
    footprints_mask,
    overlap_report,
    swaths,
)
from scoutgcs.tasks.lanes import (
    Lane,
    LaneLayout,
    fewest_turns_layout,
    lane_region,
    lane_top_m,
    lay_lanes,
    surface_row_offsets,
)
from scoutgcs.tasks.photos import Photos, SurfaceModel, distance_trigger_photos, hover_photos
from scoutgcs.tasks.route import Route, join_stops
from scoutgcs.tasks.sizing import check_survey_size, survey_size
from scoutgcs.trajectory import GridSpec

if TYPE_CHECKING:
    from scoutgcs.maps.base import ObstacleMap

Point = tuple[float, float]
OVERLAP_SURFACES = ("ground", "surface")


@dataclass(frozen=True)
class SurveyRequest:
    """What to survey and how: the area in local ENU metres, the camera and its overlaps."""

    area: Polygon | MultiPolygon
    start_m: Point
    camera: Camera = field(default_factory=Camera)
    front_overlap: float = SURVEY_FRONT_OVERLAP
    side_overlap: float = SURVEY_SIDE_OVERLAP
    lane_angle_deg: float | None = None
    """Lane direction, degrees counter-clockwise from east; None = fewest turns."""
    capture: str = "distance"
    """``distance``: trigger by distance along each lane; ``hover``: stop for each picture."""
    overlap_at: str = "ground"
    """``ground``: the overlaps hold on the ground; ``surface``: on the highest overflown roof
    of each lane (closer lanes, shorter trigger distances where roofs rise)."""

    def __post_init__(self) -> None:
        if self.capture not in ("distance", "hover"):
            raise ConfigError(f"capture {self.capture!r} is not one of distance, hover")
        if self.overlap_at not in OVERLAP_SURFACES:
            known = ", ".join(OVERLAP_SURFACES)
            raise ConfigError(f"overlap at {self.overlap_at!r} is not one of {known}")
        if not self.area.is_valid or self.area.area <= 0:
            raise ConfigError("area: the polygon is empty or crosses itself")


@dataclass(frozen=True)
class SurveyLayout:
    """Lanes laid over the area and the order to fly them, before any flight is planned."""

    request: SurveyRequest
    layout: LaneLayout
    order: tuple[tuple[int, bool], ...]
    """Lanes in flight order as (lane index, flown from b to a)."""
    spacing_m: float
    trigger_distance_m: float
    footprint_m: tuple[float, float]
    too_tall: NDArray[np.bool_] = field(repr=False)
    """The raw footprint: obstacles that cannot be overflown (not flyable, not covered)."""
    edge_margin_m: float
    grid: GridSpec
    lanes_time_s: float
    lane_trigger_m: tuple[float, ...] = ()
    """Trigger distance of each lane (index into ``layout.lanes``)."""
    surface: SurfaceModel | None = field(default=None, repr=False)
    """What the camera sees below it (ground plus overflown roofs)."""
    unreachable: NDArray[np.bool_] | None = field(default=None, repr=False)
    """Free cells no vehicle can reach from the take-off point (None: there are none)."""

    @property
    def closest_spacing_m(self) -> float:
        """The smallest distance between neighbouring rows (``spacing_m`` unless rows close up
        over roofs)."""
        gaps = np.diff(self.layout.row_offsets_m)
        return float(gaps.min()) if gaps.size else self.spacing_m

    @property
    def shortest_trigger_m(self) -> float:
        """The shortest trigger distance of any lane (``trigger_distance_m`` unless lanes over
        roofs trigger sooner)."""
        return min(self.lane_trigger_m, default=self.trigger_distance_m)

    def lane_ends(self, k: int) -> tuple[Point, Point]:
        """Entry and exit of the k-th lane in flight order."""
        lane_index, reversed_ = self.order[k]
        lane = self.layout.lanes[lane_index]
        return (lane.b_m, lane.a_m) if reversed_ else (lane.a_m, lane.b_m)

    def coverage_of(self, flights: Sequence[SurveyFlight]) -> CoverageReport:
        """Coverage and overlap of the pictures the autopilot takes on ``flights``."""
        parts, gaps = [], []
        for f in flights:
            lane_gap = [self.layout.side_gap_m(self.order[k][0]) for k in f.lanes]
            parts.append(f.photos)
            gaps.append(np.asarray(lane_gap, dtype=np.float64)[f.photos.run])
        photos = Photos.concat(parts)
        request = self.request
        surface = self.surface or _flat_surface(self.grid)
        seen = footprints_mask(self.grid, photos, request.camera, surface)
        seen.setflags(write=False)
        report = coverage_report(
            request.area,
            self.grid,
            self.too_tall,
            seen,
            self.edge_margin_m,
            unreachable=self.unreachable,
            roof=surface.top_m > 0,
        )
        overlap = overlap_report(
            photos,
            request.camera,
            np.concatenate(gaps) if gaps else np.zeros(0),
            asked_side=request.side_overlap,
            asked_front=request.front_overlap,
            kept_at=request.overlap_at,
        )
        return dataclasses.replace(report, overlap=overlap, photos=len(photos), seen=seen)

    def coverage(self, ks: Sequence[int] | None = None) -> CoverageReport:
        """Coverage by the swaths of the lanes at positions ``ks`` of the order (all by default),
        before any flight: the lane-swath model (see :mod:`scoutgcs.tasks.coverage`)."""
        chosen = range(len(self.order)) if ks is None else ks
        flown = [self.layout.lanes[self.order[k][0]] for k in chosen]
        return coverage_report(
            self.request.area,
            self.grid,
            self.too_tall,
            swaths(flown, self.layout.angle_deg, self.footprint_m),
            self.edge_margin_m,
            unreachable=self.unreachable,
        )

    def piece_cost_m(self, start_m: Point) -> Callable[[int, int], float]:
        """Straight-line estimate of flying lanes [i, j) of the order from ``start_m`` and back."""
        ends = [self.lane_ends(k) for k in range(len(self.order))]
        lane_m = [math.dist(a, b) for a, b in ends]
        hop_m = [math.dist(ends[k][1], ends[k + 1][0]) for k in range(len(ends) - 1)]
        prefix = np.concatenate([[0.0], np.cumsum(lane_m)])
        hops = np.concatenate([[0.0], np.cumsum(hop_m)]) if hop_m else np.zeros(1)

        def cost(i: int, j: int) -> float:
            inner = float(prefix[j] - prefix[i] + hops[j - 1] - hops[i])
            return math.dist(start_m, ends[i][0]) + inner + math.dist(ends[j - 1][1], start_m)

        return cost


@dataclass(frozen=True)
class SurveyFlight:
    """One verified flight over some of the lanes (all of them, a sortie, a vehicle's share)."""

    route: Route
    lanes: tuple[int, ...]
    """Positions in the layout's order that this flight flies."""
    capture_points_m: tuple[Point, ...]
    """Hover capture: where the vehicle stops for a picture (empty for distance triggering)."""
    metrics: dict[str, float | int | str]
    trigger_m: tuple[float, ...] = ()
    """Trigger distance of each lane flown, in flight order."""
    photos: Photos = field(default_factory=lambda: Photos.concat([]), repr=False)
    """The pictures the autopilot takes on this flight (``run`` k = the k-th lane flown)."""


def lay_survey(
    m: ObstacleMap, request: SurveyRequest, *, vehicle: VehicleLimits, settings: PlannerSettings
) -> SurveyLayout:
    """Lanes at the side-overlap spacing over ``request.area``, and the order to fly them."""
    from scoutgcs.planning.problem import blocked_footprint

    t0 = time.perf_counter()
    height_m = settings.scout_height_m
    spacing_m = lane_spacing_m(request.camera, height_m, request.side_overlap)
    trigger_m = trigger_distance_m(request.camera, height_m, request.front_overlap)
    size = survey_size(request.area, m.grid, spacing_m, trigger_m)
    check_survey_size(size, hover=request.capture == "hover")  # before any lane is laid
    raw, blocked = blocked_footprint(m, vehicle, settings)
    margin_m = max(TASK_EDGE_MARGIN_M, vehicle.radius_m)
    region = lane_region(request.area, m.grid, margin_m)
    unreachable, lanes_blocked = _cut_off(m.grid, raw, blocked, request.start_m, vehicle.radius_m)
    surface = _surface(m, raw)
    if request.lane_angle_deg is None:
        layout = fewest_turns_layout(
            region, lanes_blocked, m.grid, spacing_m, SURVEY_ANGLE_CANDIDATES
        )
    else:
        layout = lay_lanes(region, lanes_blocked, m.grid, spacing_m, request.lane_angle_deg)
    lane_trigger = tuple(trigger_m for _ in layout.lanes)
    if request.overlap_at == "surface":

        def above_m(top_m: float) -> float:
            return max(height_m - top_m, vehicle.vertical_clearance_m)

        offsets = surface_row_offsets(
            region,
            surface.top_m,
            m.grid,
            layout.angle_deg,
            lambda top: lane_spacing_m(request.camera, above_m(top), request.side_overlap),
        )
        layout = lay_lanes(region, lanes_blocked, m.grid, spacing_m, layout.angle_deg, offsets)
        lane_trigger = tuple(
            trigger_distance_m(
                request.camera,
                above_m(lane_top_m(lane, surface.top_m, m.grid)),
                request.front_overlap,
            )
            for lane in layout.lanes
        )
    if not layout.lanes:
        why = (
            "it is all inside obstacles too tall to overfly"
            if unreachable is None
            else "what is not inside obstacles too tall to overfly is cut off from the start"
        )
        raise PlanningError(f"survey: no lane fits in the area ({why})")
    return SurveyLayout(
        request=request,
        layout=layout,
        order=tuple(_tour(layout, request.start_m)),
        spacing_m=spacing_m,
        trigger_distance_m=trigger_m,
        footprint_m=request.camera.footprint_m(height_m),
        too_tall=raw,
        edge_margin_m=margin_m,
        grid=m.grid,
        lanes_time_s=time.perf_counter() - t0,
        lane_trigger_m=lane_trigger,
        surface=surface,
        unreachable=unreachable,
    )


def _surface(m: ObstacleMap, too_tall: NDArray[np.bool_]) -> SurfaceModel:
    """The ground and the tops the vehicle overflies (tall obstacles are flown around)."""
    hm = np.asarray(m.heightmap_m, dtype=np.float64)
    top = np.where(too_tall | ~np.isfinite(hm), 0.0, np.maximum(hm, 0.0))
    return SurfaceModel(m.grid, np.asarray(m.ground, dtype=np.float64), top)


def _cut_off(
    grid: GridSpec,
    too_tall: NDArray[np.bool_],
    blocked: NDArray[np.bool_],
    start_m: Point,
    radius_m: float,
) -> tuple[NDArray[np.bool_] | None, NDArray[np.bool_]]:
    """Free cells no vehicle can reach from ``start_m`` (None if none), and the footprint lanes
    are cut around (``blocked`` plus those cells).

    Reach is 4-connected free space of the inflated footprint, as a collision-free leg needs it
    (a leg through a cell corner touches all four cells). Ground beside tall obstacles within the
    radius of reachable space counts as reachable (it is photographed from there)."""
    from scipy import ndimage

    start = np.asarray([start_m], dtype=np.float64)
    if not grid.contains(start)[0]:
        return None, blocked  # the route names a start off the map
    cell = np.minimum(grid.metres2cell(start)[0], np.asarray(grid.shape) - 1)
    if blocked[cell[0], cell[1]]:
        return None, blocked  # the route names a start inside an obstacle
    labels, count = ndimage.label(~blocked)
    if count <= 1:
        return None, blocked
    reach = labels == labels[cell[0], cell[1]]
    steps = max(1, math.ceil(radius_m / grid.resolution_m) + 1)
    near = ndimage.binary_dilation(reach, np.ones((3, 3), dtype=bool), iterations=steps)
    unreachable = ~too_tall & ~near
    if not unreachable.any():
        return None, blocked
    return unreachable, blocked | (~reach & ~blocked)


def fly_survey(
    m: ObstacleMap,
    survey: SurveyLayout,
    ks: Sequence[int],
    *,
    vehicle: VehicleLimits,
    settings: PlannerSettings,
) -> SurveyFlight:
    """A verified flight from take-off over the lanes at positions ``ks`` of the order and back."""
    t0 = time.perf_counter()
    request = survey.request
    hover = request.capture == "hover"
    stops: list[Point] = [request.start_m]
    work: list[bool] = []
    labels = ["start"]
    captures: list[Point] = []
    lane_stops: list[list[Point]] = []
    for k in ks:
        i, rev = survey.order[k]
        spacing_m = survey.lane_trigger_m[i] if survey.lane_trigger_m else survey.trigger_distance_m
        pts = _lane_stops(survey.layout.lanes[i], rev, spacing_m if hover else None)
        lane_stops.append(pts)
        stops.extend(pts)
        work.append(False)
        work.extend([True] * (len(pts) - 1))
        labels.append(f"lane {i} start")
        labels.extend([f"lane {i} point {n}" for n in range(1, len(pts) - 1)])
        labels.append(f"lane {i} end")
        if hover:
            captures.extend(pts)
    stops.append(request.start_m)
    work.append(False)
    labels.append("start (return)")
    route = join_stops(m, stops, work=work, vehicle=vehicle, settings=settings, labels=labels)
    flown = [survey.layout.lanes[survey.order[k][0]] for k in ks]
    trigger = tuple(
        survey.lane_trigger_m[survey.order[k][0]]
        if survey.lane_trigger_m
        else survey.trigger_distance_m
        for k in ks
    )
    photos = _photos(survey, route, trigger, [len(p) for p in lane_stops])
    metrics: dict[str, float | int | str] = {
        "lane_count": len(flown),
        "cell_count": len({lane.cell for lane in flown}),
        "length_m": route.length_m,
        "lane_length_m": float(sum(lane.length_m for lane in flown)),
        "transit_length_m": route.length_m - route.work_length_m,
        "planned_transits": route.transit_count,
        "min_clearance_m": route.report.min_clearance_m,
        "waypoint_count": len(route.path3d),
        "scout_height_m": settings.scout_height_m,
        "route_time_s": time.perf_counter() - t0,
    }
    metrics["photo_count"] = len(photos)
    return SurveyFlight(route, tuple(ks), tuple(captures), metrics, trigger, photos)


def _photos(
    survey: SurveyLayout,
    route: Route,
    trigger_m: tuple[float, ...],
    stops_per_lane: Sequence[int],
) -> Photos:
    """The pictures the autopilot takes on ``route``: by distance along each lane, or one per
    hover stop (run k = the k-th lane flown)."""
    surface = survey.surface or _flat_surface(survey.grid)
    points = route.path3d.points_m
    if survey.request.capture == "hover":
        vertices: list[int] = []
        runs: list[int] = []
        stop = 1  # stop 0 is the take-off point
        for k, n in enumerate(stops_per_lane):
            vertices.extend(route.stop_vertex[stop : stop + n])
            runs.extend([k] * n)
            stop += n
        shots = hover_photos(points, vertices, surface)
        return dataclasses.replace(shots, run=np.asarray(runs, dtype=np.int64))
    return distance_trigger_photos(points, route.work_leg, trigger_m, surface)


def _flat_surface(grid: GridSpec) -> SurfaceModel:
    return SurfaceModel(grid, np.zeros(grid.shape), np.zeros(grid.shape))


def _tour(layout: LaneLayout, start_m: Point) -> list[tuple[int, bool]]:
    """Cells greedily by nearest entry corner; inside a cell, lanes back and forth."""
    lanes = layout.lanes
    remaining = set(range(len(layout.cells)))
    here = (float(start_m[0]), float(start_m[1]))
    order: list[tuple[int, bool]] = []
    while remaining:
        # (distance, cell, lanes in flying order, first lane flown b to a)
        best: tuple[float, int, tuple[int, ...], bool] | None = None
        for c in sorted(remaining):
            rows = layout.cells[c]
            for seq in (rows, rows[::-1]):
                for first_reversed in (False, True):
                    entry = lanes[seq[0]].b_m if first_reversed else lanes[seq[0]].a_m
                    d = math.hypot(entry[0] - here[0], entry[1] - here[1])
                    if best is None or d < best[0]:
                        best = (d, c, seq, first_reversed)
        assert best is not None
        _, cell, seq, first_reversed = best
        flown = [(i, first_reversed ^ (k % 2 == 1)) for k, i in enumerate(seq)]
        remaining.discard(cell)
        order.extend(flown)
        last, rev = flown[-1]
        here = lanes[last].a_m if rev else lanes[last].b_m
    return order


def _lane_stops(lane: Lane, reversed_: bool, capture_spacing_m: float | None) -> list[Point]:
    a, b = (lane.b_m, lane.a_m) if reversed_ else (lane.a_m, lane.b_m)
    if capture_spacing_m is None:
        return [a, b]
    n = max(1, math.ceil(math.dist(a, b) / capture_spacing_m - 1e-9))
    t = np.linspace(0.0, 1.0, n + 1)
    pa, pb = np.asarray(a), np.asarray(b)
    return [(float(p[0]), float(p[1])) for p in pa + t[:, None] * (pb - pa)]
