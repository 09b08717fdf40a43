"""Does the vehicle hold what we sent? The readback comparison of protocol.md A8.

Autopilots do not store items verbatim. ArduPilot packs each into 15 bytes (AP_Mission.cpp): a
NAV_WAYPOINT keeps only the hold time as whole seconds on Copter/Rover, or acceptance and pass
radius as whole metres up to 255 on Plane; altitude in centimetres; autocontinue always reads back
1; seq 0 is replaced by its home. PX4 drops the pass radius and wraps yaw. Frames come back as the
_INT twin (0≡5, 3≡6, 10≡11).

So every field is compared against what the stack is known to keep, per autopilot, vehicle type
and command: a field the stack keeps must match exactly (MISSION_ITEM_INT carries degE7 integers
and float32 values, which survive the trip bit for bit); a field it normalises must match either
the sent value or exactly the form that stack writes; a field it drops must read back as sent or
as the value that stack writes in its place (0 for a parameter, 1 for ArduPilot's autocontinue).
Whenever a readback equals only the normalised or dropped form, :func:`compare_readback` says so
in its ``notes`` instead of skipping the field silently.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from enum import Enum

from scoutgcs.config import ARDUPILOT_ALT_STEPS_PER_M, READBACK_YAW_TOL_DEG
from scoutgcs.mission.items import Autopilot, MavCmd, MavFrame, MissionItem, MissionType

_FRAME_CLASS = {
    MavFrame.GLOBAL: MavFrame.GLOBAL,
    MavFrame.GLOBAL_INT: MavFrame.GLOBAL,
    MavFrame.GLOBAL_RELATIVE_ALT: MavFrame.GLOBAL_RELATIVE_ALT,
    MavFrame.GLOBAL_RELATIVE_ALT_INT: MavFrame.GLOBAL_RELATIVE_ALT,
    MavFrame.GLOBAL_TERRAIN_ALT: MavFrame.GLOBAL_TERRAIN_ALT,
    MavFrame.GLOBAL_TERRAIN_ALT_INT: MavFrame.GLOBAL_TERRAIN_ALT,
}
_FULL_CIRCLE_DEG = 360.0
_UINT8_MAX = 255
_UINT16_MAX = 65535
# MAV_TYPE values ArduPlane reports (fixed wing and the QuadPlane VTOL types): its NAV_WAYPOINT
# storage differs from Copter's and Rover's.
_PLANE_TYPES = frozenset({1, 19, 20, 21, 22, 23, 24, 25})


class Keep(Enum):
    """How a stack stores one field (protocol.md A8; AP_Mission.cpp, PX4 mavlink_mission.cpp)."""

    KEPT = "kept"
    """Stored as a float32: must read back equal."""
    DROPPED = "dropped"
    """Not stored: reads back as 0 (a verbatim peer may still echo it)."""
    WHOLE = "whole"
    """Stored as an unsigned 16-bit integer: fractions are cut off."""
    WHOLE_255 = "whole, at most 255"
    """Stored in one byte: whole units, clamped to 0..255 (ArduPlane radii)."""
    SIGN = "sign only"
    """Only the sign survives: reads back -1 or 1 (ArduPilot NAV_LAND yaw direction)."""
    YAW = "yaw"
    """Stored as an angle: equal modulo 360 degrees (PX4)."""
    CENTIMETRES = "whole centimetres"
    """Stored as a whole number of centimetres (ArduPilot altitudes)."""


_K, _D, _W = Keep.KEPT, Keep.DROPPED, Keep.WHOLE
_ALL_KEPT = (_K, _K, _K, _K)

# ArduPilot, per command: (param1, param2, param3, param4). Commands it does not list here are
# compared in full (it refuses commands it does not know at upload).
_AP_COPTER_WAYPOINT = (_W, _D, _D, _D)
_AP_PLANE_WAYPOINT = (_D, Keep.WHOLE_255, Keep.WHOLE_255, _D)
_AP: dict[int, tuple[Keep, Keep, Keep, Keep]] = {
    MavCmd.NAV_TAKEOFF: (_W, _D, _D, _D),
    MavCmd.NAV_LAND: (_W, _D, _D, Keep.SIGN),
    MavCmd.NAV_RETURN_TO_LAUNCH: (_D, _D, _D, _D),
    MavCmd.NAV_LOITER_TIME: (_W, _D, Keep.SIGN, _D),
    MavCmd.NAV_LOITER_UNLIM: (_D, _D, _K, _D),
    MavCmd.NAV_SPLINE_WAYPOINT: (_W, _D, _D, _D),
    MavCmd.NAV_VTOL_TAKEOFF: (_D, _D, _D, _D),
    MavCmd.NAV_VTOL_LAND: (_D, _D, _D, _D),
    MavCmd.DO_CHANGE_SPEED: (_W, _K, _K, _D),
    # AP_Mission.cpp (4.1 on): mavlink_int_to_mission_cmd keeps param1 as the float distance and
    # param3 as the one-byte "trigger once now" of its Cam_Trigg_Distance, and
    # mission_cmd_to_mavlink_int returns both; param2 (shutter) and param4 are not stored. (4.0
    # and older dropped param3: such a vehicle takes no picture there, and the readback says so.)
    MavCmd.DO_SET_CAM_TRIGG_DIST: (_K, _D, Keep.WHOLE_255, _D),
    MavCmd.DO_JUMP: (_W, _K, _D, _D),
    MavCmd.DO_SET_ROI: (_W, _D, _D, _D),
    MavCmd.DO_LAND_START: (_D, _D, _D, _D),
    MavCmd.DO_MOUNT_CONTROL: (_K, _K, _K, _D),
    MavCmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION: (_W, _D, _D, _D),
    MavCmd.NAV_FENCE_POLYGON_VERTEX_EXCLUSION: (_W, _D, _D, _D),
    MavCmd.NAV_FENCE_CIRCLE_INCLUSION: (_K, _D, _D, _D),
    MavCmd.NAV_FENCE_CIRCLE_EXCLUSION: (_K, _D, _D, _D),
    MavCmd.NAV_FENCE_RETURN_POINT: (_D, _D, _D, _D),
    MavCmd.NAV_RALLY_POINT: (_D, _D, _D, _D),
}
# PX4 keeps hold time, acceptance radius and yaw of a waypoint (not the pass radius); take-off
# and landing keep their yaw; other commands keep their parameters as they are.
_Y = Keep.YAW
_PX4: dict[int, tuple[Keep, Keep, Keep, Keep]] = {
    MavCmd.NAV_WAYPOINT: (_K, _K, _D, _Y),
    MavCmd.NAV_TAKEOFF: (_K, _D, _D, _Y),
    MavCmd.NAV_LAND: (_D, _K, _D, _Y),
}
_PARAM_NAMES: dict[int, tuple[str, str, str, str]] = {
    MavCmd.NAV_WAYPOINT: ("hold time", "acceptance radius", "pass radius", "yaw"),
    MavCmd.NAV_TAKEOFF: ("pitch", "param2", "param3", "yaw"),
    MavCmd.NAV_LAND: ("abort altitude", "precision land", "param3", "yaw"),
    MavCmd.DO_SET_CAM_TRIGG_DIST: ("distance", "shutter", "trigger once now", "param4"),
}


def frame_class(frame: int) -> int:
    """The frame's family: the _INT twin maps onto the plain frame; others are their own class."""
    try:
        return int(_FRAME_CLASS.get(MavFrame(frame), frame))
    except ValueError:
        return frame


