"""QGC WPL 110 text (``.waypoints``, ``.txt``) <-> :class:`Mission`: Mission Planner, MAVProxy and
ArduPilot's own format.

Twelve tab-separated fields per line (seq, current, frame, command, p1-p4, lat, lon, alt,
autocontinue), LF endings. Latitude and longitude are written as exact decimal degE7 with 8
places, so they read back to the same integer; other numbers use the shortest text that reads
back exactly, and an unset value is ``NaN`` (the spelling Mission Planner's ``double.Parse``, Qt,
Python and C all read). One item is current.

Line 0 is where loaders disagree. An ArduPilot mission's item 0 is its home placeholder, which
every loader reads alike. A PX4 mission has no home item: QGroundControl and Mission Planner take
line 0 as the home whatever it holds, while MAVProxy's ``wp load``, pymavlink and MAVSDK's
importer keep it as an item (and would fly a planned-home line as a ground-level waypoint). No
one form reads alike in all of them, so a PX4 file is written for one loader
(:class:`~scoutgcs.mission.formats.options.WriteOptions` ``loader``): by default, and with
``mavproxy``, the items from line 0 and no home line; with ``qgc`` or ``mp``, the planned home on
line 0 and the items after it. Readers take line 0 as the home only when it looks like one
(:func:`looks_like_home`); anything else there is a mission item. A file holds one list: a file of
fence (5000-5004) or rally (5100) items reads into that list, and :class:`ListFile` writes one.
The format names no autopilot: readers pass ``autopilot`` where it matters.
"""

from __future__ import annotations

import math
from dataclasses import replace

from scoutgcs.config import WPL_MIN_DECIMALS
from scoutgcs.errors import InputError, MissionFormatError
from scoutgcs.mission.formats._util import degrees2e7, e7_text, float_text
from scoutgcs.mission.formats.options import DEFAULT_OPTIONS, HOME_LINE_LOADERS, WriteOptions
from scoutgcs.mission.items import (
    FENCE_COMMANDS,
    GLOBAL_FRAMES,
    RALLY_COMMANDS,
    Autopilot,
    MavCmd,
    MavFrame,
    Mission,
    MissionItem,
    MissionType,
    check_item_count_any,
    looks_like_home,
    with_one_current,
)
from scoutgcs.mission.retarget import retarget

SUFFIXES = (".waypoints", ".txt")
HOLDS_FENCE = False
LISTS = (MissionType.MISSION,)

HEADER = "QGC WPL 110"
FIELD_COUNT = 12


UNSET_TEXT = "NaN"
"""How an unset (NaN) value is written: .NET's invariant NaN symbol, which Mission Planner's
``double.Parse`` needs (it refuses ``nan``); Qt, Python and C read it too."""


def _line(fields: list[str]) -> str:
    return "\t".join(fields)


def _number_text(value: float, min_decimals: int = 1) -> str:
    return UNSET_TEXT if math.isnan(value) else float_text(value, min_decimals)


def _item_line(item: MissionItem, file_seq: int) -> str:
    if item.has_position:
        x = e7_text(item.x, WPL_MIN_DECIMALS)
        y = e7_text(item.y, WPL_MIN_DECIMALS)
    else:
        x, y = str(item.x), str(item.y)
    return _line(
        [
            str(file_seq),
            str(item.current),
            str(int(item.frame)),
            str(int(item.command)),
            *(_number_text(p) for p in item.params),
            x,
            y,
            _number_text(item.z),
            str(item.autocontinue),
        ]
    )


def _home_line(mission: Mission) -> str:
    def deg(value: float) -> str:
        return _number_text(value, WPL_MIN_DECIMALS)

    return _line(
        [
            "0",
            "1",
            str(int(MavFrame.GLOBAL)),
            str(int(MavCmd.NAV_WAYPOINT)),
            "0",
            "0",
            "0",
            "0",
            deg(mission.home_lat_deg),
            deg(mission.home_lon_deg),
            _number_text(mission.home_alt_amsl_m),
            "1",
        ]
    )


def lists_written(mission: Mission) -> tuple[MissionType, ...]:
    """The one list a WPL file of ``mission`` holds: the mission, or (when it has none) its
    fence, else its rally list, as MAVProxy saves them."""
    if mission.items or not (mission.fence or mission.rally):
        return (MissionType.MISSION,)
    return (MissionType.FENCE,) if mission.fence else (MissionType.RALLY,)


