"""Readback comparison (protocol.md A8): what each stack may change, and what it may not."""

from __future__ import annotations

import dataclasses
import math
import struct

from hypothesis import given
from hypothesis import strategies as st

from scoutgcs.link.readback import Storage, compare_readback, frame_class, readback_differences
from scoutgcs.mission.items import Autopilot, MavCmd, MavFrame, MissionItem, MissionType

WP = MissionItem(
    seq=1, frame=MavFrame.GLOBAL_RELATIVE_ALT, command=MavCmd.NAV_WAYPOINT,
    param1=2.0, param2=3.0, param3=4.0, param4=90.0, x=473977420, y=85455940, z=35.0,
)  # fmt: skip
HOME = MissionItem(seq=0, frame=MavFrame.GLOBAL, command=MavCmd.NAV_WAYPOINT, current=1)


def f32(value: float) -> float:
    return float(struct.unpack("<f", struct.pack("<f", value))[0])


def test_int_twin_frames_are_the_same_class() -> None:
    assert frame_class(MavFrame.GLOBAL_INT) == frame_class(MavFrame.GLOBAL)
    assert frame_class(MavFrame.GLOBAL_RELATIVE_ALT_INT) == MavFrame.GLOBAL_RELATIVE_ALT
    assert frame_class(MavFrame.GLOBAL_TERRAIN_ALT_INT) == MavFrame.GLOBAL_TERRAIN_ALT
    assert frame_class(MavFrame.GLOBAL) != frame_class(MavFrame.GLOBAL_RELATIVE_ALT)


def test_px4_readback_with_int_frame_and_wrapped_yaw_matches() -> None:
    got = dataclasses.replace(
        WP, frame=MavFrame.GLOBAL_RELATIVE_ALT_INT, param3=0.0, param4=90.0 - 360.0, z=f32(35.0)
    )
    assert readback_differences([WP], [got], Autopilot.PX4) == []


def test_ardupilot_readback_drops_waypoint_params_and_replaces_home() -> None:
    home_now = dataclasses.replace(HOME, x=1, y=2, z=500.0)
    sent = dataclasses.replace(WP, z=35.004)
    got = dataclasses.replace(WP, param2=0.0, param3=0.0, param4=0.0, z=f32(35.0))
    assert readback_differences([HOME, sent], [home_now, got], Autopilot.ARDUPILOT) == []


@given(
    stack=st.sampled_from([Autopilot.GENERIC, Autopilot.PX4, Autopilot.ARDUPILOT]),
    field=st.sampled_from(["x", "y"]),
    offset=st.sampled_from([-1, 1]),
)
def test_one_dege7_off_is_never_verified(stack: Autopilot, field: str, offset: int) -> None:
    got = dataclasses.replace(WP, **{field: getattr(WP, field) + offset})
    assert readback_differences([HOME, WP], [HOME, got], stack) != []


def test_nine_millimetres_of_altitude_are_never_verified() -> None:
    got = dataclasses.replace(WP, z=f32(35.009))
    for stack in (Autopilot.GENERIC, Autopilot.PX4, Autopilot.ARDUPILOT):
        assert readback_differences([HOME, WP], [HOME, got], stack) != [], stack


def test_ardupilot_altitude_in_whole_centimetres_is_a_note() -> None:
    sent = dataclasses.replace(WP, z=35.0071)
    got = dataclasses.replace(sent, z=f32(35.0))
    result = compare_readback([HOME, sent], [HOME, got], Storage(Autopilot.ARDUPILOT, COPTER))
    assert result.verified and any("whole centimetres" in n for n in result.notes)
    assert not compare_readback([HOME, sent], [HOME, got], Autopilot.PX4).verified


def test_ardupilot_autocontinue_0_for_an_item_sent_with_1_is_not_verified() -> None:
    got = dataclasses.replace(WP, autocontinue=0)
    storage = Storage(Autopilot.ARDUPILOT, COPTER)
    assert readback_differences([HOME, WP], [HOME, got], storage) == [
        "seq 1: autocontinue 0, sent 1"
    ]


