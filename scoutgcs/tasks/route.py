"""Join a sequence of stops into one verified flight with the default planning pipeline.

A task (survey lanes, sites) is a list of stops in flight order. Consecutive stops joined by a free
straight leg are flown straight; the others get a transit from the pipeline's planner (whichever
method the settings name). The whole horizontal path then goes through the altitude QP once and is
verified against the original map, so every transit and lane is checked in 3D together.

The footprint is inflated once for the whole map and every transit plans on a window cut from it.
With the exact default planner a transit is first planned in a tight window and proved shortest
(or re-planned once in a window that must hold the shortest path) by the ellipse bound of
:func:`ellipse_box`; otherwise, or when that fails, in the wider window and then on the whole map.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from scoutgcs.config import (
    TRANSIT_TIGHT_WINDOW_FACTOR,
    TRANSIT_TIGHT_WINDOW_MIN_M,
    TRANSIT_WINDOW_FACTOR,
    TRANSIT_WINDOW_MIN_M,
    PlannerSettings,
    VehicleLimits,
)
from scoutgcs.deadline import check_deadline
from scoutgcs.errors import InvalidEndpointError, PlanningError, VerificationError
from scoutgcs.trajectory import FloatArray, GridSpec, Path2D, Path3D, cumulative_distance_m
from scoutgcs.wording import position_text

if TYPE_CHECKING:
    from numpy.typing import NDArray

    from scoutgcs.maps.base import ObstacleMap
    from scoutgcs.planning.altitude import AltitudeProfile
    from scoutgcs.planning.path2d.base import Planner2D, PlanningProblem, PlanResult
    from scoutgcs.planning.verify import VerifyReport


@dataclass(frozen=True)
class Route:
    """A verified flight through every stop, and which of its legs do the task's work."""

    path3d: Path3D
    path2d: Path2D
    stop_vertex: tuple[int, ...]
    """Index in ``path3d`` of each stop."""
    work_leg: tuple[bool, ...]
    """Per ``path3d`` leg: True on the task's own legs (survey lanes), False on transits."""
    profile: AltitudeProfile = field(repr=False)
    report: VerifyReport = field(repr=False)
    transit_count: int = 0
    """How many stop-to-stop legs needed the planner (no straight free leg)."""
    stage_s: dict[str, float] = field(default_factory=dict, repr=False, compare=False)
    """Seconds spent in each stage: ``transits``, ``altitude``, ``verify``."""

    @property
    def length_m(self) -> float:
        return self.path3d.length_m

    @property
    def work_length_m(self) -> float:
        steps = np.linalg.norm(np.diff(self.path3d.points_m, axis=0), axis=1)
        return float(steps[np.asarray(self.work_leg, dtype=bool)].sum())


def _label(labels: Sequence[str] | None, i: int) -> str:
    return labels[i] if labels is not None else f"stop {i}"


def check_stops(
    stops_m: FloatArray, blocked: NDArray[np.bool_], m: ObstacleMap, labels: Sequence[str] | None
) -> None:
    """Raise naming the first stop outside the map or inside an inflated obstacle."""
    inside = m.grid.contains(stops_m)
    cells = np.clip(m.grid.metres2cell(stops_m), 0, np.array(m.grid.shape) - 1)
    for i in range(len(stops_m)):
        x, y = float(stops_m[i, 0]), float(stops_m[i, 1])
        if not inside[i]:
            x0, y0, x1, y1 = m.grid.bounds_m
            raise InvalidEndpointError(
                f"{_label(labels, i)} {position_text(x, y)} is outside the map "
                f"({x0:g}..{x1:g}, {y0:g}..{y1:g}) m"
            )
        if blocked[cells[i, 0], cells[i, 1]]:
            raise InvalidEndpointError(
                f"{_label(labels, i)} {position_text(x, y)} is inside an obstacle or its keep-out "
                "margin (too tall to overfly at the scouting height)"
            )


