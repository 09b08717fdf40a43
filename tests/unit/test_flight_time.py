"""The one flight-time model: analytic cases, and a property against a step-by-step simulation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from scoutgcs.errors import ConfigError
from scoutgcs.flight_time import FlightTimeModel

MODEL = FlightTimeModel(
    cruise_speed_m_s=5.0,
    climb_rate_m_s=2.5,
    descent_rate_m_s=1.5,
    accel_m_s2=2.5,
    land_speed_m_s=0.5,
    land_alt_low_m=10.0,
)


def test_a_level_leg_takes_its_length_at_cruise_speed() -> None:
    legs = MODEL.leg_times_s(np.array([[0.0, 0.0, 30.0], [100.0, 0.0, 30.0]]))
    assert legs.tolist() == [20.0]


def test_a_steep_leg_takes_its_climb_at_the_climb_rate() -> None:
    # 10 m across (2 s at cruise) but 50 m up (20 s at 2.5 m/s): the climb sets the time.
    legs = MODEL.leg_times_s(np.array([[0.0, 0.0, 0.0], [10.0, 0.0, 50.0], [20.0, 0.0, 20.0]]))
    assert legs == pytest.approx([20.0, 20.0])


def test_turns_cost_nothing_straight_on_and_speed_over_accel_for_a_reversal() -> None:
    pts = np.array([[0, 0, 30], [10, 0, 30], [20, 0, 30], [10, 0, 30], [10, 10, 30]], float)
    assert MODEL.turn_times_s(pts) == pytest.approx([0.0, 2.0, 1.0])


def test_landing_slows_for_the_last_metres() -> None:
    # 40 m: 30 m at 1.5 m/s, then 10 m at 0.5 m/s.
    assert MODEL.landing_s(40.0) == pytest.approx(20.0 + 20.0)
    assert MODEL.landing_s(4.0) == pytest.approx(8.0)


def test_a_sortie_adds_take_off_legs_turns_holds_and_landing() -> None:
    pts = np.array([[0, 0, 30], [100, 0, 30], [100, 100, 30]], float)
    t = MODEL.sortie(pts, takeoff_climb_m=30.0, landing_descent_m=30.0, hold_s=4.0)
    assert t.takeoff_s == pytest.approx(12.0)
    assert t.legs_s == pytest.approx(40.0)
    assert t.turns_s == pytest.approx(1.0)
    assert t.landing_s == pytest.approx(20.0 / 1.5 + 20.0)
    assert t.total_s == pytest.approx(12.0 + 40.0 + 1.0 + 4.0 + 20.0 / 1.5 + 20.0)
    assert all(math.isfinite(v) for v in t.as_dict().values())


@pytest.mark.parametrize("field", ["cruise_speed_m_s", "climb_rate_m_s", "accel_m_s2"])
@pytest.mark.parametrize("value", [0.0, -1.0, math.nan, math.inf])
def test_a_model_with_a_speed_that_is_not_positive_is_refused(field: str, value: float) -> None:
    with pytest.raises(ConfigError, match=field):
        FlightTimeModel(**{field: value})


def _simulated_leg_s(a: np.ndarray, b: np.ndarray, model: FlightTimeModel) -> float:
    """Fly the leg in small time steps, each axis at most its speed, both arriving together."""
    t = 0.0
    dt = 0.001
    pos = a.astype(float).copy()
    while True:
        rest = b - pos
        h = float(np.hypot(rest[0], rest[1]))
        v = float(rest[2])
        rate = model.climb_rate_m_s if v > 0 else model.descent_rate_m_s
        need = max(h / model.cruise_speed_m_s, abs(v) / rate)
        if need <= dt:
            return t + need
        pos = pos + rest * (dt / need)
        t += dt


@settings(max_examples=25, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.floats(-50, 50, allow_nan=False),
            st.floats(-50, 50, allow_nan=False),
            st.floats(0, 60, allow_nan=False),
        ),
        min_size=2,
        max_size=4,
    )
)
def test_leg_times_match_a_step_by_step_flight(points: list[tuple[float, float, float]]) -> None:
    pts = np.array(points, dtype=float)
    expected = [_simulated_leg_s(pts[i], pts[i + 1], MODEL) for i in range(len(pts) - 1)]
    assert MODEL.leg_times_s(pts) == pytest.approx(expected, abs=2e-3)
