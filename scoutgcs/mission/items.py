"""Mission values: MAVLink enums, the wire-exact :class:`MissionItem` and :class:`Mission`.

``MissionItem`` copies the MISSION_ITEM_INT fields exactly (x/y as int degE7), so formats and the
link share one type and a round trip is lossless. The semantic :class:`Waypoint` and the one
expansion from a planned local path to items, :func:`expand_mission`, live beside it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, fields, replace
from enum import IntEnum
from typing import cast

import numpy as np

from scoutgcs.config import (
    LOCAL_MAX_ABS_M,
    SPEED_TYPE_GROUND,
    THROTTLE_NO_CHANGE,
    TRIGGER_ONCE_NOW,
    MissionSettings,
)
from scoutgcs.errors import MissionFormatError, MissionLimitError
from scoutgcs.inputs import show_number
from scoutgcs.mission.geo import GeoOrigin, enu2geodetic
from scoutgcs.terrain_follow import TerrainFollowing, keep_terrain_limits
from scoutgcs.trajectory import FloatArray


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
    CONDITION_YAW = 115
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
    """The autopilot a mission is made for (MAV_AUTOPILOT values, as in .plan firmwareType)."""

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

# Commands whose x/y/z name a place. Others leave x/y at 0 or use them as raw values, and
# TAKEOFF/LAND at lat/lon 0,0 mean "here" (protocol D): neither is a point on a map.
LOCATED_COMMANDS = frozenset(
    {
        MavCmd.NAV_WAYPOINT,
        MavCmd.NAV_LOITER_UNLIM,
        MavCmd.NAV_LOITER_TURNS,
        MavCmd.NAV_LOITER_TIME,
        MavCmd.NAV_LAND,
        MavCmd.NAV_TAKEOFF,
        MavCmd.NAV_LOITER_TO_ALT,
        MavCmd.NAV_SPLINE_WAYPOINT,
        MavCmd.NAV_VTOL_TAKEOFF,
        MavCmd.NAV_VTOL_LAND,
        MavCmd.DO_LAND_START,
        MavCmd.DO_SET_ROI_LOCATION,
        MavCmd.DO_SET_ROI,
        MavCmd.NAV_FENCE_RETURN_POINT,
        MavCmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION,
        MavCmd.NAV_FENCE_POLYGON_VERTEX_EXCLUSION,
        MavCmd.NAV_FENCE_CIRCLE_INCLUSION,
        MavCmd.NAV_FENCE_CIRCLE_EXCLUSION,
        MavCmd.NAV_RALLY_POINT,
    }
)
FENCE_COMMANDS = frozenset(
    range(MavCmd.NAV_FENCE_RETURN_POINT, MavCmd.NAV_FENCE_CIRCLE_EXCLUSION + 1)
)
RALLY_COMMANDS = frozenset({MavCmd.NAV_RALLY_POINT})
ABSOLUTE_FRAMES = frozenset({MavFrame.GLOBAL, MavFrame.GLOBAL_INT})
TERRAIN_FRAMES = frozenset({MavFrame.GLOBAL_TERRAIN_ALT, MavFrame.GLOBAL_TERRAIN_ALT_INT})

DEG_E7 = 1e7
LAT_E7_MAX = 900_000_000
LON_E7_MAX = 1_800_000_000


def deg2e7(deg: float) -> int:
    """Degrees to MAVLink degE7, rounded to nearest (truncation would bias by up to 1.1 cm)."""
    return round(deg * DEG_E7)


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
    def located(self) -> bool:
        """A place on the map: a command that names one, in a global frame, not at 0,0 ("here")."""
        return (
            self.has_position
            and self.command in LOCATED_COMMANDS
            and not (self.x == 0 and self.y == 0)
        )

    @property
    def lat_deg(self) -> float:
        return e72deg(self.x)

    @property
    def lon_deg(self) -> float:
        return e72deg(self.y)

    @classmethod
    def from_wire(cls, msg: object, *, mission_type: int | None = None) -> MissionItem:
        """The item in anything that carries the MISSION_ITEM_INT field names: a pymavlink
        message, a MAVSDK ``MissionRaw.MissionItem``. ``mission_type`` stands in where the source
        has none (MAVLink 1)."""
        values = {name: getattr(msg, name) for name in WIRE_FIELDS if name != "mission_type"}
        fallback = MissionType.MISSION if mission_type is None else mission_type
        values["mission_type"] = getattr(msg, "mission_type", fallback)
        return cls(**values)

    def wire_fields(self) -> dict[str, int | float]:
        """The MISSION_ITEM_INT fields by name, ready for ``mission_raw.MissionItem(**...)``."""
        return {name: getattr(self, name) for name in WIRE_FIELDS}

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
        """Raise :class:`MissionFormatError` naming the item and field if a value cannot be sent.

        Every field is checked against its MISSION_ITEM_INT type (uint8/uint16/int32/float32), so
        an item that passes can always be encoded: a reader, ``export`` and ``upload`` refuse it up
        front instead of failing after MISSION_COUNT went out. NaN is MAVLink's "unset" for
        parameters and for a non-positional item's z; infinity is never valid.
        """
        label = f"{where}item {self.seq}"
        for name, (lo, hi, kind) in WIRE_INT_RANGES.items():
            whole = getattr(self, name)
            if isinstance(whole, bool) or not isinstance(whole, (int, np.integer)):
                raise MissionFormatError(
                    f"{label}: {name} {show_number(whole)} is not an integer ({kind})"
                )
            if not lo <= whole <= hi:
                raise MissionFormatError(
                    f"{label}: {name} {show_number(whole)} is outside {lo}..{hi} ({kind})"
                )
        if self.current not in (0, 1) or self.autocontinue not in (0, 1):
            raise MissionFormatError(f"{label}: current and autocontinue must be 0 or 1")
        for name in ("param1", "param2", "param3", "param4", "z"):
            raw = getattr(self, name)
            if isinstance(raw, bool) or not isinstance(raw, (int, float, np.floating)):
                raise MissionFormatError(f"{label}: {name} {show_number(raw)} is not a number")
            value = cast(float, raw)  # an int stays exact: float() of a 400-digit int overflows
            if not isinstance(raw, int) and math.isinf(value):
                raise MissionFormatError(
                    f"{label}: {name} is {value}; expected a finite number (or NaN for unset)"
                )
            if abs(value) >= FLOAT32_OVERFLOW:
                raise MissionFormatError(
                    f"{label}: {name} {show_number(value)} does not fit a float32 "
                    f"(|value| <= {FLOAT32_MAX:.7g})"
                )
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


FLOAT32_MAX = float(np.finfo(np.float32).max)
FLOAT32_OVERFLOW = FLOAT32_MAX + 2.0**103
"""Half a float32 ulp above the largest float32: from here on, rounding to float32 gives inf."""
INT32_MIN, INT32_MAX = -(2**31), 2**31 - 1
WIRE_INT_RANGES: dict[str, tuple[int, int, str]] = {
    "seq": (0, 65535, "uint16"),
    "frame": (0, 255, "uint8 MAV_FRAME"),
    "command": (0, 65535, "uint16 MAV_CMD"),
    "current": (0, 255, "uint8"),
    "autocontinue": (0, 255, "uint8"),
    "x": (INT32_MIN, INT32_MAX, "int32"),
    "y": (INT32_MIN, INT32_MAX, "int32"),
    "mission_type": (0, 255, "uint8 MAV_MISSION_TYPE"),
}
"""MISSION_ITEM_INT's integer fields: the range their wire type holds."""


