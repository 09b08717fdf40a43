"""Counts and durations read correctly in every message."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from scoutgcs.wording import counted, duration_text, list_count


@pytest.mark.parametrize(
    ("n", "noun", "expected"),
    [(0, "item", "0 items"), (1, "item", "1 item"), (2, "waypoint", "2 waypoints")],
)
def test_counted_uses_the_singular_only_for_one(n: int, noun: str, expected: str) -> None:
    assert counted(n, noun) == expected


def test_counted_takes_an_irregular_plural() -> None:
    assert counted(3, "entry", "entries") == "3 entries" and counted(1, "entry") == "1 entry"


@pytest.mark.parametrize(
    ("duration_s", "expected"), [(0.0004, "under 1 ms"), (0.04, "40 ms"), (2.46, "2.5 s")]
)
def test_duration_text_reads_short_times_in_milliseconds(duration_s: float, expected: str) -> None:
    assert duration_text(duration_s) == expected


@given(st.floats(0.0, 1e5))
def test_a_positive_duration_never_reads_as_zero_seconds(duration_s: float) -> None:
    text = duration_text(duration_s)
    assert text not in ("0 ms", "0 s", "0.0 s", "0.00 s")
    assert text.endswith(" ms") or text.endswith(" s")


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (("mission", 6, True), "5 mission items (+ the home at seq 0: 6 on the vehicle)"),
        (("mission", 2, True), "1 mission item (+ the home at seq 0: 2 on the vehicle)"),
        (("mission", 6, False), "6 mission items"),
        (("fence", 4, True), "4 fence items"),
        (("rally", 1, False), "1 rally item"),
    ],
)
def test_list_count_counts_as_qgroundcontrol_and_names_the_home(
    args: tuple[str, int, bool], expected: str
) -> None:
    assert list_count(*args) == expected
