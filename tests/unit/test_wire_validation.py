"""MissionItem.validate: an item that passes can always be encoded as MISSION_ITEM_INT, and one
that cannot is refused with one line naming the item and the field."""

from __future__ import annotations

import math
import os
import re
import struct
from typing import Any

import pytest
from hypothesis import given
from hypothesis import strategies as st

from scoutgcs.errors import MissionFormatError
from scoutgcs.mission.items import (
    FLOAT32_MAX,
    WIRE_INT_RANGES,
    Mission,
    MissionItem,
)

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common

_MAV = common.MAVLink(None, srcSystem=1, srcComponent=1)
_FLOAT = st.floats(-FLOAT32_MAX, FLOAT32_MAX) | st.just(math.nan)


def _encodes(item: MissionItem) -> bool:
    try:
        _MAV.mission_item_int_encode(1, 1, *item.wire_fields().values()).pack(_MAV)
    except (struct.error, OverflowError):
        return False
    return True


@st.composite
def wire_items(draw: st.DrawFn) -> dict[str, Any]:
    """Non-positional items (frame 2) with every field drawn from within and beyond its type."""
    values: dict[str, Any] = {}
    for name, (lo, hi, _kind) in WIRE_INT_RANGES.items():
        values[name] = draw(st.integers(lo - 2, hi + 2) | st.integers(-(2**70), 2**70))
    values["frame"] = 2
    values["current"] = draw(st.integers(0, 1))
    values["autocontinue"] = draw(st.integers(0, 1))
    for name in ("param1", "param2", "param3", "param4", "z"):
        values[name] = draw(_FLOAT | st.floats(allow_nan=False))
    return values


@given(wire_items())
def test_an_item_that_validates_always_encodes_and_one_that_does_not_is_refused(
    values: dict[str, Any],
) -> None:
    item = MissionItem(**values)
    carried = _encodes(item) and not any(math.isinf(v) for v in (*item.params, item.z))
    try:
        item.validate()
    except MissionFormatError as exc:
        assert not carried, exc
        assert "\n" not in str(exc)
        return
    assert carried


@pytest.mark.parametrize(
    ("field", "value", "expected"),
    [
        ("frame", 300, "frame 300 is outside 0..255"),
        ("frame", -1, "frame -1 is outside 0..255"),
        ("command", 65536, "command 65536 is outside 0..65535"),
        ("seq", 70000, "seq 70000 is outside 0..65535"),
        ("mission_type", 256, "mission_type 256 is outside 0..255"),
        ("x", 2**31, "x 2147483648 is outside"),
        ("param1", 1e39, "param1 1e+39 does not fit a float32"),
        ("param3", math.inf, "param3 is inf; expected a finite number"),
        ("z", -math.inf, "z is -inf; expected a finite number"),
        ("param2", 1.5, None),
    ],
)
def test_a_field_the_wire_cannot_carry_is_named_in_one_line(
    field: str, value: float, expected: str | None
) -> None:
    item = MissionItem(**{"seq": 4, "frame": 2, "command": 16, field: value})
    if expected is None:
        item.validate()
        return
    with pytest.raises(MissionFormatError, match=re.escape(expected)) as info:
        item.validate(where="mission ")
    assert "\n" not in str(info.value)
    assert str(info.value).startswith(f"mission item {item.seq}: {field}")


def test_a_mission_holding_an_unencodable_item_cannot_be_built() -> None:
    bad = MissionItem(seq=0, frame=2, command=16, current=1, param1=1e39)
    with pytest.raises(MissionFormatError, match="mission item 0: param1"):
        Mission(items=(bad,))


def test_nan_stays_valid_as_mavlink_unset_on_params_and_non_positional_z() -> None:
    item = MissionItem(seq=0, frame=2, command=16, param1=math.nan, z=math.nan)
    item.validate()
    assert _encodes(item)


@pytest.mark.parametrize(
    ("home", "expected"),
    [
        ((47.0, 8.0, math.inf), "home altitude inf"),
        ((91.0, 8.0, 488.0), "home latitude 91"),
        ((47.0, -1e308, 488.0), "home longitude -1e+308"),
    ],
)
def test_a_planned_home_no_file_can_hold_is_refused(
    home: tuple[float, float, float], expected: str
) -> None:
    # An inf home altitude once reached the .plan writer and crashed json.dumps.
    with pytest.raises(MissionFormatError, match=re.escape(expected)):
        Mission(home_lat_deg=home[0], home_lon_deg=home[1], home_alt_amsl_m=home[2])
    Mission(home_lat_deg=math.nan, home_lon_deg=math.nan, home_alt_amsl_m=math.nan)
