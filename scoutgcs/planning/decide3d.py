"""True 3D decisions: fly over an obstacle or around it, judged by flight time.

The band projection flies around everything that reaches into the flight band. A climb over a
long wall is often far quicker than the detour, so the time objective plans once per *band top*
(the scouting height, then each group of taller obstacle tops up to the ceiling, plus the vertical
clearance), each with the same exact 2D planner and altitude QP, and keeps the plan of least cost:

    cost_s = flight time + OFF_HEIGHT_PENALTY_S_PER_M_S x integral of |z - h| dt

Flight time follows a multicopter's waypoint navigation (ArduPilot's WPNAV_SPEED,
WPNAV_SPEED_UP / _DN): horizontal and vertical motion run together, so each straight leg takes the
longest of horizontal distance / speed and climb / climb rate (or descent / descent rate). The
penalty is what the scouting height is worth: the sensors see best there. Since the band plan at
the scouting height is always one of the candidates, the time objective is never worse than it.

On 3D occupancy maps a pass under each overhang is a candidate too (:func:`under_levels_m`,
:func:`clear_under_mask`, :func:`envelope_profile`). This module is the pure part (levels, costs,
profiles, which obstacles a path crossed); :mod:`scoutgcs.app.timeplan` runs the candidate plans.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from scoutgcs.config import (
    COSTS,
    DECIDE_LEVEL_STEP_M,
    DECIDE_MAX_LEVELS,
    MISSION_SPEED_M_S,
    OCCUPIED_P,
    PlannerSettings,
    VehicleLimits,
)
from scoutgcs.errors import ConfigError
from scoutgcs.flight_time import FlightTimeModel
from scoutgcs.maps.base import ObstacleMap
from scoutgcs.planning.geometry import footprint
from scoutgcs.planning.verify import sample_legs
from scoutgcs.trajectory import FloatArray, IntArray

BoolArray = NDArray[np.bool_]


@dataclass(frozen=True)
class TimeModel:
    """Speeds of the flight-time objective and the price of leaving the scouting height."""

    speed_m_s: float
    climb_rate_m_s: float
    descent_rate_m_s: float
    off_height_penalty_s_per_m_s: float
    scout_height_m: float

    @property
    def flight_time(self) -> FlightTimeModel:
        """The one flight-time model at these speeds: the objective's legs are timed by it."""
        return FlightTimeModel(
            cruise_speed_m_s=self.speed_m_s,
            climb_rate_m_s=self.climb_rate_m_s,
            descent_rate_m_s=self.descent_rate_m_s,
        )

    @classmethod
    def from_settings(cls, settings: PlannerSettings) -> TimeModel:
        """The model a plan's settings describe; ConfigError names the first bad value."""
        if settings.cost not in COSTS:
            raise ConfigError(f"planner cost {settings.cost!r}: expected one of {', '.join(COSTS)}")
        speed = MISSION_SPEED_M_S if settings.speed_m_s is None else settings.speed_m_s
        for name, value in (
            ("speed_m_s", speed),
            ("climb_rate_m_s", settings.climb_rate_m_s),
            ("descent_rate_m_s", settings.descent_rate_m_s),
        ):
            if not (math.isfinite(value) and value > 0):
                raise ConfigError(f"planner {name} {value!r}: expected a speed > 0 m/s")
        penalty = settings.off_height_penalty_s_per_m_s
        if not (math.isfinite(penalty) and penalty >= 0):
            raise ConfigError(
                f"planner off_height_penalty_s_per_m_s {penalty!r}: expected >= 0 s per m s"
            )
        return cls(
            speed_m_s=float(speed),
            climb_rate_m_s=float(settings.climb_rate_m_s),
            descent_rate_m_s=float(settings.descent_rate_m_s),
            off_height_penalty_s_per_m_s=float(penalty),
            scout_height_m=float(settings.scout_height_m),
        )


@dataclass(frozen=True)
class FlightCost:
    """Flight time, metre-seconds away from the scouting height, and the combined cost."""

    time_s: float
    off_height_m_s: float
    cost_s: float


