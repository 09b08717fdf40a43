"""Flight modes, arming and mission start as ArduCopter and PX4 decide them (no IO, no clock).

A start sequence that works on the fake must work on a vehicle, and the reverse, so the rules are
the stacks' own, read from their sources:

- **ArduCopter** (``GCS_MAVLINK_Copter::handle_MAV_CMD_MISSION_START``, ``ModeAuto``): MISSION_START
  with first/last item other than 0 is DENIED; otherwise it switches to AUTO (which needs a
  mission) and starts the mission, but it never arms: a disarmed copter waits in AUTO. Arming is
  refused in AUTO (``AUTO_OPTIONS`` bit "allow arming" is off by default: "Mode not armable"), in
  RTL, LAND, CIRCLE, BRAKE and SMART_RTL, and whenever a pre-arm check fails. An armed copter on
  the ground that enters AUTO needs a take-off as its first navigation item.
- **PX4** (``Commander::handle_command`` VEHICLE_CMD_MISSION_START): MISSION_START needs a valid
  mission and a first item in range, then switches to AUTO.MISSION *and arms*, through the same
  pre-arm checks as any arming (refused: TEMPORARILY_REJECTED, "Mission start denied"). A mission
  mode can be selected disarmed; an armed vehicle on the ground in AUTO.MISSION takes off.

Mode numbers: ArduCopter's ``custom_mode``; PX4's main mode in byte 2 and sub mode in byte 3 of
``custom_mode`` (``px4_custom_mode.h``), as DO_SET_MODE's param2 and param3.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from pymavlink.dialects.v20 import common as mavlink

Flavor = Literal["ardupilot", "px4"]

AP_MODES: dict[int, str] = {
    0: "STABILIZE",
    1: "ACRO",
    2: "ALT_HOLD",
    3: "AUTO",
    4: "GUIDED",
    5: "LOITER",
    6: "RTL",
    7: "CIRCLE",
    9: "LAND",
    16: "POSHOLD",
    17: "BRAKE",
    21: "SMART_RTL",
}
AP_ARMABLE = frozenset({0, 1, 2, 4, 5, 16})
"""ArduCopter modes whose ``allows_arming`` is true with default parameters."""
AP_AUTO = 3
AP_INITIAL_MODE = 0

PX4_MAIN_MANUAL = 1
PX4_MAIN_POSCTL = 3
PX4_MAIN_AUTO = 4
PX4_SUB_AUTO_READY = 1
PX4_SUB_AUTO_TAKEOFF = 2
PX4_SUB_AUTO_LOITER = 3
PX4_SUB_AUTO_MISSION = 4
PX4_SUB_AUTO_RTL = 5
PX4_SUB_AUTO_LAND = 6
PX4_MAIN_MODES: dict[int, str] = {
    1: "MANUAL",
    2: "ALTCTL",
    3: "POSCTL",
    4: "AUTO",
    5: "ACRO",
    6: "OFFBOARD",
    7: "STABILIZED",
}
PX4_AUTO_SUBS: dict[int, str] = {
    1: "READY",
    2: "TAKEOFF",
    3: "LOITER",
    4: "MISSION",
    5: "RTL",
    6: "LAND",
}
PX4_INITIAL_MODE = (PX4_MAIN_AUTO, PX4_SUB_AUTO_LOITER)
PX4_MAIN_MODE_SHIFT = 16
PX4_SUB_MODE_SHIFT = 24

ACCEPTED = mavlink.MAV_RESULT_ACCEPTED
DENIED = mavlink.MAV_RESULT_DENIED
FAILED = mavlink.MAV_RESULT_FAILED
TEMPORARILY_REJECTED = mavlink.MAV_RESULT_TEMPORARILY_REJECTED


@dataclass(frozen=True)
class Answer:
    """A command's MAV_RESULT, the STATUSTEXT the stack sends with it (or ""), and whether the
    vehicle should now take off into its mission."""

    result: int
    text: str = ""
    takeoff: bool = False

    @property
    def ok(self) -> bool:
        return bool(self.result == ACCEPTED)


@dataclass
class ModeState:
    """The mode and arming state of one fake vehicle, changed only through the stack's rules.

    ``mission_ready`` says whether a mission is stored (and, for ArduPilot, whether its first
    navigation item is a take-off); ``prearm_failure`` is the failing pre-arm check's text, or
    None when every check passes.
    """

    flavor: Flavor
    main_mode: int
    sub_mode: int = 0
    armed: bool = False

    @classmethod
    def initial(cls, flavor: Flavor) -> ModeState:
        if flavor == "px4":
            return cls(flavor, *PX4_INITIAL_MODE)
        return cls(flavor, AP_INITIAL_MODE)

    @property
    def is_px4(self) -> bool:
        return self.flavor == "px4"

    @property
    def in_mission_mode(self) -> bool:
        if self.is_px4:
            return (self.main_mode, self.sub_mode) == (PX4_MAIN_AUTO, PX4_SUB_AUTO_MISSION)
        return self.main_mode == AP_AUTO

    @property
    def custom_mode(self) -> int:
        """HEARTBEAT.custom_mode for the current mode."""
        if self.is_px4:
            return (self.main_mode << PX4_MAIN_MODE_SHIFT) | (self.sub_mode << PX4_SUB_MODE_SHIFT)
        return self.main_mode

    @property
    def name(self) -> str:
        if self.is_px4:
            main = PX4_MAIN_MODES.get(self.main_mode, str(self.main_mode))
            if self.main_mode == PX4_MAIN_AUTO:
                return f"{main}.{PX4_AUTO_SUBS.get(self.sub_mode, str(self.sub_mode))}"
            return main
        return AP_MODES.get(self.main_mode, str(self.main_mode))

    def set_mode(
        self, base_mode: int, main_mode: int, sub_mode: int, *, mission_ready: bool, flying: bool
    ) -> Answer:
        """DO_SET_MODE / SET_MODE: ``base_mode`` must ask for a custom mode."""
        if not base_mode & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            return Answer(DENIED, "Mode change denied: custom mode flag not set")
        if self.is_px4:
            known = main_mode in PX4_MAIN_MODES and (
                main_mode != PX4_MAIN_AUTO or sub_mode in PX4_AUTO_SUBS
            )
            if not known:
                return Answer(DENIED, f"Unsupported mode {main_mode}.{sub_mode}")
            to_mission = (main_mode, sub_mode) == (PX4_MAIN_AUTO, PX4_SUB_AUTO_MISSION)
            if to_mission and not mission_ready:
                return Answer(TEMPORARILY_REJECTED, "Mode change denied: no valid mission")
            self.main_mode, self.sub_mode = main_mode, sub_mode if main_mode == PX4_MAIN_AUTO else 0
            return Answer(ACCEPTED, takeoff=to_mission and self.armed and not flying)
        if main_mode not in AP_MODES:
            return Answer(FAILED, f"Flight mode change failed: unknown mode {main_mode}")
        if main_mode == AP_AUTO and not mission_ready:
            return Answer(FAILED, "Flight mode change failed: Auto: Missing Takeoff Cmd")
        self.main_mode = main_mode
        return Answer(ACCEPTED, takeoff=main_mode == AP_AUTO and self.armed and not flying)

    def arm(self, *, prearm_failure: str | None, mission_ready: bool, flying: bool) -> Answer:
        """COMPONENT_ARM_DISARM with param1 = 1."""
        if self.armed:
            return Answer(ACCEPTED)
        if self.is_px4:
            if prearm_failure is not None:
                return Answer(TEMPORARILY_REJECTED, f"Arming denied: {prearm_failure}")
            self.armed = True
            return Answer(ACCEPTED, takeoff=self.in_mission_mode and mission_ready and not flying)
        if prearm_failure is not None:
            return Answer(FAILED, f"PreArm: {prearm_failure}")
        if self.main_mode not in AP_ARMABLE:
            return Answer(FAILED, "Arm: Mode not armable")
        self.armed = True
        return Answer(ACCEPTED)

    def disarm(self, *, flying: bool, force: bool) -> Answer:
        """COMPONENT_ARM_DISARM with param1 = 0 (param2 = 21196 forces it in the air)."""
        if flying and not force:
            return Answer(FAILED, "Disarm: vehicle is flying")
        self.armed = False
        return Answer(ACCEPTED)

    def mission_start(
        self,
        first_seq: int,
        last_seq: int,
        *,
        total: int,
        mission_ready: bool,
        prearm_failure: str | None,
        flying: bool,
    ) -> Answer:
        """MAV_CMD_MISSION_START as each stack handles it (module docstring)."""
        if self.is_px4:
            if not mission_ready:
                return Answer(DENIED, "Mission start denied: no valid mission available")
            if not -1 <= first_seq < total:
                return Answer(DENIED, f"Mission start denied: item {first_seq} not in the mission")
            if not self.armed and prearm_failure is not None:
                return Answer(
                    TEMPORARILY_REJECTED, f"Mission start denied: arming denied: {prearm_failure}"
                )
            self.main_mode, self.sub_mode = PX4_MAIN_AUTO, PX4_SUB_AUTO_MISSION
            self.armed = True
            return Answer(ACCEPTED, takeoff=not flying)
        if first_seq != 0 or last_seq != 0:
            return Answer(DENIED, "Mission start: first/last item not supported")
        if not mission_ready:
            return Answer(FAILED, "Flight mode change failed: Auto: Missing Takeoff Cmd")
        self.main_mode = AP_AUTO
        return Answer(ACCEPTED, takeoff=self.armed and not flying)

    def landed(self) -> None:
        """Both stacks disarm on their own once landed (ArduCopter's and PX4's auto-disarm)."""
        self.armed = False
        if self.is_px4:
            self.main_mode, self.sub_mode = PX4_MAIN_AUTO, PX4_SUB_AUTO_LOITER
