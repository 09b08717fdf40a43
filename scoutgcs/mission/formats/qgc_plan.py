"""QGroundControl ``.plan`` (JSON): mission v2, geoFence v2, rallyPoints v2 <-> :class:`Mission`.

Writes what QGC and MAVSDK load (fileType "Plan", version 1, 7-element params with null for NaN,
doJumpId, AltitudeMode/Altitude, full double precision). The plan-wide altitude mode is the one
every item flies (Mixed when they differ, as QGC itself saves it), and the cruise and hover
speeds are the mission's own DO_CHANGE_SPEED (QGC copies them into the user's settings). With
``WriteOptions.qgc_complex`` a survey's items go into a QGC ``survey`` ComplexItem, one per
polygon of the area (:mod:`~scoutgcs.mission.formats.qgc_transect`). For ArduPilot, mission
item 0 (the home placeholder) is written as ``plannedHomePosition`` and comes back as item 0 on
reading, as QGC and MAVSDK do. The reader accepts CRLF, unknown keys and the legacy SimpleItem
forms, reads a survey's or corridor scan's expanded items, ignores version-1 geoFence/rallyPoints
sections as QGC does (with a note), and refuses other ComplexItems, other versions and other file
types with one line naming the item.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from typing import Any

from scoutgcs.errors import InputError, MissionFormatError
from scoutgcs.mission.fence import FenceCircle, FencePolygon, FenceShapes, fence_items, fence_shapes
from scoutgcs.mission.formats._util import degrees2e7, integer, json_float, number
from scoutgcs.mission.formats.jsontext import json_object, parse_json_object
from scoutgcs.mission.formats.options import DEFAULT_OPTIONS, WriteOptions
from scoutgcs.mission.formats.qgc_transect import survey_pieces, survey_span, transect_item
from scoutgcs.mission.items import (
    GLOBAL_FRAMES,
    Autopilot,
    MavCmd,
    MavFrame,
    Mission,
    MissionItem,
    MissionType,
    e72deg,
)

SUFFIXES = (".plan",)
HOLDS_FENCE = True
LISTS = (MissionType.MISSION, MissionType.FENCE, MissionType.RALLY)

FILE_TYPE = "Plan"
PLAN_VERSION = 1
MISSION_VERSION = 2
FENCE_VERSION = 2
RALLY_VERSION = 2
POLYGON_VERSION = 1
CIRCLE_VERSION = 1
GROUND_STATION = "scoutgcs"
VEHICLE_TYPE_QUADROTOR = 2
"""MAV_TYPE_QUADROTOR: scoutgcs plans rotorcraft (vertical take-off and landing, hover)."""
CRUISE_SPEED_M_S = 15
HOVER_SPEED_M_S = 5
"""QGC's own defaults, written only for a mission without a DO_CHANGE_SPEED."""
PARAM_COUNT = 7
LEGACY_PARAM_COUNT = 4

# QGC AltMode (QGroundControlQmlGlobal.h) for each frame with an altitude.
ALT_MODE_MIXED = 0
ALT_MODE_RELATIVE = 1
ALT_MODE_ABSOLUTE = 2
ALT_MODE_CALC_ABOVE_TERRAIN = 3
ALT_MODE_TERRAIN_FRAME = 4
_ALT_MODE = {
    MavFrame.GLOBAL: ALT_MODE_ABSOLUTE,
    MavFrame.GLOBAL_INT: ALT_MODE_ABSOLUTE,
    MavFrame.GLOBAL_RELATIVE_ALT: ALT_MODE_RELATIVE,
    MavFrame.GLOBAL_RELATIVE_ALT_INT: ALT_MODE_RELATIVE,
    MavFrame.GLOBAL_TERRAIN_ALT: ALT_MODE_TERRAIN_FRAME,
    MavFrame.GLOBAL_TERRAIN_ALT_INT: ALT_MODE_TERRAIN_FRAME,
}
_SIMPLE_TYPES = ("SimpleItem", "missionItem")
TRANSECT_COMPLEX_TYPES = ("survey", "CorridorScan")
"""ComplexItems whose .plan entry carries the items they fly (TransectStyleComplexItem.Items)."""
LEGACY_SECTION_VERSIONS = (None, 1)
"""geoFence / rallyPoints versions QGC loads as empty (GeoFenceController, RallyPointController)."""