def flight_cost(points_m: FloatArray, model: TimeModel) -> FlightCost:
    """Cost of flying the straight legs of ``points_m`` (N, 3), altitude linear along each leg."""
    pts = np.asarray(points_m, dtype=np.float64).reshape(-1, 3)
    if len(pts) < 2:
        return FlightCost(0.0, 0.0, 0.0)
    leg_s = model.flight_time.leg_times_s(pts)
    # |z - h| is linear along a leg; its integral over the leg's duration in closed form.
    a = pts[:-1, 2] - model.scout_height_m
    b = pts[1:, 2] - model.scout_height_m
    same_side = a * b >= 0
    total = np.abs(a) + np.abs(b)
    mean_off = np.where(
        same_side,
        0.5 * total,
        np.divide(a * a + b * b, 2.0 * total, out=np.zeros_like(total), where=total > 0),
    )
    off_m_s = float((leg_s * mean_off).sum())
    time_s = float(leg_s.sum())
    return FlightCost(time_s, off_m_s, time_s + model.off_height_penalty_s_per_m_s * off_m_s)


def cost_floor_s(
    horizontal_m: float,
    ends_z_m: tuple[float, float],
    model: TimeModel,
    slope: float,
    *,
    over_m: float | None = None,
    under_m: float | None = None,
) -> float:
    """A lower bound on the cost of any flight of at least ``horizontal_m`` between ends at
    ``ends_z_m`` that climbs to ``over_m`` (or dips to ``under_m``) on the way, at climb slopes up
    to ``slope``: what lets the time objective skip a candidate that cannot beat the best so far.

    Time is at least the horizontal distance at cruise speed and at least the climb and descent
    at their rates; each leg's vertical speed is at most its rate and at most the slope times the
    cruise speed, so crossing each metre between the scouting height and the peak (or dip) takes
    at least 1 / that speed, on the way there and back: the least metre-seconds off the height.
    """
    up = min(model.climb_rate_m_s, slope * model.speed_m_s)
    down = min(model.descent_rate_m_s, slope * model.speed_m_s)
    h = model.scout_height_m
    z_start, z_target = ends_z_m
    time_s = horizontal_m / model.speed_m_s
    off_m_s = 0.0
    if over_m is not None and up > 0 and down > 0:
        vertical_s = max(over_m - z_start, 0.0) / up + max(over_m - z_target, 0.0) / down
        time_s = max(time_s, vertical_s)
        peak = max(over_m - h, 0.0) ** 2
        off_m_s += max(peak - max(z_start - h, 0.0) ** 2, 0.0) / (2.0 * up)
        off_m_s += max(peak - max(z_target - h, 0.0) ** 2, 0.0) / (2.0 * down)
    if under_m is not None and up > 0 and down > 0:
        vertical_s = max(z_start - under_m, 0.0) / down + max(z_target - under_m, 0.0) / up
        time_s = max(time_s, vertical_s)
        dip = max(h - under_m, 0.0) ** 2
        off_m_s += max(dip - max(h - z_start, 0.0) ** 2, 0.0) / (2.0 * down)
        off_m_s += max(dip - max(h - z_target, 0.0) ** 2, 0.0) / (2.0 * up)
    return time_s + model.off_height_penalty_s_per_m_s * off_m_s


def rate_matched_vehicle(vehicle: VehicleLimits, model: TimeModel) -> VehicleLimits | None:
    """The vehicle with its climb slope capped where climb and descent rates keep pace with the
    horizontal speed (None when its own slope is already that gentle)."""
    slope = min(model.climb_rate_m_s, model.descent_rate_m_s) / model.speed_m_s
    if slope >= vehicle.max_climb_slope:
        return None
    return dataclasses.replace(vehicle, max_climb_m=slope * vehicle.step_m)


def default_band_top_m(vehicle: VehicleLimits, settings: PlannerSettings) -> float:
    """Today's band: up to the scouting height, or the ceiling if that is lower."""
    return min(settings.scout_height_m, vehicle.max_alt_m)


def raised_needs_m(m: ObstacleMap, vehicle: VehicleLimits, settings: PlannerSettings) -> FloatArray:
    """Sorted altitudes (obstacle top plus the vertical clearance) of the cells the band at the
    scouting height flies around and a band raised under the ceiling could fly over."""
    if not m.has_heights:
        return np.zeros(0)
    base_m = default_band_top_m(vehicle, settings)
    clear_m = vehicle.vertical_clearance_m
    tops = np.asarray(m.heightmap_m, dtype=np.float64)
    # One pass over the map picks the few tall cells; the rest of the tests run on those.
    tall = tops[tops > max(base_m - clear_m, 0.0)]
    need = tall[np.isfinite(tall)] + clear_m
    need = need[(need > base_m) & (need <= vehicle.max_alt_m)]
    return np.sort(need)


