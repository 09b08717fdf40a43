"""What an autopilot flies in the terrain frame, and the intermediate items that keep it in limits.

In MAV_FRAME_GLOBAL_TERRAIN_ALT each item holds a height above the terrain the autopilot knows;
between two items it interpolates that height linearly and follows the ground beneath, so the
flown altitude is ``terrain(s) + h_a + (h_b - h_a) t``, not the straight line between the items.
Up a cliff that is a near-vertical climb whatever the items say at their ends.

The terrain the autopilot knows is modelled as the ground model read at the cell centres and
interpolated bilinearly between them (how an autopilot interpolates the terrain grid a ground
station serves it, at the map's resolution): continuous, and as steep as the model itself says
(a step of H between two cells is a ramp of H per cell). The floor above the ground is held
against the ground model itself (constant per cell), as in the rest of the planner.

A leg that breaks the climb limit or the floor is split where the terrain-flown altitude strays
furthest from the planned straight leg, with an item at the planned altitude there, until every
leg keeps both; every split is a point on the planned leg, so the flight converges to the
verified plan. Kept free of the planner and of MAVLink: the mission expansion and the app both
use it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from scoutgcs.config import (
    GEOMETRY_TOL_M,
    QP_CONSTRAINT_TOL_M,
    TERRAIN_FRAME_MAX_ADDED_ITEMS,
    TERRAIN_FRAME_SAMPLES_PER_CELL,
)
from scoutgcs.errors import AltitudeInfeasibleError
from scoutgcs.trajectory import FloatArray, GridSpec, bilinear_at_m

__all__ = ["TerrainFinding", "TerrainFollowing", "check_terrain_legs", "keep_terrain_limits"]


@dataclass(frozen=True)
class TerrainFollowing:
    """The ground the autopilot follows in the terrain frame, and the limits its flight keeps."""

    ground_m: FloatArray = field(repr=False)
    """Local z of the ground per cell ``[ix, iy]`` (the ground model)."""
    grid: GridSpec
    max_climb_slope: float
    """Largest |dz/ds| of the flown altitude, metres per metre of horizontal travel."""
    min_agl_m: float
    """Floor of height above the ground model along every leg (``--min-agl``)."""

    @property
    def spacing_m(self) -> float:
        """Horizontal spacing at which the legs are followed (sub-cell)."""
        return self.grid.resolution_m / TERRAIN_FRAME_SAMPLES_PER_CELL

    def terrain_at_m(self, points_xy_m: FloatArray) -> FloatArray:
        """The terrain the autopilot follows at each point (..., 2): bilinear between cell
        centres, held flat beyond the outermost centres."""
        return bilinear_at_m(self.ground_m, self.grid, points_xy_m)

    def ground_at_m(self, points_xy_m: FloatArray) -> FloatArray:
        """The ground model under each point (..., 2): its cell's value, clipped to the map."""
        cells = self.grid.metres2cell(np.asarray(points_xy_m, dtype=np.float64))
        upper = np.asarray(self.grid.shape) - 1
        cells = np.clip(cells, 0, upper)
        return np.asarray(self.ground_m[cells[..., 0], cells[..., 1]], dtype=np.float64)


@dataclass(frozen=True)
class TerrainFinding:
    """Where a terrain-frame leg first breaks a limit: the leg, the point flown, what is wrong."""

    leg: int
    point_m: tuple[float, float, float]
    height_above_ground_m: float
    what: str

    def __str__(self) -> str:
        x, y, _ = self.point_m
        return (
            f"terrain-frame leg {self.leg} at ({x:.1f}, {y:.1f}), "
            f"{self.height_above_ground_m:.1f} m above the ground: {self.what}"
        )


@dataclass(frozen=True)
class _FlownLeg:
    t: FloatArray
    """Fraction along the leg of each sample (0 and 1 included)."""
    xy_m: FloatArray
    z_m: FloatArray
    """Altitude flown in the terrain frame (local z)."""
    planned_z_m: FloatArray
    """Altitude of the straight planned leg."""
    agl_m: FloatArray
    slope: FloatArray
    """|dz/ds| between consecutive samples."""
    excess_m: FloatArray
    """Altitude change between consecutive samples beyond what the climb limit allows."""


def _follow(a_m: FloatArray, b_m: FloatArray, tf: TerrainFollowing) -> _FlownLeg:
    """One leg a -> b ((x, y, z) local) as the autopilot flies it in the terrain frame."""
    run_m = float(np.hypot(*(b_m[:2] - a_m[:2])))
    pieces = max(1, int(np.ceil(run_m / tf.spacing_m - 1e-9)))
    uniform = np.arange(pieces + 1, dtype=np.float64) / pieces
    t = np.union1d(uniform, _centre_crossings(a_m, b_m, tf))
    t = t[np.concatenate([[True], np.diff(t) * run_m > GEOMETRY_TOL_M])]
    t[-1] = 1.0
    xy = (1.0 - t[:, None]) * a_m[:2] + t[:, None] * b_m[:2]
    ends = tf.terrain_at_m(np.stack([a_m[:2], b_m[:2]]))
    h_a, h_b = a_m[2] - ends[0], b_m[2] - ends[1]
    terrain = tf.terrain_at_m(xy)
    terrain[[0, -1]] = ends  # the ends exactly, so an item is flown where it is placed
    z = terrain + (1.0 - t) * h_a + t * h_b
    planned = (1.0 - t) * a_m[2] + t * b_m[2]
    agl = z - tf.ground_at_m(xy)
    step_m = np.diff(t) * run_m
    rise_m = np.abs(np.diff(z))
    with np.errstate(divide="ignore", invalid="ignore"):
        slope = np.where(step_m > 0, rise_m / step_m, 0.0)
    excess = rise_m - tf.max_climb_slope * step_m
    return _FlownLeg(t, xy, z, planned, agl, slope, excess)