WIRE_FIELDS: tuple[str, ...] = tuple(f.name for f in fields(MissionItem))
"""MISSION_ITEM_INT's fields, in message order (also MAVSDK's MissionRaw.MissionItem's)."""


def looks_like_home(item: MissionItem) -> bool:
    """A home line as ArduPilot, Mission Planner and MAVProxy write it: NAV_WAYPOINT (or Mission
    Planner's command 0) in an absolute frame. Anything else at seq 0 is a real item."""
    return item.command in (0, MavCmd.NAV_WAYPOINT) and item.frame in ABSOLUTE_FRAMES


def with_one_current(items: Sequence[MissionItem]) -> tuple[tuple[MissionItem, ...], str | None]:
    """``items`` with the current flag on seq 0 only, and a note when that changed anything.

    A file's flag is advisory (MAVProxy writes 0 everywhere, some writers mark two); QGC and
    Mission Planner set it on the first item when sending, and so do we.
    """
    flagged = [item.seq for item in items if item.current]
    fixed = tuple(replace(item, current=int(index == 0)) for index, item in enumerate(items))
    if not items or flagged == [items[0].seq]:
        return fixed, None
    found = "no item" if not flagged else f"items {flagged}"
    return fixed, f"{found} marked current; the first item is made current, as QGC does"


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
    check_item_count(len(items), kind, autopilot)


