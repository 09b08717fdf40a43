"""QGC WPL 110 text (``.waypoints``) <-> :class:`Mission`: the ArduPilot / Mission Planner format.

Twelve tab-separated fields per line (seq, current, frame, command, p1-p4, lat, lon, alt,
autocontinue), line 0 is home, LF endings. Latitude and longitude are written as exact decimal
degE7 with 8 places, so they read back to the same integer; other numbers use the shortest text
that reads back exactly. For PX4 missions (no home item) line 0 is still the home line and is not an
item. The format carries no fence or rally list and no autopilot: readers pass ``autopilot``.
"""

from __future__ import annotations

import math
from dataclasses import replace

from scoutgcs.config import WPL_MIN_DECIMALS
from scoutgcs.errors import InputError, MissionFormatError
from scoutgcs.mission.formats._util import degrees2e7, e7_text, float_text
from scoutgcs.mission.items import (
    GLOBAL_FRAMES,
    Autopilot,
    MavCmd,
    MavFrame,
    Mission,
    MissionItem,
    MissionType,
    check_item_count,
)

SUFFIXES = (".waypoints",)
HOLDS_FENCE = False

HEADER = "QGC WPL 110"
FIELD_COUNT = 12


def _line(fields: list[str]) -> str:
    return "\t".join(fields)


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
            *(float_text(p) for p in item.params),
            x,
            y,
            float_text(item.z),
            str(item.autocontinue),
        ]
    )


def _home_line(mission: Mission) -> str:
    def deg(value: float) -> str:
        return float_text(value, WPL_MIN_DECIMALS)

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
            float_text(mission.home_alt_amsl_m),
            "1",
        ]
    )


def dumps(mission: Mission, *, strict: bool = False) -> str:
    """The WPL text for the mission list; fence/rally raise with ``strict``, else are left out."""
    if strict and (mission.fence or mission.rally):
        raise MissionFormatError(
            f"QGC WPL cannot hold the fence ({len(mission.fence)} items) or rally "
            f"({len(mission.rally)} items); write a .plan or .geojson instead"
        )
    lines = [HEADER]
    if mission.autopilot == Autopilot.ARDUPILOT:
        lines += [_item_line(item, item.seq) for item in mission.items]
    else:
        lines.append(_home_line(mission))
        lines += [_item_line(item, item.seq + 1) for item in mission.items]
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


def _parse(text: str, autopilot: Autopilot) -> Mission:
    lines = [(n, raw.rstrip("\r")) for n, raw in enumerate(text.lstrip("\ufeff").split("\n"), 1)]
    content = [(n, line) for n, line in lines if line.strip() and not line.startswith("#")]
    if not content:
        raise MissionFormatError(f"empty file, expected a {HEADER!r} header")
    header_no, header = content[0]
    if header.strip() != HEADER:
        raise MissionFormatError(f"line {header_no}: expected {HEADER!r}, got {header.strip()!r}")
    # Count before parsing: a huge file is refused in a moment, not after every line is read.
    home_line = 0 if autopilot == Autopilot.ARDUPILOT else 1
    check_item_count(len(content) - 1 - home_line, MissionType.MISSION, autopilot)
    rows: list[tuple[int, list[str]]] = []
    for number, line in content[1:]:
        fields = line.split()
        if len(fields) != FIELD_COUNT:
            raise MissionFormatError(f"line {number}: {len(fields)} fields, expected {FIELD_COUNT}")
        if _int_field(fields[0], "seq", f"line {number}") != len(rows):
            raise MissionFormatError(f"line {number}: seq {fields[0]}, expected {len(rows)}")
        rows.append((number, fields))
    if not rows:
        return Mission(autopilot=autopilot)
    if autopilot == Autopilot.ARDUPILOT:
        items = tuple(_parse_line(fields, f"line {n}") for n, fields in rows)
        home = (items[0].lat_deg, items[0].lon_deg, items[0].z)
        if not items[0].has_position:
            raise MissionFormatError(f"line {rows[0][0]}: the home line needs a global frame")
        if len(items) > 1 and items[0].current and items[1].current:
            # PX4 files mark their first real item current after the home line.
            raise MissionFormatError(
                f"line {rows[1][0]}: a second item marked current after the home line; this looks "
                "like a PX4 file (read it with --autopilot px4)"
            )
    else:
        # Line 0 is the planned home only (QGC convention), not an item: NaN means "no home".
        n0, f0 = rows[0]
        home = (
            _float_field(f0[8], "home latitude", f"line {n0}"),
            _float_field(f0[9], "home longitude", f"line {n0}"),
            _float_field(f0[10], "home altitude", f"line {n0}"),
        )
        items = tuple(
            replace(_parse_line(fields, f"line {n}"), seq=i)
            for i, (n, fields) in enumerate(rows[1:])
        )
    return Mission(
        items=items,
        home_lat_deg=home[0],
        home_lon_deg=home[1],
        home_alt_amsl_m=home[2],
        autopilot=autopilot,
    )


def loads(
    text: str, source_name: str = "<string>", *, autopilot: Autopilot | None = None
) -> Mission:
    """Parse WPL text for ``autopilot`` (default ArduPilot: line 0 is the home item 0)."""
    try:
        return _parse(text, Autopilot.ARDUPILOT if autopilot is None else Autopilot(autopilot))
    except InputError as exc:
        raise type(exc)(f"{source_name}: {exc}") from None
