"""The flight-time objective: costs, the levels it tries, and its over-or-around decisions."""

from __future__ import annotations

import dataclasses
import itertools
import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from scoutgcs.app.pipeline import plan_outcome
from scoutgcs.cli import main
from scoutgcs.config import TIME_OBJECTIVE_GAP, PlannerSettings, VehicleLimits
from scoutgcs.errors import EXIT_USAGE, ConfigError
from scoutgcs.maps.base import ObstacleMap
from scoutgcs.planning.decide3d import (
    TimeModel,
    band_levels_m,
    breakpoints,
    envelope_profile,
    flight_cost,
    under_levels_m,
)
from scoutgcs.trajectory import GridSpec

MODEL = TimeModel(
    speed_m_s=5.0,
    climb_rate_m_s=2.5,
    descent_rate_m_s=1.5,
    off_height_penalty_s_per_m_s=0.1,
    scout_height_m=35.0,
)


def wall_map(wall_top_m: float, y_cells: tuple[int, int] = (5, 115)) -> ObstacleMap:
    """100 x 120 m, a 2 m thick wall across x = 50 m from y0 to y1 (a gap at both ends)."""
    heights = np.zeros((100, 120))
    heights[50:52, y_cells[0] : y_cells[1]] = wall_top_m
    return ObstacleMap(GridSpec(heights.shape, 1.0), heights)


def plan(m: ObstacleMap, cost: str, **kw: float) -> dict[str, object]:
    outcome = plan_outcome(
        m,
        (10.5, 60.5),
        (90.5, 60.5),
        vehicle=VehicleLimits(),
        settings=PlannerSettings(cost=cost, **kw),  # type: ignore[arg-type]
    )
    assert outcome.planned is not None, outcome.error
    return {**outcome.metrics, "points": outcome.planned.path3d.points_m}


def test_a_level_leg_takes_distance_over_speed_and_costs_no_penalty() -> None:
    cost = flight_cost(np.array([[0.0, 0.0, 35.0], [30.0, 40.0, 35.0]]), MODEL)
    assert cost.time_s == pytest.approx(10.0)
    assert cost.off_height_m_s == 0.0 and cost.cost_s == pytest.approx(10.0)


def test_steep_legs_are_limited_by_the_climb_and_descent_rates() -> None:
    up = flight_cost(np.array([[0.0, 0.0, 35.0], [5.0, 0.0, 45.0]]), MODEL)
    down = flight_cost(np.array([[0.0, 0.0, 45.0], [5.0, 0.0, 35.0]]), MODEL)
    assert up.time_s == pytest.approx(10.0 / 2.5)
    assert down.time_s == pytest.approx(10.0 / 1.5)


@given(
    z=st.lists(st.floats(0.0, 120.0), min_size=2, max_size=6),
    run_m=st.floats(0.5, 200.0),
)
def test_off_height_metre_seconds_match_a_fine_numerical_integral(
    z: list[float], run_m: float
) -> None:
    pts = np.array([[i * run_m, 0.0, zi] for i, zi in enumerate(z)])
    cost = flight_cost(pts, MODEL)
    expected = 0.0
    for a, b in itertools.pairwise(pts):
        leg_s = flight_cost(np.stack([a, b]), MODEL).time_s
        t = np.linspace(0.0, 1.0, 20001)
        off = np.abs(a[2] + t * (b[2] - a[2]) - 35.0)
        expected += leg_s * float(np.trapezoid(off, t))
    assert cost.off_height_m_s == pytest.approx(expected, rel=1e-6, abs=1e-6)
    assert cost.cost_s == pytest.approx(cost.time_s + 0.1 * cost.off_height_m_s)


def test_levels_are_the_band_then_grouped_tops_under_the_ceiling() -> None:
    heights = np.zeros((10, 10))
    heights[1, 1], heights[3, 3], heights[5, 5], heights[7, 7] = 20.0, 44.0, 62.0, 200.0
    m = ObstacleMap(GridSpec(heights.shape, 1.0), heights)
    # 20 m is under the band already; 200 m + 5 m is above the 120 m ceiling.
    assert band_levels_m(m, VehicleLimits(), PlannerSettings()) == [35.0, 50.0, 70.0]
    flat = ObstacleMap(
        GridSpec((4, 4), 1.0), np.where(np.eye(4) > 0, np.inf, 0.0), has_heights=False
    )
    assert band_levels_m(flat, VehicleLimits(), PlannerSettings()) == [35.0]


