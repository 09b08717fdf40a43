"""Heights as OpenStreetMap and GeoJSON building data really write them.

``height`` is metres by the OSM convention, but real files carry units (``12 m``, ``150 ft``,
``40'``, ``12'6"``), lists and ranges (``45;50``, ``10-12``), decimal commas (``45,5``) and
exponents (``4.5e1``). Every reading that could be meant is considered and the highest one is
taken: an obstacle read too tall costs a detour, one read too short costs the vehicle.
"""

from __future__ import annotations

import math
import re

from scoutgcs.config import FEET_TO_M

__all__ = ["LengthError", "parse_count", "parse_length_m"]

_NUMBER = r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?"
_PART = re.compile(rf"^~?\s*({_NUMBER})\s*([a-z'\"’]*)\.?$")
_FEET_INCHES = re.compile(r"^~?\s*(\d+(?:\.\d+)?)\s*['’]\s*(\d+(?:\.\d+)?)\s*(?:\"|''|in)?$")
_SEPARATORS = re.compile(r"\s*;\s*|\s*,\s+|(?<=[\d.'\"mst])\s*(?:-|–|\bto\b)\s*(?=[~\d.])")
_DECIMAL_COMMA = re.compile(r"(?<=\d),(?=\d)")
_UNIT_M: dict[str, float] = {
    "": 1.0,
    "m": 1.0,
    "meter": 1.0,
    "meters": 1.0,
    "metre": 1.0,
    "metres": 1.0,
    "ft": FEET_TO_M,
    "feet": FEET_TO_M,
    "foot": FEET_TO_M,
    "'": FEET_TO_M,
    "’": FEET_TO_M,
}


class LengthError(ValueError):
    """A value that is not a length; the message says what it is instead."""


def _parts(text: str) -> list[str]:
    return [p for p in _SEPARATORS.split(text.strip().lower()) if p]


def _readings(text: str) -> list[str]:
    """``45,5`` is 45.5 (a decimal comma) or the list 45 and 5: both readings are kept."""
    readings = [text]
    if _DECIMAL_COMMA.search(text):
        readings.append(_DECIMAL_COMMA.sub(".", text))
        readings.append(_DECIMAL_COMMA.sub("; ", text))
    return readings


def _part_value(part: str, unit_default: str) -> tuple[float, str]:
    feet_inches = _FEET_INCHES.match(part)
    if feet_inches:
        feet, inches = (float(g) for g in feet_inches.groups())
        return (feet + inches / 12.0) * FEET_TO_M, "ft"
    match = _PART.match(part)
    if match is None:
        raise LengthError(f"{part!r} is not a number with an optional unit")
    unit = match.group(2)
    if unit not in _UNIT_M:
        raise LengthError(f"unit {unit!r} is not one of m, ft")
    return float(match.group(1)) * _UNIT_M[unit or unit_default], unit


def parse_length_m(value: object) -> float | None:
    """The length ``value`` stands for, in metres (the highest of a list or range); None when it
    is absent (None or blank). LengthError when it is not a finite length."""
    if value is None:
        return None
    if isinstance(value, bool):
        raise LengthError(f"{value!r} is not a number")
    if isinstance(value, int | float):
        number = float(value)
        if not math.isfinite(number):
            raise LengthError(f"{value!r} is not a finite number")
        return number
    if not isinstance(value, str):
        raise LengthError(f"{value!r} is not a number or text")
    if not value.strip():
        return None
    tops: list[float] = []
    errors: list[LengthError] = []
    for reading in _readings(value):
        parts = _parts(reading)
        # "10-12 m": a unit written once applies to every number before it.
        matches = (_PART.match(p) for p in reversed(parts))
        last_unit = next((m.group(2) for m in matches if m and m.group(2)), "")
        try:
            values = [_part_value(p, last_unit if last_unit in _UNIT_M else "")[0] for p in parts]
        except LengthError as exc:
            errors.append(exc)
            continue
        if values and all(math.isfinite(v) for v in values):
            tops.append(max(values))
        else:
            errors.append(LengthError(f"{value!r} is not a finite length"))
    if not tops:
        raise errors[0] if errors else LengthError(f"{value!r} is not a length")
    return max(tops)


def parse_count(value: object) -> float | None:
    """A storey count (``5``, ``5.5``, ``3;4``: the highest); None when absent."""
    if isinstance(value, str) and re.search(r"[a-z'\"]", value.strip().lower()):
        raise LengthError(f"{value!r} is not a number of storeys")
    return parse_length_m(value)
