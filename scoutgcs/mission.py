"""Mission values: MAVLink enums, the wire-exact :class:`MissionItem` and the :class:`Mission` container.

``MissionItem`` copies the MISSION_ITEM_INT fields exactly (x/y as int degE7), so formats and the link
share one type and a round trip is lossless. The semantic waypoint model and the expansion from a
planned path live beside it (see :func:`expand_mission`, added with the missions stage).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import IntEnum

from scoutgcs.errors import MissionLimitError, MissionFormatError


class MavCmd(IntEnum):
    """The MAV_CMD values scoutgcs writes or reads (common.xml)."""

    NAV_WAYPOINT = 16
    NAV_LOITER_UNLIM = 17
    NAV_LOITER_TURNS = 18
    NAV_LOITER_TIME = 19
    NAV_RETURN_TO_LAUNCH = 20
    NAV_LAND = 21
    NAV_TAKEOFF = 22
    NAV_LOITER_TO_ALT = 31
    NAV_SPLINE_WAYPOINT = 82
    NAV_VTOL_TAKEOFF = 84
    NAV_VTOL_LAND = 85
    DO_JUMP = 177
    DO_CHANGE_SPEED = 178
    DO_LAND_START = 189
    DO_SET_ROI_LOCATION = 195
    DO_SET_ROI_NONE = 197
    DO_SET_ROI = 201
    DO_MOUNT_CONTROL = 205
    DO_SET_CAM_TRIGG_DIST = 206
    DO_SET_CAM_TRIGG_INTERVAL = 214
    DO_GIMBAL_MANAGER_PITCHYAW = 1000
    IMAGE_START_CAPTURE = 2000
    IMAGE_STOP_CAPTURE = 2001
    NAV_FENCE_RETURN_POINT = 5000
    NAV_FENCE_POLYGON_VERTEX_INCLUSION = 5001
    NAV_FENCE_POLYGON_VERTEX_EXCLUSION = 5002
    NAV_FENCE_CIRCLE_INCLUSION = 5003
    NAV_FENCE_CIRCLE_EXCLUSION = 5004
    NAV_RALLY_POINT = 5100


class MavFrame(IntEnum):
    """MAV_FRAME values used in mission items."""

    GLOBAL = 0
    MISSION = 2
    GLOBAL_RELATIVE_ALT = 3
    GLOBAL_INT = 5
    GLOBAL_RELATIVE_ALT_INT = 6
    GLOBAL_TERRAIN_ALT = 10
    GLOBAL_TERRAIN_ALT_INT = 11


class MissionType(IntEnum):
    """MAV_MISSION_TYPE: which of the vehicle's three lists a transfer addresses."""

    MISSION = 0
    FENCE = 1
    RALLY = 2
    ALL = 255


class Autopilot(IntEnum):
    """The autopilot flavour a mission is made for (MAV_AUTOPILOT values, as in .plan firmwareType)."""

    GENERIC = 0
    ARDUPILOT = 3
    PX4 = 12


# Frames whose x/y are latitude/longitude in degE7 (everything but MAV_FRAME_MISSION).
GLOBAL_FRAMES = frozenset(
    {
        MavFrame.GLOBAL,
        MavFrame.GLOBAL_RELATIVE_ALT,
        MavFrame.GLOBAL_INT,
        MavFrame.GLOBAL_RELATIVE_ALT_INT,
        MavFrame.GLOBAL_TERRAIN_ALT,
        MavFrame.GLOBAL_TERRAIN_ALT_INT,
    }
)

DEG_E7 = 1e7
LAT_E7_MAX = 900_000_000
LON_E7_MAX = 1_800_000_000


def deg2e7(deg: float) -> int:
    """Degrees to MAVLink degE7, rounded to nearest (never truncated: truncation biases up to 1.1 cm)."""
    return int(round(deg * DEG_E7))


def e72deg(value_e7: int) -> float:
    """MAVLink degE7 to degrees."""
    return value_e7 / DEG_E7


def _same_float(a: float, b: float) -> bool:
    return (math.isnan(a) and math.isnan(b)) or a == b