def _list_text(items: tuple[MissionItem, ...]) -> str:
    return "\n".join([HEADER, *(_item_line(item, item.seq) for item in items)]) + "\n"


def writes_home_line(mission: Mission, options: WriteOptions = DEFAULT_OPTIONS) -> bool:
    """Whether the file of ``mission`` has a planned-home line 0 before the items: a PX4 (or
    generic) mission written for QGroundControl or Mission Planner. ArduPilot's item 0 is its
    home already."""
    return mission.autopilot != Autopilot.ARDUPILOT and options.loader in HOME_LINE_LOADERS


def loader_note(mission: Mission, options: WriteOptions = DEFAULT_OPTIONS) -> str | None:
    """One line for the summary when the file suits some loaders only (a PX4 mission)."""
    if mission.autopilot == Autopilot.ARDUPILOT or not mission.items:
        return None
    if writes_home_line(mission, options):
        return (
            "PX4 .waypoints written for QGroundControl and Mission Planner (planned home on "
            "line 0); MAVProxy and MAVSDK would fly that line as a waypoint: use --for mavproxy"
        )
    return (
        "PX4 .waypoints written for MAVProxy, pymavlink and MAVSDK (items from line 0, no home "
        "line); QGroundControl and Mission Planner drop line 0 as the home: use --for qgc or mp, "
        "or the .plan"
    )


def dumps(
    mission: Mission, *, strict: bool = False, options: WriteOptions = DEFAULT_OPTIONS
) -> str:
    """The WPL text for the mission list (or the fence/rally list of a mission without one,
    :func:`lists_written`); the lists left out raise with ``strict``. A PX4 mission's line 0
    depends on ``options.loader`` (:func:`writes_home_line`)."""
    (kind,) = lists_written(mission)
    left_out = [
        (k.name.lower(), len(mission.items_of(k)))
        for k in (MissionType.FENCE, MissionType.RALLY)
        if k != kind and mission.items_of(k)
    ]
    if strict and left_out:
        held = " or ".join(f"{name} ({n} items)" for name, n in left_out)
        raise MissionFormatError(
            f"QGC WPL holds one list and cannot hold the {held} as well; write a .plan or "
            ".geojson instead"
        )
    if kind != MissionType.MISSION:
        return _list_text(mission.items_of(kind))
    lines = [HEADER]
    if writes_home_line(mission, options):
        # The home line is the current one, as Mission Planner writes it; the items follow.
        lines.append(_home_line(mission))
        lines += [_item_line(replace(item, current=0), item.seq + 1) for item in mission.items]
    else:
        lines += [_item_line(item, item.seq) for item in mission.items]
    return "\n".join(lines) + "\n"


def _int_field(text: str, name: str, where: str, allowed: tuple[int, ...] | None = None) -> int:
    try:
        value = int(text)
    except ValueError:
        raise MissionFormatError(f"{where}: {name} {text!r} is not an integer") from None
    if allowed is not None and value not in allowed:
        raise MissionFormatError(f"{where}: {name} {value} is not one of {allowed}")
    return value