@dataclass(frozen=True)
class Storage:
    """What one vehicle keeps of a mission item; built by :func:`storage_for`."""

    autopilot: Autopilot
    vehicle_type: int | None = None
    """MAV_TYPE from the heartbeat; None when unknown (both ArduPilot layouts are then allowed)."""

    @property
    def name(self) -> str:
        if self.autopilot != Autopilot.ARDUPILOT:
            return self.autopilot.name.capitalize() if self.autopilot != Autopilot.PX4 else "PX4"
        if self.vehicle_type is None:
            return "ArduPilot"
        return "ArduPlane" if self.vehicle_type in _PLANE_TYPES else "ArduPilot Copter/Rover"

    def params(self, command: int) -> list[tuple[Keep, Keep, Keep, Keep]]:
        """The possible storage layouts of ``command`` (two for an ArduPilot of unknown type)."""
        if self.autopilot == Autopilot.ARDUPILOT:
            if command == MavCmd.NAV_WAYPOINT:
                if self.vehicle_type is None:
                    return [_AP_COPTER_WAYPOINT, _AP_PLANE_WAYPOINT]
                plane = self.vehicle_type in _PLANE_TYPES
                return [_AP_PLANE_WAYPOINT if plane else _AP_COPTER_WAYPOINT]
            return [_AP.get(command, _ALL_KEPT)]
        if self.autopilot == Autopilot.PX4:
            return [_PX4.get(command, _ALL_KEPT)]
        return [_ALL_KEPT]

    def autocontinue_written(self, mission_type: int) -> int | None:
        """The autocontinue the stack reads back whatever was sent (None: it keeps the sent one).

        ArduPilot does not store the flag: mission items and rally points read back 1, fence
        points 0 (MissionItemProtocol_Fence.cpp)."""
        if self.autopilot != Autopilot.ARDUPILOT:
            return None
        return 0 if mission_type == MissionType.FENCE else 1


def storage_for(autopilot: Autopilot, vehicle_type: int | None = None) -> Storage:
    return Storage(autopilot, vehicle_type)


