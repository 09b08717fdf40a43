"""A task's size from its request alone, and the refusals that come before any work."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.affinity import rotate
from shapely.geometry import box

from scoutgcs.config import (
    ALTITUDE_MAX_SAMPLES,
    MISSION_ITEMS_FIXED,
    MISSION_ITEMS_PER_LANE,
    SITES_MAX,
    SIZING_FLIGHT_SHARE,
    SURVEY_MAX_LANE_M,
    SURVEY_MIN_LANE_SPACING_M,
    SURVEY_MIN_TRIGGER_M,
    TASK_EDGE_MARGIN_M,
)
from scoutgcs.errors import ConfigError
from scoutgcs.tasks.sizing import (
    check_flight_length,
    check_sites_size,
    check_survey_items,
    check_survey_size,
    survey_size,
)
from scoutgcs.trajectory import GridSpec

BIG_GRID = GridSpec((10_000, 10_000), 1.0)


@settings(max_examples=60, deadline=None)
@given(
    width_m=st.floats(10.0, 1_000.0),
    height_m=st.floats(10.0, 1_000.0),
    angle_deg=st.floats(0.0, 180.0),
    spacing_m=st.floats(1.0, 100.0),
)
def test_a_rectangle_has_its_area_over_the_spacing_in_lanes_and_its_width_in_rows(
    width_m: float, height_m: float, angle_deg: float, spacing_m: float
) -> None:
    # Turned about its centre in the middle of a 10 km map: wholly inside it.
    area = rotate(box(5_000, 5_000, 5_000 + width_m, 5_000 + height_m), angle_deg)
    size = survey_size(area, BIG_GRID, spacing_m, 10.0)
    assert size.area_m2 == pytest.approx(width_m * height_m, rel=1e-9)
    assert size.lane_m == pytest.approx(width_m * height_m / spacing_m, rel=1e-9)
    rows = min(width_m, height_m) / spacing_m
    assert max(1, math.floor(rows - 1e-6)) <= size.rows <= max(1, math.floor(rows + 1e-6))


def test_only_the_part_inside_the_map_less_its_edge_margin_counts() -> None:
    grid = GridSpec((100, 100), 1.0)
    size = survey_size(box(50, 50, 150, 150), grid, 5.0, 2.0)
    side_m = 100.0 - TASK_EDGE_MARGIN_M - 50.0
    assert size.area_m2 == pytest.approx(side_m**2)
    assert size.lane_m == pytest.approx(side_m**2 / 5.0)
    assert size.captures == math.ceil(side_m**2 / 5.0 / 2.0)


@pytest.mark.parametrize(
    ("spacing_m", "trigger_m", "needle"),
    [
        (SURVEY_MIN_LANE_SPACING_M * 0.99, 5.0, "--side-overlap"),
        (5.0, SURVEY_MIN_TRIGGER_M * 0.99, "--front-overlap"),
    ],
)
def test_lanes_or_pictures_closer_than_their_floor_are_refused(
    spacing_m: float, trigger_m: float, needle: str
) -> None:
    size = survey_size(box(0, 0, 50, 50), BIG_GRID, spacing_m, trigger_m)
    with pytest.raises(ConfigError, match=needle) as caught:
        check_survey_size(size, hover=False)
    assert "--height" in str(caught.value) and "\n" not in str(caught.value)
    check_survey_size(survey_size(box(0, 0, 50, 50), BIG_GRID, 5.0, 5.0), hover=False)


def test_a_ten_kilometre_square_at_default_spacing_is_over_the_lane_budget() -> None:
    size = survey_size(box(0, 0, 10_000, 10_000), BIG_GRID, 19.6, 10.9)
    assert size.lane_m > SURVEY_MAX_LANE_M
    with pytest.raises(ConfigError, match=r"at most 600 km in one job: survey a smaller --area"):
        check_survey_size(size, hover=False)


def test_hover_capture_is_bounded_by_its_stops() -> None:
    size = survey_size(box(0, 0, 2_000, 2_000), BIG_GRID, 20.0, 1.0)  # 200 km, 200,000 pictures
    check_survey_size(size, hover=False)
    with pytest.raises(ConfigError, match="--capture distance"):
        check_survey_size(size, hover=True)


@given(lanes=st.integers(1, 5_000), vehicles=st.integers(1, 100), limit=st.integers(10, 65_535))
def test_the_item_refusal_is_a_lower_bound_on_the_busiest_vehicle(
    lanes: int, vehicles: int, limit: int
) -> None:
    busiest = MISSION_ITEMS_PER_LANE * math.ceil(lanes / vehicles) + MISSION_ITEMS_FIXED
    kwargs = {"vehicles": vehicles, "item_limit": limit, "autopilot": "px4"}
    if busiest > limit:
        with pytest.raises(ConfigError, match="--max-flight-time or --max-distance"):
            check_survey_items(lanes, split=False, **kwargs)  # type: ignore[arg-type]
    else:
        check_survey_items(lanes, split=False, **kwargs)  # type: ignore[arg-type]
    check_survey_items(lanes, split=True, **kwargs)  # type: ignore[arg-type]  # sorties: unknown


def test_one_flight_longer_than_an_altitude_profile_names_the_endurance_flags() -> None:
    most_m = ALTITUDE_MAX_SAMPLES * 1.0
    args = {"split": False, "sample_spacing_m": 1.0, "what": "survey"}
    check_flight_length(SIZING_FLIGHT_SHARE * most_m, vehicles=1, **args)  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="--max-flight-time or --max-distance"):
        check_flight_length(most_m, vehicles=1, **args)  # type: ignore[arg-type]
    check_flight_length(most_m, vehicles=2, **args)  # type: ignore[arg-type]


def test_sites_over_the_budget_or_the_item_list_are_refused() -> None:
    args = {"items_per_site": 1, "vehicles": 1, "split": False, "autopilot": "px4"}
    with pytest.raises(ConfigError, match=f"at most {SITES_MAX:,} in one job"):
        check_sites_size(SITES_MAX + 1, item_limit=None, **args)  # type: ignore[arg-type]
    check_sites_size(SITES_MAX, item_limit=None, **args)  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="at least 503 mission items"):
        check_sites_size(250, item_limit=500, **{**args, "items_per_site": 2})  # type: ignore[arg-type]