def _float_field(text: str, name: str, where: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise MissionFormatError(f"{where}: {name} {text!r} is not a number") from None


def _parse_line(fields: list[str], where: str) -> MissionItem:
    frame = _int_field(fields[2], "frame", where)
    params = [_float_field(fields[4 + i], f"param{i + 1}", where) for i in range(4)]
    if frame in GLOBAL_FRAMES:
        x = degrees2e7(_float_field(fields[8], "latitude", where), f"{where} latitude")
        y = degrees2e7(_float_field(fields[9], "longitude", where), f"{where} longitude")
    else:
        raw = [_float_field(fields[i], "x/y", where) for i in (8, 9)]
        if not all(math.isfinite(v) and v.is_integer() for v in raw):
            raise MissionFormatError(f"{where}: x/y must be integers in frame {frame}")
        x, y = int(raw[0]), int(raw[1])
    item = MissionItem(
        seq=_int_field(fields[0], "seq", where),
        current=_int_field(fields[1], "current", where, (0, 1)),
        frame=frame,
        command=_int_field(fields[3], "command", where),
        param1=params[0],
        param2=params[1],
        param3=params[2],
        param4=params[3],
        x=x,
        y=y,
        z=_float_field(fields[10], "altitude", where),
        autocontinue=_int_field(fields[11], "autocontinue", where, (0, 1)),
    )
    try:
        item.validate()
    except MissionFormatError as exc:
        raise MissionFormatError(f"{where}: {str(exc).split(': ', 1)[-1]}") from None
    return item


def _content_rows(text: str) -> list[tuple[int, list[str]]]:
    """(line number, fields) of every item line, after checking the header and the seq column."""
    lines = [(n, raw.rstrip("\r")) for n, raw in enumerate(text.lstrip("\ufeff").split("\n"), 1)]
    content = [(n, line) for n, line in lines if line.strip() and not line.startswith("#")]
    if not content:
        raise MissionFormatError(f"empty file, expected a {HEADER!r} header")
    header_no, header = content[0]
    if header.strip() != HEADER:
        raise MissionFormatError(f"line {header_no}: expected {HEADER!r}, got {header.strip()!r}")
    # Count before parsing: a huge file is refused in a moment, not after every line is read.
    check_item_count_any(len(content) - 2)  # less the header and a possible home line
    rows: list[tuple[int, list[str]]] = []
    for number, line in content[1:]:
        fields = line.split()
        if len(fields) != FIELD_COUNT:
            raise MissionFormatError(f"line {number}: {len(fields)} fields, expected {FIELD_COUNT}")
        if _int_field(fields[0], "seq", f"line {number}") != len(rows):
            raise MissionFormatError(f"line {number}: seq {fields[0]}, expected {len(rows)}")
        rows.append((number, fields))
    return rows


def _read_home_line(number: int, fields: list[str]) -> tuple[float, float, float] | None:
    """Line 0's home (lat_deg, lon_deg, alt_amsl_m; NaN where unknown) if it looks like one:
    NAV_WAYPOINT (or Mission Planner's command 0) in an absolute frame. None: a real item."""
    where = f"line {number}"
    frame = _int_field(fields[2], "frame", where)
    command = _int_field(fields[3], "command", where)
    if not looks_like_home(MissionItem(seq=0, frame=frame, command=command)):
        return None
    return (
        _float_field(fields[8], "home latitude", where),
        _float_field(fields[9], "home longitude", where),
        _float_field(fields[10], "home altitude", where),
    )


def _list_kind(items: list[MissionItem], rows: list[tuple[int, list[str]]]) -> MissionType:
    """Which list the file holds: fence (5000-5004), rally (5100) or mission; never a mix."""

    def kind(item: MissionItem) -> MissionType:
        if item.command in FENCE_COMMANDS:
            return MissionType.FENCE
        if item.command in RALLY_COMMANDS:
            return MissionType.RALLY
        return MissionType.MISSION

    if not items:
        return MissionType.MISSION
    first = kind(items[0])
    for item, (number, _) in zip(items, rows, strict=True):
        if kind(item) != first:
            raise MissionFormatError(
                f"line {number}: a {kind(item).name.lower()} item (command {item.command}) in a "
                f"file of {first.name.lower()} items; a file holds one list"
            )
    return first


def _parse(text: str, autopilot: Autopilot | None) -> Mission:
    rows = _content_rows(text)
    notes: list[str] = []
    home = (math.nan, math.nan, math.nan)
    home_row = _read_home_line(*rows[0]) if rows else None
    body = rows[1:] if home_row is not None else rows
    if home_row is not None:
        home = home_row
    items = [replace(_parse_line(fields, f"line {n}"), seq=i) for i, (n, fields) in enumerate(body)]
    kind = _list_kind(items, body)
    if kind != MissionType.MISSION:
        listed = tuple(replace(item, mission_type=kind) for item in items)
        return Mission(
            fence=listed if kind == MissionType.FENCE else (),
            rally=listed if kind == MissionType.RALLY else (),
            home_lat_deg=home[0],
            home_lon_deg=home[1],
            home_alt_amsl_m=home[2],
            autopilot=Autopilot.GENERIC if autopilot is None else autopilot,
            extras={"notes": notes},
        )
    if rows and home_row is None:
        notes.append(
            f"line {rows[0][0]}: seq 0 (command {items[0].command}, frame {items[0].frame}) is a "
            "mission item, not a home line (NAV_WAYPOINT in an absolute frame)"
        )
    known_home = home_row is not None and all(math.isfinite(v) for v in home)
    if known_home and autopilot in (None, Autopilot.ARDUPILOT):
        n0, f0 = rows[0]
        placeholder = _parse_line(f0, f"line {n0}")
        if placeholder.command == 0:
            notes.append(f"line {n0}: Mission Planner's home (command 0) read as NAV_WAYPOINT")
            placeholder = replace(placeholder, command=MavCmd.NAV_WAYPOINT)
        items = [placeholder, *(replace(item, seq=item.seq + 1) for item in items)]
        home = (placeholder.lat_deg, placeholder.lon_deg, placeholder.z)
        stack = Autopilot.ARDUPILOT
    else:
        stack = Autopilot.GENERIC if autopilot in (None, Autopilot.ARDUPILOT) else autopilot
    fixed, note = with_one_current(items)
    home_flagged = home_row is not None and rows[0][1][1] == "1"
    if note and not (
        stack != Autopilot.ARDUPILOT and home_flagged and not any(i.current for i in items)
    ):
        notes.append(note)  # a current home line stands for the first item when it is dropped
    mission = Mission(
        items=fixed,
        home_lat_deg=home[0],
        home_lon_deg=home[1],
        home_alt_amsl_m=home[2],
        autopilot=stack,
        extras={"notes": notes},
    )
    if autopilot == Autopilot.ARDUPILOT and stack != Autopilot.ARDUPILOT:
        mission, changed = retarget(mission, Autopilot.ARDUPILOT)
        mission.extras["notes"] = [*notes, *changed]
    return mission


def loads(
    text: str, source_name: str = "<string>", *, autopilot: Autopilot | None = None
) -> Mission:
    """Parse WPL text; line 0 is the home only when it looks like one (:func:`looks_like_home`).

    With a home line, the mission is ArduPilot's (home placeholder at item 0), or PX4's with
    ``autopilot`` PX4 (the line is the planned home, not an item). Without one, every line is an
    item and the mission is generic (no home slot) unless ``autopilot`` asks for ArduPilot, when
    a placeholder is made at the first positioned item. A file of fence (5000-5004) or rally
    (5100) items reads into that list. What was changed is in ``extras["notes"]``.
    """
    try:
        return _parse(text, None if autopilot is None else Autopilot(autopilot))
    except InputError as exc:
        raise type(exc)(f"{source_name}: {exc}") from None


class ListFile:
    """A WPL file of one list (fence or rally), as MAVProxy's ``fence save`` / ``rally save``
    write them: the header, then the list's items from seq 0, with no home line."""

    HOLDS_FENCE = False

    def __init__(self, kind: MissionType, suffix: str) -> None:
        self.kind = kind
        self.SUFFIXES = (suffix,)
        self.LISTS = (kind,)

    def dumps(
        self, mission: Mission, *, strict: bool = False, options: WriteOptions = DEFAULT_OPTIONS
    ) -> str:
        """The WPL text of the ``kind`` list; the other lists raise with ``strict``."""
        others = [
            (k.name.lower(), len(mission.items_of(k)))
            for k in (MissionType.MISSION, MissionType.FENCE, MissionType.RALLY)
            if k != self.kind and mission.items_of(k)
        ]
        if strict and others:
            held = ", ".join(f"{name} ({n} items)" for name, n in others)
            raise MissionFormatError(
                f"a {self.SUFFIXES[0]} file holds only the {self.kind.name.lower()} list, not "
                f"the {held}; write a .plan or .geojson instead"
            )
        items = mission.items_of(self.kind)
        if not items:
            raise MissionFormatError(f"the mission has no {self.kind.name.lower()} items to write")
        return _list_text(items)

    def loads(
        self, text: str, source_name: str = "<string>", *, autopilot: Autopilot | None = None
    ) -> Mission:
        return loads(text, source_name, autopilot=autopilot)


FENCE_FILE = ListFile(MissionType.FENCE, ".fence.txt")
RALLY_FILE = ListFile(MissionType.RALLY, ".rally.txt")