def band_levels_m(
    m: ObstacleMap,
    vehicle: VehicleLimits,
    settings: PlannerSettings,
    needs_m: FloatArray | None = None,
) -> list[float]:
    """Band tops to try, lowest first: today's band, then levels that clear taller obstacles.

    An obstacle the band blocks can be flown over when its top plus the vertical clearance is
    under the ceiling; such tops are grouped into ``DECIDE_LEVEL_STEP_M`` levels (rounded up, so
    each level clears its whole group), at most ``DECIDE_MAX_LEVELS`` of them, spread over the
    range. A 2D map (no heights) has only today's band. ``needs_m``: :func:`raised_needs_m`,
    if the caller has it already.
    """
    base_m = default_band_top_m(vehicle, settings)
    levels = [base_m]
    need = raised_needs_m(m, vehicle, settings) if needs_m is None else needs_m
    if len(need) == 0:
        return levels
    grouped = np.unique(
        np.minimum(np.ceil(need / DECIDE_LEVEL_STEP_M) * DECIDE_LEVEL_STEP_M, vehicle.max_alt_m)
    )
    if len(grouped) > DECIDE_MAX_LEVELS:
        pick = np.unique(np.linspace(0, len(grouped) - 1, DECIDE_MAX_LEVELS).round().astype(int))
        grouped = grouped[pick]
    levels += [float(v) for v in grouped if v > base_m]
    return levels


def lowest_need_m(needs_m: FloatArray, above_m: float, upto_m: float) -> float | None:
    """The lowest of the sorted ``needs_m`` (:func:`raised_needs_m`) in (above_m, upto_m]: what
    a band topped at ``upto_m`` flies over and one topped at ``above_m`` flies around (or None)."""
    i = int(np.searchsorted(needs_m, above_m, side="right"))
    if i >= len(needs_m) or needs_m[i] > upto_m:
        return None
    return float(needs_m[i])


@dataclass(frozen=True)
class Overflight:
    """One obstacle the band at the scouting height would fly around, which this path crossed
    (over it, or under it when ``flown_at_m`` is below ``top_m``)."""

    label: int
    top_m: float
    centre_m: tuple[float, float]
    flown_at_m: float
    """Lowest altitude of the path where it crosses the obstacle's columns."""


def overflown_obstacles(
    m: ObstacleMap, vehicle: VehicleLimits, settings: PlannerSettings, points_m: FloatArray
) -> list[Overflight]:
    """The obstacles (8-connected groups of columns) that today's band would have flown around
    and that the flown polyline ``points_m`` (N, 3) crosses, over or under, in flight order."""
    blocked = footprint(
        m, "band", default_band_top_m(vehicle, settings), vehicle.vertical_clearance_m
    )
    if not blocked.any():
        return []
    labels, _ = ndimage.label(blocked, structure=np.ones((3, 3), dtype=bool))
    grid = m.grid
    samples, _ = sample_legs(np.asarray(points_m, dtype=np.float64), 0.25 * grid.resolution_m)
    cells = grid.metres2cell(samples[:, :2])
    inside = (
        (cells[:, 0] >= 0)
        & (cells[:, 0] < grid.shape[0])
        & (cells[:, 1] >= 0)
        & (cells[:, 1] < grid.shape[1])
    )
    cells, samples = cells[inside], samples[inside]
    hit = labels[cells[:, 0], cells[:, 1]]
    out: list[Overflight] = []
    for label in dict.fromkeys(int(v) for v in hit if v > 0):
        where = np.argwhere(labels == label)
        centre = grid.cell2metres(where).mean(axis=0)
        out.append(
            Overflight(
                label=label,
                top_m=float(m.heightmap_m[where[:, 0], where[:, 1]].max()),
                centre_m=(float(centre[0]), float(centre[1])),
                flown_at_m=float(samples[hit == label, 2].min()),
            )
        )
    return out


