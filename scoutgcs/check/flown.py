"""A mission file's items as the autopilot flies them: the densely sampled 3D line from the
take-off at home to the landing (or the return to launch).

Each item's altitude is read in its own frame: above home (``GLOBAL_RELATIVE_ALT[_INT]``: home
AMSL + z), AMSL (``GLOBAL[_INT]``), or above the terrain (``GLOBAL_TERRAIN_ALT[_INT]``), where the
autopilot follows the ground along the leg: the height above the ground beneath is interpolated
between the leg's ends. Between other waypoints the altitude is linear. A take-off climbs
vertically at home, a landing flies to its point at the current altitude and descends, a return
to launch climbs to the autopilot's least return altitude, flies home and lands. DO_JUMP loops are
flown once (said as a note). Speeds follow DO_CHANGE_SPEED; holds (waypoint hold times, timed
loiters) are kept for the flight time.

Built in two steps: :func:`route` reads the items into moves (pure, no map), and :func:`fly`
samples the moves against a :class:`~scoutgcs.check.surface.Surface` and settles the altitudes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum
from typing import Any

import numpy as np
from numpy.typing import NDArray

from scoutgcs.check.surface import Surface, SurfaceSamples
from scoutgcs.config import (
    CHECK_HOME_GROUND_TOL_M,
    CHECK_MAX_SAMPLE_SPACING_M,
    CHECK_RTL_ALT_ARDUPILOT_M,
    CHECK_RTL_ALT_PX4_M,
    CHECK_SAMPLE_SPACING_CELLS,
    CHECK_TOUCHDOWN_CLEARANCE_M,
)
from scoutgcs.mission.geo import GeoOrigin, enu2geodetic, geodetic2enu
from scoutgcs.mission.items import (
    ABSOLUTE_FRAMES,
    TERRAIN_FRAMES,
    Autopilot,
    MavCmd,
    MavFrame,
    Mission,
    MissionItem,
)
from scoutgcs.trajectory import FloatArray

RELATIVE_FRAMES = frozenset({MavFrame.GLOBAL_RELATIVE_ALT, MavFrame.GLOBAL_RELATIVE_ALT_INT})

_TAKEOFFS = frozenset({MavCmd.NAV_TAKEOFF, MavCmd.NAV_VTOL_TAKEOFF})
_LANDINGS = frozenset({MavCmd.NAV_LAND, MavCmd.NAV_VTOL_LAND})
_GOTOS = frozenset(
    {
        MavCmd.NAV_WAYPOINT,
        MavCmd.NAV_SPLINE_WAYPOINT,
        MavCmd.NAV_LOITER_TIME,
        MavCmd.NAV_LOITER_TURNS,
        MavCmd.NAV_LOITER_TO_ALT,
        MavCmd.NAV_LOITER_UNLIM,
    }
)


class AltFrame(Enum):
    """How an item's z is read."""

    RELATIVE = "relative"
    AMSL = "amsl"
    TERRAIN = "terrain"


def alt_frame_of(frame: int) -> AltFrame | None:
    """The altitude frame of a MAV_FRAME, None for frames without a place (MAV_FRAME_MISSION)."""
    if frame in RELATIVE_FRAMES:
        return AltFrame.RELATIVE
    if frame in ABSOLUTE_FRAMES:
        return AltFrame.AMSL
    if frame in TERRAIN_FRAMES:
        return AltFrame.TERRAIN
    return None


@dataclass(frozen=True)
class Altitude:
    """A target altitude: ``z`` metres in ``frame``; None frame keeps the current altitude."""

    frame: AltFrame | None
    z_m: float = 0.0


KEEP = Altitude(None)


class MoveKind(Enum):
    VERTICAL = "vertical"
    """Climb or descend at the current position (take-off, altitude change, RTL climb)."""
    GOTO = "goto"
    """Fly a straight leg to a position."""
    TOUCHDOWN = "touchdown"
    """Descend to the surface beneath and stop (landing)."""
    RTL_CLIMB = "rtl_climb"
    """Climb to the least return altitude, if below it."""


@dataclass(frozen=True)
class Move:
    kind: MoveKind
    item: int
    """The item (seq) this move flies."""
    xy_m: tuple[float, float] | None = None
    """GOTO: the position, local ENU at home."""
    altitude: Altitude = KEEP
    hold_s: float = 0.0
    """Time spent at the end of the move (a hold, a timed loiter)."""
    speed_m_s: float | None = None
    """Horizontal speed from this move on (DO_CHANGE_SPEED before it), None: unchanged."""