def check_item_count_any(count: int) -> None:
    """Refuse a list longer than any list of ArduPilot or PX4 can be, before parsing its items
    (for readers that learn the autopilot or the list only from the items themselves)."""
    most = max(
        ITEM_LIMITS[ap][kind]
        for ap in (Autopilot.ARDUPILOT, Autopilot.PX4)
        for kind in (MissionType.MISSION, MissionType.FENCE, MissionType.RALLY)
    )
    if count > most:
        raise MissionLimitError(
            f"{count} items exceed the largest list any autopilot here holds ({most})"
        )


def check_item_count(count: int, kind: MissionType, autopilot: Autopilot) -> None:
    """Refuse a list over the autopilot's item limit; readers call it before parsing items."""
    limit = ITEM_LIMITS[autopilot][kind]
    if count > limit:
        raise MissionLimitError(
            f"{kind.name.lower()}: {count} items exceed the {autopilot.name} limit of {limit}"
        )


@dataclass(frozen=True)
class Mission:
    """The three lists a vehicle stores, plus the planned home and the target autopilot.

    ``home_*`` is the planned home (AMSL altitude); on ArduPilot ``items[0]`` is its placeholder.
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
        # NaN means "no planned home"; anything else must be a place (writers put it in JSON).
        for name, value, limit in (
            ("home latitude", self.home_lat_deg, 90.0),
            ("home longitude", self.home_lon_deg, 180.0),
            ("home altitude", self.home_alt_amsl_m, LOCAL_MAX_ABS_M),
        ):
            if not (math.isnan(value) or abs(value) <= limit):
                raise MissionFormatError(f"mission {name} {value:g} is outside +-{limit:g}")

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


# --- Semantic waypoints and the expansion of a planned path -------------------------------------


def wire_float(value: float) -> float:
    """``value`` as MAVLink carries it (float32), so what we store is what a download returns."""
    return float(np.float32(value))


@dataclass(frozen=True)
class Waypoint:
    """A position the vehicle flies to, in the terms a person plans with.

    ``rel_alt_m`` is above home (the map's ground level), ``amsl_m`` above mean sea level,
    ``terrain_alt_m`` above the ground beneath (NaN: unknown, the map has no terrain);
    ``yaw_deg`` NaN means "unset: the autopilot's default heading behaviour".
    """

    lat_deg: float
    lon_deg: float
    rel_alt_m: float
    amsl_m: float
    acceptance_radius_m: float = 0.0
    hold_s: float = 0.0
    yaw_deg: float = math.nan
    terrain_alt_m: float = math.nan

    def alt_m(self, frame: MavFrame) -> float:
        """The altitude in ``frame`` (relative, terrain or AMSL)."""
        relative = frame in (MavFrame.GLOBAL_RELATIVE_ALT, MavFrame.GLOBAL_RELATIVE_ALT_INT)
        if frame in (MavFrame.GLOBAL_TERRAIN_ALT, MavFrame.GLOBAL_TERRAIN_ALT_INT):
            return self.terrain_alt_m
        return self.rel_alt_m if relative else self.amsl_m


def _yaw_param(yaw_deg: float, autopilot: Autopilot) -> float:
    # ArduPilot rejects NaN on some builds (protocol A9): send 0 there, NaN only on PX4.
    if math.isnan(yaw_deg):
        return 0.0 if autopilot == Autopilot.ARDUPILOT else math.nan
    return wire_float(yaw_deg)


def _positional(
    seq: int,
    command: MavCmd,
    wp: Waypoint,
    frame: MavFrame,
    autopilot: Autopilot,
    params: tuple[float, float, float] = (0.0, 0.0, 0.0),
    alt_m: float | None = None,
) -> MissionItem:
    return MissionItem(
        seq=seq,
        frame=frame,
        command=command,
        current=1 if seq == 0 else 0,
        param1=wire_float(params[0]),
        param2=wire_float(params[1]),
        param3=wire_float(params[2]),
        param4=_yaw_param(wp.yaw_deg, autopilot),
        x=deg2e7(wp.lat_deg),
        y=deg2e7(wp.lon_deg),
        z=wire_float(wp.alt_m(frame) if alt_m is None else alt_m),
    )


def _command(seq: int, command: MavCmd, params: tuple[float, float, float, float]) -> MissionItem:
    return MissionItem(
        seq=seq,
        frame=MavFrame.MISSION,
        command=command,
        current=1 if seq == 0 else 0,
        param1=wire_float(params[0]),
        param2=wire_float(params[1]),
        param3=wire_float(params[2]),
        param4=wire_float(params[3]),
    )


def autopilot_from_name(name: str) -> Autopilot:
    """``"ardupilot"`` / ``"px4"`` (settings and command line) to :class:`Autopilot`."""
    from scoutgcs.errors import ConfigError

    try:
        return {"ardupilot": Autopilot.ARDUPILOT, "px4": Autopilot.PX4}[name.lower()]
    except KeyError:
        raise ConfigError(f"autopilot {name!r} is not one of ardupilot, px4") from None


def _path_array(path_enu: object, ground_m: FloatArray | None = None) -> FloatArray:
    """The (N, 3) local path, from an array or anything with ``points_m`` (a Path3D)."""
    from scoutgcs.errors import InputError

    raw = getattr(path_enu, "points_m", path_enu)
    pts = np.asarray(raw, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) < 1:
        raise InputError(f"path: expected an (N, 3) array of local ENU metres, got {pts.shape}")
    bad = np.flatnonzero(~np.all(np.isfinite(pts), axis=1))
    if bad.size:
        raise InputError(f"path waypoint {bad[0]}: coordinates must be finite, got {pts[bad[0]]}")
    floor = np.zeros(len(pts)) if ground_m is None else np.asarray(ground_m, dtype=np.float64)
    if floor.shape != (len(pts),):
        raise InputError(f"path: {len(floor)} ground heights for {len(pts)} waypoints")
    below = np.flatnonzero(pts[:, 2] < floor)
    if below.size:
        raise InputError(
            f"path waypoint {below[0]}: z {pts[below[0], 2]} m is below the ground "
            f"{floor[below[0]]:g} m beneath it"
        )
    return pts


def waypoints_from_enu(
    path_enu: FloatArray,
    origin: GeoOrigin,
    settings: MissionSettings,
    ground_m: FloatArray | None = None,
) -> tuple[Waypoint, ...]:
    """One :class:`Waypoint` per path vertex, converted in one vectorised call.

    Local z is up from the origin's altitude, so ``amsl_m`` is the origin altitude plus local z
    (the tangent plane's curvature drop is not an altitude above ground). ``ground_m`` (local z
    of the ground under each vertex, over terrain) gives the height above the terrain.
    """
    pts = _path_array(path_enu, ground_m)
    above = pts[:, 2] - (np.zeros(len(pts)) if ground_m is None else np.asarray(ground_m))
    known = ground_m is not None
    lat, lon, _ = enu2geodetic(pts, origin)
    lat_a, lon_a = np.atleast_1d(lat), np.atleast_1d(lon)
    return tuple(
        Waypoint(
            lat_deg=float(lat_a[i]),
            lon_deg=float(lon_a[i]),
            rel_alt_m=float(pts[i, 2]),
            amsl_m=origin.alt_amsl_m + float(pts[i, 2]),
            acceptance_radius_m=settings.acceptance_radius_m,
            hold_s=settings.hold_s,
            terrain_alt_m=float(above[i]) if known else math.nan,
        )
        for i in range(len(pts))
    )


def camera_trigger_distance_m(settings: MissionSettings, height_m: float) -> float:
    """Trigger spacing: the given distance, or footprint x (1 - overlap) at ``height_m``.

    The footprint is ``2 h tan(hfov / 2)`` along the flight direction.
    """
    if settings.trigger_distance_m is not None:
        return settings.trigger_distance_m
    footprint_m = 2.0 * height_m * math.tan(math.radians(settings.camera_hfov_deg) / 2.0)
    return footprint_m * (1.0 - settings.overlap)


_ALT_FRAMES = {
    "relative": MavFrame.GLOBAL_RELATIVE_ALT,
    "amsl": MavFrame.GLOBAL,
    "terrain": MavFrame.GLOBAL_TERRAIN_ALT,
}
"""The mission frame of each ``MissionSettings.alt_frame``."""


def expand_mission(
    path_enu: FloatArray,
    origin: GeoOrigin,
    settings: MissionSettings,
    *,
    fence: Sequence[MissionItem] = (),
    rally: Sequence[MissionItem] = (),
    ground_m: FloatArray | None = None,
    terrain: TerrainFollowing | None = None,
) -> Mission:
    """The mission that flies ``path_enu`` ((N, 3) local ENU metres, start first) from ``origin``.

    Items: [ArduPilot: home placeholder] -> NAV_TAKEOFF to the first altitude -> DO_CHANGE_SPEED ->
    [DO_SET_CAM_TRIGG_DIST d] -> NAV_WAYPOINT per later vertex -> [DO_SET_CAM_TRIGG_DIST 0] ->
    NAV_LAND at the target or NAV_RETURN_TO_LAUNCH. Home is the first vertex at ground level.
    Both trigger items have param3 = 1, as QGroundControl writes them: the camera also takes one
    picture right there, so the first and the last point of the flight are photographed.
    ``fence`` and ``rally`` (built by :mod:`scoutgcs.mission.fence`) are carried as they are.
    ``ground_m`` (local z of the ground under each vertex) is needed by the terrain frame, whose
    altitudes are above the ground beneath; it also lets a path dip below home's altitude.
    In the terrain frame, ``terrain`` (the ground the autopilot follows and the limits) adds the
    intermediate items that keep the climb limit and the floor between two items, where the
    autopilot follows the ground (:mod:`scoutgcs.terrain_follow`), or refuses naming the leg;
    the items' heights are then above that terrain. Parameters and altitudes are stored at
    float32, as MAVLink carries them.
    """
    from scoutgcs.errors import InputError

    pts = _path_array(path_enu, ground_m)
    autopilot = autopilot_from_name(settings.autopilot)
    frame = _ALT_FRAMES[settings.alt_frame]
    if frame == MavFrame.GLOBAL_TERRAIN_ALT and ground_m is None and terrain is None:
        raise InputError(
            "--alt-frame terrain needs the ground beneath each waypoint: plan over a terrain map"
        )
    if frame == MavFrame.GLOBAL_TERRAIN_ALT and terrain is not None:
        pts = keep_terrain_limits(pts, terrain)
        ground_m = terrain.terrain_at_m(pts[:, :2])
    wps = waypoints_from_enu(pts, origin, settings, ground_m)
    ground0_m = 0.0 if ground_m is None else float(np.asarray(ground_m)[0])
    home_lat_deg = e72deg(deg2e7(wps[0].lat_deg))
    home_lon_deg = e72deg(deg2e7(wps[0].lon_deg))
    home_amsl_m = wire_float(origin.alt_amsl_m)
    lift_m = pts[:, 2] - (0.0 if ground_m is None else np.asarray(ground_m, dtype=np.float64))
    airborne = np.flatnonzero(lift_m > 0)
    if airborne.size == 0:
        raise InputError("path: every waypoint is at ground level; nothing to take off to")
    takeoff_alt_rel_m = float(pts[airborne[0], 2])

    items: list[MissionItem] = []

    def seq() -> int:
        return len(items)

    if autopilot == Autopilot.ARDUPILOT:
        items.append(
            MissionItem(
                seq=0,
                frame=MavFrame.GLOBAL,
                command=MavCmd.NAV_WAYPOINT,
                current=1,
                x=deg2e7(home_lat_deg),
                y=deg2e7(home_lon_deg),
                z=home_amsl_m,
            )
        )
    start = wps[0]
    takeoff = Waypoint(
        start.lat_deg,
        start.lon_deg,
        rel_alt_m=takeoff_alt_rel_m,
        amsl_m=origin.alt_amsl_m + takeoff_alt_rel_m,
        terrain_alt_m=takeoff_alt_rel_m - ground0_m,
    )
    items.append(_positional(seq(), MavCmd.NAV_TAKEOFF, takeoff, frame, autopilot))
    items.append(
        _command(
            seq(),
            MavCmd.DO_CHANGE_SPEED,
            (SPEED_TYPE_GROUND, settings.speed_m_s, THROTTLE_NO_CHANGE, 0.0),
        )
    )
    if settings.camera:
        height_m = settings.scout_height_m or float(lift_m[airborne].min())
        distance_m = camera_trigger_distance_m(settings, height_m)
        trigger = (distance_m, 0.0, TRIGGER_ONCE_NOW, 0.0)
        items.append(_command(seq(), MavCmd.DO_SET_CAM_TRIGG_DIST, trigger))
    for wp in wps[1:]:
        items.append(
            _positional(
                seq(),
                MavCmd.NAV_WAYPOINT,
                wp,
                frame,
                autopilot,
                params=(wp.hold_s, wp.acceptance_radius_m, 0.0),
            )
        )
    if settings.camera:
        items.append(
            _command(seq(), MavCmd.DO_SET_CAM_TRIGG_DIST, (0.0, 0.0, TRIGGER_ONCE_NOW, 0.0))
        )
    if settings.end == "land":
        target = wps[-1]
        land_m = {
            MavFrame.GLOBAL_RELATIVE_ALT: 0.0,
            MavFrame.GLOBAL_TERRAIN_ALT: 0.0,
        }.get(frame, origin.alt_amsl_m + float(pts[-1, 2] - lift_m[-1]))
        items.append(_positional(seq(), MavCmd.NAV_LAND, target, frame, autopilot, alt_m=land_m))
    else:
        items.append(_command(seq(), MavCmd.NAV_RETURN_TO_LAUNCH, (0.0, 0.0, 0.0, 0.0)))
    return Mission(
        items=tuple(items),
        fence=tuple(fence),
        rally=tuple(rally),
        home_lat_deg=home_lat_deg,
        home_lon_deg=home_lon_deg,
        home_alt_amsl_m=home_amsl_m,
        autopilot=autopilot,
    )
