"""Altitude profile along a 2D path: floors from the map, the climb-limited QP, and simplification.

This is the only module that knows the QP solver (OSQP). The profile holds the scouting height where
the floor (ground or overflown obstacle plus clearance), the ceiling and the climb limit allow, then
keeps only the altitude breakpoints the autopilot needs (it flies straight legs, altitude linear).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from scoutgcs.config import (
    ALTITUDE_MAX_SAMPLES,
    ALTITUDE_QP_ALPHA,
    ALTITUDE_QP_EPS,
    ALTITUDE_QP_MAX_ITER,
    ALTITUDE_QP_RHO,
    ALTITUDE_SNAP_M,
    ALTITUDE_SPACING_SLACK,
    FLOOR_CHECK_SAMPLES_PER_CELL,
    FLOOR_REPAIR_MAX_ROUNDS,
    GEOMETRY_TOL_M,
    QP_CONSTRAINT_TOL_M,
    TERRAIN_ALTITUDE_TOLERANCE_M,
    PlannerSettings,
    VehicleLimits,
)
from scoutgcs.errors import AltitudeInfeasibleError, ConfigError, PlanningError
from scoutgcs.trajectory import (
    FloatArray,
    GridSpec,
    Path2D,
    Path3D,
    cumulative_distance_m,
    frozen_array,
)

__all__ = [
    "AltitudeProfile",
    "altitude_envelope_solution",
    "altitude_objective",
    "check_altitude_feasible",
    "hold_floor_between_breakpoints",
    "leg_ceilings_m",
    "leg_floors_m",
    "plan_altitude",
    "sample_legs",
    "segment_square_distance_m",
    "simplify_altitude",
    "solve_altitude_qp",
]


def segment_square_distance_m(
    a_m: FloatArray, b_m: FloatArray, lo_m: FloatArray, hi_m: FloatArray
) -> FloatArray:
    """Exact distance from segments ``a``-``b`` to axis-aligned squares ``[lo, hi]`` (all (..., 2)).

    Two disjoint convex sets are closest at a vertex of one of them, so the distance is the smallest
    of the endpoint-to-square and corner-to-segment distances, or zero where they intersect.
    """
    a = np.asarray(a_m, dtype=np.float64)
    b = np.asarray(b_m, dtype=np.float64)
    lo = np.asarray(lo_m, dtype=np.float64)
    hi = np.asarray(hi_m, dtype=np.float64)

    def point_box(p: FloatArray) -> FloatArray:
        d = np.maximum(np.maximum(lo - p, p - hi), 0.0)
        return np.asarray(np.hypot(d[..., 0], d[..., 1]))

    ab = b - a
    ab2 = np.einsum("...i,...i->...", ab, ab)
    safe_ab2 = np.where(ab2 > 0, ab2, 1.0)
    best = np.minimum(point_box(a), point_box(b))
    corners = (
        lo,
        hi,
        np.stack([lo[..., 0], hi[..., 1]], axis=-1),
        np.stack([hi[..., 0], lo[..., 1]], axis=-1),
    )
    side = []
    for c in corners:
        t = np.clip(np.einsum("...i,...i->...", c - a, ab) / safe_ab2, 0.0, 1.0)
        closest = a + t[..., None] * ab
        best = np.minimum(best, np.hypot(*np.moveaxis(c - closest, -1, 0)))
        side.append(ab[..., 0] * (c[..., 1] - a[..., 1]) - ab[..., 1] * (c[..., 0] - a[..., 0]))
    # Separating axes: x, y, and the segment's normal (corners all on one side of its line).
    seg_lo = np.minimum(a, b)
    seg_hi = np.maximum(a, b)
    overlap_xy = np.all((seg_lo <= hi) & (seg_hi >= lo), axis=-1)
    s = np.stack(side, axis=-1)
    straddles = (s.min(axis=-1) <= 0) & (s.max(axis=-1) >= 0)
    return np.asarray(np.where(overlap_xy & straddles, 0.0, best))


def leg_floors_m(
    samples_xy_m: FloatArray,
    heightmap_m: FloatArray,
    grid: GridSpec,
    vehicle: VehicleLimits,
    ground_m: FloatArray | None = None,
    min_agl_m: float = 0.0,
) -> FloatArray:
    """The lowest safe altitude at each sample, counting the legs on either side of it.

    A leg's floor is the highest finite obstacle top within ``radius_m`` of the leg (exact
    segment-to-cell distance) plus the vertical clearance, never below the ground floor. Both ends
    of a leg get its floor: the altitude is linear along a leg, so it then stays above the floor
    everywhere on it. Unbounded (2D) obstacles are walls the 2D planner keeps away from, not
    floors. Over terrain (``ground_m``, local z of the ground per cell) obstacles stand on the
    ground and the ground floor is kept above the highest ground near the leg. ``min_agl_m`` (the
    hard floor above the ground, ``--min-agl``) raises the ground floor; roofs keep the vertical
    clearance.
    """
    pts = np.asarray(samples_xy_m, dtype=np.float64)
    n = len(pts)
    ground_floor_m = max(vehicle.min_alt_m, vehicle.vertical_clearance_m, min_agl_m)
    if ground_m is not None:
        tops = np.where(np.isfinite(heightmap_m) & (heightmap_m > 0), heightmap_m, -np.inf)
        surface = np.maximum(
            ground_m + tops + vehicle.vertical_clearance_m, ground_m + ground_floor_m
        )
        if n < 2:
            return np.asarray(surface[tuple(grid.metres2cell(pts).T)], dtype=np.float64)
        return _per_sample(
            _leg_reduce(pts, surface, grid, vehicle.radius_m, np.maximum), np.maximum
        )
    if n < 2:
        return np.full(n, ground_floor_m)
    tops = np.where(np.isfinite(heightmap_m), heightmap_m, 0.0)
    leg_top = np.maximum(_leg_reduce(pts, tops, grid, vehicle.radius_m, np.maximum), 0.0)
    leg_floor = np.where(leg_top > 0, leg_top + vehicle.vertical_clearance_m, 0.0)
    return _per_sample(np.maximum(leg_floor, ground_floor_m), np.maximum)


def leg_ceilings_m(
    samples_xy_m: FloatArray, ground_m: FloatArray, grid: GridSpec, vehicle: VehicleLimits
) -> FloatArray:
    """The highest allowed altitude at each sample: the ceiling above the LOWEST ground within the
    radius of the legs on either side, so the linear altitude of a leg never exceeds it."""
    pts = np.asarray(samples_xy_m, dtype=np.float64)
    if len(pts) < 2:
        return np.asarray(ground_m[tuple(grid.metres2cell(pts).T)] + vehicle.max_alt_m)
    low = _leg_reduce(pts, np.asarray(ground_m), grid, vehicle.radius_m, np.minimum)
    return _per_sample(low, np.minimum) + vehicle.max_alt_m


def _per_sample(per_leg: FloatArray, op: np.ufunc) -> FloatArray:
    """Both ends of each leg take its value; inner samples the stricter of their two legs."""
    n = len(per_leg) + 1
    out = np.empty(n)
    out[0] = per_leg[0]
    out[-1] = per_leg[-1]
    out[1:-1] = op(per_leg[:-1], per_leg[1:])
    return out


def _leg_reduce(
    pts: FloatArray, field_m: FloatArray, grid: GridSpec, reach_m: float, op: np.ufunc
) -> FloatArray:
    """``op`` (np.maximum or np.minimum) of ``field_m`` over the cells within ``reach_m`` of each
    leg between consecutive points (exact segment-to-cell distance; the cells a leg crosses always
    count)."""
    res = grid.resolution_m
    a, b = pts[:-1], pts[1:]
    lo_c = np.floor((np.minimum(a, b) - reach_m - np.asarray(grid.origin_m)) / res).astype(np.int64)
    hi_c = np.floor((np.maximum(a, b) + reach_m - np.asarray(grid.origin_m)) / res).astype(np.int64)
    # Only cells on the map matter: a radius of many cells (1 m at 1 mm cells) must not make the
    # loop below walk thousands of offsets beyond the map's edge.
    upper = np.asarray(grid.shape, dtype=np.int64) - 1
    lo_c = np.clip(lo_c, 0, upper)
    hi_c = np.clip(hi_c, -1, upper)
    span = max(0, int((hi_c - lo_c).max()) + 1)
    offsets = np.arange(span)
    worst = np.inf if op is np.minimum else -np.inf
    out = np.full(len(a), worst)
    for dx in offsets:
        for dy in offsets:
            ix = lo_c[:, 0] + dx
            iy = lo_c[:, 1] + dy
            valid = (
                (ix <= hi_c[:, 0])
                & (iy <= hi_c[:, 1])
                & (ix >= 0)
                & (iy >= 0)
                & (ix < grid.shape[0])
                & (iy < grid.shape[1])
            )
            if not valid.any():
                continue
            k = np.nonzero(valid)[0]
            h = field_m[ix[k], iy[k]]
            hit = op(h, out[k]) != out[k]
            if not hit.any():
                continue
            k, h = k[hit], h[hit]
            cell = np.stack([ix[k], iy[k]], axis=-1).astype(np.float64)
            cell_lo = cell * res + np.asarray(grid.origin_m)
            d = segment_square_distance_m(a[k], b[k], cell_lo, cell_lo + res)
            near = (d < reach_m - GEOMETRY_TOL_M) | (d <= 0.0)
            out[k[near]] = op(out[k[near]], h[near])
    return out


def _where(distance_m: FloatArray, xy_m: FloatArray | None, i: int) -> str:
    at = f"{distance_m[i]:.1f} m along the path"
    if xy_m is not None:
        at += f" at ({xy_m[i, 0] + 0.0:.1f}, {xy_m[i, 1] + 0.0:.1f})"  # + 0.0: never "-0.0"
    return at


def check_altitude_feasible(
    distance_m: FloatArray,
    floor_m: FloatArray,
    ceiling_m: float | FloatArray,
    start_z_m: float,
    target_z_m: float,
    max_slope: float,
    xy_m: FloatArray | None = None,
    ground_m: FloatArray | None = None,
) -> None:
    """Raise :class:`AltitudeInfeasibleError` naming the first place the constraints conflict.

    Forward and backward sweeps of the reachable altitude interval find the exact sample: a
    ceiling below a floor, a start or target outside its bounds, or a climb limit too tight to get
    over a floor or down to the target. ``ceiling_m`` may vary per sample (over terrain). A climb
    refusal also says how high above the ground (``ground_m`` per sample; 0 on flat maps) the
    vehicle could at best be there.
    """
    d = np.asarray(distance_m, dtype=np.float64)
    f = np.asarray(floor_m, dtype=np.float64)
    n = len(d)
    g = np.zeros(n) if ground_m is None else np.asarray(ground_m, dtype=np.float64)
    c = np.broadcast_to(np.asarray(ceiling_m, dtype=np.float64), (n,))
    tol = QP_CONSTRAINT_TOL_M
    bad = np.nonzero(f > c + tol)[0]
    if len(bad):
        i = int(bad[0])
        raise AltitudeInfeasibleError(
            f"ceiling {c[i]:.1f} m is below the floor {f[i]:.1f} m "
            f"{_where(d, xy_m, i)}: raise --max-alt or plan around the obstacle"
        )
    for name, z, i in (("start", start_z_m, 0), ("target", target_z_m, n - 1)):
        if z < f[i] - tol or z > c[i] + tol:
            fix = "raise --max-alt" if z > c[i] else "lower --min-agl or --vertical-clearance"
            at = "" if xy_m is None else f" ({xy_m[i, 0]:.1f}, {xy_m[i, 1]:.1f})"
            raise AltitudeInfeasibleError(
                f"{name} altitude {z:.1f} m is outside the allowed band at the {name}{at}, "
                f"from the floor {f[i]:.1f} m to the ceiling {c[i]:.1f} m: give its Z "
                f"(it defaults to --height) within the band or {fix}"
            )
    fwd_lo, fwd_hi = _forward_band(d, f, c, start_z_m, max_slope)
    bad = np.flatnonzero(fwd_lo > fwd_hi + tol)
    if len(bad):
        i = int(bad[0])
        raise AltitudeInfeasibleError(
            f"climb limit {max_slope:.3f} m/m is too tight to clear the floor {f[i]:.1f} m "
            f"{_where(d, xy_m, i)} from the start altitude {start_z_m:.1f} m: at most "
            f"{fwd_hi[i] - g[i]:.1f} m above the ground there, the floor is "
            f"{f[i] - g[i]:.1f} m above it"
        )
    back_lo, back_hi = _backward_band(d, f, c, target_z_m, max_slope)
    meet = np.maximum(back_lo, fwd_lo)[:-1] > np.minimum(back_hi, fwd_hi)[:-1] + tol
    bad = np.flatnonzero(meet)
    if len(bad):
        i = int(bad[-1])  # the sweep runs back from the target: the last conflict meets it first
        low = max(back_lo[i], fwd_lo[i])
        raise AltitudeInfeasibleError(
            f"climb limit {max_slope:.3f} m/m is too tight to reach the target altitude "
            f"{target_z_m:.1f} m: the leg {_where(d, xy_m, i)} cannot meet both ends "
            f"(it would need {low - g[i]:.1f} m above the ground there, at most "
            f"{min(back_hi[i], fwd_hi[i]) - g[i]:.1f} m reachable)"
        )


def _forward_band(
    d: FloatArray, f: FloatArray, c: FloatArray, start_z_m: float, max_slope: float
) -> tuple[FloatArray, FloatArray]:
    """The altitudes reachable at each sample from the start under the floors and ceilings.

    ``lo[i] = max(f[i], lo[i-1] - s (d[i] - d[i-1]))`` unrolls to a running maximum of
    ``f[j] + s d[j]`` minus ``s d[i]`` (and alike for ``hi``), so one accumulate replaces the loop.
    """
    sd = max_slope * d
    lo_key = np.concatenate([[start_z_m + sd[0]], f[1:] + sd[1:]])
    hi_key = np.concatenate([[start_z_m - sd[0]], c[1:] - sd[1:]])
    lo = np.maximum.accumulate(lo_key) - sd
    hi = np.minimum.accumulate(hi_key) + sd
    return np.asarray(lo), np.asarray(hi)


def _backward_band(
    d: FloatArray, f: FloatArray, c: FloatArray, target_z_m: float, max_slope: float
) -> tuple[FloatArray, FloatArray]:
    """The altitudes from which the target can still be reached, per sample (see the forward)."""
    sd = max_slope * d
    lo_key = np.concatenate([f[:-1] - sd[:-1], [target_z_m - sd[-1]]])
    hi_key = np.concatenate([c[:-1] + sd[:-1], [target_z_m + sd[-1]]])
    lo = np.maximum.accumulate(lo_key[::-1])[::-1] + sd
    hi = np.minimum.accumulate(hi_key[::-1])[::-1] - sd
    return np.asarray(lo), np.asarray(hi)


def altitude_objective(z_m: FloatArray, height_m: float | FloatArray) -> float:
    """The QP's objective: sum of squared deviations from the scouting height (m^2)."""
    return float(np.sum((np.asarray(z_m) - height_m) ** 2))