@dataclass(frozen=True)
class Home:
    """Where the flight starts: the file's home (or the first waypoint without one)."""

    lat_deg: float
    lon_deg: float
    file_amsl_m: float
    """The home altitude the file states (NaN: it states none)."""
    source: str


@dataclass(frozen=True)
class Route:
    """The moves of one mission, in the local ENU frame at home."""

    home: Home
    frame: GeoOrigin
    moves: tuple[Move, ...]
    notes: tuple[str, ...] = ()
    ends_landed: bool = True
    autopilot: Autopilot = Autopilot.ARDUPILOT

    @property
    def flies(self) -> bool:
        return bool(self.moves)


def mission_home(mission: Mission) -> Home | None:
    """The mission's home: its planned home, else the first item with a place (None: none)."""
    if mission.has_home:
        return Home(mission.home_lat_deg, mission.home_lon_deg, mission.home_alt_amsl_m, "home")
    for item in _flight_items(mission):
        if item.located:
            return Home(item.lat_deg, item.lon_deg, math.nan, f"item {item.seq}")
    return None


def _flight_items(mission: Mission) -> tuple[MissionItem, ...]:
    """The items flown: on ArduPilot item 0 is the home placeholder, not flown."""
    if mission.autopilot == Autopilot.ARDUPILOT and mission.items:
        return mission.items[1:]
    return mission.items


def rtl_alt_m(autopilot: Autopilot) -> float:
    return CHECK_RTL_ALT_PX4_M if autopilot == Autopilot.PX4 else CHECK_RTL_ALT_ARDUPILOT_M


def route(mission: Mission) -> Route | None:
    """The moves the autopilot makes for ``mission`` (None when nothing in it has a place)."""
    home = mission_home(mission)
    if home is None:
        return None
    frame = GeoOrigin(home.lat_deg, home.lon_deg, 0.0)
    moves: list[Move] = []
    notes: list[str] = []
    speed: float | None = None
    airborne = False
    ended = False
    for item in _flight_items(mission):
        if ended:
            break
        command = item.command
        if command == MavCmd.DO_CHANGE_SPEED:
            if item.param2 > 0 and math.isfinite(item.param2):
                speed = float(item.param2)
            continue
        if command == MavCmd.DO_JUMP:
            notes.append(f"item {item.seq}: DO_JUMP is not followed (each item is flown once)")
            continue
        alt_frame = alt_frame_of(item.frame)
        altitude = KEEP if alt_frame is None else Altitude(alt_frame, float(item.z))
        xy = _local_xy(item, frame) if item.located else None
        if command in _TAKEOFFS:
            moves.append(Move(MoveKind.VERTICAL, item.seq, altitude=altitude, speed_m_s=speed))
            speed, airborne = None, True
        elif command in _GOTOS:
            if not airborne:
                notes.append(
                    f"item {item.seq}: no take-off item before it; taken as a vertical climb at "
                    "home to its altitude"
                )
                moves.append(Move(MoveKind.VERTICAL, item.seq, altitude=altitude))
                airborne = True
            moves.append(
                Move(
                    MoveKind.GOTO if xy is not None else MoveKind.VERTICAL,
                    item.seq,
                    xy_m=xy,
                    altitude=altitude,
                    hold_s=_hold_s(item),
                    speed_m_s=speed,
                )
            )
            speed = None
            if command == MavCmd.NAV_LOITER_UNLIM:
                notes.append(f"item {item.seq}: loiters without end; the rest is not flown")
                ended = True
        elif command in _LANDINGS or (command == MavCmd.NAV_RETURN_TO_LAUNCH and not airborne):
            if not airborne:
                notes.append(f"item {item.seq}: lands before any take-off; nothing is flown")
                break
            if xy is not None:
                moves.append(Move(MoveKind.GOTO, item.seq, xy_m=xy, speed_m_s=speed))
            moves.append(Move(MoveKind.TOUCHDOWN, item.seq))
            ended = True
        elif command == MavCmd.NAV_RETURN_TO_LAUNCH:
            moves.append(Move(MoveKind.RTL_CLIMB, item.seq, speed_m_s=speed))
            moves.append(Move(MoveKind.GOTO, item.seq, xy_m=(0.0, 0.0)))
            moves.append(Move(MoveKind.TOUCHDOWN, item.seq))
            ended = True
    return Route(
        home=home,
        frame=frame,
        moves=tuple(moves),
        notes=tuple(notes),
        ends_landed=ended and bool(moves) and moves[-1].kind is MoveKind.TOUCHDOWN,
        autopilot=mission.autopilot,
    )


