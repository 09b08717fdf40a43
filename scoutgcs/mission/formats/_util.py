"""Helpers the format modules share: strict JSON number reading and degE7 text."""

from __future__ import annotations

import math
from decimal import Decimal

from scoutgcs.errors import MissionFormatError
from scoutgcs.mission.items import DEG_E7, deg2e7


def number(value: object, where: str, *, allow_null: bool = False) -> float:
    """A JSON number as float (``null`` -> NaN when allowed); booleans and strings are refused."""
    if value is None and allow_null:
        return math.nan
    if isinstance(value, bool) or not isinstance(value, int | float):
        expected = "a number or null" if allow_null else "a number"
        raise MissionFormatError(f"{where}: expected {expected}, got {value!r}")
    return float(value)


def integer(value: object, where: str) -> int:
    """A JSON integer (``3`` or ``3.0``); anything else is refused."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise MissionFormatError(f"{where}: expected an integer, got {value!r}")
    if isinstance(value, float) and not value.is_integer():
        raise MissionFormatError(f"{where}: expected an integer, got {value!r}")
    return int(value)


def json_float(value: float) -> float | None:
    """NaN -> ``null`` (JSON has no NaN); everything else as is."""
    return None if math.isnan(value) else float(value)


def degrees2e7(value: float, where: str) -> int:
    """Degrees (from a file) to degE7, refusing NaN and infinities before rounding."""
    if not math.isfinite(value):
        raise MissionFormatError(f"{where}: expected finite degrees, got {value}")
    if abs(value) > MAX_ABS_DEG:  # 1e308 degrees would overflow when scaled to degE7
        raise MissionFormatError(f"{where}: {value:g} deg is outside -180..180")
    return deg2e7(value)


MAX_ABS_DEG = 180.0


def e7_text(value_e7: int, decimals: int) -> str:
    """degE7 as exact decimal degrees with ``decimals`` (>= 7) places: no float rounding at all."""
    sign = "-" if value_e7 < 0 else ""
    whole, frac = divmod(abs(value_e7), int(DEG_E7))
    return f"{sign}{whole}.{frac:07d}{'0' * (decimals - 7)}"


def float_text(value: float, min_decimals: int = 1) -> str:
    """The shortest positional text that reads back as exactly ``value`` (``nan`` for NaN)."""
    if math.isnan(value):
        return "nan"
    if math.isinf(value):
        return "inf" if value > 0 else "-inf"
    text = format(Decimal(repr(value)), "f")
    if "." not in text:
        text += "."
    decimals = len(text.split(".")[1])
    return text + "0" * max(0, min_decimals - decimals)