def altitude_envelope_solution(
    distance_m: FloatArray,
    floor_m: FloatArray,
    ceiling_m: float | FloatArray,
    start_z_m: float,
    target_z_m: float,
    height_m: float | FloatArray,
    max_slope: float,
) -> FloatArray:
    """The QP's exact optimum in O(n), independent of any solver (a check on OSQP).

    Every feasible profile lies between the lowest and highest slope-limited envelopes through the
    floors, ceiling and end heights (two sweeps each). Both envelopes obey the climb limit, so the
    height clipped into them does too, and it minimises each (z_i - h)^2 on its own: it is optimal.
    Assumes :func:`check_altitude_feasible` passed.
    """
    d = np.asarray(distance_m, dtype=np.float64)
    step = (np.diff(d) * max_slope).tolist()
    n = len(d)
    low = np.asarray(floor_m, dtype=np.float64).tolist()
    high = np.broadcast_to(np.asarray(ceiling_m, dtype=np.float64), (n,)).tolist()
    low[0] = max(low[0], start_z_m)
    high[0] = min(high[0], start_z_m)
    low[-1] = max(low[-1], target_z_m)
    high[-1] = min(high[-1], target_z_m)
    for i in range(1, n):
        low[i] = max(low[i], low[i - 1] - step[i - 1])
        high[i] = min(high[i], high[i - 1] + step[i - 1])
    for i in range(n - 2, -1, -1):
        low[i] = max(low[i], low[i + 1] - step[i])
        high[i] = min(high[i], high[i + 1] + step[i])
    return np.asarray(np.clip(height_m, low, high), dtype=np.float64)


