"""The flight plan's parts: home on the ground, a sortie's time, launch points, the user's frame,
strict JSON."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from scoutgcs.app.flightplan import Home, home_at, sortie_time
from scoutgcs.app.userframe import UserFrame, show_position
from scoutgcs.errors import ConfigError
from scoutgcs.fleet.assign import check_launch_points, spread_launch_points
from scoutgcs.flight_time import FlightTimeModel
from scoutgcs.jsontext import dumps_json, finite_or_null
from scoutgcs.maps.base import ObstacleMap
from scoutgcs.mission.geo import GeoOrigin, enu2geodetic
from scoutgcs.trajectory import GridSpec
from scoutgcs.wording import position_text, positions_shown_by

ORIGIN = GeoOrigin(47.3977, 8.5456, 488.0)


def _sloped_map() -> ObstacleMap:
    """A 100 m map whose ground rises 0.5 m per metre east."""
    grid = GridSpec((100, 100), 1.0)
    ground = np.tile((np.arange(100) + 0.5)[:, None] * 0.5, (1, 100))
    return ObstacleMap(grid=grid, heightmap_m=np.zeros(grid.shape), ground_m=ground)


def test_home_stands_on_the_ground_at_take_off_and_its_altitude_is_the_origins_plus_it() -> None:
    m = _sloped_map()
    home = home_at(m, (60.2, 10.0), ORIGIN)
    # The ground where it stands: 0.5 m per metre east, between the cell centres.
    assert home.position_m == pytest.approx((60.2, 10.0, 30.1))
    assert home.geo is not None and home.geo.alt_amsl_m == pytest.approx(488.0 + 30.1)
    lat, lon, _ = enu2geodetic(np.array([60.2, 10.0, 0.0]), ORIGIN)
    assert (home.geo.lat_deg, home.geo.lon_deg) == pytest.approx((float(lat), float(lon)), abs=1e-7)
    on_roof = home_at(m, (60.2, 10.0), ORIGIN, roof_m=12.0)
    assert on_roof.position_m[2] == pytest.approx(42.1)
    assert home_at(m, (1.0, 1.0), None).geo is None


def test_a_sortie_that_returns_to_launch_is_timed_back_over_home_and_down_onto_it() -> None:
    model = FlightTimeModel()
    home = Home((0.0, 0.0, 0.0), None)
    pts = np.array([[0.0, 0.0, 35.0], [100.0, 0.0, 35.0]])
    landed = sortie_time(model, pts, home, 0.0, end="land", hold_s=4.0)
    back = sortie_time(model, pts, home, 0.0, end="rtl", hold_s=4.0)
    assert landed.legs_s == pytest.approx(100.0 / model.cruise_speed_m_s)
    assert back.legs_s == pytest.approx(2 * 100.0 / model.cruise_speed_m_s)
    assert back.turns_s == pytest.approx(model.cruise_speed_m_s / model.accel_m_s2)  # reversal
    assert landed.takeoff_s == pytest.approx(35.0 / model.climb_rate_m_s)
    assert landed.holds_s == 4.0
    slow_m = model.land_alt_low_m
    assert landed.landing_s == pytest.approx(
        (35.0 - slow_m) / model.descent_rate_m_s + slow_m / model.land_speed_m_s
    )


@settings(max_examples=40, deadline=None)
@given(
    st.integers(1, 12),
    st.floats(1.0, 50.0),
    st.tuples(st.floats(-100, 100), st.floats(-100, 100)),
    st.integers(0, 2**16),
)
def test_spread_launch_points_start_at_the_start_and_keep_the_spacing(
    vehicles: int, spacing_m: float, start: tuple[float, float], seed: int
) -> None:
    rng = np.random.default_rng(seed)
    blocked_half = rng.random() < 0.5

    def usable(points: np.ndarray) -> np.ndarray:
        # Some ground is taken: everything west of the start, in half the cases.
        return points[:, 0] >= start[0] if blocked_half else np.ones(len(points), bool)

    points = spread_launch_points(start, vehicles, spacing_m, usable)
    assert len(points) == vehicles and points[0] == pytest.approx(start)
    for a in range(vehicles):
        for b in range(a + 1, vehicles):
            assert math.dist(points[a], points[b]) >= spacing_m * (1 - 1e-9)
    assert all(p[0] >= start[0] - 1e-9 for p in points[1:]) or not blocked_half


def test_launch_points_are_refused_when_there_is_no_room_or_two_are_too_close() -> None:
    with pytest.raises(ConfigError, match=r"--launch X,Y once per vehicle"):
        spread_launch_points((0.0, 0.0), 3, 10.0, lambda p: np.zeros(len(p), bool))
    with pytest.raises(ConfigError, match=r"--launch 1 and 2 are 3\.0 m apart"):
        check_launch_points([(0.0, 0.0), (3.0, 0.0)], 10.0)


def test_a_frame_framed_at_home_answers_in_the_maps_own_metres() -> None:
    home = GeoOrigin(*[float(v) for v in enu2geodetic(np.array([250.0, 40.0, 0.0]), ORIGIN)])
    home = GeoOrigin(home.lat_deg, home.lon_deg, ORIGIN.alt_amsl_m + 20.0)
    frame = UserFrame("local", home, ORIGIN)
    pos = frame.positions(np.array([[0.0, 0.0, 35.0], [-50.0, 10.0, 35.0]]))
    assert pos[0] == pytest.approx([250.0, 40.0, 55.0], abs=1e-3)
    assert pos[1] == pytest.approx([200.0, 50.0, 55.0], abs=1e-2)
    assert frame.map_offset_m == pytest.approx((250.0, 40.0), abs=1e-3)
    assert frame.show(0.0, 0.0) == "(250.00, 40.00) m"
    wgs = UserFrame("wgs84", ORIGIN)
    assert wgs.show(0.0, 0.0) == show_position((47.3977, 8.5456), "wgs84")
    assert UserFrame().show(1.0, 2.5) == "(1.00, 2.50) m"


def test_messages_quote_positions_through_the_frame_a_job_shows_them_in() -> None:
    assert position_text(3.0, 4.0) == "(3.00, 4.00) m"
    with positions_shown_by(UserFrame("wgs84", ORIGIN).show):
        assert position_text(0.0, 0.0) == "(47.3977000, 8.5456000)"
    assert position_text(3.0, 4.0) == "(3.00, 4.00) m"


@given(
    st.recursive(
        st.floats(allow_nan=True, allow_infinity=True) | st.integers() | st.none() | st.text(),
        lambda inner: (
            st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=3), inner, max_size=4)
        ),
        max_leaves=12,
    )
)
def test_json_text_is_strict_and_keeps_every_finite_value(value: object) -> None:
    def refuse(name: str) -> object:
        raise ValueError(name)

    back = json.loads(dumps_json(value), parse_constant=refuse)
    assert back == json.loads(json.dumps(finite_or_null(value)))


def test_numpy_values_and_infinities_become_plain_json() -> None:
    doc = {"a": np.float64("inf"), "b": np.arange(3), "c": (np.float32(1.5), math.nan)}
    assert json.loads(dumps_json(doc)) == {"a": None, "b": [0, 1, 2], "c": [1.5, None]}