def _local_xy(item: MissionItem, frame: GeoOrigin) -> tuple[float, float]:
    enu = geodetic2enu(item.lat_deg, item.lon_deg, frame.alt_amsl_m, frame)
    return (float(enu[0]), float(enu[1]))


def _hold_s(item: MissionItem) -> float:
    """Seconds the vehicle stays at the item: a waypoint's hold, a timed loiter (loiter turns
    are not timed: their radius and speed are the autopilot's parameters, not the file's)."""
    if item.command in (MavCmd.NAV_WAYPOINT, MavCmd.NAV_LOITER_TIME):
        value = item.param1
        return float(value) if math.isfinite(value) and value > 0 else 0.0
    return 0.0


# --- Flying the moves over a surface ----------------------------------------------------------


@dataclass(frozen=True)
class FlownLine:
    """The flown line, sampled densely: per sample its position, altitude and item.

    Samples of vertical moves stand for the whole climb or descent at their position, at its
    lowest altitude (``vertical``); the others are the straight legs (``cruise``).
    ``path_m`` is the line for the flight-time model: (M, 3) local x, y and AMSL z from the top
    of the take-off to the start of the final descent, with ``path_speed_m_s`` per leg and
    ``path_hold_s`` per point; ``sample_point`` maps each sample to its point on the path.
    """

    route: Route
    home_amsl_m: float
    """Home as flown: the file's home where it agrees with the ground or the roof beneath, else
    the ground (the vehicle stands on it)."""
    home_ground_amsl_m: float
    """The ground (DTM) beneath home (NaN: the map does not know it)."""
    home_surface_amsl_m: float
    """The surface (ground or roof) at home (NaN: unknown)."""
    xy_m: FloatArray
    lat_deg: FloatArray
    lon_deg: FloatArray
    alt_amsl_m: FloatArray
    item: NDArray[np.int64]
    vertical: NDArray[np.bool_]
    terrain_leg: NDArray[np.bool_]
    """The sample lies on a leg the autopilot flies terrain-following."""
    move: NDArray[np.int64]
    samples: SurfaceSamples
    path_m: FloatArray
    path_speed_m_s: FloatArray
    path_hold_s: FloatArray
    path_item: NDArray[np.int64]
    """The item each path point belongs to (the leg ending there flies toward it)."""
    path_terrain: NDArray[np.bool_]
    """The leg ending at each path point is flown terrain-following."""
    sample_point: NDArray[np.int64]
    sample_frac: FloatArray
    """Each sample lies ``sample_frac`` of the way from its point to the next one."""
    takeoff_climb_m: float
    landing_descent_m: float | None
    spacing_m: float
    notes: tuple[str, ...] = field(default=())

    @property
    def agl_m(self) -> FloatArray:
        return np.asarray(self.alt_amsl_m - self.samples.ground_amsl_m, dtype=np.float64)

    @property
    def cruise(self) -> NDArray[np.bool_]:
        return ~self.vertical


@dataclass
class _Builder:
    xy: list[FloatArray] = field(default_factory=list)
    item: list[NDArray[np.int64]] = field(default_factory=list)
    vertical: list[NDArray[np.bool_]] = field(default_factory=list)
    move: list[NDArray[np.int64]] = field(default_factory=list)

    def add(self, xy: FloatArray, item: int, vertical: bool, move: int) -> None:
        n = len(xy)
        self.xy.append(xy)
        self.item.append(np.full(n, item, dtype=np.int64))
        self.vertical.append(np.full(n, vertical, dtype=bool))
        self.move.append(np.full(n, move, dtype=np.int64))


def sample_spacing_m(surface: Surface) -> float:
    return min(CHECK_SAMPLE_SPACING_CELLS * surface.cell_m, CHECK_MAX_SAMPLE_SPACING_M)