def solve_altitude_qp(
    distance_m: FloatArray,
    floor_m: FloatArray,
    ceiling_m: float | FloatArray,
    start_z_m: float,
    target_z_m: float,
    height_m: float | FloatArray,
    max_slope: float,
    xy_m: FloatArray | None = None,
    ground_m: FloatArray | None = None,
) -> FloatArray:
    """Altitudes z_i minimising sum (z_i - h)^2 under the floor, ceiling, climb and end constraints.

    Feasibility is checked first so that an impossible profile gets a precise message; OSQP then
    solves the sparse QP with tight tolerances and solution polishing.

    With one scouting height the QP splits: every feasible profile lies between the slope-limited
    envelopes through the bounds (:func:`altitude_envelope_solution`), so a sample strictly inside
    them with h between them holds exactly h at the optimum. Fixing those samples leaves
    independent stretches (climbs over roofs, descents to the ends), and OSQP solves only those,
    each tied to its fixed neighbours; a survey flown level at the scouting height needs no solve.
    """
    d = np.asarray(distance_m, dtype=np.float64)
    f = np.asarray(floor_m, dtype=np.float64)
    n = len(d)
    check_altitude_feasible(d, f, ceiling_m, start_z_m, target_z_m, max_slope, xy_m, ground_m)
    if n == 1:
        return np.array([start_z_m])
    lower = f.copy()
    upper = np.broadcast_to(np.asarray(ceiling_m, dtype=np.float64), (n,)).copy()
    target = np.broadcast_to(np.asarray(height_m, dtype=np.float64), (n,))
    lower[0] = upper[0] = start_z_m
    lower[-1] = upper[-1] = target_z_m
    step = np.diff(d) * max_slope
    solve = np.ones(n, dtype=bool)
    if np.ndim(height_m) == 0:
        h = float(height_m)
        fwd_lo, fwd_hi = _forward_band(d, lower, upper, start_z_m, max_slope)
        back_lo, back_hi = _backward_band(d, lower, upper, target_z_m, max_slope)
        low, high = np.maximum(fwd_lo, back_lo), np.minimum(fwd_hi, back_hi)
        # A margin far above the sweeps' rounding: a sample this close to an envelope is solved.
        held = (low <= h - QP_CONSTRAINT_TOL_M) & (high >= h + QP_CONSTRAINT_TOL_M)
        held[[0, -1]] = False
        lower[held] = upper[held] = h
        solve = ~held
        solve[[0, -1]] = False  # the ends are fixed by their own equal bounds
    z = lower.copy()  # held samples and the two ends keep their (equal) bounds
    result = None
    # Runs of solved samples do not share a constraint: each is its own small QP.
    edges = np.flatnonzero(np.diff(np.concatenate([[0], solve.view(np.int8), [0]])))
    for first, stop in edges.reshape(-1, 2).tolist():
        z[first:stop], result = _osqp_run(lower, upper, target, step, first, stop)
    # The problem is feasible, so tiny solver residuals are clipped into the bounds; anything bigger
    # than the tolerance after that is a solver failure, never silently accepted.
    z = np.clip(z, lower, upper)
    # Polishing leaves ~1e-14 noise on active values; snap it so that waypoints read 35.0.
    for level in (lower, upper, target):
        z = np.where(np.abs(z - level) <= ALTITUDE_SNAP_M, level, z)
    worst = float(np.max(np.abs(np.diff(z)) - step))
    if worst > QP_CONSTRAINT_TOL_M and np.ndim(height_m) == 0:
        # OSQP settled on a slightly wrong active set. With one scouting height the exact optimum
        # is known in O(n) (the clipped envelope), so take it rather than fail a feasible plan.
        z = altitude_envelope_solution(
            d, f, ceiling_m, start_z_m, target_z_m, float(height_m), max_slope
        )
        worst = float(np.max(np.abs(np.diff(z)) - step))
    if worst > QP_CONSTRAINT_TOL_M:
        i = int(np.argmax(np.abs(np.diff(z)) - step))
        status = result.info.status if result is not None else "no solve"
        raise PlanningError(
            f"altitude QP ({status}) exceeds the climb limit by {worst:.2e} m {_where(d, xy_m, i)}"
        )
    return z