def _centre_crossings(a_m: FloatArray, b_m: FloatArray, tf: TerrainFollowing) -> FloatArray:
    """Fractions along a -> b where the leg crosses a line of cell centres: the terrain is
    bilinear between them, so its slope changes only there (a split lands on the foot and the
    top of a cliff face, not a quarter cell off them)."""
    out = []
    for axis in (0, 1):
        lo, hi = sorted((float(a_m[axis]), float(b_m[axis])))
        if hi - lo <= 0:
            continue
        res, origin = tf.grid.resolution_m, float(tf.grid.origin_m[axis])
        first = math.ceil((lo - origin) / res - 0.5)
        last = math.floor((hi - origin) / res - 0.5)
        centres = origin + (np.arange(first, last + 1) + 0.5) * res
        out.append((centres - a_m[axis]) / (b_m[axis] - a_m[axis]))
    t = np.concatenate(out) if out else np.zeros(0)
    return np.asarray(t[(t > 0.0) & (t < 1.0)], dtype=np.float64)


def _leg_problem(flown: _FlownLeg, tf: TerrainFollowing) -> tuple[int, str] | None:
    """The first sample where the flown leg breaks the climb limit or the floor, and why."""
    steep = np.flatnonzero(flown.excess_m > QP_CONSTRAINT_TOL_M)
    low = np.flatnonzero(flown.agl_m < tf.min_agl_m - QP_CONSTRAINT_TOL_M)
    first_steep = int(steep[0]) if len(steep) else None
    first_low = int(low[0]) if len(low) else None
    if first_steep is None and first_low is None:
        return None
    if first_low is None or (first_steep is not None and first_steep < first_low):
        assert first_steep is not None
        return first_steep, (
            f"following the ground climbs {flown.slope[first_steep]:.3f} m/m "
            f"({np.degrees(np.arctan(flown.slope[first_steep])):.0f} deg), above the climb "
            f"limit {tf.max_climb_slope:.3f} m/m"
        )
    return first_low, f"below --min-agl {tf.min_agl_m:g} m"


def check_terrain_legs(points_m: FloatArray, tf: TerrainFollowing) -> TerrainFinding | None:
    """The first place the terrain-frame flight of ``points_m`` ((N, 3) local) breaks the climb
    limit or the floor above the ground; None when every leg keeps both."""
    pts = np.asarray(points_m, dtype=np.float64)
    for k in range(len(pts) - 1):
        flown = _follow(pts[k], pts[k + 1], tf)
        problem = _leg_problem(flown, tf)
        if problem is not None:
            i, what = problem
            x, y = (float(v) for v in flown.xy_m[i])
            return TerrainFinding(k, (x, y, float(flown.z_m[i])), float(flown.agl_m[i]), what)
    return None


def keep_terrain_limits(points_m: FloatArray, tf: TerrainFollowing) -> FloatArray:
    """``points_m`` ((N, 3) local, a verified flight) with the intermediate points a terrain-frame
    mission needs to keep the climb limit and the floor; the first and last points and all the
    others are kept as they are.

    Raises :class:`AltitudeInfeasibleError` naming the leg, the position and the height above
    the ground when more than ``TERRAIN_FRAME_MAX_ADDED_ITEMS`` would be needed, or when a leg
    breaks a limit where it already lies on the planned line (the plan itself does not keep it
    under this terrain model).
    """
    pts = np.asarray(points_m, dtype=np.float64)
    out: list[FloatArray] = [pts[0]]
    added = 0
    for k in range(len(pts) - 1):
        stack = [(pts[k], pts[k + 1])]
        while stack:
            a, b = stack.pop()
            flown = _follow(a, b, tf)
            problem = _leg_problem(flown, tf)
            if problem is None:
                out.append(b)
                continue
            i, what = problem
            gap = np.abs(flown.z_m - flown.planned_z_m)
            gap[[0, -1]] = 0.0
            split = int(np.argmax(gap))
            if gap[split] <= QP_CONSTRAINT_TOL_M or added >= TERRAIN_FRAME_MAX_ADDED_ITEMS:
                x, y = (float(v) for v in flown.xy_m[i])
                why = (
                    f"more than {TERRAIN_FRAME_MAX_ADDED_ITEMS} intermediate items would be needed"
                    if gap[split] > QP_CONSTRAINT_TOL_M
                    else "the planned leg itself does not keep it over this terrain"
                )
                raise AltitudeInfeasibleError(
                    f"--alt-frame terrain: the leg {k} at ({x:.1f}, {y:.1f}), "
                    f"{flown.agl_m[i]:.1f} m above the ground: {what}; {why} (use --alt-frame "
                    "relative or amsl, which fly the verified straight legs)"
                )
            mid = np.array([*flown.xy_m[split], flown.planned_z_m[split]])
            added += 1
            stack.append((mid, b))  # popped last: the first half is flown first
            stack.append((a, mid))
    return np.asarray(out, dtype=np.float64)