@dataclass(frozen=True, eq=False)
class MissionItem:
    """One MISSION_ITEM_INT, field for field. ``x``/``y`` are degE7 in global frames, raw otherwise.

    Equality treats NaN parameters as equal to NaN (NaN means "unset" in MAVLink).
    """

    seq: int
    frame: int
    command: int
    current: int = 0
    autocontinue: int = 1
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    x: int = 0
    y: int = 0
    z: float = 0.0
    mission_type: int = MissionType.MISSION

    @property
    def params(self) -> tuple[float, float, float, float]:
        return (self.param1, self.param2, self.param3, self.param4)

    @property
    def has_position(self) -> bool:
        return self.frame in GLOBAL_FRAMES

    @property
    def lat_deg(self) -> float:
        return e72deg(self.x)

    @property
    def lon_deg(self) -> float:
        return e72deg(self.y)

    def _key(self) -> tuple[object, ...]:
        return (
            self.seq,
            self.frame,
            self.command,
            self.current,
            self.autocontinue,
            self.x,
            self.y,
            self.mission_type,
        )

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, MissionItem):
            return NotImplemented
        return self._key() == other._key() and all(
            _same_float(a, b)
            for a, b in zip((*self.params, self.z), (*other.params, other.z), strict=True)
        )

    def __hash__(self) -> int:
        return hash(self._key())

    def validate(self, where: str = "") -> None:
        """Raise :class:`MissionFormatError` naming the item if a field is out of MAVLink's range."""
        label = f"{where}item {self.seq}"
        if self.seq < 0:
            raise MissionFormatError(f"{label}: seq must be >= 0")
        if self.current not in (0, 1) or self.autocontinue not in (0, 1):
            raise MissionFormatError(f"{label}: current and autocontinue must be 0 or 1")
        if not 0 <= self.command <= 65535:
            raise MissionFormatError(f"{label}: command {self.command} is not a MAV_CMD (0..65535)")
        if self.has_position:
            if not -LAT_E7_MAX <= self.x <= LAT_E7_MAX:
                raise MissionFormatError(
                    f"{label}: latitude {self.x / DEG_E7:.7f} deg is outside -90..90"
                )
            if not -LON_E7_MAX <= self.y <= LON_E7_MAX:
                raise MissionFormatError(
                    f"{label}: longitude {self.y / DEG_E7:.7f} deg is outside -180..180"
                )
            if not math.isfinite(self.z):
                raise MissionFormatError(f"{label}: altitude must be a finite number, got {self.z}")
        else:
            if not (-(2**31) <= self.x < 2**31 and -(2**31) <= self.y < 2**31):
                raise MissionFormatError(f"{label}: x/y do not fit int32")
        for i, p in enumerate(self.params, start=1):
            if math.isinf(p):
                raise MissionFormatError(f"{label}: param{i} is infinite")


# Per-autopilot item limits (mission, fence, rally). ArduPilot's is storage based; we use the
# common 16 KB FRAM figure so that a mission which fits here fits on nearly every board.
ITEM_LIMITS: dict[Autopilot, dict[MissionType, int]] = {
    Autopilot.PX4: {MissionType.MISSION: 500, MissionType.FENCE: 64, MissionType.RALLY: 32},
    Autopilot.ARDUPILOT: {MissionType.MISSION: 700, MissionType.FENCE: 255, MissionType.RALLY: 100},
    Autopilot.GENERIC: {
        MissionType.MISSION: 65535,
        MissionType.FENCE: 65535,
        MissionType.RALLY: 65535,
    },
}


def _check_list(items: tuple[MissionItem, ...], kind: MissionType, autopilot: Autopilot) -> None:
    name = kind.name.lower()
    for index, item in enumerate(items):
        if item.seq != index:
            raise MissionFormatError(
                f"{name} item {index}: seq is {item.seq}, expected {index} (contiguous from 0)"
            )
        if item.mission_type != kind:
            raise MissionFormatError(
                f"{name} item {index}: mission_type is {item.mission_type}, expected {int(kind)}"
            )
        item.validate(where=f"{name} ")
    if kind == MissionType.MISSION and items:
        currents = [i.seq for i in items if i.current]
        if len(currents) > 1:
            raise MissionFormatError(
                f"mission: items {currents} are all marked current; exactly one may be"
            )
    limit = ITEM_LIMITS[autopilot][kind]
    if len(items) > limit:
        raise MissionLimitError(
            f"{name}: {len(items)} items exceed the {autopilot.name} limit of {limit}"
        )


@dataclass(frozen=True)
class Mission:
    """The three lists a vehicle stores, plus the planned home and the target autopilot.

    ``home_*`` is the planned home (AMSL altitude). On ArduPilot, ``items[0]`` is the home placeholder.
    Validated on construction: contiguous seq, at most one current item, per-autopilot limits.
    """

    items: tuple[MissionItem, ...] = ()
    fence: tuple[MissionItem, ...] = ()
    rally: tuple[MissionItem, ...] = ()
    home_lat_deg: float = math.nan
    home_lon_deg: float = math.nan
    home_alt_amsl_m: float = math.nan
    autopilot: Autopilot = Autopilot.ARDUPILOT
    extras: dict[str, object] = field(default_factory=dict, compare=False, hash=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "items", tuple(self.items))
        object.__setattr__(self, "fence", tuple(self.fence))
        object.__setattr__(self, "rally", tuple(self.rally))
        object.__setattr__(self, "autopilot", Autopilot(self.autopilot))
        _check_list(self.items, MissionType.MISSION, self.autopilot)
        _check_list(self.fence, MissionType.FENCE, self.autopilot)
        _check_list(self.rally, MissionType.RALLY, self.autopilot)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Mission):
            return NotImplemented
        return (
            self.items == other.items
            and self.fence == other.fence
            and self.rally == other.rally
            and self.autopilot == other.autopilot
            and all(_same_float(a, b) for a, b in zip(self._home(), other._home(), strict=True))
        )

    __hash__ = None  # type: ignore[assignment]

    def _home(self) -> tuple[float, float, float]:
        return (self.home_lat_deg, self.home_lon_deg, self.home_alt_amsl_m)

    @property
    def has_home(self) -> bool:
        return not any(math.isnan(v) for v in self._home())

    def items_of(self, kind: MissionType) -> tuple[MissionItem, ...]:
        """The list a transfer of ``kind`` carries."""
        return {
            MissionType.MISSION: self.items,
            MissionType.FENCE: self.fence,
            MissionType.RALLY: self.rally,
        }[MissionType(kind)]