def _osqp_run(
    lower: FloatArray,
    upper: FloatArray,
    target: FloatArray,
    step: FloatArray,
    first: int,
    stop: int,
) -> tuple[FloatArray, Any]:
    """OSQP's altitudes at samples ``first:stop``; the samples around the run are fixed.

    Next to a fixed sample (at its equal bounds) the climb limit is a bound of the run's end,
    within one climb step of the fixed value, so nothing outside the run enters the QP.
    """
    import osqp
    import scipy.sparse as sp

    n = stop - first
    lo, hi = lower[first:stop].copy(), upper[first:stop].copy()
    want, run_step = target[first:stop], step[first : stop - 1]
    if first > 0:
        lo[0] = max(lo[0], lower[first - 1] - step[first - 1])
        hi[0] = min(hi[0], lower[first - 1] + step[first - 1])
    if stop < len(lower):
        lo[-1] = max(lo[-1], lower[stop] - step[stop - 1])
        hi[-1] = min(hi[-1], lower[stop] + step[stop - 1])
    # The problem is feasible, so these bounds can cross only by rounding (a pinned sample).
    hi = np.maximum(hi, lo)
    diff = sp.diags([-np.ones(n - 1), np.ones(n - 1)], [0, 1], shape=(n - 1, n))
    a_mat = sp.vstack([sp.identity(n), diff], format="csc")
    solver = osqp.OSQP()
    solver.setup(
        sp.identity(n, format="csc") * 2.0,
        -2.0 * want,
        a_mat,
        np.concatenate([lo, -run_step]),
        np.concatenate([hi, run_step]),
        verbose=False,
        eps_abs=ALTITUDE_QP_EPS[0],
        eps_rel=ALTITUDE_QP_EPS[0],
        max_iter=ALTITUDE_QP_MAX_ITER,
        rho=ALTITUDE_QP_RHO,
        alpha=ALTITUDE_QP_ALPHA,
        polishing=True,
    )
    # Loose tolerances plus polishing usually recover the exact active set at once; when polishing
    # fails, tighten and continue from the warm start instead of paying for tight tolerances always.
    # Polishing can "succeed" on a wrong active set, so a solution is only taken when its own
    # constraint violation and the dual residual are both within tolerance.
    for eps in ALTITUDE_QP_EPS:
        solver.update_settings(eps_abs=eps, eps_rel=eps)
        result = solver.solve(raise_error=False)
        x = np.asarray(result.x, dtype=np.float64)
        if x.shape != (n,) or not np.all(np.isfinite(x)):
            continue
        worst = max(
            float(np.max(lo - x)),
            float(np.max(x - hi)),
            float(np.max(np.abs(np.diff(x)) - run_step, initial=0.0)),
        )
        if (
            result.info.status_polish == 1
            and worst <= QP_CONSTRAINT_TOL_M
            and result.info.dual_res <= QP_CONSTRAINT_TOL_M
        ):
            break
    x = np.asarray(result.x, dtype=np.float64)
    if x.shape != (n,) or not np.all(np.isfinite(x)):
        raise PlanningError(f"altitude QP failed ({result.info.status}) on {n} samples")
    return x, result