def under_levels_m(
    m: ObstacleMap, vehicle: VehicleLimits, settings: PlannerSettings
) -> list[float]:
    """Cruise altitudes under overhangs (3D occupancy only), highest first: each underside of a
    solid that has nothing beneath it gives ``bottom - vertical clearance``, kept when that is
    still the vertical clearance above the ground and below the scouting height."""
    occ = m.occupancy
    if occ is None or occ.ndim != 3:
        return []
    z_res = m.z_resolution_m if m.z_resolution_m is not None else m.resolution_m
    solid = occ >= OCCUPIED_P
    # A column's lowest solid voxel is an underside when there is air below it (index > 0).
    first = np.argmax(solid, axis=2)
    over_air = first[(first > 0) & solid.any(axis=2)]
    if len(over_air) == 0:
        return []
    bottoms_m = np.unique(over_air) * z_res
    clear_m = vehicle.vertical_clearance_m
    lowest_m = max(clear_m, vehicle.min_alt_m, vehicle.min_agl_floor_m(settings.scout_height_m))
    cruise = bottoms_m - clear_m
    cruise = cruise[(cruise >= lowest_m) & (cruise < default_band_top_m(vehicle, settings))]
    grouped = np.unique(np.floor(cruise / DECIDE_LEVEL_STEP_M) * DECIDE_LEVEL_STEP_M)
    grouped = np.maximum(grouped, lowest_m)
    return [float(v) for v in np.unique(grouped)[::-1][:DECIDE_MAX_LEVELS]]


def clear_under_mask(m: ObstacleMap, cruise_m: float, vertical_clearance_m: float) -> BoolArray:
    """Columns with nothing solid from the ground up to ``cruise_m`` + the vertical clearance:
    where the vehicle may pass at ``cruise_m`` whatever is above it."""
    occ = m.occupancy
    if occ is None or occ.ndim != 3:
        return np.asarray(m.heightmap_m <= 0, dtype=np.bool_)
    z_res = m.z_resolution_m if m.z_resolution_m is not None else m.resolution_m
    layers = min(occ.shape[2], math.ceil((cruise_m + vertical_clearance_m) / z_res - 1e-9))
    return np.asarray(~(occ[:, :, :layers] >= OCCUPIED_P).any(axis=2), dtype=np.bool_)


def envelope_profile(
    distance_m: FloatArray,
    lower_m: FloatArray,
    upper_m: FloatArray,
    height_m: float,
    slope: float,
) -> FloatArray | None:
    """Altitudes nearest ``height_m`` inside per-sample bounds with |dz/ds| <= ``slope``.

    The bounds are tightened by what the slope lets the vehicle reach (a forward and a backward
    pass), then the height is clipped into them; min and max of slope-limited functions are
    slope-limited, so the result keeps the slope. None when the bounds cross (no profile exists).
    With one floor per sample and no ceilings below the band this is what the altitude QP finds.
    """
    d = np.asarray(distance_m, dtype=np.float64)
    lo = np.asarray(lower_m, dtype=np.float64).copy()
    hi = np.asarray(upper_m, dtype=np.float64).copy()
    step = np.diff(d) * slope
    for i in range(1, len(d)):
        lo[i] = max(lo[i], lo[i - 1] - step[i - 1])
        hi[i] = min(hi[i], hi[i - 1] + step[i - 1])
    for i in range(len(d) - 2, -1, -1):
        lo[i] = max(lo[i], lo[i + 1] - step[i])
        hi[i] = min(hi[i], hi[i + 1] + step[i])
    if np.any(lo > hi + 1e-9):
        return None
    return np.asarray(np.clip(height_m, lo, hi))


def breakpoints(distance_m: FloatArray, z_m: FloatArray, keep: IntArray) -> IntArray:
    """Indices where the piecewise-linear altitude changes slope, plus ``keep`` and both ends:
    the flown legs then reproduce the profile exactly (no tolerance against ceilings)."""
    d = np.asarray(distance_m, dtype=np.float64)
    z = np.asarray(z_m, dtype=np.float64)
    slope = np.diff(z) / np.maximum(np.diff(d), 1e-12)
    bend = np.flatnonzero(np.abs(np.diff(slope)) > 1e-9) + 1
    return np.unique(np.concatenate([[0, len(d) - 1], bend, np.asarray(keep, dtype=np.int64)]))


def sample_polyline(points_m: FloatArray, spacing_m: float) -> tuple[FloatArray, IntArray]:
    """Points along each leg at most ``spacing_m`` apart (every vertex exactly, once) and the
    index of each vertex among them."""
    pts = np.asarray(points_m, dtype=np.float64)
    parts = [pts[:1]]
    vertex_idx = [0]
    for a, b in itertools.pairwise(pts):
        n = max(1, math.ceil(float(np.linalg.norm(b - a)) / spacing_m - 1e-9))
        t = np.arange(1, n + 1)[:, None] / n
        leg = (1.0 - t) * a + t * b
        leg[-1] = b
        parts.append(leg)
        vertex_idx.append(vertex_idx[-1] + n)
    return np.vstack(parts), np.asarray(vertex_idx, dtype=np.int64)