@dataclass
class Readback:
    """The outcome of a readback comparison."""

    differences: list[str] = field(default_factory=list)
    """What the vehicle holds differently: any entry means the upload is not verified."""
    notes: list[str] = field(default_factory=list)
    """Fields the vehicle normalised or dropped as its stack is known to (one line per kind)."""

    @property
    def verified(self) -> bool:
        return not self.differences


def f32(value: float) -> float:
    """``value`` as the float32 the wire carries (what any vehicle receives and can store)."""
    try:
        return float(struct.unpack("<f", struct.pack("<f", value))[0])
    except OverflowError:
        return math.copysign(math.inf, value)


def _same_param(sent: float, got: float) -> bool:
    """Equal as float32, bit for bit (NaN only equals NaN): the wire loses nothing else."""
    if math.isnan(sent) or math.isnan(got):
        return math.isnan(sent) and math.isnan(got)
    return f32(sent) == f32(got)


def _ardupilot_altitudes_m(sent_m: float) -> tuple[float, ...]:
    """What ArduPilot can read back for altitude ``sent_m``: whole centimetres, cut or rounded
    (its float-to-int conversion truncates; float32 arithmetic may land either side)."""
    if not math.isfinite(sent_m):
        return (sent_m,)
    steps = f32(sent_m) * ARDUPILOT_ALT_STEPS_PER_M
    return tuple(
        f32(whole / ARDUPILOT_ALT_STEPS_PER_M) for whole in {math.trunc(steps), round(steps)}
    )


def _same_yaw(sent_deg: float, got_deg: float) -> bool:
    if math.isnan(sent_deg) or math.isnan(got_deg):
        return math.isnan(sent_deg) and math.isnan(got_deg)
    diff = (sent_deg - got_deg + _FULL_CIRCLE_DEG / 2) % _FULL_CIRCLE_DEG - _FULL_CIRCLE_DEG / 2
    return abs(diff) <= READBACK_YAW_TOL_DEG


def _whole(value: float, ceiling: int) -> float:
    if not math.isfinite(value):
        return 0.0
    return float(min(ceiling, max(0, math.trunc(value))))


_NORMALISED: dict[Keep, Callable[[float], float]] = {
    Keep.DROPPED: lambda _v: 0.0,
    Keep.WHOLE: lambda v: _whole(v, _UINT16_MAX),
    Keep.WHOLE_255: lambda v: _whole(v, _UINT8_MAX),
    Keep.SIGN: lambda v: -1.0 if v < 0 else 1.0,
}


def _param_outcome(keep: Keep, sent: float, got: float) -> str | None:
    """``"same"``, ``"normalised"`` (equal to the stack's stored form only) or None (differs)."""
    if keep == Keep.YAW:
        return "same" if _same_yaw(sent, got) else None
    if _same_param(sent, got):
        return "same"
    normalise = _NORMALISED.get(keep)
    if normalise is not None and _same_param(normalise(sent), got):
        return "normalised"
    return None


class _Notes:
    """Folds per-item normalisations into one line per (command, field, storage rule)."""

    def __init__(self, storage: Storage) -> None:
        self._storage = storage
        self._seen: dict[tuple[str, str, str], list[tuple[int, float, float]]] = {}

    def add(
        self, command: int, field_name: str, keep: Keep, seq: int, sent: float, got: float
    ) -> None:
        try:
            cmd = MavCmd(command).name
        except ValueError:
            cmd = f"command {command}"
        self._seen.setdefault((cmd, field_name, keep.value), []).append((seq, sent, got))

    def lines(self) -> list[str]:
        out = []
        for (cmd, field_name, rule), hits in self._seen.items():
            seq, sent, got = hits[0]
            verb = "does not store" if rule == Keep.DROPPED.value else f"stores ({rule})"
            many = f"{len(hits)} items" if len(hits) > 1 else "1 item"
            out.append(
                f"{self._storage.name} {verb} {cmd} {field_name}: {many} read back as stored "
                f"(seq {seq}: sent {sent:g}, holds {got:g})"
            )
        return out


def _param_name(command: int, index: int) -> str:
    names = _PARAM_NAMES.get(command)
    label = f"param{index}"
    return (
        label
        if names is None or names[index - 1].startswith("param")
        else (f"{label} ({names[index - 1]})")
    )