# --- writing ---


def _coordinate(item: MissionItem) -> tuple[float, float]:
    if item.has_position:
        return (e72deg(item.x), e72deg(item.y))
    return (float(item.x), float(item.y))


def _simple_item(item: MissionItem, jump_id: int, seq2jump: Mapping[int, int]) -> dict[str, Any]:
    lat, lon = _coordinate(item)
    params = [*item.params, lat, lon, item.z]
    if item.command == MavCmd.DO_JUMP and item.param1 in seq2jump:
        # .plan DO_JUMP targets are doJumpIds, not sequence numbers (QGC MissionController).
        params[0] = float(seq2jump[int(item.param1)])
    out: dict[str, Any] = {
        "type": "SimpleItem",
        "command": int(item.command),
        "frame": int(item.frame),
        "autoContinue": bool(item.autocontinue),
        "params": [json_float(p) for p in params],
        "doJumpId": jump_id,
    }
    mode = _ALT_MODE.get(MavFrame(item.frame)) if item.frame in _ALT_MODE else None
    if mode is not None:
        out["AltitudeMode"] = mode
        out["Altitude"] = json_float(item.z)
        out["AMSLAltAboveTerrain"] = None
    return out


def _home(mission: Mission) -> tuple[list[float | None], tuple[MissionItem, ...]]:
    """plannedHomePosition and the items written after it."""
    items = mission.items
    if mission.autopilot == Autopilot.ARDUPILOT and items:
        home = items[0]
        if home.command != MavCmd.NAV_WAYPOINT or not home.has_position:
            raise MissionFormatError(
                f"mission item 0 (command {home.command}): an ArduPilot mission starts with the "
                "home placeholder NAV_WAYPOINT (16) in a global frame"
            )
        return [e72deg(home.x), e72deg(home.y), json_float(home.z)], items[1:]
    return [
        json_float(mission.home_lat_deg),
        json_float(mission.home_lon_deg),
        json_float(mission.home_alt_amsl_m),
    ], items


def _geofence(mission: Mission) -> dict[str, Any]:
    shapes = fence_shapes(mission.fence)
    out: dict[str, Any] = {
        "version": FENCE_VERSION,
        "polygons": [
            {
                "version": POLYGON_VERSION,
                "inclusion": p.inclusion,
                "polygon": [[lat, lon] for lat, lon in p.vertices_deg],
            }
            for p in shapes.polygons
        ],
        "circles": [
            {
                "version": CIRCLE_VERSION,
                "inclusion": c.inclusion,
                "circle": {"center": list(c.center_deg), "radius": json_float(c.radius_m)},
            }
            for c in shapes.circles
        ],
    }
    if shapes.return_point is not None:
        out["breachReturn"] = [json_float(v) for v in shapes.return_point]
    return out


def global_altitude_mode(items: tuple[MissionItem, ...]) -> int:
    """QGC's ``globalPlanAltitudeMode``: the mode every item with an altitude flies, Mixed (0)
    when they differ. QGC gives a new item the plan's mode, and copies the previous item's only
    when the plan is Mixed (``MissionController::_insertSimpleMissionItemWorker``)."""
    modes = {_ALT_MODE[MavFrame(it.frame)] for it in items if it.frame in _ALT_MODE}
    if len(modes) == 1:
        return modes.pop()
    return ALT_MODE_MIXED if modes else ALT_MODE_RELATIVE


