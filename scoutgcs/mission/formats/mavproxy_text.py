"""MAVProxy's legacy fence and rally text files -> the fence / rally lists of a :class:`Mission`.

Before fences and rally points travelled as mission items, MAVProxy (and ArduPilot's autotest
data) kept them as plain text, and pymavlink's loaders still read both forms (protocol.md C2):

- fence: one ``lat lon`` pair per line; the first is the breach return point, then the polygon's
  vertices, and the last line repeats the first vertex (the closing point);
- rally: ``RALLY lat lon alt break_alt land_dir flags`` per line, alt above home in metres.

They are read only; scoutgcs writes the lists back as MAVProxy writes them today (WPL files of
fence or rally items, :data:`qgc_wpl.FENCE_FILE` / :data:`qgc_wpl.RALLY_FILE`).
"""

from __future__ import annotations

from scoutgcs.errors import InputError, MissionFormatError
from scoutgcs.mission.fence import FencePolygon, FenceShapes, fence_items
from scoutgcs.mission.formats._util import degrees2e7
from scoutgcs.mission.items import Autopilot, MavCmd, MavFrame, Mission, MissionItem, MissionType

FENCE_MIN_LINES = 5
"""Return point, at least three vertices, closing point."""
RALLY_FIELDS = 7
RALLY_KEYWORD = "RALLY"


def _lines(text: str) -> list[tuple[int, list[str]]]:
    out = []
    for number, raw in enumerate(text.lstrip("\ufeff").split("\n"), 1):
        line = raw.strip()
        if line and not line.startswith("#"):
            out.append((number, line.split()))
    return out


_LIMIT_DEG = {"latitude": 90.0, "longitude": 180.0}


def _degrees(text: str, name: str, where: str) -> int:
    try:
        value = float(text)
    except ValueError:
        raise MissionFormatError(f"{where}: {name} {text!r} is not a number") from None
    limit = _LIMIT_DEG[name]
    if not -limit <= value <= limit:
        raise MissionFormatError(f"{where}: {name} {value} is outside -{limit:g}..{limit:g}")
    return degrees2e7(value, f"{where} {name}")


def looks_like_fence(text: str) -> bool:
    """First content line is two numbers (pymavlink's test for the legacy fence form)."""
    lines = _lines(text)
    if not lines:
        return False
    first = lines[0][1]
    try:
        return len(first) == 2 and all(isinstance(float(v), float) for v in first)
    except ValueError:
        return False


def looks_like_rally(text: str) -> bool:
    lines = _lines(text)
    return bool(lines) and lines[0][1][0].upper() == RALLY_KEYWORD


def loads_fence(text: str, source_name: str = "<string>") -> Mission:
    """The legacy fence text as a fence list: NAV_FENCE_RETURN_POINT, then one inclusion polygon."""
    try:
        points = []
        for number, fields in _lines(text):
            where = f"line {number}"
            if len(fields) != 2:
                raise MissionFormatError(
                    f"{where}: {len(fields)} fields, expected 2 (lat lon) in a fence point file"
                )
            points.append(
                (_degrees(fields[0], "latitude", where), _degrees(fields[1], "longitude", where))
            )
        if len(points) < FENCE_MIN_LINES:
            raise MissionFormatError(
                f"{len(points)} points; a fence point file needs at least {FENCE_MIN_LINES} "
                "(return point, 3 vertices, closing point)"
            )
        notes = []
        vertices, closing = points[1:-1], points[-1]
        if closing != vertices[0]:
            notes.append(
                "the last point does not repeat the first vertex; it is taken as the closing "
                "point and left out, as pymavlink does"
            )
        deg = [(lat / 1e7, lon / 1e7) for lat, lon in vertices]
        ret = points[0]
        items = fence_items(
            FenceShapes(
                polygons=(FencePolygon(True, tuple(deg)),),
                return_point=(ret[0] / 1e7, ret[1] / 1e7, 0.0),
            )
        )
    except InputError as exc:
        raise type(exc)(f"{source_name}: {exc}") from None
    return Mission(fence=items, autopilot=Autopilot.GENERIC, extras={"notes": notes})


def loads_rally(text: str, source_name: str = "<string>") -> Mission:
    """The legacy rally text as a rally list of NAV_RALLY_POINT items (altitude above home)."""
    try:
        items: list[MissionItem] = []
        extra_lines = []
        for number, fields in _lines(text):
            where = f"line {number}"
            if fields[0].upper() != RALLY_KEYWORD or len(fields) != RALLY_FIELDS:
                raise MissionFormatError(
                    f"{where}: expected 'RALLY lat lon alt break_alt land_dir flags' "
                    f"({RALLY_FIELDS} fields), got {len(fields)} fields"
                )
            try:
                alt_m, *rest = (float(v) for v in fields[3:])
            except ValueError:
                raise MissionFormatError(
                    f"{where}: alt/break_alt/land_dir/flags must be numbers"
                ) from None
            if any(rest):
                extra_lines.append(number)
            items.append(
                MissionItem(
                    seq=len(items),
                    frame=MavFrame.GLOBAL_RELATIVE_ALT,
                    command=MavCmd.NAV_RALLY_POINT,
                    current=int(not items),
                    autocontinue=0,
                    x=_degrees(fields[1], "latitude", where),
                    y=_degrees(fields[2], "longitude", where),
                    z=alt_m,
                    mission_type=MissionType.RALLY,
                )
            )
        if not items:
            raise MissionFormatError("no RALLY lines")
    except InputError as exc:
        raise type(exc)(f"{source_name}: {exc}") from None
    notes = []
    if extra_lines:
        notes.append(
            f"lines {extra_lines}: break_alt, land_dir and flags have no field in a MAVLink rally "
            "item (NAV_RALLY_POINT) and are not kept"
        )
    return Mission(rally=tuple(items), autopilot=Autopilot.GENERIC, extras={"notes": notes})
