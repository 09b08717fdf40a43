"""Readback comparison (protocol.md A8): what each stack may change, and what it may not."""

from __future__ import annotations

import dataclasses
import math
import struct

from hypothesis import given
from hypothesis import strategies as st

from scoutgcs.link.readback import frame_class, readback_differences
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
    got = dataclasses.replace(WP, param2=0.0, param3=0.0, param4=0.0, z=35.004)
    assert readback_differences([HOME, WP], [home_now, got], Autopilot.ARDUPILOT) == []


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


def test_ardupilot_fence_points_read_back_in_frame_0_at_altitude_0_and_still_match():
    sent = MissionItem(seq=0, frame=3, command=MavCmd.NAV_FENCE_RETURN_POINT, x=1, y=2, z=55.0,
                       mission_type=MissionType.FENCE)  # fmt: skip
    got = MissionItem(seq=0, frame=0, command=MavCmd.NAV_FENCE_RETURN_POINT, x=1, y=2, z=0.0,
                      autocontinue=0, mission_type=MissionType.FENCE)  # fmt: skip
    assert readback_differences([sent], [got], Autopilot.ARDUPILOT, MissionType.FENCE) == []
    assert readback_differences([sent], [got], Autopilot.PX4, MissionType.FENCE) != []