def mission_speed_m_s(items: tuple[MissionItem, ...]) -> float | None:
    """The speed the mission's first DO_CHANGE_SPEED sets (what ``--speed`` asked for)."""
    for item in items:
        speed = item.param2
        if item.command == MavCmd.DO_CHANGE_SPEED and math.isfinite(speed) and speed > 0:
            return float(speed)
    return None


def _plan_items(
    items: tuple[MissionItem, ...], seq2jump: Mapping[int, int], options: WriteOptions
) -> list[dict[str, Any]]:
    """The mission's items as SimpleItems, or with a survey's span as one ComplexItem."""
    written = [_simple_item(it, i + 1, seq2jump) for i, it in enumerate(items)]
    if not options.qgc_complex or options.area is None:
        return written
    start, end = survey_span(items)

    def wrapped(item: MissionItem, jump_id: int) -> dict[str, Any]:
        # As QGC's MissionItem::save writes a ComplexItem's Items: no AltitudeMode keys.
        out = _simple_item(item, jump_id, seq2jump)
        for key in ("AltitudeMode", "Altitude", "AMSLAltAboveTerrain"):
            out.pop(key, None)
        return out

    polygons = options.area.polygons()
    surveys = [
        transect_item(items[lo:hi], polygons[k], wrapped, lo + 1)
        for lo, hi, k in survey_pieces(items, start, end, options.area)
    ]
    return [*written[:start], *surveys, *written[end:]]


def loader_note(mission: Mission, options: WriteOptions = DEFAULT_OPTIONS) -> str | None:
    """What QGroundControl shows of a ``--qgc-survey`` plan that differs from the area: one
    survey item per polygon (a QGC survey holds one), and no holes (QGC's survey has none)."""
    area = options.area
    if not options.qgc_complex or area is None:
        return None
    _, items = _home(mission)
    start, end = survey_span(items)
    pieces = survey_pieces(items, start, end, area)
    polygons = area.polygons()
    said = []
    if len(polygons) > 1:
        flown = ", ".join(str(k + 1) for _, _, k in pieces)
        said.append(
            f"{len(pieces)} QGC survey item{'s' if len(pieces) != 1 else ''}, one per polygon "
            f"of {area.source} in flight order (polygon{'s' if len(pieces) != 1 else ''} "
            f"{flown} of {len(polygons)})"
        )
    holes = sum(len(polygons[k].holes_deg) for _, _, k in pieces)
    if holes:
        what, it = ("the hole", "it") if holes == 1 else (f"the {holes} holes", "them")
        said.append(
            f"QGC's survey has no holes: it shows {what} in {area.source} as ground to survey; "
            f"the saved lanes skip {it}, but lanes QGC lays when the survey is edited cross {it}"
        )
    return "; ".join(said) or None


def dumps(
    mission: Mission, *, strict: bool = False, options: WriteOptions = DEFAULT_OPTIONS
) -> str:
    """The ``.plan`` JSON text for ``mission`` (fence and rally included; ``strict`` is unused).

    ``options.qgc_complex`` writes the survey as a QGC ComplexItem around our own items.
    """
    home, items = _home(mission)
    first_seq = len(mission.items) - len(items)
    seq2jump = {first_seq + i: i + 1 for i in range(len(items))}
    speed_m_s = mission_speed_m_s(items)
    body = {
        "fileType": FILE_TYPE,
        "version": PLAN_VERSION,
        "groundStation": GROUND_STATION,
        "mission": {
            "version": MISSION_VERSION,
            "firmwareType": int(mission.autopilot),
            "vehicleType": VEHICLE_TYPE_QUADROTOR,
            "cruiseSpeed": CRUISE_SPEED_M_S if speed_m_s is None else speed_m_s,
            "hoverSpeed": HOVER_SPEED_M_S if speed_m_s is None else speed_m_s,
            "globalPlanAltitudeMode": global_altitude_mode(items),
            "plannedHomePosition": home,
            "items": _plan_items(items, seq2jump, options),
        },
        "geoFence": _geofence(mission),
        "rallyPoints": {
            "version": RALLY_VERSION,
            "points": [[it.lat_deg, it.lon_deg, json_float(it.z)] for it in mission.rally],
        },
    }
    return json.dumps(body, indent=4, allow_nan=False) + "\n"


