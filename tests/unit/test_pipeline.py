"""The pipeline end to end on small maps: verified plans, and each failure as its typed error."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import scoutgcs
from scoutgcs.app.pipeline import clearance_summary, plan_outcome, plan_path
from scoutgcs.config import PlannerSettings, VehicleLimits
from scoutgcs.errors import (
    AltitudeInfeasibleError,
    InvalidEndpointError,
    PlanningError,
    UnreachableError,
)
from scoutgcs.maps.base import ObstacleMap
from scoutgcs.planning.verify import sample_legs, verify_path
from scoutgcs.trajectory import GridSpec

VEHICLE = VehicleLimits(radius_m=1.0, vertical_clearance_m=5.0, max_alt_m=120.0)


def _block_map() -> ObstacleMap:
    """40 x 20 m: a low block (20 m, overflown) and a tower (80 m, flown around)."""
    heights = np.zeros((40, 20))
    heights[10:15, 0:20] = 20.0
    heights[25:30, 5:20] = 80.0
    return ObstacleMap(GridSpec((40, 20), 1.0), heights)


def test_plan_is_verified_with_exact_ends_at_scouting_height() -> None:
    planned = plan_path(_block_map(), (2.0, 10.0), (38.0, 10.0), vehicle=VEHICLE)
    pts = planned.path3d.points_m
    assert pts[0].tolist() == [2.0, 10.0, 35.0] and pts[-1].tolist() == [38.0, 10.0, 35.0]
    assert verify_path(planned.path3d, planned.map, VEHICLE).ok
    # The tower is flown around (south of it), the low block overflown in a straight line.
    assert planned.path2d.length_m > 36.0
    flown, _ = sample_legs(pts, 0.25)
    beside_tower = (flown[:, 0] > 25.0) & (flown[:, 0] < 30.0)
    assert beside_tower.any() and np.all(flown[beside_tower, 1] <= 4.0 + 1e-9)
    metrics = planned.metrics
    for key in (
        "length_m",
        "min_clearance_m",
        "max_climb_slope",
        "altitude_rmse_m",
        "plan_time_s",
        "waypoint_count",
        "method",
        "status",
    ):
        assert key in metrics
    assert metrics["status"] == "ok" and metrics["method"] == "default"
    assert metrics["waypoint_count"] == len(pts)
    assert float(metrics["min_clearance_m"]) >= VEHICLE.radius_m


def test_prism_projection_flies_around_the_low_block_too() -> None:
    band = plan_path(_block_map(), (2.0, 10.0), (20.0, 10.0), vehicle=VEHICLE)
    assert band.path2d.length_m == pytest.approx(18.0)  # straight over the low block
    with pytest.raises(UnreachableError):
        # The low block spans the whole map height: with the prism rule nothing gets past it.
        plan_path(
            _block_map(),
            (2.0, 10.0),
            (20.0, 10.0),
            vehicle=VEHICLE,
            settings=PlannerSettings(projection="all"),
        )


def test_low_ceiling_makes_the_band_lower_so_blocks_are_avoided_not_infeasible() -> None:
    heights = np.zeros((40, 20))
    heights[18:22, 0:12] = 22.0
    m = ObstacleMap(GridSpec((40, 20), 1.0), heights)
    vehicle = VehicleLimits(max_alt_m=25.0, min_agl_m=15.0)  # ends at 20 m, under 2/3 of 35 m
    planned = plan_path(
        m, (2.0, 5.0, 20.0), (38.0, 5.0, 20.0), vehicle=vehicle, settings=PlannerSettings()
    )
    assert planned.report.max_alt_m <= 25.0 + 1e-6
    assert planned.path2d.length_m > 36.0  # went round the block's north end


def test_start_outside_the_map_names_the_point() -> None:
    with pytest.raises(InvalidEndpointError, match=r"start \(-3\.00, 10\.00\) m is outside"):
        plan_path(_block_map(), (-3.0, 10.0), (38.0, 10.0), vehicle=VEHICLE)


def test_target_in_an_inflated_obstacle_names_its_clearance() -> None:
    with pytest.raises(InvalidEndpointError, match=r"target \(27\.00, 10\.00\).*clearance"):
        plan_path(_block_map(), (2.0, 10.0), (27.0, 10.0), vehicle=VEHICLE)


def test_enclosed_target_is_unreachable_with_the_documented_message() -> None:
    heights = np.zeros((20, 20))
    heights[8:16, 8] = heights[8:16, 15] = heights[8, 8:16] = heights[15, 8:16] = np.inf
    m = ObstacleMap(GridSpec((20, 20), 1.0), heights, has_heights=False)
    with pytest.raises(
        UnreachableError,
        match=r"^target \(12\.00, 12\.00\) is unreachable from start \(2\.00, 2\.00\)$",
    ):
        plan_path(m, (2.0, 2.0), (12.0, 12.0), vehicle=VEHICLE)


def test_stuck_seed_method_raises_but_its_partial_path_is_kept() -> None:
    heights = np.zeros((60, 60))
    heights[25:35, 10:40] = np.inf
    m = ObstacleMap(GridSpec((60, 60), 1.0), heights, has_heights=False)
    seed = PlannerSettings(method="seed")
    outcome = plan_outcome(m, (5.0, 25.0), (55.0, 25.0), vehicle=VEHICLE, settings=seed)
    assert outcome.status == "stuck" and not outcome.ok
    assert outcome.plan is not None and outcome.plan.path is not None
    assert len(outcome.plan.path) > 2
    assert isinstance(outcome.error, PlanningError)
    assert "stuck at" in str(outcome.error)
    with pytest.raises(PlanningError, match="seed method stuck at"):
        plan_path(m, (5.0, 25.0), (55.0, 25.0), vehicle=VEHICLE, settings=seed)


def test_climb_limit_too_tight_from_a_low_start_is_altitude_infeasible() -> None:
    heights = np.zeros((40, 20))
    heights[6:10, :] = 28.0
    m = ObstacleMap(GridSpec((40, 20), 1.0), heights)
    low_floor = dataclasses.replace(VEHICLE, min_agl_m=5.0)  # a start at 6 m is above the floor
    with pytest.raises(AltitudeInfeasibleError, match="too tight"):
        plan_path(m, (2.0, 10.0, 6.0), (38.0, 10.0), vehicle=low_floor)


def test_plan_path_is_exported_from_the_package() -> None:
    assert scoutgcs.plan_path is plan_path


@pytest.mark.parametrize("method", ["default", "seed"])
def test_city_block_crossing_is_verified_and_no_shorter_than_the_straight_line(method: str) -> None:
    outcome = plan_outcome(
        "builtin:city-block",
        (5.0, 110.0),
        (215.0, 110.0),
        vehicle=VehicleLimits(),
        settings=PlannerSettings(method=method),
    )
    assert outcome.ok, outcome.error
    assert outcome.planned is not None
    assert outcome.planned.report.ok
    assert outcome.planned.path2d.length_m >= 210.0 - 1e-9


@settings(max_examples=20)
@given(st.integers(0, 2**32 - 1))
def test_any_plan_returned_passes_the_independent_map_check(seed: int) -> None:
    rng = np.random.default_rng(seed)
    heights = np.zeros((30, 30))
    for _ in range(8):
        x0, y0 = rng.integers(0, 28, size=2)
        w, h = rng.integers(1, 6, size=2)
        heights[x0 : x0 + w, y0 : y0 + h] = rng.choice([8.0, 25.0, 60.0, 100.0])
    m = ObstacleMap(GridSpec((30, 30), 1.0), heights)
    method = "seed" if seed % 2 else "default"
    outcome = plan_outcome(
        m,
        (float(rng.uniform(0, 30)), float(rng.uniform(0, 30))),
        (float(rng.uniform(0, 30)), float(rng.uniform(0, 30))),
        vehicle=VehicleLimits(max_climb_m=2.0, step_m=1.0),
        settings=PlannerSettings(method=method),
    )
    if outcome.planned is None:
        assert outcome.error is not None and outcome.status != "ok"
        return
    planned = outcome.planned
    assert verify_path(planned.path3d, m, VehicleLimits(max_climb_m=2.0, step_m=1.0)).ok
    assert planned.path3d.points_m[0, :2].tolist() == list(planned.start_m[:2])
    assert planned.path3d.points_m[-1, :2].tolist() == list(planned.target_m[:2])


def test_clearance_preference_sees_distances_beyond_the_radius() -> None:
    """The radius-capped field is only for plain shortest paths: a preference gets the full one."""
    heights = np.zeros((60, 40))
    heights[28:32, 0:25] = 80.0  # a wall the path must round near its tip at y = 25
    m = ObstacleMap(GridSpec((60, 40), 1.0), heights)
    shortest = plan_path(m, (5.0, 10.0), (55.0, 10.0), vehicle=VEHICLE)
    wide = plan_path(
        m,
        (5.0, 10.0),
        (55.0, 10.0),
        vehicle=VEHICLE,
        settings=PlannerSettings(clearance_weight=2.0),
    )
    assert float(shortest.metrics["min_clearance_m"]) < VEHICLE.radius_m + 1.0
    assert float(wide.metrics["min_clearance_m"]) > float(shortest.metrics["min_clearance_m"]) + 1.0
    assert float(shortest.metrics["footprint_stage_s"]) >= 0.0
    assert float(shortest.metrics["pipeline_time_s"]) >= float(shortest.metrics["planner_stage_s"])


def test_a_plan_over_a_roof_and_beside_a_tower_names_both_clearances() -> None:
    planned = plan_path(_block_map(), (2.0, 10.0), (38.0, 10.0), vehicle=VEHICLE)
    m = planned.metrics
    # Over the 20 m block at 35 m: 15 m of vertical clearance; beside the 80 m tower: >= radius.
    assert float(m["min_vertical_clearance_m"]) == pytest.approx(15.0)
    assert float(m["min_horizontal_clearance_m"]) >= VEHICLE.radius_m
    assert m["min_clearance_m"] == m["min_horizontal_clearance_m"]
    text = clearance_summary(m)
    assert "horizontal clearance" in text and "vertical clearance 15.00 m over the roofs" in text


def test_a_plan_high_above_everything_has_no_infinite_clearance() -> None:
    heights = np.zeros((30, 10))
    heights[10:20, :] = 20.0
    planned = plan_path(
        ObstacleMap(GridSpec((30, 10), 1.0), heights), (1.0, 5.0), (29.0, 5.0), vehicle=VEHICLE
    )
    m = planned.metrics
    assert "min_horizontal_clearance_m" not in m and "min_clearance_m" not in m
    assert not any(v == np.inf for v in m.values() if isinstance(v, float))
    assert clearance_summary(m).startswith("no obstacle beside the path reaches the flight height")


def test_a_plan_over_open_ground_flies_over_no_roof() -> None:
    heights = np.zeros((30, 10))
    heights[10:20, 8:] = 80.0
    planned = plan_path(
        ObstacleMap(GridSpec((30, 10), 1.0), heights), (1.0, 3.0), (29.0, 3.0), vehicle=VEHICLE
    )
    assert "min_vertical_clearance_m" not in planned.metrics
    assert clearance_summary(planned.metrics).endswith(", no roof flown over")