def _compare_params(
    sent: MissionItem, got: MissionItem, storage: Storage, notes: _Notes
) -> list[str]:
    """Differences in param1..4 under the best-matching layout of the stack."""
    best: tuple[list[str], list[tuple[int, Keep]]] | None = None
    for layout in storage.params(sent.command):
        diffs: list[str] = []
        normalised: list[tuple[int, Keep]] = []
        for index, keep in enumerate(layout, start=1):
            a, b = sent.params[index - 1], got.params[index - 1]
            outcome = _param_outcome(keep, a, b)
            if outcome is None:
                diffs.append(
                    f"seq {sent.seq}: {_param_name(sent.command, index)} {b:g}, sent {a:g}"
                )
            elif outcome == "normalised":
                normalised.append((index, keep))
        if best is None or len(diffs) < len(best[0]):
            best = (diffs, normalised)
    assert best is not None
    diffs, normalised = best
    if not diffs:
        for index, keep in normalised:
            notes.add(
                sent.command, _param_name(sent.command, index), keep, sent.seq,
                sent.params[index - 1], got.params[index - 1],
            )  # fmt: skip
    return diffs


def _compare_item(
    sent: MissionItem, got: MissionItem, storage: Storage, notes: _Notes
) -> list[str]:
    where = f"seq {sent.seq}"
    if sent.command != got.command:
        return [f"{where}: command {got.command}, sent {sent.command}"]
    out: list[str] = []
    ardupilot = storage.autopilot == Autopilot.ARDUPILOT
    ap_fence = ardupilot and sent.mission_type == MissionType.FENCE
    if frame_class(sent.frame) != frame_class(got.frame):
        # ArduPilot reports DO items in frame 2 and fence points in frame 0 whatever was sent.
        normal = MavFrame.GLOBAL if ap_fence else MavFrame.MISSION
        if ardupilot and (ap_fence or not sent.has_position) and got.frame == normal:
            notes.add(sent.command, "frame", Keep.DROPPED, sent.seq, sent.frame, got.frame)
        else:
            out.append(f"{where}: frame {got.frame}, sent {sent.frame}")
    if sent.has_position:
        if sent.x != got.x:
            out.append(f"{where}: latitude {got.x} degE7, sent {sent.x}")
        if sent.y != got.y:
            out.append(f"{where}: longitude {got.y} degE7, sent {sent.y}")
        if not _same_param(sent.z, got.z):
            if ap_fence and got.z == 0.0:  # fence points carry no altitude on ArduPilot
                notes.add(sent.command, "altitude", Keep.DROPPED, sent.seq, sent.z, got.z)
            elif ardupilot and not ap_fence and f32(got.z) in _ardupilot_altitudes_m(sent.z):
                notes.add(sent.command, "altitude", Keep.CENTIMETRES, sent.seq, sent.z, got.z)
            else:
                out.append(f"{where}: altitude {got.z:.4f} m, sent {sent.z:.4f} m")
    else:
        if (sent.x, sent.y) != (got.x, got.y):
            out.append(f"{where}: x/y {got.x}/{got.y}, sent {sent.x}/{sent.y}")
        if not _same_param(sent.z, got.z):
            out.append(f"{where}: z {got.z:g}, sent {sent.z:g}")
    out.extend(_compare_params(sent, got, storage, notes))
    if sent.autocontinue != got.autocontinue:
        if got.autocontinue == storage.autocontinue_written(sent.mission_type):
            notes.add(
                sent.command, "autocontinue", Keep.DROPPED, sent.seq,
                sent.autocontinue, got.autocontinue,
            )  # fmt: skip
        else:
            out.append(f"{where}: autocontinue {got.autocontinue}, sent {sent.autocontinue}")
    return out


def compare_readback(
    sent: Sequence[MissionItem],
    got: Sequence[MissionItem],
    storage: Storage | Autopilot,
    mission_type: int = MissionType.MISSION,
) -> Readback:
    """Compare a downloaded list with the one sent, under the storing stack's rules.

    ``storage`` is the stack that stores the list (an :class:`Autopilot` means "vehicle type
    unknown"). On ArduPilot, mission seq 0 is the vehicle's home and is not compared.
    """
    rules = storage if isinstance(storage, Storage) else Storage(storage)
    if len(sent) != len(got):
        return Readback([f"vehicle holds {len(got)} items, sent {len(sent)}"])
    notes = _Notes(rules)
    skip_home = rules.autopilot == Autopilot.ARDUPILOT and mission_type == MissionType.MISSION
    out: list[str] = []
    for index, (a, b) in enumerate(zip(sent, got, strict=True)):
        if skip_home and index == 0:
            continue
        out.extend(_compare_item(a, b, rules, notes))
    return Readback(out, notes.lines() if not out else [])


def item_differences(sent: MissionItem, got: MissionItem, autopilot: Autopilot) -> list[str]:
    """What differs between a sent item and its readback, beyond what the stack may change."""
    return _compare_item(sent, got, Storage(autopilot), _Notes(Storage(autopilot)))


def readback_differences(
    sent: Sequence[MissionItem],
    got: Sequence[MissionItem],
    autopilot: Autopilot | Storage,
    mission_type: int = MissionType.MISSION,
) -> list[str]:
    """Every difference that matters; an empty list means the vehicle holds what was sent."""
    return compare_readback(sent, got, autopilot, mission_type).differences