def simplify_altitude(
    distance_m: FloatArray,
    z_m: FloatArray,
    floor_m: FloatArray,
    tolerance_m: float,
    keep: np.ndarray | None = None,
    ceiling_m: FloatArray | None = None,
) -> np.ndarray:
    """Indices of the altitude breakpoints to keep (first and last always, plus ``keep``).

    Greedy furthest reach: a chord from breakpoint i to j is allowed when the linear altitude
    stays within ``tolerance_m`` of the QP profile and above every floor in between. Its slope is a
    weighted mean of the per-step slopes and it lies between two altitudes under the ceiling, so the
    climb limit and a constant ceiling keep holding; a ceiling that varies (``ceiling_m``, over
    terrain) bounds the chord like the floor does. Each chord is found in one pass (a slope
    window).
    """
    d = np.asarray(distance_m, dtype=np.float64)
    z = np.asarray(z_m, dtype=np.float64)
    f = np.asarray(floor_m, dtype=np.float64)
    n = len(d)
    forced = np.zeros(n, dtype=bool)
    forced[0] = forced[-1] = True
    if keep is not None:
        forced[np.asarray(keep, dtype=np.int64)] = True
    lows = np.maximum(z - tolerance_m, f)
    highs = z + tolerance_m
    if ceiling_m is not None:
        highs = np.minimum(highs, np.asarray(ceiling_m, dtype=np.float64))
    kept = [0]
    i = 0
    dl, zl, lol, hil, fl = d.tolist(), z.tolist(), lows.tolist(), highs.tolist(), forced.tolist()
    while i < n - 1:
        s_lo, s_hi = -np.inf, np.inf
        best = i + 1
        j = i + 1
        while j < n:
            run = dl[j] - dl[i]
            if run <= 0:
                best = j
                break
            s = (zl[j] - zl[i]) / run
            if s_lo - 1e-12 <= s <= s_hi + 1e-12:
                best = j
            if fl[j]:
                break
            s_lo = max(s_lo, (lol[j] - zl[i]) / run)
            s_hi = min(s_hi, (hil[j] - zl[i]) / run)
            if s_lo > s_hi:
                break
            j += 1
        kept.append(best)
        i = best
    return np.asarray(kept, dtype=np.int64)