def test_position_error_beyond_one_dege7_is_reported() -> None:
    got = dataclasses.replace(WP, x=WP.x + 2)
    diffs = readback_differences([WP], [got], Autopilot.GENERIC)
    assert diffs == [f"seq 1: latitude {WP.x + 2} degE7, sent {WP.x}"]


def test_altitude_error_beyond_a_centimetre_is_reported() -> None:
    got = dataclasses.replace(WP, z=35.02)
    assert "altitude" in readback_differences([HOME, WP], [HOME, got], Autopilot.ARDUPILOT)[0]


def test_changed_command_frame_or_stored_param_is_reported() -> None:
    assert readback_differences([WP], [dataclasses.replace(WP, command=22)], Autopilot.PX4)
    assert readback_differences([WP], [dataclasses.replace(WP, frame=0)], Autopilot.PX4)
    assert readback_differences([WP], [dataclasses.replace(WP, param1=9.0)], Autopilot.PX4)
    speed = MissionItem(2, MavFrame.MISSION, MavCmd.DO_CHANGE_SPEED, param1=1.0, param2=8.0)
    slower = dataclasses.replace(speed, param2=5.0)
    assert readback_differences([HOME, speed], [HOME, slower], Autopilot.ARDUPILOT) == [
        "seq 2: param2 5, sent 8"
    ]


def test_ardupilot_seq_0_is_home_and_never_compared() -> None:
    assert readback_differences([WP], [HOME], Autopilot.ARDUPILOT) == []
    assert readback_differences([WP], [HOME], Autopilot.PX4) != []


def test_missing_items_are_reported() -> None:
    assert readback_differences([HOME, WP], [HOME], Autopilot.PX4) == [
        "vehicle holds 1 items, sent 2"
    ]


def test_ardupilot_fence_altitude_is_not_compared() -> None:
    vertex = MissionItem(
        0, MavFrame.GLOBAL, MavCmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION, param1=4.0,
        x=WP.x, y=WP.y, z=12.0, mission_type=MissionType.FENCE,
    )  # fmt: skip
    got = dataclasses.replace(vertex, z=0.0)
    assert readback_differences([vertex], [got], Autopilot.ARDUPILOT, MissionType.FENCE) == []
    assert readback_differences([vertex], [got], Autopilot.PX4, MissionType.FENCE) != []
    other = dataclasses.replace(vertex, z=7.0)  # neither sent nor what ArduPilot writes (0)
    assert readback_differences([vertex], [other], Autopilot.ARDUPILOT, MissionType.FENCE) != []


def test_nan_matches_only_nan() -> None:
    nan_yaw = dataclasses.replace(WP, param4=math.nan)
    assert readback_differences([nan_yaw], [nan_yaw], Autopilot.GENERIC) == []
    assert readback_differences([nan_yaw], [WP], Autopilot.GENERIC) != []


finite = st.floats(-1e6, 1e6, allow_nan=False)


@given(
    p=st.tuples(finite, finite, finite, finite),
    lat=st.integers(-900_000_000, 900_000_000),
    lon=st.integers(-1_800_000_000, 1_800_000_000),
    z=st.floats(-500, 10_000, allow_nan=False),
)
def test_a_float32_wire_round_trip_always_matches(
    p: tuple[float, float, float, float], lat: int, lon: int, z: float
) -> None:
    sent = MissionItem(3, 6, 16, param1=p[0], param2=p[1], param3=p[2], param4=p[3],
                       x=lat, y=lon, z=z)  # fmt: skip
    wire = dataclasses.replace(
        sent, param1=f32(p[0]), param2=f32(p[1]), param3=f32(p[2]), param4=f32(p[3]), z=f32(z)
    )
    assert readback_differences([sent], [wire], Autopilot.GENERIC) == []


