"""The fake vehicle's mode, arming and mission-start rules are the stacks' own."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pymavlink.dialects.v20 import common as mavlink

from sitl_fakes.modes import (
    AP_AUTO,
    PX4_MAIN_AUTO,
    PX4_SUB_AUTO_LOITER,
    PX4_SUB_AUTO_MISSION,
    ModeState,
)

CUSTOM = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
AP_GUIDED = 4
AP_RTL = 6


def test_arducopter_mission_start_switches_to_auto_but_never_arms() -> None:
    s = ModeState.initial("ardupilot")
    answer = s.mission_start(0, 0, total=4, mission_ready=True, prearm_failure=None, flying=False)
    assert answer.ok and not answer.takeoff
    assert s.main_mode == AP_AUTO and not s.armed


def test_arducopter_refuses_to_arm_in_auto_with_default_auto_options() -> None:
    s = ModeState.initial("ardupilot")
    assert s.set_mode(CUSTOM, AP_AUTO, 0, mission_ready=True, flying=False).ok
    answer = s.arm(prearm_failure=None, mission_ready=True, flying=False)
    assert answer.result == mavlink.MAV_RESULT_FAILED and "not armable" in answer.text
    assert not s.armed


def test_arducopter_armed_in_guided_takes_off_when_switched_to_auto() -> None:
    s = ModeState.initial("ardupilot")
    assert s.set_mode(CUSTOM, AP_GUIDED, 0, mission_ready=True, flying=False).ok
    assert s.arm(prearm_failure=None, mission_ready=True, flying=False).ok
    answer = s.set_mode(CUSTOM, AP_AUTO, 0, mission_ready=True, flying=False)
    assert answer.ok and answer.takeoff


def test_arducopter_mission_start_with_first_or_last_item_is_denied() -> None:
    s = ModeState.initial("ardupilot")
    answer = s.mission_start(2, 0, total=4, mission_ready=True, prearm_failure=None, flying=False)
    assert answer.result == mavlink.MAV_RESULT_DENIED and s.main_mode != AP_AUTO


def test_auto_without_a_mission_is_refused_on_both_stacks() -> None:
    ap, px4 = ModeState.initial("ardupilot"), ModeState.initial("px4")
    assert not ap.set_mode(CUSTOM, AP_AUTO, 0, mission_ready=False, flying=False).ok
    assert not px4.set_mode(
        CUSTOM, PX4_MAIN_AUTO, PX4_SUB_AUTO_MISSION, mission_ready=False, flying=False
    ).ok
    assert not px4.mission_start(
        0, 0, total=0, mission_ready=False, prearm_failure=None, flying=False
    ).ok


def test_px4_mission_start_arms_through_its_pre_arm_checks() -> None:
    s = ModeState.initial("px4")
    refused = s.mission_start(
        0, 0, total=4, mission_ready=True, prearm_failure="GPS fix too low", flying=False
    )
    assert refused.result == mavlink.MAV_RESULT_TEMPORARILY_REJECTED
    assert "GPS fix too low" in refused.text and not s.armed
    started = s.mission_start(0, 0, total=4, mission_ready=True, prearm_failure=None, flying=False)
    assert started.ok and started.takeoff and s.armed and s.in_mission_mode


def test_px4_custom_mode_packs_main_and_sub_mode_as_px4_custom_mode_h() -> None:
    s = ModeState.initial("px4")
    assert (s.main_mode, s.sub_mode) == (PX4_MAIN_AUTO, PX4_SUB_AUTO_LOITER)
    assert s.custom_mode == (4 << 16) | (3 << 24) and s.name == "AUTO.LOITER"


@pytest.mark.parametrize("flavor", ["ardupilot", "px4"])
def test_a_failing_pre_arm_check_refuses_arming_with_its_text(flavor: str) -> None:
    s = ModeState.initial(flavor)  # type: ignore[arg-type]
    answer = s.arm(prearm_failure="Compass not calibrated", mission_ready=True, flying=False)
    assert not answer.ok and "Compass not calibrated" in answer.text and not s.armed


def test_a_mode_change_without_the_custom_mode_flag_is_denied() -> None:
    s = ModeState.initial("ardupilot")
    assert s.set_mode(0, AP_RTL, 0, mission_ready=True, flying=False).result == (
        mavlink.MAV_RESULT_DENIED
    )


COMMANDS = st.sampled_from(["arm", "disarm", "start", "auto", "guided", "loiter", "land"])


@settings(max_examples=200, deadline=None)
@given(
    st.sampled_from(["ardupilot", "px4"]),
    st.lists(st.tuples(COMMANDS, st.booleans(), st.booleans()), max_size=12),
)
def test_no_sequence_of_commands_takes_off_disarmed_and_arducopter_arms_only_on_request(
    flavor: str, steps: list[tuple[str, bool, bool]]
) -> None:
    s = ModeState.initial(flavor)  # type: ignore[arg-type]
    flying = False
    for command, mission_ready, prearm_ok in steps:
        was_armed = s.armed
        fail = None if prearm_ok else "check"
        if command == "arm":
            a = s.arm(prearm_failure=fail, mission_ready=mission_ready, flying=flying)
        elif command == "disarm":
            a = s.disarm(flying=flying, force=False)
        elif command == "start":
            a = s.mission_start(
                0, 0, total=4, mission_ready=mission_ready, prearm_failure=fail, flying=flying
            )
        else:
            main, sub = {
                "auto": (AP_AUTO, 0) if flavor == "ardupilot" else (4, 4),
                "guided": (4, 0) if flavor == "ardupilot" else (4, 3),
                "loiter": (5, 0) if flavor == "ardupilot" else (4, 3),
                "land": (9, 0) if flavor == "ardupilot" else (4, 6),
            }[command]
            a = s.set_mode(CUSTOM, main, sub, mission_ready=mission_ready, flying=flying)
        if a.takeoff:
            assert s.armed and s.in_mission_mode and not flying
            flying = True
        if s.armed and not was_armed:
            assert a.ok and prearm_ok  # arming always passes the pre-arm checks
            if flavor == "ardupilot":
                assert command == "arm"  # ArduCopter arms only when asked to arm
        if flying and not s.armed:
            pytest.fail(f"{flavor} disarmed in the air after {command}")