def join_stops(
    m: ObstacleMap,
    stops_m: Sequence[Sequence[float]],
    *,
    work: Sequence[bool],
    vehicle: VehicleLimits,
    settings: PlannerSettings,
    labels: Sequence[str] | None = None,
) -> Route:
    """Fly through ``stops_m`` ((x, y) local metres) in order, at the scouting height.

    ``work[i]`` marks the leg from stop i to stop i + 1 as task work; a work leg must be straight
    and free (survey lanes are laid that way). Raises InvalidEndpointError naming a bad stop,
    PlanningError naming a leg no transit joins, VerificationError if the 3D check fails.
    """
    from scoutgcs.planning.altitude import plan_altitude
    from scoutgcs.planning.geometry import segments_free
    from scoutgcs.planning.problem import make_planner, planning_problem
    from scoutgcs.planning.verify import verify_path

    stops = np.asarray(stops_m, dtype=np.float64).reshape(-1, 2)
    if len(stops) < 2 or len(work) != len(stops) - 1:
        raise ValueError(
            f"need >= 2 stops and one work flag per leg, got {len(stops)}, {len(work)}"
        )
    # One inflation for the whole map: every transit plans on a window cut from it.
    whole = planning_problem(m, stops[0], stops[-1], vehicle, settings)
    blocked = whole.blocked
    check_stops(stops, blocked, m, labels)
    straight = segments_free(blocked, m.grid, stops[:-1], stops[1:])
    planner: Planner2D | None = None
    pieces: list[FloatArray] = [stops[:1]]
    piece_work: list[bool] = []
    transit_count = 0
    started = time.perf_counter()
    for i in range(len(stops) - 1):
        check_deadline("joining the stops of a route")
        a, b = stops[i], stops[i + 1]
        if math.dist(a, b) == 0:
            continue
        if straight[i]:
            leg = b[None, :]
        elif work[i]:
            raise PlanningError(
                f"work leg {_label(labels, i)} -> {_label(labels, i + 1)}: not a free straight leg"
            )
        else:
            transit_count += 1
            planner = planner or make_planner(settings.method)
            leg = _transit(planner, whole, a, b, _label(labels, i), _label(labels, i + 1))
        pieces.append(leg)
        piece_work.extend([bool(work[i])] * len(leg))
    xy = np.vstack(pieces)
    path2d = Path2D(xy)
    planned = time.perf_counter()
    # Over terrain the flight starts and ends at the scouting height above the ground there.
    ends_z_m = settings.scout_height_m + (
        m.ground_at_m(xy[[0, -1]]) if m.has_terrain else np.zeros(2)
    )
    profile = plan_altitude(
        path2d,
        m.heightmap_m,
        m.grid,
        float(ends_z_m[0]),
        float(ends_z_m[1]),
        vehicle=vehicle,
        settings=settings,
        ground_m=m.ground if m.has_terrain else None,
    )
    climbed = time.perf_counter()
    report = verify_path(
        profile.path3d, m, vehicle, min_agl_m=vehicle.min_agl_floor_m(settings.scout_height_m)
    )
    stage_s = {
        "transits": planned - started,
        "altitude": climbed - planned,
        "verify": time.perf_counter() - climbed,
    }
    if not report.ok:
        raise VerificationError(f"task flight fails the final map check: {report.failure}")
    path3d = profile.path3d
    d2 = cumulative_distance_m(xy)
    d3 = cumulative_distance_m(path3d.xy_m)
    mid = (d3[:-1] + d3[1:]) / 2
    leg2 = np.clip(np.searchsorted(d2, mid) - 1, 0, max(len(piece_work) - 1, 0))
    work_leg = tuple(bool(piece_work[j]) for j in leg2) if piece_work else ()
    stop_d = d2[_stop_indices(xy, stops)]
    stop_vertex = tuple(int(j) for j in np.searchsorted(d3, stop_d - 1e-6))
    return Route(path3d, path2d, stop_vertex, work_leg, profile, report, transit_count, stage_s)


def _transit(
    planner: Planner2D,
    whole: PlanningProblem,
    a: FloatArray,
    b: FloatArray,
    from_label: str,
    to_label: str,
) -> FloatArray:
    """The planner's horizontal path from ``a`` to ``b`` (without ``a``), in a window first."""
    result = _shortest_in_tight_window(planner, whole, a, b)
    if result is None:
        wide = _window_around(whole.grid, a, b, _margin_m(a, b, wide=True))
        result = planner.plan(_cut(whole, wide, a, b))
        if not (result.status and result.path is not None) and wide != _whole_window(whole.grid):
            result = planner.plan(_cut(whole, None, a, b))
    if result.status and result.path is not None:
        leg = np.array(result.path.points_m[1:], dtype=np.float64)
        leg[-1] = b
        return leg
    raise PlanningError(
        f"no transit from {from_label} ({a[0]:.1f}, {a[1]:.1f}) m to {to_label} "
        f"({b[0]:.1f}, {b[1]:.1f}) m: {result.message or result.status.value}"
    )


Window = tuple[int, int, int, int]
"""Cells ``[i0, i1) x [j0, j1)`` of the map's grid."""


def _shortest_in_tight_window(
    planner: Planner2D, whole: PlanningProblem, a: FloatArray, b: FloatArray
) -> PlanResult | None:
    """The exact planner's shortest transit, found in a small window; None if not proved so.

    A path of length L from ``a`` to ``b`` lies inside the ellipse of points whose distances to
    ``a`` and ``b`` sum to at most L. When the exact shortest path in the window is that long and
    the ellipse, with a cell to spare, lies inside the window, no path leaving the window can be
    as short: it is the shortest on the whole map. Otherwise its length bounds the shortest one,
    so one more search in the window holding that ellipse finds it.
    """
    if planner.name != "default" or whole.clearance_weight > 0:
        return None  # only the exact search's answer is a proven shortest path
    grid = whole.grid
    bounds = _window_around(grid, a, b, _margin_m(a, b, wide=False))
    for _ in range(2):
        result = planner.plan(_cut(whole, bounds, a, b))
        if not (result.status and result.path is not None) or result.stats.get("exact") != 1.0:
            return None
        box_lo, box_hi = ellipse_box(a, b, result.path.length_m)
        if _holds(grid, bounds, box_lo, box_hi):
            return result
        bounds = _window_of_box(grid, box_lo - grid.resolution_m, box_hi + grid.resolution_m)
    return result  # planned in the window that holds the ellipse: the shortest