@dataclass(frozen=True)
class AltitudeProfile:
    """The altitude stage's output: the dense QP profile and the simplified flyable path."""

    samples_xy_m: FloatArray = field(repr=False)
    distance_m: FloatArray = field(repr=False)
    floor_m: FloatArray = field(repr=False)
    z_m: FloatArray = field(repr=False)
    """QP altitude at each sample."""
    ceiling_m: float
    height_m: float
    kept: np.ndarray = field(repr=False)
    """Indices of the samples kept as waypoints."""
    path3d: Path3D
    objective_m2: float
    rmse_m: float
    """Root mean square deviation of the dense profile from the scouting height."""
    solve_time_s: float
    ground_m: FloatArray | None = field(default=None, repr=False)
    """Ground (local z) under each sample over terrain; None over flat ground (z = 0)."""
    ceiling_profile_m: FloatArray | None = field(default=None, repr=False)
    """Highest allowed local z at each sample over terrain (``ceiling_m`` above the ground)."""

    def __post_init__(self) -> None:
        for name in ("samples_xy_m", "distance_m", "floor_m", "z_m"):
            object.__setattr__(self, name, frozen_array(getattr(self, name)))
        for name in ("ground_m", "ceiling_profile_m"):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, frozen_array(getattr(self, name)))
        object.__setattr__(self, "kept", frozen_array(self.kept, dtype=np.int64))