def test_time_objective_climbs_over_a_long_wall_instead_of_the_detour() -> None:
    m = wall_map(45.0)
    band = plan(m, "length")
    quick = plan(m, "time")
    assert float(np.max(band["points"][:, 2])) == pytest.approx(35.0)  # type: ignore[index]
    assert float(np.max(quick["points"][:, 2])) >= 50.0 - 1e-6  # type: ignore[index]
    assert float(quick["time_cost_s"]) < 0.95 * float(band["time_cost_s"])  # type: ignore[arg-type]
    assert float(quick["horizontal_length_m"]) < float(band["horizontal_length_m"])  # type: ignore[arg-type]
    decision = str(quick["decision"])
    assert decision.startswith("over the obstacle at (51, 60) m, top 45 m, flown at 50 m")
    assert "% less" in decision and quick["crossed_count"] == 1


def test_a_tall_short_wall_is_flown_around_like_the_band_plan() -> None:
    # 100 m tall: climbing 70 m and back costs far more than the short way round its end.
    m = wall_map(100.0, (40, 80))
    band = plan(m, "length")
    quick = plan(m, "time")
    assert quick["crossed_count"] == 0
    assert str(quick["decision"]).startswith("the band plan is quickest")
    assert float(quick["time_cost_s"]) == pytest.approx(float(band["time_cost_s"]))  # type: ignore[arg-type]


@settings(max_examples=6, deadline=None)
@given(seed=st.integers(0, 2**31), penalty=st.sampled_from([0.0, 0.01, 0.5]))
def test_time_objective_is_never_costlier_than_the_band_plan(seed: int, penalty: float) -> None:
    rng = np.random.default_rng(seed)
    heights = np.zeros((80, 80))
    for _ in range(8):
        x, y = rng.integers(15, 65, size=2)
        heights[x : x + rng.integers(2, 12), y : y + rng.integers(2, 12)] = rng.choice(
            [20.0, 45.0, 70.0, 150.0]
        )
    heights[:12, :12] = heights[-12:, -12:] = 0.0
    m = ObstacleMap(GridSpec(heights.shape, 1.0), heights)
    kw = {"off_height_penalty_s_per_m_s": penalty}
    args = ((5.5, 5.5), (74.5, 74.5))
    band = plan_outcome(m, *args, vehicle=VehicleLimits(), settings=PlannerSettings(**kw))
    quick = plan_outcome(
        m, *args, vehicle=VehicleLimits(), settings=PlannerSettings(cost="time", **kw)
    )
    if band.planned is None:
        return
    assert quick.planned is not None
    assert float(quick.metrics["time_cost_s"]) <= float(band.metrics["time_cost_s"]) + 1e-9


def test_bad_rates_are_refused_with_the_value_named() -> None:
    with pytest.raises(ConfigError, match=r"climb_rate_m_s -1\.0: expected a speed > 0 m/s"):
        TimeModel.from_settings(PlannerSettings(climb_rate_m_s=-1.0))
    with pytest.raises(ConfigError, match="cost 'fast'"):
        TimeModel.from_settings(PlannerSettings(cost="fast"))


