"""How the loaders we cannot run here read a QGC WPL 110 file, written down from their source.

- QGroundControl, ``MissionController::_loadTextMissionFile`` (mavlink/qgroundcontrol): for
  "QGC WPL 110" the planned home is line 0 whatever it holds; every later line is an item, its
  fields parsed with ``QString::toDouble`` (C locale, which reads ``NaN``).
- Mission Planner (ArduPilot/MissionPlanner, ``FlightPlanner.readQGC110wpfile`` ->
  ``WaypointFile.ReadWaypointFile``): line 0 is the home; fields go through
  ``double.Parse(..., CultureInfo.InvariantCulture)``, whose NaN symbol is ``NaN`` and which
  refuses ``nan``, ``inf`` and ``-nan`` (.NET Framework).

Each returns (home fields or None, items as (frame, command, params, lat, lon, alt, current)).
"""

from __future__ import annotations

import math
import re

WplItem = tuple[int, int, tuple[float, float, float, float], float, float, float, int]

_DOTNET_INVARIANT_NUMBER = re.compile(r"^[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$")
_DOTNET_NAN = "NaN"


def dotnet_double_parse(text: str) -> float:
    """``double.Parse(text, CultureInfo.InvariantCulture)``: digits, or the invariant ``NaN``."""
    if text == _DOTNET_NAN:
        return math.nan
    if not _DOTNET_INVARIANT_NUMBER.match(text):
        raise ValueError(f"double.Parse: {text!r} is not in a correct format")
    return float(text)


def _rows(text: str) -> list[list[str]]:
    lines = [ln for ln in text.split("\n") if ln.strip()]
    assert lines[0].split(" ") == ["QGC", "WPL", "110"]
    return [ln.split("\t") for ln in lines[1:]]


def _item(row: list[str], parse: object) -> WplItem:
    number = parse if callable(parse) else float
    params = (number(row[4]), number(row[5]), number(row[6]), number(row[7]))
    return (
        int(row[2]),
        int(row[3]),
        params,
        number(row[8]),
        number(row[9]),
        number(row[10]),
        int(row[1]),
    )


def qgc_reads(text: str) -> tuple[list[str], list[WplItem]]:
    """QGC: line 0 is the planned home; the rest are the items."""
    rows = _rows(text)
    return rows[0], [_item(r, float) for r in rows[1:]]


def mission_planner_reads(text: str) -> tuple[list[str], list[WplItem]]:
    """Mission Planner: line 0 is the home; every field through .NET's double.Parse."""
    rows = _rows(text)
    for row in rows:
        for field in row[4:11]:
            dotnet_double_parse(field)
    return rows[0], [_item(r, dotnet_double_parse) for r in rows[1:]]
