"""Plan a survey: lanes over an area, flown cell by cell, joined into one verified flight.

Flow: footprint (what is too tall to overfly) -> lanes at the side-overlap spacing, cut around it
and grouped into cells (:mod:`scoutgcs.tasks.lanes`) -> cells ordered greedily from the take-off
point, each flown back and forth from the nearest of its four corners (:func:`lay_survey`) ->
some or all lanes joined by the pipeline's planner, altitude QP and 3D verification
(:func:`fly_survey`, :mod:`scoutgcs.tasks.route`) -> coverage of what was flown.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray
from shapely.geometry import Polygon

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
from scoutgcs.tasks.coverage import CoverageReport, coverage_report, swaths
from scoutgcs.tasks.lanes import Lane, LaneLayout, fewest_turns_layout, lane_region, lay_lanes
from scoutgcs.tasks.route import Route, join_stops
from scoutgcs.tasks.sizing import check_survey_size, survey_size
from scoutgcs.trajectory import GridSpec

if TYPE_CHECKING:
    from scoutgcs.maps.base import ObstacleMap

Point = tuple[float, float]


@dataclass(frozen=True)
class SurveyRequest:
    """What to survey and how: the area in local ENU metres, the camera and its overlaps."""

    area: Polygon
    start_m: Point
    camera: Camera = field(default_factory=Camera)
    front_overlap: float = SURVEY_FRONT_OVERLAP
    side_overlap: float = SURVEY_SIDE_OVERLAP
    lane_angle_deg: float | None = None
    """Lane direction, degrees counter-clockwise from east; None = fewest turns."""
    capture: str = "distance"
    """``distance``: trigger by distance along each lane; ``hover``: stop for each picture."""

    def __post_init__(self) -> None:
        if self.capture not in ("distance", "hover"):
            raise ConfigError(f"capture {self.capture!r} is not one of distance, hover")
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

    def lane_ends(self, k: int) -> tuple[Point, Point]:
        """Entry and exit of the k-th lane in flight order."""
        lane_index, reversed_ = self.order[k]
        lane = self.layout.lanes[lane_index]
        return (lane.b_m, lane.a_m) if reversed_ else (lane.a_m, lane.b_m)

    def coverage(self, ks: Sequence[int] | None = None) -> CoverageReport:
        """Coverage by the lanes at positions ``ks`` of the order (all by default)."""
        chosen = range(len(self.order)) if ks is None else ks
        flown = [self.layout.lanes[self.order[k][0]] for k in chosen]
        return coverage_report(
            self.request.area,
            self.grid,
            self.too_tall,
            swaths(flown, self.layout.angle_deg, self.footprint_m),
            self.edge_margin_m,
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
    if request.lane_angle_deg is None:
        layout = fewest_turns_layout(region, blocked, m.grid, spacing_m, SURVEY_ANGLE_CANDIDATES)
    else:
        layout = lay_lanes(region, blocked, m.grid, spacing_m, request.lane_angle_deg)
    if not layout.lanes:
        raise PlanningError(
            "survey: no lane fits in the area (it is all inside obstacles too tall to overfly)"
        )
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
    )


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
    for k in ks:
        i, rev = survey.order[k]
        pts = _lane_stops(survey.layout.lanes[i], rev, survey.trigger_distance_m if hover else None)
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
    return SurveyFlight(route, tuple(ks), tuple(captures), metrics)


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