def ellipse_box(a_m: FloatArray, b_m: FloatArray, length_m: float) -> tuple[FloatArray, FloatArray]:
    """Bounding box of every point whose distances to ``a_m`` and ``b_m`` sum to ``length_m``.

    The ellipse has semi-axes L/2 along a-b and sqrt((L/2)^2 - (|ab|/2)^2) across it; its extent
    along each map axis follows from the axis' direction cosines. A hair of slack absorbs
    rounding, so the box never cuts the ellipse.
    """
    a = np.asarray(a_m, dtype=np.float64)
    b = np.asarray(b_m, dtype=np.float64)
    half_focal = math.dist(a, b) / 2
    major = max(length_m / 2, half_focal) * (1 + 1e-9) + 1e-9
    minor2 = major**2 - half_focal**2
    u = (b - a) / (2 * half_focal) if half_focal > 0 else np.array([1.0, 0.0])
    half = np.sqrt(major**2 * u**2 + minor2 * u[::-1] ** 2)
    centre = (a + b) / 2
    return centre - half, centre + half


def _holds(grid: GridSpec, bounds: Window, box_lo: FloatArray, box_hi: FloatArray) -> bool:
    """Whether the box lies inside the window by a whole cell on every side not on the map edge.

    Then every cell a path inside the box touches (corners included) is a cell of the window.
    """
    i0, i1, j0, j1 = bounds
    res = grid.resolution_m
    ox, oy = grid.origin_m
    nx, ny = grid.shape
    return bool(
        (i0 == 0 or box_lo[0] >= ox + (i0 + 1) * res)
        and (i1 == nx or box_hi[0] <= ox + (i1 - 1) * res)
        and (j0 == 0 or box_lo[1] >= oy + (j0 + 1) * res)
        and (j1 == ny or box_hi[1] <= oy + (j1 - 1) * res)
    )


def _margin_m(a_m: FloatArray, b_m: FloatArray, *, wide: bool) -> float:
    if wide:
        return max(TRANSIT_WINDOW_MIN_M, TRANSIT_WINDOW_FACTOR * math.dist(a_m, b_m))
    return max(TRANSIT_TIGHT_WINDOW_MIN_M, TRANSIT_TIGHT_WINDOW_FACTOR * math.dist(a_m, b_m))


def _window_around(grid: GridSpec, a_m: FloatArray, b_m: FloatArray, margin_m: float) -> Window:
    """The cells of the ends' bounding box plus ``margin_m``, clipped to the map."""
    return _window_of_box(grid, np.minimum(a_m, b_m) - margin_m, np.maximum(a_m, b_m) + margin_m)


def _whole_window(grid: GridSpec) -> Window:
    return 0, grid.shape[0], 0, grid.shape[1]


def _window_of_box(grid: GridSpec, lo_m: FloatArray, hi_m: FloatArray) -> Window:
    c_lo = np.clip(grid.metres2cell(lo_m), 0, np.array(grid.shape))
    c_hi = np.clip(grid.metres2cell(hi_m) + 1, 0, np.array(grid.shape))
    return int(c_lo[0]), int(c_hi[0]), int(c_lo[1]), int(c_hi[1])


def _cut(
    whole: PlanningProblem, bounds: Window | None, a_m: FloatArray, b_m: FloatArray
) -> PlanningProblem:
    """The query from ``a_m`` to ``b_m`` on the whole map's footprint cut to ``bounds``."""
    ends = {"start_m": (float(a_m[0]), float(a_m[1])), "target_m": (float(b_m[0]), float(b_m[1]))}
    grid = whole.grid
    if bounds is None or bounds == _whole_window(grid):
        return dataclasses.replace(whole, **ends)  # type: ignore[arg-type]
    i0, i1, j0, j1 = bounds
    origin = grid.cell2metres(np.array([i0, j0], dtype=np.float64)) - grid.resolution_m / 2
    window = GridSpec((i1 - i0, j1 - j0), grid.resolution_m, (float(origin[0]), float(origin[1])))
    return dataclasses.replace(
        whole,
        grid=window,
        blocked=whole.blocked[i0:i1, j0:j1],
        clearance_m=whole.clearance_m[i0:i1, j0:j1],
        **ends,  # type: ignore[arg-type]
    )


def _stop_indices(xy: FloatArray, stops: FloatArray) -> list[int]:
    """Where each stop lies in the joined vertex list (stops occur in order, as exact copies)."""
    out: list[int] = []
    j = 0
    for s in stops:
        while j < len(xy) - 1 and not np.array_equal(xy[j], s):
            j += 1
        out.append(j)
    return out
