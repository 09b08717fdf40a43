"""Does the vehicle hold what we sent? The tolerant readback comparison of protocol.md A8.

Autopilots do not store items verbatim: ArduPilot packs each into 15 bytes (altitude in cm, only
some parameters, autocontinue forced to 1) and replaces seq 0 with its home; PX4 drops the pass
radius and wraps yaw; frames come back as the _INT twin (0≡5, 3≡6, 10≡11). So a readback is
compared by command, frame class, position within one degE7 and one centimetre, and only the
parameters the stack keeps.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from scoutgcs.config import (
    READBACK_ALT_TOL_M,
    READBACK_LATLON_TOL_E7,
    READBACK_PARAM_REL_TOL,
    READBACK_YAW_TOL_DEG,
)
from scoutgcs.mission.items import Autopilot, MavCmd, MavFrame, MissionItem, MissionType

_FRAME_CLASS = {
    MavFrame.GLOBAL: MavFrame.GLOBAL,
    MavFrame.GLOBAL_INT: MavFrame.GLOBAL,
    MavFrame.GLOBAL_RELATIVE_ALT: MavFrame.GLOBAL_RELATIVE_ALT,
    MavFrame.GLOBAL_RELATIVE_ALT_INT: MavFrame.GLOBAL_RELATIVE_ALT,
    MavFrame.GLOBAL_TERRAIN_ALT: MavFrame.GLOBAL_TERRAIN_ALT,
    MavFrame.GLOBAL_TERRAIN_ALT_INT: MavFrame.GLOBAL_TERRAIN_ALT,
}

_ALL_PARAMS = (1, 2, 3, 4)

# Parameters ArduPilot keeps, per command, across Copter, Plane and Rover (AP_Mission.cpp): what is
# not listed for a known command is dropped or vehicle-type dependent, so it is not compared.
_AP_STORED: dict[int, tuple[int, ...]] = {
    MavCmd.NAV_WAYPOINT: (),
    MavCmd.NAV_TAKEOFF: (),
    MavCmd.NAV_LAND: (),
    MavCmd.NAV_RETURN_TO_LAUNCH: (),
    MavCmd.NAV_LOITER_TIME: (1,),
    MavCmd.NAV_LOITER_UNLIM: (),
    MavCmd.NAV_LOITER_TURNS: (1,),
    MavCmd.DO_CHANGE_SPEED: (1, 2, 3),
    MavCmd.DO_SET_CAM_TRIGG_DIST: (1, 3),
    MavCmd.DO_JUMP: (1, 2),
    MavCmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION: (1,),
    MavCmd.NAV_FENCE_POLYGON_VERTEX_EXCLUSION: (1,),
    MavCmd.NAV_FENCE_CIRCLE_INCLUSION: (1,),
    MavCmd.NAV_FENCE_CIRCLE_EXCLUSION: (1,),
    MavCmd.NAV_FENCE_RETURN_POINT: (),
    MavCmd.NAV_RALLY_POINT: (),
}

# PX4 drops the NAV_WAYPOINT pass radius (p3); p4 is yaw, stored in radians and wrapped.
_PX4_STORED: dict[int, tuple[int, ...]] = {MavCmd.NAV_WAYPOINT: (1, 2, 4)}
_YAW_PARAM: dict[int, int] = {MavCmd.NAV_WAYPOINT: 4, MavCmd.NAV_TAKEOFF: 4, MavCmd.NAV_LAND: 4}
_FULL_CIRCLE_DEG = 360.0


def frame_class(frame: int) -> int:
    """The frame's family: the _INT twin maps onto the plain frame; others are their own class."""
    try:
        return int(_FRAME_CLASS.get(MavFrame(frame), frame))
    except ValueError:
        return frame


def _stored_params(autopilot: Autopilot, command: int) -> tuple[int, ...]:
    if autopilot == Autopilot.ARDUPILOT:
        return _AP_STORED.get(command, _ALL_PARAMS)
    if autopilot == Autopilot.PX4:
        return _PX4_STORED.get(command, _ALL_PARAMS)
    return _ALL_PARAMS


def _same_param(sent: float, got: float) -> bool:
    if math.isnan(sent) or math.isnan(got):
        return math.isnan(sent) and math.isnan(got)
    return math.isclose(sent, got, rel_tol=READBACK_PARAM_REL_TOL, abs_tol=READBACK_PARAM_REL_TOL)


def _same_yaw(sent_deg: float, got_deg: float) -> bool:
    if math.isnan(sent_deg) or math.isnan(got_deg):
        return math.isnan(sent_deg) and math.isnan(got_deg)
    diff = (sent_deg - got_deg + _FULL_CIRCLE_DEG / 2) % _FULL_CIRCLE_DEG - _FULL_CIRCLE_DEG / 2
    return abs(diff) <= READBACK_YAW_TOL_DEG


def item_differences(sent: MissionItem, got: MissionItem, autopilot: Autopilot) -> list[str]:
    """What differs between a sent item and its readback, beyond what the stack may change."""
    where = f"seq {sent.seq}"
    if sent.command != got.command:
        return [f"{where}: command {got.command}, sent {sent.command}"]
    out: list[str] = []
    # ArduPilot keeps a fence point's lat/lon only: it reads back in frame 0 at altitude 0.
    ap_fence = autopilot == Autopilot.ARDUPILOT and sent.mission_type == MissionType.FENCE
    if frame_class(sent.frame) != frame_class(got.frame) and not ap_fence:
        out.append(f"{where}: frame {got.frame}, sent {sent.frame}")
    if sent.has_position:
        if abs(sent.x - got.x) > READBACK_LATLON_TOL_E7:
            out.append(f"{where}: latitude {got.x} degE7, sent {sent.x}")
        if abs(sent.y - got.y) > READBACK_LATLON_TOL_E7:
            out.append(f"{where}: longitude {got.y} degE7, sent {sent.y}")
        if not ap_fence and not abs(sent.z - got.z) <= READBACK_ALT_TOL_M:
            out.append(f"{where}: altitude {got.z:.3f} m, sent {sent.z:.3f} m")
    else:
        if (sent.x, sent.y) != (got.x, got.y):
            out.append(f"{where}: x/y {got.x}/{got.y}, sent {sent.x}/{sent.y}")
        if not _same_param(sent.z, got.z):
            out.append(f"{where}: z {got.z:g}, sent {sent.z:g}")
    yaw_index = _YAW_PARAM.get(sent.command) if autopilot == Autopilot.PX4 else None
    for index in _stored_params(autopilot, sent.command):
        a, b = sent.params[index - 1], got.params[index - 1]
        same = _same_yaw(a, b) if index == yaw_index else _same_param(a, b)
        if not same:
            out.append(f"{where}: param{index} {b:g}, sent {a:g}")
    return out


def readback_differences(
    sent: Sequence[MissionItem],
    got: Sequence[MissionItem],
    autopilot: Autopilot,
    mission_type: int = MissionType.MISSION,
) -> list[str]:
    """Every difference that matters; an empty list means the vehicle holds what was sent.

    ``autopilot`` is the stack that stores the list: on ArduPilot, mission seq 0 is the vehicle's
    home and is skipped.
    """
    if len(sent) != len(got):
        return [f"vehicle holds {len(got)} items, sent {len(sent)}"]
    skip_home = autopilot == Autopilot.ARDUPILOT and mission_type == MissionType.MISSION
    out: list[str] = []
    for index, (a, b) in enumerate(zip(sent, got, strict=True)):
        if skip_home and index == 0:
            continue
        out.extend(item_differences(a, b, autopilot))
    return out
