"""The altitude stage: floors, the climb-limited QP, infeasibility messages, simplification."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from scoutgcs.config import QP_CONSTRAINT_TOL_M, PlannerSettings, VehicleLimits
from scoutgcs.errors import AltitudeInfeasibleError, ConfigError
from scoutgcs.planning.altitude import (
    altitude_envelope_solution,
    altitude_objective,
    check_altitude_feasible,
    hold_floor_between_breakpoints,
    leg_floors_m,
    plan_altitude,
    sample_legs,
    segment_square_distance_m,
    simplify_altitude,
    solve_altitude_qp,
)
from scoutgcs.trajectory import GridSpec, Path2D

CEILING_M = 120.0


@st.composite
def feasible_profiles(draw: st.DrawFn, max_n: int = 60) -> dict[str, object]:
    """A QP instance feasible by construction: floors lie under a climb-limited witness profile."""
    n = draw(st.integers(2, max_n))
    steps = np.array(draw(st.lists(st.floats(0.05, 3.0), min_size=n - 1, max_size=n - 1)))
    distance = np.concatenate([[0.0], np.cumsum(steps)])
    slope = draw(st.floats(0.1, 2.0))
    moves = np.array(draw(st.lists(st.floats(-1.0, 1.0), min_size=n - 1, max_size=n - 1)))
    witness = [draw(st.floats(5.0, CEILING_M))]
    for step_m, move in zip(steps, moves, strict=True):
        witness.append(float(np.clip(witness[-1] + move * slope * step_m, 5.0, CEILING_M)))
    gaps = np.array(draw(st.lists(st.floats(0.0, 40.0), min_size=n, max_size=n)))
    floors = np.maximum(np.array(witness) - gaps, 0.0)
    return {
        "distance_m": distance,
        "floor_m": floors,
        "ceiling_m": CEILING_M,
        "start_z_m": witness[0],
        "target_z_m": witness[-1],
        "height_m": draw(st.floats(5.0, 110.0)),
        "max_slope": slope,
    }


def _assert_constraints_hold(z: np.ndarray, p: dict[str, object]) -> None:
    d = np.asarray(p["distance_m"])
    tol = QP_CONSTRAINT_TOL_M
    assert np.all(z >= np.asarray(p["floor_m"]) - tol)
    assert np.all(z <= CEILING_M + tol)
    assert np.all(np.abs(np.diff(z)) <= float(p["max_slope"]) * np.diff(d) + tol)  # type: ignore[arg-type]
    assert z[0] == pytest.approx(p["start_z_m"], abs=tol)
    assert z[-1] == pytest.approx(p["target_z_m"], abs=tol)


@given(feasible_profiles())
def test_qp_solution_satisfies_every_constraint(p: dict[str, object]) -> None:
    z = solve_altitude_qp(**p)  # type: ignore[arg-type]
    _assert_constraints_hold(z, p)


@given(feasible_profiles())
def test_qp_objective_equals_exact_envelope_solution(p: dict[str, object]) -> None:
    z = solve_altitude_qp(**p)  # type: ignore[arg-type]
    exact = altitude_envelope_solution(**p)  # type: ignore[arg-type]
    _assert_constraints_hold(exact, p)
    h = float(p["height_m"])  # type: ignore[arg-type]
    expected = altitude_objective(exact, h)
    assert altitude_objective(z, h) == pytest.approx(expected, rel=1e-6, abs=1e-6)


def test_qp_matches_the_analytic_optimum_over_a_tall_block() -> None:
    # 1.5 m spacing at slope 4: 6 m per sample. Floors of 50 m at samples 5-7 force the climb
    # from z0 = 20 at the limit (each z_i >= 50 - 6 (5 - i) and <= 20 + 6 i, so equal); the block
    # is held at its floor; the descent runs at the limit until the scouting height 35 is within
    # reach, then the end 30 m (a 5 m step). Exact by hand, no reference solver to drift.
    d = np.arange(12, dtype=np.float64) * 1.5
    floors = np.full(12, 5.0)
    floors[5:8] = 50.0
    z = solve_altitude_qp(d, floors, CEILING_M, 20.0, 30.0, 35.0, 4.0)
    expected = np.array([20, 26, 32, 38, 44, 50, 50, 50, 44, 38, 35, 30], dtype=np.float64)
    np.testing.assert_allclose(z, expected, atol=1e-6)
    assert altitude_objective(z, 35.0) == pytest.approx(1195.0, abs=1e-5)


def test_qp_holds_height_and_ramps_at_the_climb_limit_from_low_start() -> None:
    d = np.arange(101, dtype=np.float64)
    z = solve_altitude_qp(d, np.full(101, 5.0), CEILING_M, 10.0, 35.0, 35.0, 1.0)
    np.testing.assert_allclose(z[:26], 10.0 + d[:26], atol=1e-6)
    np.testing.assert_allclose(z[25:], 35.0, atol=1e-6)


def test_ceiling_below_a_floor_names_the_leg() -> None:
    d = np.arange(20, dtype=np.float64)
    xy = np.column_stack([d, np.zeros(20)])
    floors = np.full(20, 5.0)
    floors[12] = 130.0
    expected = r"ceiling 120\.0 m.*12\.0 m along.*\(12\.0, 0\.0\)"
    with pytest.raises(AltitudeInfeasibleError, match=expected):
        solve_altitude_qp(d, floors, CEILING_M, 35.0, 35.0, 35.0, 1.0, xy)


def test_climb_limit_too_tight_to_clear_an_obstacle_names_it() -> None:
    d = np.arange(20, dtype=np.float64)
    floors = np.full(20, 5.0)
    floors[5] = 80.0
    expected = r"too tight to clear the floor 80\.0 m 5\.0 m"
    with pytest.raises(AltitudeInfeasibleError, match=expected):
        solve_altitude_qp(d, floors, CEILING_M, 35.0, 35.0, 35.0, 1.0)


def test_climb_limit_too_tight_for_the_end_heights_is_reported() -> None:
    d = np.arange(11, dtype=np.float64)
    with pytest.raises(AltitudeInfeasibleError, match=r"target altitude 90\.0 m"):
        solve_altitude_qp(d, np.full(11, 5.0), CEILING_M, 30.0, 90.0, 35.0, 1.0)


def test_start_below_its_floor_is_reported() -> None:
    d = np.arange(5, dtype=np.float64)
    with pytest.raises(AltitudeInfeasibleError, match=r"start altitude 2\.0 m"):
        solve_altitude_qp(d, np.full(5, 5.0), CEILING_M, 2.0, 35.0, 35.0, 1.0)


def test_end_height_above_the_ceiling_names_the_band_and_the_flag_to_change() -> None:
    d = np.arange(5, dtype=np.float64)
    expected = r"start altitude 35\.0 m .* floor 5\.0 m to the ceiling 20\.0 m: .*raise --max-alt"
    with pytest.raises(AltitudeInfeasibleError, match=expected):
        solve_altitude_qp(d, np.full(5, 5.0), 20.0, 35.0, 15.0, 35.0, 1.0)


@given(feasible_profiles(max_n=80), st.floats(0.01, 2.0))
def test_simplified_profile_keeps_constraints_and_tolerance(
    p: dict[str, object], tolerance_m: float
) -> None:
    z = solve_altitude_qp(**p)  # type: ignore[arg-type]
    d = np.asarray(p["distance_m"])
    floors = np.asarray(p["floor_m"])
    kept = simplify_altitude(d, z, floors, tolerance_m)
    assert kept[0] == 0 and kept[-1] == len(d) - 1
    assert np.all(np.diff(kept) > 0)
    flown = np.interp(d, d[kept], z[kept])
    assert np.all(np.abs(flown - z) <= tolerance_m + 1e-9)
    _assert_constraints_hold(flown, p)


def test_flat_profile_simplifies_to_its_two_ends_plus_forced_vertices() -> None:
    d = np.arange(50, dtype=np.float64)
    z = np.full(50, 35.0)
    assert simplify_altitude(d, z, np.full(50, 5.0), 0.05).tolist() == [0, 49]
    forced = simplify_altitude(d, z, np.full(50, 5.0), 0.05, keep=np.array([20]))
    assert forced.tolist() == [0, 20, 49]


@given(
    st.tuples(st.floats(-3, 3), st.floats(-3, 3)),
    st.tuples(st.floats(-3, 3), st.floats(-3, 3)),
    st.tuples(st.floats(-2, 2), st.floats(-2, 2)),
)
def test_segment_square_distance_matches_dense_sampling(
    a: tuple[float, float], b: tuple[float, float], lo: tuple[float, float]
) -> None:
    lo_a = np.array(lo)
    hi_a = lo_a + 1.0
    got = float(segment_square_distance_m(np.array(a), np.array(b), lo_a, hi_a))
    t = np.linspace(0.0, 1.0, 4001)[:, None]
    pts = np.array(a) + t * (np.array(b) - np.array(a))
    gap = np.maximum(np.maximum(lo_a - pts, pts - hi_a), 0.0)
    brute = float(np.hypot(gap[:, 0], gap[:, 1]).min())
    seg_len = float(np.hypot(*(np.array(b) - np.array(a))))
    assert got <= brute + 1e-9
    assert got >= brute - seg_len / 4000 - 1e-9


def test_leg_floor_counts_obstacles_within_the_radius_only() -> None:
    grid = GridSpec((10, 10), 1.0)
    heights = np.zeros((10, 10))
    heights[5, 6] = 60.0  # square y in [6, 7]: 1.5 m from the leg along y = 4.5
    heights[5, 3] = 30.0  # square y in [3, 4]: 0.5 m from the leg
    heights[5, 5] = np.inf  # a wall is never a floor
    samples = np.array([[4.5, 4.5], [5.5, 4.5]])
    vehicle = VehicleLimits(radius_m=1.0, vertical_clearance_m=5.0)
    np.testing.assert_allclose(leg_floors_m(samples, heights, grid, vehicle), [35.0, 35.0])
    narrow = VehicleLimits(radius_m=0.4, vertical_clearance_m=5.0)
    np.testing.assert_allclose(leg_floors_m(samples, heights, grid, narrow), [5.0, 5.0])


def test_planned_profile_overflies_a_low_block_with_clearance() -> None:
    grid = GridSpec((60, 10), 1.0)
    heights = np.zeros((60, 10))
    heights[28:32, :] = 40.0
    path = Path2D(np.array([[1.0, 5.0], [59.0, 5.0]]))
    vehicle = VehicleLimits(radius_m=1.0, vertical_clearance_m=5.0, max_climb_m=1.0, step_m=1.0)
    profile = plan_altitude(
        path, heights, grid, 35.0, 35.0, vehicle=vehicle, settings=PlannerSettings()
    )
    xy = profile.path3d.xy_m
    assert xy[0].tolist() == [1.0, 5.0] and xy[-1].tolist() == [59.0, 5.0]
    over = (profile.samples_xy_m[:, 0] > 26.0) & (profile.samples_xy_m[:, 0] < 34.0)
    kept = profile.kept
    flown = np.interp(profile.distance_m, profile.distance_m[kept], profile.z_m[kept])
    assert np.all(flown[over] >= 45.0 - 1e-6)
    assert len(profile.path3d) < len(profile.samples_xy_m) / 4
    assert profile.rmse_m > 0.0


SCALES_M = [1e-3, 1e-2, 0.1, 1.0, 10.0, 100.0, 1000.0]
"""Cell sizes from millimetre maps to kilometre cells."""


@st.composite
def scaled_polylines(draw: st.DrawFn) -> tuple[np.ndarray, float]:
    """Vertices with long, short and near-duplicate (one ulp) legs, on a map of cell ``scale``."""
    scale = draw(st.sampled_from(SCALES_M))
    n = draw(st.integers(2, 8))
    pts = [np.array(draw(st.lists(st.floats(0.0, 50.0), min_size=2, max_size=2))) * scale]
    for _ in range(n - 1):
        kind = draw(st.sampled_from(["long", "short", "ulp"]))
        if kind == "ulp":
            nxt = np.nextafter(pts[-1], np.inf) if draw(st.booleans()) else pts[-1] * (1 + 1e-15)
            nxt = np.where(nxt == pts[-1], np.nextafter(pts[-1], np.inf), nxt)
        else:
            reach = 50.0 if kind == "long" else 1e-3
            delta = np.array(draw(st.lists(st.floats(-reach, reach), min_size=2, max_size=2)))
            nxt = pts[-1] + delta * scale
        if not np.linalg.norm(nxt - pts[-1]) > 0:  # a repeat, as the planner drops it
            continue
        pts.append(nxt)
    return np.array(pts), scale


@settings(max_examples=200)
@given(scaled_polylines(), st.sampled_from([1e-3, 0.1, 1.0, 7.0]))
def test_sampling_puts_every_vertex_exactly_on_its_own_sample_at_every_scale(
    case: tuple[np.ndarray, float], spacing_factor: float
) -> None:
    vertices, scale = case
    spacing_m = spacing_factor * scale
    try:
        samples, idx = sample_legs(vertices, spacing_m)
    except ConfigError:
        # Refused only when the profile really would be that large.
        legs = np.linalg.norm(np.diff(vertices, axis=0), axis=1)
        assert np.sum(np.ceil(legs / spacing_m)) > 400_000
        return
    assert idx[0] == 0 and idx[-1] == len(samples) - 1
    assert np.all(np.diff(idx) >= 1)
    assert np.array_equal(samples[idx], vertices)
    steps = np.linalg.norm(np.diff(samples, axis=0), axis=1)
    assert np.all(steps > 0)
    assert np.all(steps <= spacing_m * (1 + 1e-6) + 1e-12 * scale)


def test_sampling_refuses_a_spacing_that_would_take_millions_of_samples() -> None:
    with pytest.raises(ConfigError, match=r"sample_spacing_m 0\.0001 m .* altitude samples"):
        sample_legs(np.array([[0.0, 0.0], [300.0, 400.0]]), 1e-4)


@settings(max_examples=15, deadline=None)
@given(st.sampled_from(SCALES_M), st.integers(0, 3))
def test_long_corner_to_corner_leg_plans_at_every_cell_size(scale_m: float, bend: int) -> None:
    # A 50 x 50 km map at 1 km cells once crashed here (a float search missed the last vertex).
    cells = 12
    grid = GridSpec((cells, cells), scale_m)
    far = (cells - 0.5) * scale_m
    mid = [[0.5 * scale_m, far]] * bend
    path = Path2D(np.array([[0.5 * scale_m, 0.5 * scale_m], *mid, [far, far]]))
    profile = plan_altitude(
        path,
        np.zeros((cells, cells)),
        grid,
        35.0,
        35.0,
        vehicle=VehicleLimits(),
        settings=PlannerSettings(),
    )
    assert np.array_equal(profile.path3d.xy_m[[0, -1]], path.points_m[[0, -1]])
    assert np.array_equal(profile.samples_xy_m[profile.kept][[0, -1]], path.points_m[[0, -1]])


def test_fifty_km_diagonal_at_one_km_cells_ends_exactly_at_the_target() -> None:
    # The float search for vertex samples overshot the last sample on this 69 km leg.
    grid = GridSpec((50, 50), 1000.0)
    path = Path2D(np.array([[500.0, 500.0], [49_500.0, 49_500.0]]))
    profile = plan_altitude(
        path,
        np.zeros((50, 50)),
        grid,
        35.0,
        35.0,
        vehicle=VehicleLimits(),
        settings=PlannerSettings(),
    )
    assert profile.path3d.xy_m[-1].tolist() == [49_500.0, 49_500.0]
    assert len(profile.samples_xy_m) == int(np.ceil(49_000 * np.sqrt(2))) + 1


def test_a_profile_osqp_leaves_over_the_climb_limit_gets_the_exact_envelope_optimum() -> None:
    """Hypothesis found this one: OSQP stops 1.5e-6 m over the climb limit after polishing."""
    d = np.array(
        [0.0, 1.0, 2.0, 3.0, 4.0, 6.0, 6.52527852, 7.56814507, *np.arange(8.67844785, 27.0, 1.0)]
    )
    f = np.array([24.0] * 5 + [23.15, 21.86162238, 23.43654218] + [24.43654218] * 19)
    kwargs = {
        "ceiling_m": 120.0,
        "start_z_m": 24.0,
        "target_z_m": 24.436542177158145,
        "height_m": 5.0,
        "max_slope": 0.790309975328111,
    }
    z = solve_altitude_qp(d, f, **kwargs)  # type: ignore[arg-type]
    exact = altitude_envelope_solution(d, f, **kwargs)  # type: ignore[arg-type]
    assert np.max(np.abs(np.diff(z)) - np.diff(d) * kwargs["max_slope"]) <= 1e-6
    assert np.allclose(z, exact, atol=1e-5)


def test_end_height_outside_the_band_reads_as_one_clause_naming_the_place() -> None:
    d = np.arange(5, dtype=np.float64)
    xy = np.column_stack([d + 5.0, np.full(5, 5.0)])
    with pytest.raises(AltitudeInfeasibleError) as caught:
        check_altitude_feasible(d, np.full(5, 5.0), 120.0, 2.0, 35.0, 1.0, xy_m=xy)
    message = str(caught.value)
    assert "start altitude 2.0 m is outside the allowed band at the start (5.0, 5.0), " in message
    assert "from the floor 5.0 m to the ceiling 120.0 m: give its Z" in message


def _sweep_reference(
    d: np.ndarray, f: np.ndarray, c: float, start: float, target: float, slope: float
) -> str:
    """The reachable-band sweeps written as plain loops: the first conflict they meet, or ""."""
    tol = QP_CONSTRAINT_TOL_M
    step = np.diff(d) * slope
    n = len(d)
    lo = hi = start
    fwd = [(lo, hi)]
    for i in range(1, n):
        lo, hi = max(f[i], lo - step[i - 1]), min(c, hi + step[i - 1])
        if lo > hi + tol:
            return f"clear the floor at {i}"
        fwd.append((lo, hi))
    lo = hi = target
    for i in range(n - 2, -1, -1):
        lo, hi = max(f[i], lo - step[i]), min(c, hi + step[i])
        if max(lo, fwd[i][0]) > min(hi, fwd[i][1]) + tol:
            return f"meet both ends at {i}"
    return ""


@settings(max_examples=200)
@given(
    st.lists(st.floats(0.1, 3.0), min_size=1, max_size=40),
    st.lists(st.floats(0.0, 90.0), min_size=41, max_size=41),
    st.floats(0.05, 2.0),
    st.floats(20.0, 60.0),
    st.floats(20.0, 60.0),
)
def test_feasibility_sweeps_name_the_sample_the_loops_name(
    steps: list[float], floors: list[float], slope: float, start: float, target: float
) -> None:
    d = np.concatenate([[0.0], np.cumsum(steps)])
    f = np.minimum(np.array(floors[: len(d)]), 60.0)
    f[0], f[-1] = min(f[0], start), min(f[-1], target)
    expected = _sweep_reference(d, f, CEILING_M, start, target, slope)
    xy = np.column_stack([d, np.zeros(len(d))])
    try:
        check_altitude_feasible(d, f, CEILING_M, start, target, slope, xy_m=xy)
    except AltitudeInfeasibleError as caught:
        where = f"{d[int(expected.split()[-1])]:.1f} m along the path" if expected else "none"
        assert expected and where in str(caught)
        assert ("clear the floor" in str(caught)) == expected.startswith("clear")
    else:
        assert expected == ""


@st.composite
def level_profiles_with_roofs(draw: st.DrawFn) -> dict[str, object]:
    """Long stretches at the scouting height broken by roofs to climb over (several QP runs)."""
    n = draw(st.integers(30, 300))
    distance = np.arange(n, dtype=np.float64) * draw(st.floats(0.25, 2.0))
    floors = np.full(n, 5.0)
    for _ in range(draw(st.integers(0, 6))):
        at = draw(st.integers(1, n - 2))
        floors[at : at + draw(st.integers(1, 12))] = draw(st.floats(10.0, 70.0))
    height = draw(st.floats(15.0, 40.0))
    return {
        "distance_m": distance,
        "floor_m": floors,
        "ceiling_m": CEILING_M,
        "start_z_m": max(height, floors[0]),
        "target_z_m": max(height, floors[-1]),
        "height_m": height,
        "max_slope": draw(st.floats(0.5, 3.0)),
    }


@settings(max_examples=60, deadline=None)
@given(level_profiles_with_roofs())
def test_split_qp_matches_the_exact_optimum_around_every_roof(p: dict[str, object]) -> None:
    """Solving only the stretches off the scouting height gives the whole QP's optimum."""
    try:
        exact = altitude_envelope_solution(**p)  # type: ignore[arg-type]
        z = solve_altitude_qp(**p)  # type: ignore[arg-type]
    except AltitudeInfeasibleError:
        return  # too steep a roof for this climb limit: nothing to compare
    _assert_constraints_hold(z, p)
    np.testing.assert_allclose(z, exact, atol=1e-5)
    at_height = exact == p["height_m"]
    assert np.all(z[at_height] == exact[at_height])  # held samples are exact, not solved


