"""formats.qgc_wpl: QGC WPL 110 text <-> Mission."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import given

from scoutgcs.errors import InputError, MissionFormatError
from scoutgcs.mission.formats import qgc_wpl
from scoutgcs.mission.items import Autopilot, MavCmd
from tests.strategies import missions, scout_mission

DATA = Path(__file__).resolve().parents[1] / "data" / "missions"


@given(missions(with_fence=False))
def test_loads_dumps_round_trips_exactly_nan_included(mission):
    assert qgc_wpl.loads(qgc_wpl.dumps(mission), autopilot=mission.autopilot) == mission


@pytest.mark.parametrize("autopilot", ["ardupilot", "px4"])
def test_writer_matches_the_golden_file(autopilot):
    golden = (DATA / f"scout_{autopilot}.waypoints").read_text(encoding="utf-8")
    mission = scout_mission(autopilot, with_fence=False)
    assert qgc_wpl.dumps(mission) == golden
    ap = Autopilot.ARDUPILOT if autopilot == "ardupilot" else Autopilot.PX4
    assert qgc_wpl.loads(golden, "golden", autopilot=ap) == mission


def test_layout_is_header_then_twelve_tab_separated_fields_with_lf_endings():
    text = qgc_wpl.dumps(scout_mission("ardupilot", with_fence=False))
    lines = text.split("\n")
    assert lines[0] == "QGC WPL 110"
    assert lines[-1] == "" and "\r" not in text
    assert all(len(line.split("\t")) == 12 for line in lines[1:-1])


def test_latitude_and_longitude_have_eight_decimals():
    text = qgc_wpl.dumps(scout_mission("ardupilot", with_fence=False))
    home = text.split("\n")[1].split("\t")
    assert home[:4] == ["0", "1", "0", "16"]
    assert all(len(field.split(".")[1]) == 8 for field in home[8:10])


def test_ardupilot_line_0_is_item_0_the_home():
    mission = scout_mission("ardupilot", with_fence=False)
    lines = qgc_wpl.dumps(mission).split("\n")
    assert len(lines) == len(mission.items) + 2
    assert lines[2].split("\t")[3] == str(int(MavCmd.NAV_TAKEOFF))


def test_px4_line_0_is_the_home_line_and_not_an_item():
    mission = scout_mission("px4", with_fence=False)
    lines = qgc_wpl.dumps(mission).split("\n")
    assert len(lines) == len(mission.items) + 3
    home = lines[1].split("\t")
    assert home[3] == "16" and float(home[10]) == mission.home_alt_amsl_m
    takeoff = lines[2].split("\t")
    assert (takeoff[0], takeoff[3]) == ("1", "22")
    read = qgc_wpl.loads("\n".join(lines), autopilot=Autopilot.PX4)
    assert read.items[0].command == MavCmd.NAV_TAKEOFF and read.items[0].seq == 0


def test_reader_tolerates_crlf_blank_lines_and_comments():
    mission = scout_mission("ardupilot", with_fence=False)
    lines = qgc_wpl.dumps(mission).split("\n")
    messy = "\r\n".join([lines[0], "", "# planned by hand", *lines[1:3], "   ", *lines[3:]])
    assert qgc_wpl.loads(messy) == mission


def test_fence_and_rally_are_left_out_unless_strict():
    mission = scout_mission("ardupilot")
    assert qgc_wpl.loads(qgc_wpl.dumps(mission)).items == mission.items
    with pytest.raises(MissionFormatError, match="cannot hold the fence"):
        qgc_wpl.dumps(mission, strict=True)


def _error(text: str) -> str:
    with pytest.raises(InputError) as info:
        qgc_wpl.loads(text, "bad.waypoints")
    message = str(info.value)
    assert message.startswith("bad.waypoints: ") and "\n" not in message
    return message


def _golden_lines() -> list[str]:
    return qgc_wpl.dumps(scout_mission("ardupilot", with_fence=False)).split("\n")


def test_an_eleven_column_line_is_refused_naming_the_line():
    lines = _golden_lines()
    lines[3] = "\t".join(lines[3].split("\t")[:11])
    assert "line 4: 11 fields, expected 12" in _error("\n".join(lines))


def test_latitude_91_is_refused_naming_the_line():
    lines = _golden_lines()
    fields = lines[5].split("\t")
    fields[8] = "91.00000000"
    lines[5] = "\t".join(fields)
    message = _error("\n".join(lines))
    assert "line 6" in message and "latitude" in message


def test_nan_altitude_is_refused():
    lines = _golden_lines()
    fields = lines[5].split("\t")
    fields[10] = "nan"
    lines[5] = "\t".join(fields)
    assert "altitude" in _error("\n".join(lines))


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("", "empty"),
        ("QGC WPL 120\n", "expected 'QGC WPL 110'"),
        ("QGC WPL 110\n1\t0\t0\t16\t0\t0\t0\t0\t1\t2\t3\t1\n", "seq 1, expected 0"),
        ("QGC WPL 110\n0\t0\t0\t16\t0\t0\t0\t0\t1\t2\tx\t1\n", "altitude 'x'"),
        ("QGC WPL 110\n0\t2\t0\t16\t0\t0\t0\t0\t1\t2\t3\t1\n", "current 2"),
    ],
)
def test_malformed_files_are_refused(text, expected):
    assert expected in _error(text)


def test_header_only_is_an_empty_mission():
    assert qgc_wpl.loads("QGC WPL 110\n").items == ()


def test_a_mission_planner_file_keeps_each_line_in_its_own_frame():
    # Hand-written in Mission Planner's style: CRLF, 6 decimals, a blank line, frames 0/3/10/2.
    mission = qgc_wpl.loads((DATA / "mission_planner_mixed_frames.waypoints").read_text("utf-8"))
    assert [int(i.frame) for i in mission.items] == [0, 3, 10, 0, 2]
    assert [int(i.command) for i in mission.items] == [16, 22, 16, 16, 20]
    assert (mission.items[2].x, mission.items[2].y, mission.items[2].z) == (
        -353615530,
        1491639560,
        30.0,
    )
    assert (mission.home_lat_deg, mission.home_alt_amsl_m) == (-35.363262, 584.09)
    assert mission.items[3].param1 == 2.0


def test_a_px4_file_read_as_ardupilot_says_which_autopilot_it_looks_like():
    px4 = (DATA / "scout_px4.waypoints").read_text("utf-8")
    with pytest.raises(
        MissionFormatError, match=r"line 3: .*looks like a PX4 file.*--autopilot px4"
    ):
        qgc_wpl.loads(px4)
    assert qgc_wpl.loads(px4, autopilot=Autopilot.PX4).autopilot == Autopilot.PX4