# --- reading ---


def _list(value: object, where: str) -> list[Any]:
    if not isinstance(value, list):
        raise MissionFormatError(f"{where}: expected a JSON array, got {type(value).__name__}")
    return value


def _version(section: Mapping[str, Any], expected: int, where: str) -> None:
    found = section.get("version")
    if isinstance(found, bool) or found != expected:
        raise MissionFormatError(
            f"{where}: version {found!r} is not supported (expected {expected})"
        )


def _item_values(raw: Mapping[str, Any], where: str) -> tuple[list[float], int, int, bool]:
    """(7 params, command, frame, autocontinue) from any SimpleItem form QGC still loads."""
    for key in ("command", "frame", "autoContinue"):
        if key not in raw:
            raise MissionFormatError(f"{where}: missing {key!r}")
    command = integer(raw["command"], f"{where} command")
    frame = integer(raw["frame"], f"{where} frame")
    autocontinue = raw["autoContinue"]
    if not isinstance(autocontinue, bool):
        raise MissionFormatError(f"{where}: autoContinue must be true or false")
    if "params" in raw:
        params = _list(raw["params"], f"{where} params")
    else:  # v1 items: param1..param4 keys
        params = [raw.get(f"param{i}", 0.0) for i in range(1, LEGACY_PARAM_COUNT + 1)]
    if len(params) == LEGACY_PARAM_COUNT and "coordinate" in raw:
        coordinate = _list(raw["coordinate"], f"{where} coordinate")
        if len(coordinate) != 3:
            raise MissionFormatError(f"{where}: coordinate must be [lat, lon, alt]")
        params = [*params, *coordinate]
    if len(params) != PARAM_COUNT:
        raise MissionFormatError(f"{where}: params must hold 7 values, got {len(params)}")
    values = [number(p, f"{where} params[{i}]", allow_null=True) for i, p in enumerate(params)]
    return values, command, frame, autocontinue


def _mission_item(
    seq: int,
    values: list[float],
    command: int,
    frame: int,
    ac: bool,
    where: str,
    notes: list[str] | None = None,
) -> MissionItem:
    if frame in GLOBAL_FRAMES:
        x = degrees2e7(values[4], f"{where} latitude")
        y = degrees2e7(values[5], f"{where} longitude")
    else:  # MAV_FRAME_MISSION: x/y are raw integers (null reads as 0, as MAVSDK does)
        raw = [0.0 if math.isnan(v) else v for v in values[4:6]]
        for i, v in zip((4, 5), raw, strict=True):
            if not (math.isfinite(v) and -(2**31) <= v < 2**31):
                raise MissionFormatError(
                    f"{where}: params[{i}] must be an integer in frame {frame}, got {v}"
                )
        if notes is not None and not all(v.is_integer() for v in raw):
            # QGC keeps whatever a position-less item held there and sends it cast to int32.
            notes.append(
                f"{where}: params[4..5] {raw} in frame {frame} (no position) read as integers "
                "toward zero, as QGroundControl does"
            )
        x, y = int(raw[0]), int(raw[1])
    item = MissionItem(
        seq=seq,
        frame=frame,
        command=command,
        current=1 if seq == 0 else 0,
        autocontinue=int(ac),
        param1=values[0],
        param2=values[1],
        param3=values[2],
        param4=values[3],
        x=x,
        y=y,
        z=values[6],
    )
    try:
        item.validate()
    except MissionFormatError as exc:
        raise MissionFormatError(f"{where}: {str(exc).split(': ', 1)[-1]}") from None
    return item