def plan_altitude(
    path: Path2D,
    heightmap_m: FloatArray,
    grid: GridSpec,
    start_z_m: float,
    target_z_m: float,
    *,
    vehicle: VehicleLimits,
    settings: PlannerSettings,
    ground_m: FloatArray | None = None,
) -> AltitudeProfile:
    """Sample ``path`` (keeping every vertex), solve the altitude QP, simplify it to waypoints.

    Over terrain (``ground_m``: local z of the ground per cell) the QP holds the scouting height
    above the ground beneath each sample, under a ceiling above the lowest nearby ground and over
    floors above the highest; start and target z are local (ground plus their height).
    """
    vertices = _dedupe(path.points_m)
    samples, vertex_idx = sample_legs(vertices, settings.sample_spacing_m)
    d = cumulative_distance_m(samples)
    min_agl_m = vehicle.min_agl_floor_m(settings.scout_height_m)
    floors = leg_floors_m(samples, heightmap_m, grid, vehicle, ground_m, min_agl_m)
    under: FloatArray | None = None
    ceiling: float | FloatArray = vehicle.max_alt_m
    wanted: float | FloatArray = settings.scout_height_m
    if ground_m is not None:
        cells = grid.metres2cell(samples)
        ix = np.clip(cells[:, 0], 0, grid.shape[0] - 1)
        iy = np.clip(cells[:, 1], 0, grid.shape[1] - 1)
        under = np.asarray(ground_m[ix, iy], dtype=np.float64)
        ceiling = leg_ceilings_m(samples, ground_m, grid, vehicle)
        wanted = under + settings.scout_height_m
    t0 = time.perf_counter()
    z = solve_altitude_qp(
        d,
        floors,
        ceiling,
        start_z_m,
        target_z_m,
        wanted,
        vehicle.max_climb_slope,
        samples,
        under,
    )
    solve_time_s = time.perf_counter() - t0
    kept = simplify_altitude(
        d,
        z,
        floors,
        settings.altitude_tolerance_m
        if under is None
        else max(settings.altitude_tolerance_m, TERRAIN_ALTITUDE_TOLERANCE_M),
        keep=vertex_idx,
        ceiling_m=None if under is None else np.asarray(ceiling),
    )
    kept = hold_floor_between_breakpoints(samples, z, kept, grid, ground_m, min_agl_m)
    pts3 = np.column_stack([samples[kept], z[kept]])
    return AltitudeProfile(
        samples_xy_m=samples,
        distance_m=d,
        floor_m=floors,
        z_m=z,
        ceiling_m=vehicle.max_alt_m,
        height_m=settings.scout_height_m,
        kept=kept,
        path3d=Path3D(pts3),
        objective_m2=altitude_objective(z, wanted),
        rmse_m=float(np.sqrt(np.mean((z - wanted) ** 2))),
        solve_time_s=solve_time_s,
        ground_m=under,
        ceiling_profile_m=None if under is None else np.asarray(ceiling),
    )