def fly(r: Route, surface: Surface, radius_m: float, cruise_speed_m_s: float) -> FlownLine:
    """Sample ``r``'s moves every ``sample_spacing_m`` against ``surface`` and settle each
    sample's altitude in its item's frame."""
    spacing = sample_spacing_m(surface)
    b = _Builder()
    here = np.zeros(2)
    b.add(here[None, :], r.moves[0].item if r.moves else 0, True, -1)  # home (take-off spot)
    for index, mv in enumerate(r.moves):
        if mv.kind is MoveKind.GOTO and mv.xy_m is not None:
            target = np.asarray(mv.xy_m, dtype=np.float64)
            n = max(1, math.ceil(float(np.linalg.norm(target - here)) / spacing - 1e-9))
            t = np.arange(1, n + 1, dtype=np.float64)[:, None] / n
            b.add(here + t * (target - here), mv.item, False, index)
            here = target
        else:
            b.add(here[None, :].copy(), mv.item, True, index)
    xy = np.concatenate(b.xy)
    lat, lon, _ = enu2geodetic(np.column_stack([xy, np.zeros(len(xy))]), r.frame)
    lat_a = np.atleast_1d(np.asarray(lat, dtype=np.float64))
    lon_a = np.atleast_1d(np.asarray(lon, dtype=np.float64))
    samples = surface.sample(lat_a, lon_a, radius_m)
    item = np.concatenate(b.item)
    vertical = np.concatenate(b.vertical)
    # The surface right under the take-off and landing spots (a roof to stand on, or the ground).
    beneath = np.full(len(xy), np.nan)
    spots = np.flatnonzero(vertical)
    beneath[spots] = surface.sample(lat_a[spots], lon_a[spots], 0.0).surface_amsl_m
    move = np.concatenate(b.move)
    return _settle(
        r, xy, lat_a, lon_a, item, vertical, move, samples, beneath, spacing, cruise_speed_m_s
    )


def _home_as_flown(r: Route, ground: float, surface: float) -> float:
    """The file's home where it agrees with the ground or the roof beneath it, else the ground
    (the vehicle stands on it, and its relative altitudes count from there)."""
    stated = r.home.file_amsl_m
    if not math.isfinite(ground):
        return stated if math.isfinite(stated) else 0.0
    agrees = math.isfinite(stated) and (
        abs(stated - ground) <= CHECK_HOME_GROUND_TOL_M
        or (math.isfinite(surface) and abs(stated - surface) <= CHECK_HOME_GROUND_TOL_M)
    )
    return stated if agrees else ground


@dataclass
class _Path:
    """The flight-time model's polyline, built a stretch at a time."""

    speed_m_s: float
    count: int = 0
    points: list[FloatArray] = field(default_factory=list)
    speeds: list[FloatArray] = field(default_factory=list)
    """The speed flown toward each point (the first point's is never used)."""
    holds: list[FloatArray] = field(default_factory=list)
    items: list[NDArray[np.int64]] = field(default_factory=list)
    terrain: list[NDArray[np.bool_]] = field(default_factory=list)

    def add_many(
        self, xyz: FloatArray, hold_last_s: float, item: int, terrain: bool = False
    ) -> NDArray[np.int64]:
        """Append points (k, 3); the last one holds ``hold_last_s``. Their indices."""
        k = len(xyz)
        holds = np.zeros(k)
        holds[-1] = hold_last_s
        self.points.append(np.asarray(xyz, dtype=np.float64).reshape(k, 3))
        self.speeds.append(np.full(k, self.speed_m_s))
        self.holds.append(holds)
        self.items.append(np.full(k, item, dtype=np.int64))
        self.terrain.append(np.full(k, terrain, dtype=bool))
        self.count += k
        return np.arange(self.count - k, self.count, dtype=np.int64)

    def add(self, x: float, y: float, z: float, hold_s: float, item: int) -> int:
        return int(self.add_many(np.array([[x, y, z]]), hold_s, item)[0])

    def array(self, parts: list[NDArray[Any]], dtype: type) -> NDArray[Any]:
        return np.concatenate(parts).astype(dtype) if parts else np.zeros(0, dtype=dtype)