def test_cli_cost_time_reports_the_decision(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    src = tmp_path / "wall.npz"
    np.savez(src, heightmap_m=wall_map(45.0).heightmap_m, resolution_m=1.0)
    argv = ["plan", "--map", str(src), "--start", "10.5,60.5", "--target", "90.5,60.5"]
    assert main([*argv, "--cost", "time"]) == 0
    err = capsys.readouterr().err
    assert "flight time" in err and "over the obstacle at (51, 60) m" in err
    # A rate out of its range is refused while the flags are parsed, naming flag and range.
    assert main([*argv, "--cost", "time", "--descent-rate", "0"]) == EXIT_USAGE
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--descent-rate: 0 is out of range" in err[0]
    assert "m/s in [0.01, 100]" in err[0]


def bridge_map(deck_top_m: int) -> ObstacleMap:
    """3D occupancy, 1 m voxels: a deck from 15 m up across x = 60-66 m (y 5-235 m) on piers."""
    occ = np.zeros((120, 240, 100), dtype=np.float32)
    occ[60:66, 5:235, 15:deck_top_m] = 1.0
    occ[60:66, 5:9, :15] = occ[60:66, 231:235, :15] = 1.0
    top = np.where(occ.any(axis=2), 100 - np.argmax(occ[:, :, ::-1], axis=2), 0).astype(float)
    return ObstacleMap(GridSpec(occ.shape[:2], 1.0), top, occupancy=occ, z_resolution_m=1.0)


LOW_FLOOR = VehicleLimits(min_agl_m=5.0)
"""Passes under a deck at 10 m need a floor above the ground below the default (2/3 of 35 m)."""


def test_under_levels_are_deck_bottoms_less_the_clearance() -> None:
    assert under_levels_m(bridge_map(90), LOW_FLOOR, PlannerSettings()) == [10.0]
    assert under_levels_m(wall_map(45.0), LOW_FLOOR, PlannerSettings()) == []


def test_under_levels_below_the_floor_above_the_ground_are_never_tried() -> None:
    assert under_levels_m(bridge_map(90), VehicleLimits(), PlannerSettings()) == []
    assert under_levels_m(bridge_map(90), VehicleLimits(min_agl_m=10.0), PlannerSettings()) == [
        10.0
    ]


def test_time_objective_flies_under_a_tall_deck_and_the_map_check_agrees() -> None:
    outcome = plan_outcome(
        bridge_map(90),
        (5.5, 120.5),
        (115.5, 120.5),
        vehicle=LOW_FLOOR,
        settings=PlannerSettings(cost="time"),
    )
    assert outcome.planned is not None and outcome.planned.report.ok
    pts = outcome.planned.path3d.points_m
    under_deck = (pts[:, 0] > 58) & (pts[:, 0] < 68)
    assert under_deck.any() and float(pts[under_deck, 2].max()) <= 10.0 + 1e-9
    assert abs(float(pts[:, 1].max()) - 120.5) < 1e-9  # straight across, no detour round the end
    decision = str(outcome.metrics["decision"])
    assert decision.startswith("under the obstacle at") and "flown at 10 m" in decision


@given(
    bounds=st.lists(st.tuples(st.floats(0.0, 60.0), st.floats(0.0, 60.0)), min_size=2, max_size=40),
    slope=st.floats(0.05, 2.0),
)
def test_envelope_profile_keeps_bounds_and_slope_or_says_none(
    bounds: list[tuple[float, float]], slope: float
) -> None:
    lo = np.array([min(a, b) for a, b in bounds])
    hi = np.array([max(a, b) for a, b in bounds])
    d = np.arange(len(bounds), dtype=float)
    z = envelope_profile(d, lo, hi, 35.0, slope)
    if z is None:
        # Infeasible means some pair of samples cannot be joined within the slope.
        gap = lo[:, None] - hi[None, :] - slope * np.abs(d[:, None] - d[None, :])
        assert gap.max() > 0
        return
    assert np.all(z >= lo - 1e-9) and np.all(z <= hi + 1e-9)
    assert np.all(np.abs(np.diff(z)) <= slope + 1e-9)
    # Where every bound leaves room for the height, the height itself is flown throughout.
    if np.all((lo <= 35.0) & (hi >= 35.0)):
        assert np.all(z == 35.0)
    kept = breakpoints(d, z, np.array([0]))
    assert np.allclose(np.interp(d, d[kept], z[kept]), z)


def test_a_scenario_asks_for_the_time_objective_in_its_planner_table(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    np.savez(tmp_path / "wall.npz", heightmap_m=wall_map(45.0).heightmap_m, resolution_m=1.0)
    scenario = tmp_path / "wall.toml"
    scenario.write_text(
        '[map]\nsource = "wall.npz"\n[start]\nx = 10.5\ny = 60.5\n[target]\nx = 90.5\n'
        'y = 60.5\n[planner]\ncost = "time"\nclimb_rate_m_s = 3.0\n'
    )
    assert main(["plan", str(scenario), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["metrics"]["cost"] == "time"
    assert summary["metrics"]["decision"].startswith("over the obstacle at (51, 60) m")
    assert "band 50 m" in summary["metrics"]["candidates"]


def test_a_straight_band_plan_ends_the_search_before_any_other_candidate() -> None:
    heights = np.zeros((100, 120))
    heights[5:10, 100:110] = 90.0  # a tower well off the straight line: a level, never needed
    m = ObstacleMap(GridSpec(heights.shape, 1.0), heights)
    assert band_levels_m(m, VehicleLimits(), PlannerSettings()) == [35.0, 95.0]
    quick = plan(m, "time")
    # 16 s is the straight line's time: no candidate's bound is below it, so none is planned.
    assert quick["candidates"] == (
        "band 35 m, slope 0.71: 16.0 s; band 35 m, slope 0.30: skipped (at least 16.0 s); "
        "band 95 m, slope 0.71: skipped (at least 83.1 s); "
        "band 95 m, slope 0.30: skipped (at least 103.8 s)"
    )
    assert quick["candidates_planned"] == 1 and quick["candidates_skipped"] == 3
    assert float(quick["flight_time_s"]) == pytest.approx(80.0 / 5.0)


def _random_scene(rng: np.random.Generator, with_deck: bool) -> ObstacleMap:
    """70 x 70 m: a wall across the way with a gap somewhere, a few boxes, maybe a deck on piers."""
    nx, ny, nz = 70, 70, 100
    heights = np.zeros((nx, ny))
    x = int(rng.integers(25, 45))
    gap = int(rng.integers(0, 60))
    heights[x : x + 2, :] = rng.choice([20.0, 42.0, 48.0, 63.0, 90.0])
    heights[x : x + 2, gap : gap + 6] = 0.0
    for _ in range(int(rng.integers(0, 6))):
        bx, by = rng.integers(12, 58, size=2)
        heights[bx : bx + rng.integers(2, 9), by : by + rng.integers(2, 9)] = rng.choice(
            [15.0, 38.0, 52.0, 70.0, 110.0]
        )
    heights[:10, :10] = heights[-10:, -10:] = 0.0
    if not with_deck:
        return ObstacleMap(GridSpec(heights.shape, 1.0), heights)
    solid = np.arange(nz)[None, None, :] < heights[:, :, None]
    dx = int(rng.integers(15, 50))
    bottom, top = int(rng.choice([12, 18])), int(rng.choice([40, 70]))
    solid[dx : dx + 5, 12:58, bottom:top] = True
    solid[dx : dx + 5, 12:15, :bottom] = solid[dx : dx + 5, 55:58, :bottom] = True
    occ = solid.astype(np.float32)
    tops = np.where(solid.any(axis=2), nz - np.argmax(solid[:, :, ::-1], axis=2), 0).astype(float)
    return ObstacleMap(GridSpec((nx, ny), 1.0), tops, occupancy=occ, z_resolution_m=1.0)


@settings(max_examples=12, deadline=None)
@given(
    seed=st.integers(0, 2**31),
    with_deck=st.booleans(),
    penalty=st.sampled_from([0.0, 0.01, 0.2]),
    climb=st.sampled_from([1.0, 2.5, 6.0]),
)
def test_pruned_search_costs_within_the_stated_gap_of_planning_every_candidate(
    seed: int, with_deck: bool, penalty: float, climb: float
) -> None:
    from scoutgcs.app.timeplan import plan_by_time, search_candidates

    rng = np.random.default_rng(seed)
    m = _random_scene(rng, with_deck)
    kw = {"off_height_penalty_s_per_m_s": penalty, "climb_rate_m_s": climb}
    args = (m, (5.5, 5.5), (64.5, float(rng.uniform(5.5, 64.5))))
    vehicle, plan_settings = VehicleLimits(), PlannerSettings(cost="time", **kw)  # type: ignore[arg-type]
    # Every counted candidate costs at least its bound: what makes skipping it safe.
    every = search_candidates(*args, vehicle=vehicle, settings=plan_settings, prune=False)
    assert all(t.outcome is not None for t in every)
    for t in every:
        if t.outcome is not None and t.outcome.planned is not None:
            assert t.bound_s <= float(t.outcome.metrics["time_cost_s"]) * (1 + 1e-9), t
    pruned = plan_by_time(*args, vehicle=vehicle, settings=plan_settings)
    full = plan_by_time(*args, vehicle=vehicle, settings=plan_settings, prune=False)
    assert (pruned.planned is None) == (full.planned is None)
    if full.planned is None:
        assert pruned.status == full.status
        return
    best_s, found_s = float(full.metrics["time_cost_s"]), float(pruned.metrics["time_cost_s"])
    assert best_s * (1 - 1e-9) <= found_s <= best_s / (1 - TIME_OBJECTIVE_GAP) * (1 + 1e-9)
    assert int(pruned.metrics["candidates_planned"]) <= int(full.metrics["candidates_planned"])


@given(
    legs=st.lists(st.tuples(st.floats(0.5, 80.0), st.floats(-1.0, 1.0)), min_size=1, max_size=8),
    z0=st.floats(5.0, 60.0),
    slope=st.floats(0.05, 2.0),
    penalty=st.sampled_from([0.0, 0.01, 0.5]),
)
def test_no_flight_costs_less_than_its_bound(
    legs: list[tuple[float, float]], z0: float, slope: float, penalty: float
) -> None:
    """Random climb-limited polylines: the cost is at least the bound for their own peak, dip,
    ends and horizontal length (the bound the time objective skips candidates by)."""
    from scoutgcs.planning.decide3d import cost_floor_s

    model = dataclasses.replace(MODEL, off_height_penalty_s_per_m_s=penalty)
    pts = [np.array([0.0, 0.0, z0])]
    for run_m, rise in legs:
        z = max(0.0, float(pts[-1][2]) + rise * slope * run_m)
        pts.append(np.array([float(pts[-1][0]) + run_m, 0.0, z]))
    path = np.stack(pts)
    cost = flight_cost(path, model).cost_s
    ends = (float(path[0, 2]), float(path[-1, 2]))
    run = float(path[-1, 0])
    for peak in ({"over_m": float(path[:, 2].max())}, {"under_m": float(path[:, 2].min())}, {}):
        assert cost_floor_s(run, ends, model, slope, **peak) <= cost * (1 + 1e-9) + 1e-9


def test_over_terrain_the_band_plan_is_the_only_candidate() -> None:
    # The long wall again, on a gentle slope: the objective's altitudes would be local z there.
    flat = wall_map(45.0)
    ground = np.linspace(0.0, 20.0, flat.shape[0])[:, None] * np.ones(flat.shape)
    m = ObstacleMap(flat.grid, flat.heightmap_m, ground_m=ground)
    band, quick = plan(m, "length"), plan(m, "time")
    assert quick["candidates"] == f"band 35 m, slope 0.71: {float(band['time_cost_s']):.1f} s"
    assert str(quick["decision"]).startswith("over terrain the band plan is the only candidate")
    np.testing.assert_array_equal(quick["points"], band["points"])  # type: ignore[arg-type]


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**31))
def test_under_levels_are_the_undersides_with_air_beneath(seed: int) -> None:
    rng = np.random.default_rng(seed)
    occ = (rng.random((6, 5, 40)) < 0.04).astype(np.float32)
    tops = np.where(occ.any(axis=2), 40 - np.argmax(occ[:, :, ::-1], axis=2), 0).astype(float)
    m = ObstacleMap(GridSpec((6, 5), 1.0), tops, occupancy=occ, z_resolution_m=1.0)
    # The obvious rule, voxel by voxel: solid here, and nothing solid anywhere beneath.
    bottoms = {
        k
        for i, j, k in itertools.product(range(6), range(5), range(1, 40))
        if occ[i, j, k] > 0 and not occ[i, j, :k].any()
    }
    lowest = max(LOW_FLOOR.vertical_clearance_m, LOW_FLOOR.min_alt_m, 5.0)
    cruise = {b - 5.0 for b in bottoms if lowest <= b - 5.0 < 35.0}
    grouped = sorted({max(np.floor(c / 5.0) * 5.0, lowest) for c in cruise}, reverse=True)
    assert under_levels_m(m, LOW_FLOOR, PlannerSettings()) == grouped[:6]