def test_a_long_level_flight_holds_the_scouting_height_exactly() -> None:
    d = np.arange(50_001, dtype=np.float64)
    z = solve_altitude_qp(d, np.full(len(d), 5.0), CEILING_M, 35.0, 35.0, 35.0, 0.5)
    assert np.all(z == 35.0)


def test_reduced_legs_that_cut_under_the_floor_get_their_breakpoints_back() -> None:
    # A ridge 2 m wide: the QP climbs over it, a chord from end to end would cut through it.
    grid = GridSpec((40, 4), 1.0)
    ground = np.zeros((40, 4))
    ground[19:21, :] = 30.0
    xy = np.column_stack([np.arange(40) + 0.5, np.full(40, 2.0)])
    z = np.where(np.abs(xy[:, 0] - 20.0) < 12.0, 55.0, 25.0)  # any profile safe at its samples
    kept = hold_floor_between_breakpoints(xy, z, np.array([0, 39]), grid, ground, 20.0)
    assert kept[0] == 0 and kept[-1] == 39 and len(kept) > 2
    flown = np.interp(np.linspace(0.5, 39.5, 4001), xy[kept, 0], z[kept])
    under = ground[np.clip(np.floor(np.linspace(0.5, 39.5, 4001)).astype(int), 0, 39), 0]
    assert np.all(flown - under >= 20.0 - 1e-9)


def test_a_leg_under_the_floor_with_no_breakpoint_left_is_refused_naming_where() -> None:
    grid = GridSpec((10, 4), 1.0)
    ground = np.zeros((10, 4))
    ground[5, :] = 30.0
    xy = np.array([[0.5, 2.0], [9.5, 2.0]])
    with pytest.raises(AltitudeInfeasibleError, match=r"at \(5\.\d, 2\.0\) is .* m above the"):
        hold_floor_between_breakpoints(
            xy, np.array([40.0, 40.0]), np.array([0, 1]), grid, ground, 20.0
        )