def _flattened(raw_items: list[Any]) -> list[tuple[Mapping[str, Any], str]]:
    """Every SimpleItem in order, with a survey's or corridor scan's expanded items in its place.

    QGC saves the items a TransectStyle ComplexItem flies (``TransectStyleComplexItem.Items``), and
    MAVSDK flattens them the same way; other complex items carry no items and are refused.
    """
    out: list[tuple[Mapping[str, Any], str]] = []
    for index, raw_any in enumerate(raw_items):
        raw = json_object(raw_any, f"mission item {index}")
        kind = raw.get("type")
        if kind != "ComplexItem":
            out.append((raw, f"mission item {index} ({kind})"))
            continue
        complex_type = raw.get("complexItemType")
        where = f"mission item {index} (ComplexItem {complex_type!r})"
        if complex_type not in TRANSECT_COMPLEX_TYPES:
            raise MissionFormatError(
                f"{where}: carries no expanded items (only survey and CorridorScan do); "
                "QGroundControl expands it on upload: upload from QGroundControl, or download the "
                "mission from the vehicle afterwards and use that file"
            )
        transect = raw.get("TransectStyleComplexItem")
        expanded = transect.get("Items") if isinstance(transect, dict) else None
        if not isinstance(expanded, list) or not expanded:
            raise MissionFormatError(
                f"{where}: no TransectStyleComplexItem.Items (the expanded survey); save the plan "
                "again from QGroundControl"
            )
        for sub, item_any in enumerate(expanded):
            item = json_object(item_any, f"{where} item {sub}")
            out.append((item, f"{where} item {sub} ({item.get('type')})"))
    return out


def _terrain_altitude(raw: Mapping[str, Any], values: list[float], where: str) -> str | None:
    """QGC's AltitudeMode 3 ("calc above terrain"): params[6] is the AMSL altitude QGC computed
    from terrain tiles, null when it never had them; ``AMSLAltAboveTerrain`` may still hold it."""
    if raw.get("AltitudeMode") != ALT_MODE_CALC_ABOVE_TERRAIN or not math.isnan(values[6]):
        return None
    amsl = raw.get("AMSLAltAboveTerrain")
    if isinstance(amsl, int | float) and not isinstance(amsl, bool) and math.isfinite(amsl):
        values[6] = float(amsl)
        return f"{where}: altitude from AMSLAltAboveTerrain ({amsl} m AMSL), params[6] is null"
    raise MissionFormatError(
        f"{where}: AltitudeMode 3 ('calc above terrain') without a computed altitude: QGC saved "
        "the plan before it had terrain data for this item; open the plan in QGroundControl "
        "with terrain data available and save it again"
    )


def _read_items(mission: Mapping[str, Any], first_seq: int, notes: list[str]) -> list[MissionItem]:
    raw_items = _list(mission.get("items"), "mission items")
    parsed: list[tuple[list[float], int, int, bool, int, str]] = []
    jump2seq: dict[int, int] = {}
    for index, (raw, where) in enumerate(_flattened(raw_items)):
        kind = raw.get("type")
        if kind not in _SIMPLE_TYPES:
            raise MissionFormatError(f"{where}: unknown item type {kind!r}")
        values, command, frame, ac = _item_values(raw, where)
        note = _terrain_altitude(raw, values, where)
        if note:
            notes.append(note)
        seq = first_seq + index
        jump_id = raw.get("doJumpId", index + 1)
        jump2seq[integer(jump_id, f"{where} doJumpId")] = seq
        parsed.append((values, command, frame, ac, seq, where))
    items = []
    for values, command, frame, ac, seq, where in parsed:
        if command == MavCmd.DO_JUMP:
            target = values[0]
            if not (math.isfinite(target) and int(target) in jump2seq):
                raise MissionFormatError(f"{where}: DO_JUMP target doJumpId {target} not found")
            values = [float(jump2seq[int(target)]), *values[1:]]
        items.append(_mission_item(seq, values, command, frame, ac, where, notes))
    return items