def _settle(
    r: Route,
    xy: FloatArray,
    lat: FloatArray,
    lon: FloatArray,
    item: NDArray[np.int64],
    vertical: NDArray[np.bool_],
    move: NDArray[np.int64],
    samples: SurfaceSamples,
    beneath: FloatArray,
    spacing: float,
    cruise_speed_m_s: float,
) -> FlownLine:
    known = np.isfinite(samples.ground_amsl_m)
    # The surface a vehicle would stand on: a roof right beneath, else the ground.
    stand = np.where(np.isfinite(beneath), beneath, samples.ground_amsl_m)
    home_ground, home_stand = float(samples.ground_amsl_m[0]), float(stand[0])
    home_amsl = _home_as_flown(r, home_ground, home_stand)
    ground = np.where(known, samples.ground_amsl_m, home_amsl)
    stand = np.where(np.isfinite(stand), stand, ground)
    alt = np.full(len(xy), np.nan)
    terrain = np.zeros(len(xy), dtype=bool)
    point = np.zeros(len(xy), dtype=np.int64)
    frac = np.zeros(len(xy))
    alt[0] = home_amsl + CHECK_TOUCHDOWN_CLEARANCE_M
    path = _Path(cruise_speed_m_s)
    current = home_amsl
    rtl_min = home_amsl + rtl_alt_m(r.autopilot)
    takeoff_climb = 0.0
    landing_descent: float | None = None

    def target_amsl(a: Altitude, at: int) -> float:
        if a.frame is AltFrame.RELATIVE:
            return home_amsl + a.z_m
        if a.frame is AltFrame.AMSL:
            return a.z_m
        if a.frame is AltFrame.TERRAIN:
            return float(ground[at]) + a.z_m
        return current

    starts = np.flatnonzero(np.diff(move, prepend=-2) != 0)
    ends = np.append(starts[1:], len(move))
    for lo, hi in zip(starts.tolist(), ends.tolist(), strict=True):
        index = int(move[lo])
        if index < 0:
            continue
        mv = r.moves[index]
        if mv.speed_m_s is not None:
            path.speed_m_s = mv.speed_m_s
        if mv.kind is MoveKind.GOTO:
            t = np.arange(1, hi - lo + 1, dtype=np.float64) / (hi - lo)
            if mv.altitude.frame is AltFrame.TERRAIN:
                start_agl = current - float(ground[lo - 1])
                alt[lo:hi] = ground[lo:hi] + start_agl + t * (mv.altitude.z_m - start_agl)
                terrain[lo:hi] = True
                stretch = np.column_stack([xy[lo:hi], alt[lo:hi]])
                point[lo:hi] = path.add_many(stretch, mv.hold_s, mv.item, terrain=True)
            else:
                end = target_amsl(mv.altitude, hi - 1)
                alt[lo:hi] = current + t * (end - current)
                point[lo:hi] = path.count - 1
                frac[lo:hi] = t
                last = path.add(float(xy[hi - 1, 0]), float(xy[hi - 1, 1]), end, mv.hold_s, mv.item)
                point[hi - 1], frac[hi - 1] = last, 0.0
            current = float(alt[hi - 1])
            continue
        x, y = float(xy[lo, 0]), float(xy[lo, 1])
        if mv.kind is MoveKind.TOUCHDOWN:
            end = float(stand[lo])
            alt[lo] = end + CHECK_TOUCHDOWN_CLEARANCE_M
            landing_descent = max(current - end, 0.0)
            point[lo] = max(path.count - 1, 0)
            current = end
            continue
        if mv.kind is MoveKind.RTL_CLIMB:
            end = max(current, rtl_min)
        else:
            end = target_amsl(mv.altitude, lo)
        if not path.count:
            takeoff_climb = max(end - home_amsl, 0.0)
            alt[lo] = home_amsl + CHECK_TOUCHDOWN_CLEARANCE_M
        else:
            alt[lo] = min(current, end)
        point[lo] = path.add(x, y, end, mv.hold_s, mv.item)
        current = end
    if not path.count:
        path.add(0.0, 0.0, home_amsl, 0.0, 0)
    return FlownLine(
        route=r,
        home_amsl_m=home_amsl,
        home_ground_amsl_m=home_ground,
        home_surface_amsl_m=home_stand,
        xy_m=xy,
        lat_deg=lat,
        lon_deg=lon,
        alt_amsl_m=alt,
        item=item,
        vertical=vertical,
        terrain_leg=terrain,
        move=move,
        samples=samples,
        path_m=np.concatenate(path.points).reshape(-1, 3),
        path_speed_m_s=path.array(path.speeds, np.float64)[1:],
        path_hold_s=path.array(path.holds, np.float64),
        path_item=path.array(path.items, np.int64),
        path_terrain=path.array(path.terrain, np.bool_),
        sample_point=point,
        sample_frac=frac,
        takeoff_climb_m=takeoff_climb,
        landing_descent_m=landing_descent if r.ends_landed else None,
        spacing_m=spacing,
        notes=r.notes,
    )
