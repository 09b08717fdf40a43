"""Join a sequence of stops into one verified flight with the default planning pipeline.

A task (survey lanes, sites) is a list of stops in flight order. Consecutive stops joined by a free
straight leg are flown straight; the others get a transit from the pipeline's planner (whichever
method the settings name). The whole horizontal path then goes through the altitude QP once and is
verified against the original map, so every transit and lane is checked in 3D together.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from scoutgcs.config import (
    TRANSIT_WINDOW_FACTOR,
    TRANSIT_WINDOW_MIN_M,
    PlannerSettings,
    VehicleLimits,
)
from scoutgcs.errors import InvalidEndpointError, PlanningError, VerificationError
from scoutgcs.trajectory import FloatArray, GridSpec, Path2D, Path3D, cumulative_distance_m

if TYPE_CHECKING:
    from numpy.typing import NDArray

    from scoutgcs.maps.base import ObstacleMap
    from scoutgcs.planning.altitude import AltitudeProfile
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
                f"{_label(labels, i)} ({x:.2f}, {y:.2f}) m is outside the map "
                f"({x0:g}..{x1:g}, {y0:g}..{y1:g}) m"
            )
        if blocked[cells[i, 0], cells[i, 1]]:
            raise InvalidEndpointError(
                f"{_label(labels, i)} ({x:.2f}, {y:.2f}) m is inside an obstacle or its keep-out "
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
    from scoutgcs.app.pipeline import blocked_footprint
    from scoutgcs.planning.altitude import plan_altitude
    from scoutgcs.planning.geometry import segments_free
    from scoutgcs.planning.verify import verify_path

    stops = np.asarray(stops_m, dtype=np.float64).reshape(-1, 2)
    if len(stops) < 2 or len(work) != len(stops) - 1:
        raise ValueError(
            f"need >= 2 stops and one work flag per leg, got {len(stops)}, {len(work)}"
        )
    _, blocked = blocked_footprint(m, vehicle, settings)
    check_stops(stops, blocked, m, labels)
    straight = segments_free(blocked, m.grid, stops[:-1], stops[1:])
    pieces: list[FloatArray] = [stops[:1]]
    piece_work: list[bool] = []
    transit_count = 0
    for i in range(len(stops) - 1):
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
            leg = _transit(m, a, b, vehicle, settings, _label(labels, i), _label(labels, i + 1))
        pieces.append(leg)
        piece_work.extend([bool(work[i])] * len(leg))
    xy = np.vstack(pieces)
    path2d = Path2D(xy)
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
    report = verify_path(profile.path3d, m, vehicle)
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
    return Route(path3d, path2d, stop_vertex, work_leg, profile, report, transit_count)


def _transit(
    m: ObstacleMap,
    a: FloatArray,
    b: FloatArray,
    vehicle: VehicleLimits,
    settings: PlannerSettings,
    from_label: str,
    to_label: str,
) -> FloatArray:
    """The planner's horizontal path from ``a`` to ``b`` (without ``a``), in a window first."""
    from scoutgcs.app.pipeline import make_planner, planning_problem

    planner = make_planner(settings.method)
    result = None
    for where in (crop_map(m, a, b), m):
        result = planner.plan(planning_problem(where, tuple(a), tuple(b), vehicle, settings))
        if result.status and result.path is not None:
            leg = np.array(result.path.points_m[1:], dtype=np.float64)
            leg[-1] = b
            return leg
        if where is m:
            break
    assert result is not None
    raise PlanningError(
        f"no transit from {from_label} ({a[0]:.1f}, {a[1]:.1f}) m to {to_label} "
        f"({b[0]:.1f}, {b[1]:.1f}) m: {result.message or result.status.value}"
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


def crop_map(m: ObstacleMap, a_m: FloatArray, b_m: FloatArray) -> ObstacleMap:
    """``m`` cut to the window a transit from ``a_m`` to ``b_m`` is first planned in.

    Every array field laid out on the map's grid is sliced alike, so map kinds with more layers
    (occupancy, unknown cells, ground) stay consistent.
    """
    grid = m.grid
    margin_m = max(TRANSIT_WINDOW_MIN_M, TRANSIT_WINDOW_FACTOR * math.dist(a_m, b_m))
    lo = np.minimum(a_m, b_m) - margin_m
    hi = np.maximum(a_m, b_m) + margin_m
    c_lo = np.clip(grid.metres2cell(lo), 0, np.array(grid.shape))
    c_hi = np.clip(grid.metres2cell(hi) + 1, 0, np.array(grid.shape))
    if np.all(c_lo == 0) and np.all(c_hi == np.array(grid.shape)):
        return m
    sx, sy = slice(int(c_lo[0]), int(c_hi[0])), slice(int(c_lo[1]), int(c_hi[1]))
    origin = grid.cell2metres(c_lo.astype(np.float64)) - grid.resolution_m / 2
    window = GridSpec(
        (sx.stop - sx.start, sy.stop - sy.start),
        grid.resolution_m,
        (float(origin[0]), float(origin[1])),
    )
    changes: dict[str, object] = {"grid": window}
    for f in dataclasses.fields(m):
        value = getattr(m, f.name)
        if isinstance(value, np.ndarray) and value.shape[:2] == grid.shape:
            changes[f.name] = value[sx, sy]
    return dataclasses.replace(m, **changes)  # type: ignore[arg-type]
