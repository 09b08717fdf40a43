"""A small parameter table for the fake autopilot: what a ground station reads on connecting.

QGroundControl loads every parameter before it shows a vehicle as ready, and MAVSDK and Mission
Planner read a few by name. The table holds the parameters that shape a mission flight (speeds,
take-off, landing, terrain), with each stack's names and default values, so a ground station that
reads them gets the numbers the real stack would give.
"""

from __future__ import annotations

from dataclasses import dataclass

AP_DEFAULTS: tuple[tuple[str, float], ...] = (
    ("SYSID_THISMAV", 1.0),
    ("FRAME_CLASS", 1.0),
    ("WPNAV_SPEED", 1000.0),
    ("WPNAV_SPEED_UP", 250.0),
    ("WPNAV_SPEED_DN", 150.0),
    ("WPNAV_ACCEL", 250.0),
    ("WPNAV_RADIUS", 200.0),
    ("LAND_SPEED", 50.0),
    ("LAND_ALT_LOW", 1000.0),
    ("RTL_ALT", 1500.0),
    ("AUTO_OPTIONS", 0.0),
    ("TERRAIN_ENABLE", 1.0),
    ("TERRAIN_SPACING", 100.0),
    ("FENCE_ENABLE", 0.0),
    ("ARMING_CHECK", 1.0),
)
PX4_DEFAULTS: tuple[tuple[str, float], ...] = (
    ("MAV_SYS_ID", 1.0),
    ("MAV_TYPE", 2.0),
    ("MPC_XY_CRUISE", 5.0),
    ("MPC_Z_V_AUTO_UP", 3.0),
    ("MPC_Z_V_AUTO_DN", 1.5),
    ("MPC_LAND_SPEED", 0.7),
    ("MIS_TAKEOFF_ALT", 2.5),
    ("NAV_ACC_RAD", 2.0),
    ("RTL_RETURN_ALT", 60.0),
    ("COM_DISARM_LAND", 2.0),
    ("GF_ACTION", 1.0),
)
SYSID_NAMES = {"SYSID_THISMAV", "MAV_SYS_ID"}


@dataclass
class FakeParams:
    """Parameters by index, in a fixed order (PARAM_VALUE carries index and count)."""

    names: list[str]
    values: list[float]

    @classmethod
    def defaults(cls, flavor: str, sysid: int) -> FakeParams:
        table = PX4_DEFAULTS if flavor == "px4" else AP_DEFAULTS
        names = [name for name, _ in table]
        values = [float(sysid) if name in SYSID_NAMES else value for name, value in table]
        return cls(names, values)

    def __len__(self) -> int:
        return len(self.names)

    def at(self, index: int) -> tuple[str, float]:
        return self.names[index], self.values[index]

    def index_of(self, name: str) -> int:
        """The parameter's index, or -1 when the stack has no such parameter."""
        try:
            return self.names.index(name)
        except ValueError:
            return -1

    def value(self, name: str) -> float:
        return self.values[self.names.index(name)]

    def set(self, name: str, value: float) -> int:
        """Set a known parameter; returns its index, or -1 (unknown names are ignored)."""
        index = self.index_of(name)
        if index >= 0:
            self.values[index] = float(value)
        return index
