"""mission.retarget: ArduPilot <-> PX4 conventions, each change named, no item ever dropped."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest
from hypothesis import assume, given

from scoutgcs.errors import MissionFormatError
from scoutgcs.mission.items import (
    TERRAIN_FRAMES,
    Autopilot,
    MavCmd,
    MavFrame,
    Mission,
    MissionItem,
)
from scoutgcs.mission.retarget import retarget
from tests.strategies import missions


def _no_terrain(mission: Mission) -> bool:
    return not any(item.frame in TERRAIN_FRAMES for item in mission.items)


@given(missions(autopilot=Autopilot.ARDUPILOT, with_fence=False, nan_params=False))
def test_ardupilot_to_px4_and_back_gives_the_same_mission(mission):
    assume(_no_terrain(mission))
    px4, notes = retarget(mission, Autopilot.PX4)
    assert px4.autopilot == Autopilot.PX4
    assert len(px4.items) == max(len(mission.items) - 1, 0)
    if mission.items:
        assert "home placeholder" in " ".join(notes)
    back, _ = retarget(px4, Autopilot.ARDUPILOT)
    # a mission of nothing but ArduPilot's home is an empty mission on either stack
    assert back.items == (mission.items if len(mission.items) > 1 else ())


@given(missions(autopilot=Autopilot.PX4, with_fence=False))
def test_px4_to_ardupilot_keeps_every_item_behind_a_placeholder_and_sends_no_nan(mission):
    assume(mission.has_home or any(item.located for item in mission.items))
    ap, notes = retarget(mission, Autopilot.ARDUPILOT)
    if not mission.items:
        assert ap.items == ()
        return
    assert len(ap.items) == len(mission.items) + 1
    assert ap.items[0].command == MavCmd.NAV_WAYPOINT and ap.items[0].frame == MavFrame.GLOBAL
    for ours, theirs in zip(mission.items, ap.items[1:], strict=True):
        assert (theirs.command, theirs.frame, theirs.x, theirs.y) == (
            ours.command,
            ours.frame,
            ours.x,
            ours.y,
        )
        assert [0.0 if math.isnan(p) else p for p in ours.params] == list(theirs.params)
    assert [i.current for i in ap.items] == [1] + [0] * len(mission.items)
    assert any("home placeholder" in n for n in notes)


def _wp(seq: int, **fields: object) -> MissionItem:
    values: dict[str, object] = {
        "seq": seq, "frame": MavFrame.GLOBAL_RELATIVE_ALT, "command": MavCmd.NAV_WAYPOINT,
        "current": int(seq == 0), "x": 473_977_420 + seq, "y": 85_455_940, "z": 30.0,
    }  # fmt: skip
    values.update(fields)
    return MissionItem(**values)  # type: ignore[arg-type]


def test_do_jump_targets_move_with_the_home_slot_both_ways():
    jump = MissionItem(seq=2, frame=MavFrame.MISSION, command=MavCmd.DO_JUMP, param1=1.0, param2=3)
    px4 = Mission(items=(_wp(0), _wp(1), jump), autopilot=Autopilot.PX4)
    ap, notes = retarget(px4, Autopilot.ARDUPILOT)
    assert ap.items[3].param1 == 2.0 and any("DO_JUMP" in n for n in notes)
    again, _ = retarget(ap, Autopilot.PX4)
    assert again.items[2].param1 == 1.0


def test_a_do_jump_to_ardupilots_home_slot_has_no_px4_counterpart():
    home = MissionItem(seq=0, frame=MavFrame.GLOBAL, command=MavCmd.NAV_WAYPOINT, current=1,
                       x=1, y=1, z=400.0)  # fmt: skip
    jump = MissionItem(seq=1, frame=MavFrame.MISSION, command=MavCmd.DO_JUMP, param1=0.0)
    with pytest.raises(MissionFormatError, match="DO_JUMP to seq 0 is the home slot"):
        retarget(Mission(items=(home, jump), autopilot=Autopilot.ARDUPILOT), Autopilot.PX4)


def test_the_home_placeholder_prefers_the_vehicles_home_position_and_says_which():
    mission = Mission(items=(_wp(0), _wp(1)), autopilot=Autopilot.GENERIC)
    ap, notes = retarget(mission, Autopilot.ARDUPILOT, vehicle_home=(47.5, 8.25, 410.0))
    assert (ap.items[0].x, ap.items[0].y, ap.items[0].z) == (475_000_000, 82_500_000, 410.0)
    assert any("HOME_POSITION" in n for n in notes)
    first, notes = retarget(mission, Autopilot.ARDUPILOT)
    assert (first.items[0].x, first.items[0].y) == (mission.items[0].x, mission.items[0].y)
    assert any("first positioned item" in n for n in notes)


def test_px4_refuses_terrain_frames_naming_the_item():
    mission = Mission(items=(_wp(0), _wp(1, frame=MavFrame.GLOBAL_TERRAIN_ALT)),
                      autopilot=Autopilot.GENERIC)  # fmt: skip
    with pytest.raises(MissionFormatError, match="mission item 1: terrain frame 10"):
        retarget(mission, Autopilot.PX4)


def test_the_current_flag_is_normalised_and_said_once():
    mission = Mission(items=(_wp(0, current=0), _wp(1)), autopilot=Autopilot.PX4)
    fixed, notes = retarget(mission, Autopilot.PX4)
    assert [i.current for i in fixed.items] == [1, 0]
    assert len([n for n in notes if "current" in n]) == 1
    assert retarget(replace(fixed), Autopilot.PX4)[1] == []
