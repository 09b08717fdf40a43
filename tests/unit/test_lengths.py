"""Heights as building data writes them: units, lists, ranges, decimal commas, exponents."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from scoutgcs.config import FEET_TO_M
from scoutgcs.geodata.lengths import LengthError, parse_count, parse_length_m


@pytest.mark.parametrize(
    ("text", "metres"),
    [
        ("150 ft", 150 * FEET_TO_M),
        ("150ft", 150 * FEET_TO_M),
        ("40'", 40 * FEET_TO_M),
        ("12'6\"", 12.5 * FEET_TO_M),
        ("45;50", 50.0),
        ("45, 50", 50.0),
        ("45,5", 45.5),
        ("45,50", 50.0),  # a decimal comma or a list: the taller reading
        ("4.5e1", 45.0),
        ("4.5e-1", 0.45),
        ("10-12", 12.0),
        ("10 - 12 m", 12.0),
        ("10 to 12", 12.0),
        ("12 m", 12.0),
        ("12 metres", 12.0),
        ("~10", 10.0),
        ("-45", -45.0),
    ],
)
def test_heights_in_the_forms_osm_and_geojson_use_read_as_metres(text: str, metres: float) -> None:
    assert parse_length_m(text) == pytest.approx(metres)


@pytest.mark.parametrize("text", ["tall", "12 km", "1e999", "12 m m", "nan", "inf"])
def test_a_value_that_is_no_length_is_refused(text: str) -> None:
    with pytest.raises(LengthError):
        parse_length_m(text)


def test_absent_heights_are_none_and_a_storey_count_takes_no_unit() -> None:
    assert parse_length_m(None) is None and parse_length_m("  ") is None
    assert parse_count("3;4") == 4.0
    with pytest.raises(LengthError):
        parse_count("4 m")


@given(
    values=st.lists(st.floats(0.1, 900.0, allow_nan=False), min_size=1, max_size=4),
    unit=st.sampled_from(["", " m", "m", " ft", "ft"]),
    separator=st.sampled_from([";", "; ", ", "]),
)
def test_a_list_of_heights_reads_as_its_highest(
    values: list[float], unit: str, separator: str
) -> None:
    factor = FEET_TO_M if "ft" in unit else 1.0
    text = separator.join(f"{v:.2f}{unit}" for v in values)
    expected = max(round(v, 2) for v in values) * factor
    assert parse_length_m(text) == pytest.approx(expected)
