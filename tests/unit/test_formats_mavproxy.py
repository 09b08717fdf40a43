"""formats.mavproxy_text: MAVProxy's legacy fence-point and rally text, read into their lists."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from scoutgcs.errors import MissionFormatError
from scoutgcs.mission.fence import fence_shapes
from scoutgcs.mission.formats import mavproxy_text, reader_for_content
from scoutgcs.mission.items import MavCmd, MissionType

_LAT = st.floats(-89.9, 89.9).map(lambda v: round(v, 6))
_LON = st.floats(-179.9, 179.9).map(lambda v: round(v, 6))


@given(st.tuples(_LAT, _LON), st.lists(st.tuples(_LAT, _LON), min_size=3, max_size=12))
def test_fence_points_read_as_return_point_and_one_inclusion_polygon(ret, vertices):
    lines = [ret, *vertices, vertices[0]]
    text = "".join(f"{lat:.6f}\t{lon:.6f}\n" for lat, lon in lines)
    mission = mavproxy_text.loads_fence(text)
    shapes = fence_shapes(mission.fence)
    assert shapes.return_point is not None
    assert shapes.return_point[:2] == pytest.approx(ret, abs=1e-7)
    (polygon,) = shapes.polygons
    assert polygon.inclusion and len(polygon.vertices_deg) == len(vertices)
    for got, want in zip(polygon.vertices_deg, vertices, strict=True):
        assert got == pytest.approx(want, abs=1e-7)
    assert {i.mission_type for i in mission.fence} == {MissionType.FENCE}
    assert mission.extras["notes"] == []


@given(st.lists(st.tuples(_LAT, _LON, st.floats(0, 500).map(lambda v: round(v, 2))), min_size=1,
                max_size=10))  # fmt: skip
def test_rally_lines_read_as_rally_points_above_home(points):
    text = "".join(f"RALLY {lat:.6f}\t{lon:.6f}\t{alt:.2f}\t0\t0\t0\n" for lat, lon, alt in points)
    mission = mavproxy_text.loads_rally(text)
    assert [i.command for i in mission.rally] == [MavCmd.NAV_RALLY_POINT] * len(points)
    assert [i.z for i in mission.rally] == [alt for _, _, alt in points]
    assert [i.current for i in mission.rally] == [1] + [0] * (len(points) - 1)


def test_an_open_fence_says_the_last_point_was_taken_as_the_closing_point():
    text = "1 2\n1.1 2\n1.2 2.1\n1.0 2.2\n1.3 2.3\n"
    assert "closing point" in mavproxy_text.loads_fence(text).extras["notes"][0]


def test_rally_fields_without_a_mavlink_home_are_named_when_not_zero():
    mission = mavproxy_text.loads_rally("RALLY -35.36 149.16 60 40 0 0\n")
    assert "break_alt, land_dir and flags" in mission.extras["notes"][0]


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("1 2\n1 2 3\n", "line 2: 3 fields, expected 2"),
        ("1 2\n1.1 2\n1.2 2\n1 2\n", "4 points"),
        ("91 2\n1.1 2\n1.2 2\n1.3 2\n1.1 2\n", "line 1: latitude 91.0 is outside -90..90"),
        ("1 x\n", "not a number"),
    ],
)
def test_malformed_fence_files_are_refused_naming_the_line(text, expected):
    with pytest.raises(MissionFormatError) as info:
        mavproxy_text.loads_fence(text, "f.txt")
    assert str(info.value).startswith("f.txt: ") and expected in str(info.value)


def test_a_malformed_rally_line_is_refused_naming_it():
    with pytest.raises(MissionFormatError, match=r"r.txt: line 2: expected 'RALLY lat lon"):
        mavproxy_text.loads_rally("RALLY 1 2 3 4 5 6\nRALLY 1 2\n", "r.txt")


def test_content_that_is_no_known_form_is_refused_naming_what_was_expected():
    with pytest.raises(MissionFormatError, match=r"x.txt: not a mission, fence or rally file"):
        reader_for_content("hello world\n", "x.txt")