# --- per-stack storage rules: every kept field is compared, normalisations are reported ---------

TAKEOFF = MissionItem(1, MavFrame.GLOBAL_RELATIVE_ALT, MavCmd.NAV_TAKEOFF, param1=15.0, z=20.0)
LAND = MissionItem(
    2, MavFrame.GLOBAL_RELATIVE_ALT, MavCmd.NAV_LAND, param1=30.0, param4=-1.0,
    x=WP.x, y=WP.y, z=0.0,
)  # fmt: skip
COPTER, PLANE = 2, 1


def test_ardupilot_copter_waypoint_hold_time_is_compared() -> None:
    held_longer = dataclasses.replace(WP, param1=7.0)
    diffs = readback_differences(
        [HOME, WP], [HOME, held_longer], Storage(Autopilot.ARDUPILOT, COPTER)
    )
    assert diffs == ["seq 1: param1 (hold time) 7, sent 2"]


def test_ardupilot_takeoff_pitch_and_landing_abort_altitude_are_compared() -> None:
    storage = Storage(Autopilot.ARDUPILOT, COPTER)
    got_takeoff = dataclasses.replace(TAKEOFF, param1=0.0)
    assert readback_differences([HOME, TAKEOFF], [HOME, got_takeoff], storage) == [
        "seq 1: param1 (pitch) 0, sent 15"
    ]
    got_land = dataclasses.replace(LAND, seq=1, param1=10.0)
    assert readback_differences([HOME, dataclasses.replace(LAND, seq=1)], [HOME, got_land], storage)


def test_ardupilot_landing_yaw_keeps_only_its_sign() -> None:
    storage = Storage(Autopilot.ARDUPILOT, COPTER)
    flipped = dataclasses.replace(LAND, param4=1.0)
    assert readback_differences([HOME, TAKEOFF, LAND], [HOME, TAKEOFF, flipped], storage) == [
        "seq 2: param4 (yaw) 1, sent -1"
    ]
    sent = dataclasses.replace(LAND, param4=-35.0)
    result = compare_readback([HOME, TAKEOFF, sent], [HOME, TAKEOFF, LAND], storage)
    assert result.verified
    assert any("NAV_LAND param4 (yaw)" in note and "sign only" in note for note in result.notes)


def test_ardupilot_autocontinue_is_reported_not_skipped() -> None:
    sent = dataclasses.replace(WP, autocontinue=0)
    result = compare_readback([HOME, sent], [HOME, WP], Storage(Autopilot.ARDUPILOT, COPTER))
    assert result.verified
    assert any("autocontinue" in note for note in result.notes)
    strict = compare_readback([sent], [WP], Autopilot.PX4)
    assert strict.differences == ["seq 1: autocontinue 1, sent 0"]


def test_ardupilot_hold_time_in_whole_seconds_is_a_note_and_other_values_fail() -> None:
    storage = Storage(Autopilot.ARDUPILOT, COPTER)
    sent = dataclasses.replace(WP, param1=2.7)
    truncated = dataclasses.replace(WP, param1=2.0, param2=0.0, param3=0.0, param4=0.0)
    result = compare_readback([HOME, sent], [HOME, truncated], storage)
    assert result.verified
    assert any("hold time" in n and "whole" in n for n in result.notes)
    assert any("does not store NAV_WAYPOINT param2" in n for n in result.notes)
    rounded_up = dataclasses.replace(truncated, param1=3.0)
    assert not compare_readback([HOME, sent], [HOME, rounded_up], storage).verified