def _legacy_section(root: Mapping[str, Any], key: str, current: int, notes: list[str]) -> bool:
    """True if ``root[key]`` is an old-format section QGC ignores (version 1 or none): say so."""
    section = root.get(key)
    if not isinstance(section, dict):
        return False
    version = section.get("version")
    if version in LEGACY_SECTION_VERSIONS and not isinstance(version, bool):
        notes.append(
            f"{key}: version {version!r} is the old format QGroundControl ignores; left out "
            f"(re-save the plan in QGroundControl to convert it to version {current})"
        )
        return True
    return False


def _read_fence(root: Mapping[str, Any], notes: list[str]) -> tuple[MissionItem, ...]:
    if "geoFence" not in root or _legacy_section(root, "geoFence", FENCE_VERSION, notes):
        return ()
    fence = json_object(root["geoFence"], "geoFence")
    _version(fence, FENCE_VERSION, "geoFence")
    polygons = []
    for i, raw_any in enumerate(_list(fence.get("polygons", []), "geoFence polygons")):
        where = f"geoFence polygon {i}"
        raw = json_object(raw_any, where)
        inclusion = raw.get("inclusion", True)
        if not isinstance(inclusion, bool):
            raise MissionFormatError(f"{where}: inclusion must be true or false")
        vertices = []
        for j, v in enumerate(_list(raw.get("polygon"), f"{where} polygon")):
            pair = _list(v, f"{where} vertex {j}")
            if len(pair) != 2:
                raise MissionFormatError(f"{where} vertex {j}: expected [lat, lon]")
            lat = number(pair[0], f"{where} vertex {j} latitude")
            lon = number(pair[1], f"{where} vertex {j} longitude")
            vertices.append((e72deg(degrees2e7(lat, where)), e72deg(degrees2e7(lon, where))))
        polygons.append(FencePolygon(inclusion, tuple(vertices)))
    circles = []
    for i, raw_any in enumerate(_list(fence.get("circles", []), "geoFence circles")):
        where = f"geoFence circle {i}"
        raw = json_object(raw_any, where)
        inclusion = raw.get("inclusion", True)
        if not isinstance(inclusion, bool):
            raise MissionFormatError(f"{where}: inclusion must be true or false")
        circle = json_object(raw.get("circle"), f"{where} circle")
        center = _list(circle.get("center"), f"{where} center")
        if len(center) != 2:
            raise MissionFormatError(f"{where}: center must be [lat, lon]")
        lat = degrees2e7(number(center[0], f"{where} latitude"), where)
        lon = degrees2e7(number(center[1], f"{where} longitude"), where)
        radius = number(circle.get("radius"), f"{where} radius")
        circles.append(FenceCircle(inclusion, (e72deg(lat), e72deg(lon)), radius))
    breach = None
    if fence.get("breachReturn") is not None:
        point = _list(fence["breachReturn"], "geoFence breachReturn")
        if len(point) != 3:
            raise MissionFormatError("geoFence breachReturn: expected [lat, lon, alt]")
        lat = degrees2e7(number(point[0], "geoFence breachReturn latitude"), "geoFence")
        lon = degrees2e7(number(point[1], "geoFence breachReturn longitude"), "geoFence")
        breach = (e72deg(lat), e72deg(lon), number(point[2], "geoFence breachReturn altitude"))
    return fence_items(FenceShapes(tuple(polygons), tuple(circles), breach))