def hold_floor_between_breakpoints(
    samples_xy_m: FloatArray,
    z_m: FloatArray,
    kept: np.ndarray,
    grid: GridSpec,
    ground_m: FloatArray | None,
    min_agl_m: float,
) -> np.ndarray:
    """``kept`` with the breakpoints back that the flown legs need to stay ``min_agl_m`` above
    the ground model.

    The autopilot flies straight legs between the kept breakpoints, altitude linear. Each leg is
    checked against the ground beneath (``ground_m`` per cell; 0 on a flat map) at
    ``FLOOR_CHECK_SAMPLES_PER_CELL`` points per cell; where one cuts under the floor, the QP
    sample nearest its deepest point is kept again, and the check repeats. Every QP sample holds
    the floor over the ground within the radius of its legs, so keeping them all always holds it;
    a leg that still cuts under with no sample left inside is refused, naming where.
    """
    from scoutgcs.planning.verify import sample_legs as sample_flown_legs

    xy = np.asarray(samples_xy_m, dtype=np.float64)
    z = np.asarray(z_m, dtype=np.float64)
    idx = np.asarray(kept, dtype=np.int64)
    spacing_m = grid.resolution_m / FLOOR_CHECK_SAMPLES_PER_CELL
    upper = np.asarray(grid.shape) - 1
    for _ in range(FLOOR_REPAIR_MAX_ROUNDS):
        flown, leg = sample_flown_legs(np.column_stack([xy[idx], z[idx]]), spacing_m)
        if ground_m is None:
            agl = flown[:, 2]
        else:
            cells = np.clip(grid.metres2cell(flown[:, :2]), 0, upper)
            agl = flown[:, 2] - np.asarray(ground_m)[cells[:, 0], cells[:, 1]]
        short = agl < min_agl_m - QP_CONSTRAINT_TOL_M
        if not short.any():
            return idx
        added = []
        for k in np.unique(leg[short]).tolist():
            on_leg = np.flatnonzero(short & (leg == k))
            worst = int(on_leg[np.argmin(agl[on_leg])])
            first, last = int(idx[k]), int(idx[k + 1])
            if last - first < 2:
                x, y = flown[worst, :2]
                raise AltitudeInfeasibleError(
                    f"the flown leg at ({x:.1f}, {y:.1f}) is {agl[worst]:.1f} m above the "
                    f"ground, below --min-agl {min_agl_m:g} m, with no breakpoint left to keep"
                )
            inner = np.arange(first + 1, last)
            gap = np.linalg.norm(xy[inner] - flown[worst, :2], axis=1)
            added.append(int(inner[np.argmin(gap)]))
        idx = np.union1d(idx, np.asarray(added, dtype=np.int64))
    x, y = xy[idx[0]]
    raise AltitudeInfeasibleError(
        f"the flown legs from ({x:.1f}, {y:.1f}) still cut under --min-agl {min_agl_m:g} m "
        f"after {FLOOR_REPAIR_MAX_ROUNDS} rounds of breakpoints added back"
    )


def sample_legs(vertices_m: FloatArray, spacing_m: float) -> tuple[FloatArray, np.ndarray]:
    """Samples at most ``spacing_m`` apart along each leg, and the exact index of every vertex.

    Each leg is cut into a whole number of equal pieces, so a vertex's index is the running sum of
    the piece counts: integer arithmetic, never a float search, so a 1 km leg at 1 mm spacing or a
    leg one ulp long still lands every vertex on its own sample. The vertices are copied in
    exactly (``a + 1.0 * (b - a)`` can miss ``b`` by an ulp), so the flown path keeps the planner's
    checked corners. ``vertices_m`` must have no repeated consecutive points.
    """
    pts = np.asarray(vertices_m, dtype=np.float64)
    if len(pts) < 2:
        return pts.copy(), np.zeros(len(pts), dtype=np.int64)
    leg_m = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    pieces = np.maximum(1, np.ceil(leg_m / spacing_m - ALTITUDE_SPACING_SLACK)).astype(np.int64)
    total = int(pieces.sum()) + 1
    if total > ALTITUDE_MAX_SAMPLES:
        raise ConfigError(
            f"planner sample_spacing_m {spacing_m:g} m would take {total:,} altitude samples over "
            f"{float(leg_m.sum()):.6g} m; at most {ALTITUDE_MAX_SAMPLES:,}: use a larger spacing"
        )
    vertex_idx = np.concatenate([[0], np.cumsum(pieces)])
    leg_of = np.repeat(np.arange(len(pieces)), pieces)
    within = np.arange(total - 1) - vertex_idx[leg_of] + 1
    t = (within / pieces[leg_of])[:, None]
    a = pts[:-1][leg_of]
    samples = np.concatenate([pts[:1], a + t * (pts[1:][leg_of] - a)])
    samples[vertex_idx] = pts
    return samples, vertex_idx


def _dedupe(points_m: FloatArray) -> FloatArray:
    pts = np.asarray(points_m, dtype=np.float64)
    if len(pts) < 2:
        return pts
    step = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    return np.concatenate([pts[:1], pts[1:][step > 0]])