def test_arduplane_keeps_radii_up_to_255_and_drops_hold_time() -> None:
    storage = Storage(Autopilot.ARDUPILOT, PLANE)
    sent = dataclasses.replace(WP, param1=5.0, param2=300.0, param3=40.0)
    stored = dataclasses.replace(sent, param1=0.0, param2=255.0, param4=0.0)
    result = compare_readback([HOME, sent], [HOME, stored], storage)
    assert result.verified, result.differences
    wrong_radius = dataclasses.replace(stored, param3=12.0)
    assert compare_readback([HOME, sent], [HOME, wrong_radius], storage).differences == [
        "seq 1: param3 (pass radius) 12, sent 40"
    ]


def test_px4_compares_hold_time_acceptance_radius_and_yaw() -> None:
    for index in (1, 2):
        got = dataclasses.replace(WP, **{f"param{index}": 99.0})
        assert readback_differences([WP], [got], Autopilot.PX4), index
    assert readback_differences([WP], [dataclasses.replace(WP, param4=45.0)], Autopilot.PX4)


@given(hold_s=st.floats(0, 65535, allow_nan=False), delta=st.floats(1.01, 100))
def test_ardupilot_accepts_exactly_the_truncated_or_the_sent_hold_time(
    hold_s: float, delta: float
) -> None:
    storage = Storage(Autopilot.ARDUPILOT, COPTER)
    sent = dataclasses.replace(WP, param1=f32(hold_s))
    for held in (float(math.trunc(f32(hold_s))), f32(hold_s)):
        assert compare_readback(
            [HOME, sent], [HOME, dataclasses.replace(WP, param1=held)], storage
        ).verified
    off = dataclasses.replace(WP, param1=f32(hold_s) + delta)
    assert not compare_readback([HOME, sent], [HOME, off], storage).verified


def test_ardupilot_fence_points_read_back_in_frame_0_at_altitude_0_and_still_match():
    sent = MissionItem(seq=0, frame=3, command=MavCmd.NAV_FENCE_RETURN_POINT, x=1, y=2, z=55.0,
                       mission_type=MissionType.FENCE)  # fmt: skip
    got = MissionItem(seq=0, frame=0, command=MavCmd.NAV_FENCE_RETURN_POINT, x=1, y=2, z=0.0,
                      autocontinue=0, mission_type=MissionType.FENCE)  # fmt: skip
    assert readback_differences([sent], [got], Autopilot.ARDUPILOT, MissionType.FENCE) == []
    assert readback_differences([sent], [got], Autopilot.PX4, MissionType.FENCE) != []


# AP_Mission.cpp keeps DO_SET_CAM_TRIGG_DIST's distance (param1) and its "trigger once now" byte
# (param3), and returns 0 for the shutter (param2) and param4.
TRIGGER = MissionItem(
    2, MavFrame.MISSION, MavCmd.DO_SET_CAM_TRIGG_DIST, param1=12.5, param2=40.0, param3=1.0
)


def test_ardupilot_camera_trigger_keeps_distance_and_trigger_once_and_drops_the_shutter() -> None:
    as_ardupilot_holds_it = dataclasses.replace(TRIGGER, param2=0.0)
    result = compare_readback([HOME, TRIGGER], [HOME, as_ardupilot_holds_it], Autopilot.ARDUPILOT)
    assert result.verified
    assert result.notes == [
        "ArduPilot does not store DO_SET_CAM_TRIGG_DIST param2 (shutter): 1 item read back as "
        "stored (seq 2: sent 40, holds 0)"
    ]


def test_ardupilot_camera_trigger_that_lost_its_trigger_once_is_not_verified() -> None:
    lost = dataclasses.replace(TRIGGER, param2=0.0, param3=0.0)  # what a 4.0 vehicle holds
    assert readback_differences([HOME, TRIGGER], [HOME, lost], Autopilot.ARDUPILOT) == [
        "seq 2: param3 (trigger once now) 0, sent 1"
    ]
    farther = dataclasses.replace(TRIGGER, param1=15.0, param2=0.0)
    assert readback_differences([HOME, TRIGGER], [HOME, farther], Autopilot.ARDUPILOT) == [
        "seq 2: param1 (distance) 15, sent 12.5"
    ]