def _read_rally(root: Mapping[str, Any], notes: list[str]) -> tuple[MissionItem, ...]:
    if "rallyPoints" not in root or _legacy_section(root, "rallyPoints", RALLY_VERSION, notes):
        return ()
    rally = json_object(root["rallyPoints"], "rallyPoints")
    _version(rally, RALLY_VERSION, "rallyPoints")
    items = []
    for i, raw in enumerate(_list(rally.get("points", []), "rallyPoints points")):
        where = f"rally point {i}"
        point = _list(raw, where)
        if len(point) != 3:
            raise MissionFormatError(f"{where}: expected [lat, lon, alt]")
        item = MissionItem(
            seq=i,
            frame=MavFrame.GLOBAL_RELATIVE_ALT,
            command=MavCmd.NAV_RALLY_POINT,
            current=1 if i == 0 else 0,
            autocontinue=0,  # as QGC's RallyPointManager and MAVSDK send rally points
            x=degrees2e7(number(point[0], f"{where} latitude"), where),
            y=degrees2e7(number(point[1], f"{where} longitude"), where),
            z=number(point[2], f"{where} altitude", allow_null=True),
            mission_type=MissionType.RALLY,
        )
        try:
            item.validate()
        except MissionFormatError as exc:
            raise MissionFormatError(f"{where}: {str(exc).split(': ', 1)[-1]}") from None
        items.append(item)
    return tuple(items)


def _parse(text: str) -> Mission:
    root = parse_json_object(text, "a QGroundControl plan (JSON)")
    if root.get("fileType") != FILE_TYPE:
        raise MissionFormatError(f"fileType {root.get('fileType')!r} is not 'Plan'")
    _version(root, PLAN_VERSION, "plan")
    if "mission" not in root:
        raise MissionFormatError("no 'mission' section")
    mission = json_object(root["mission"], "mission")
    _version(mission, MISSION_VERSION, "mission")
    if "firmwareType" not in mission:
        raise MissionFormatError("mission: missing 'firmwareType' (3 ArduPilot, 12 PX4, 0 generic)")
    firmware = integer(mission["firmwareType"], "mission firmwareType")
    try:
        autopilot = Autopilot(firmware)
    except ValueError:
        autopilot = Autopilot.GENERIC
    home_raw = _list(mission.get("plannedHomePosition"), "mission plannedHomePosition")
    if len(home_raw) != 3:
        raise MissionFormatError("mission plannedHomePosition: expected [lat, lon, alt AMSL]")
    home = [
        number(v, f"mission plannedHomePosition[{i}]", allow_null=True)
        for i, v in enumerate(home_raw)
    ]
    items: list[MissionItem] = []
    if autopilot == Autopilot.ARDUPILOT and not any(math.isnan(v) for v in home):
        items.append(
            MissionItem(
                seq=0,
                frame=MavFrame.GLOBAL,
                command=MavCmd.NAV_WAYPOINT,
                current=1,
                x=degrees2e7(home[0], "mission plannedHomePosition latitude"),
                y=degrees2e7(home[1], "mission plannedHomePosition longitude"),
                z=home[2],
            )
        )
        items[0].validate(where="mission plannedHomePosition ")
        home = [items[0].lat_deg, items[0].lon_deg, home[2]]
    notes: list[str] = []
    items += _read_items(mission, first_seq=len(items), notes=notes)
    if autopilot == Autopilot.ARDUPILOT and items and items[0].seq == 0 and math.isnan(home[0]):
        # No planned home to make ArduPilot's seq 0 from: keep every item, fill the slot later.
        notes.append(
            "mission: an ArduPilot plan without plannedHomePosition; its items are kept and the "
            "home slot is filled on export or upload (vehicle's HOME_POSITION, else first item)"
        )
        autopilot = Autopilot.GENERIC
    return Mission(
        items=tuple(items),
        fence=_read_fence(root, notes),
        rally=_read_rally(root, notes),
        home_lat_deg=home[0],
        home_lon_deg=home[1],
        home_alt_amsl_m=home[2],
        autopilot=autopilot,
        extras={"notes": notes},
    )


def loads(
    text: str, source_name: str = "<string>", *, autopilot: Autopilot | None = None
) -> Mission:
    """Parse ``.plan`` text; errors are one line naming ``source_name`` and the item.

    ``autopilot`` is ignored: the plan names its own (``firmwareType``).
    """
    try:
        return _parse(text)
    except InputError as exc:
        raise type(exc)(f"{source_name}: {exc}") from None
