"""formats.qgc_wpl: QGC WPL 110 text <-> Mission."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pytest
from hypothesis import given

from scoutgcs.errors import InputError, MissionFormatError
from scoutgcs.mission.formats import qgc_wpl
from scoutgcs.mission.formats.options import WriteOptions
from scoutgcs.mission.items import Autopilot, MavCmd, MissionType, looks_like_home
from scoutgcs.mission.retarget import retarget
from tests.strategies import missions, scout_mission

DATA = Path(__file__).resolve().parents[1] / "data" / "missions"


FOR_QGC = WriteOptions(loader="qgc")


@given(missions(with_fence=False))
def test_loads_dumps_round_trips_exactly_nan_included(mission):
    """For QGC and Mission Planner a PX4 file keeps its planned home on line 0: all of it reads
    back; the default (MAVProxy) form has no home line, so a PX4 mission reads back without one."""
    assert qgc_wpl.loads(qgc_wpl.dumps(mission, options=FOR_QGC), autopilot=mission.autopilot) == (
        mission
    )
    read = qgc_wpl.loads(qgc_wpl.dumps(mission), autopilot=mission.autopilot)
    if mission.autopilot == Autopilot.ARDUPILOT:
        assert read == mission
    elif not (mission.items and looks_like_home(mission.items[0])):
        # (A PX4 list that starts with what looks like a home line is read as having one.)
        assert read.items == mission.items and not read.has_home


@given(missions(with_fence=False))
def test_every_file_has_one_current_line_and_no_lowercase_nan(mission):
    for options in (FOR_QGC, WriteOptions(loader="mavproxy"), WriteOptions()):
        rows = [ln.split("\t") for ln in qgc_wpl.dumps(mission, options=options).split("\n")[1:-1]]
        assert sum(row[1] == "1" for row in rows) == (1 if rows else 0)
        assert not any(field in ("nan", "-nan", "inf") for row in rows for field in row)


@pytest.mark.parametrize(
    ("autopilot", "name", "options"),
    [
        ("ardupilot", "scout_ardupilot.waypoints", WriteOptions()),
        ("px4", "scout_px4.waypoints", FOR_QGC),
        ("px4", "scout_px4_mavproxy.waypoints", WriteOptions()),
    ],
)
def test_writer_matches_the_golden_file(autopilot, name, options):
    golden = (DATA / name).read_text(encoding="utf-8")
    mission = scout_mission(autopilot, with_fence=False)
    assert qgc_wpl.dumps(mission, options=options) == golden
    ap = Autopilot.ARDUPILOT if autopilot == "ardupilot" else Autopilot.PX4
    read = qgc_wpl.loads(golden, "golden", autopilot=ap)
    assert read.items == mission.items
    assert read == mission or not qgc_wpl.writes_home_line(mission, options)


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


def test_px4_line_0_is_the_takeoff_by_default_so_mavproxy_invents_no_waypoint():
    mission = scout_mission("px4", with_fence=False)
    lines = qgc_wpl.dumps(mission).split("\n")
    assert len(lines) == len(mission.items) + 2
    takeoff = lines[1].split("\t")
    assert takeoff[:4] == ["0", "1", "3", "22"]
    assert "MAVProxy" in (qgc_wpl.loader_note(mission) or "")


def test_px4_for_qgc_line_0_is_the_home_line_and_not_an_item():
    mission = scout_mission("px4", with_fence=False)
    lines = qgc_wpl.dumps(mission, options=FOR_QGC).split("\n")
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


def test_a_px4_file_read_without_autopilot_is_the_px4_mission_behind_a_home_placeholder():
    px4 = (DATA / "scout_px4.waypoints").read_text("utf-8")
    as_px4 = qgc_wpl.loads(px4, autopilot=Autopilot.PX4)
    plain = qgc_wpl.loads(px4)
    assert plain.autopilot == Autopilot.ARDUPILOT
    assert plain.items[0].command == MavCmd.NAV_WAYPOINT and plain.items[0].frame == 0
    assert [i.command for i in plain.items[1:]] == [i.command for i in as_px4.items]
    assert retarget(plain, Autopilot.PX4)[0] == as_px4


def _wpl(*rows: str) -> str:
    return "\n".join(["QGC WPL 110", *rows]) + "\n"


TAKEOFF_FIRST = _wpl(
    "0\t0\t3\t22\t0\t0\t0\t0\t0\t0\t10\t1",
    "1\t0\t3\t16\t0\t0\t0\t0\t47.3980000\t8.5460000\t10\t1",
    "2\t0\t2\t20\t0\t0\t0\t0\t0\t0\t0\t1",
)


def test_a_takeoff_on_line_0_is_a_mission_item_not_a_home():
    for autopilot in (None, Autopilot.PX4):
        mission = qgc_wpl.loads(TAKEOFF_FIRST, autopilot=autopilot)
        assert [int(i.command) for i in mission.items] == [22, 16, 20]
        assert not mission.has_home
        assert any("line 2: seq 0 (command 22" in note for note in mission.extras["notes"])


def test_a_takeoff_on_line_0_read_for_ardupilot_gets_a_placeholder_at_the_first_position():
    mission = qgc_wpl.loads(TAKEOFF_FIRST, autopilot=Autopilot.ARDUPILOT)
    assert [int(i.command) for i in mission.items] == [16, 22, 16, 20]
    assert (mission.items[0].x, mission.items[0].y) == (473980000, 85460000)
    assert mission.items[1:] == tuple(
        replace(item, seq=item.seq + 1, current=0)
        for item in qgc_wpl.loads(TAKEOFF_FIRST, autopilot=Autopilot.PX4).items
    )
    assert any("first positioned item" in note for note in mission.extras["notes"])


@pytest.mark.parametrize("currents", [(0, 0, 0), (1, 1, 0), (0, 0, 1)])
def test_current_flags_are_advisory_the_first_item_is_made_current_and_said_once(currents):
    rows = TAKEOFF_FIRST.split("\n")
    for line_no, current in enumerate(currents, start=1):
        fields = rows[line_no].split("\t")
        fields[1] = str(current)
        rows[line_no] = "\t".join(fields)
    mission = qgc_wpl.loads("\n".join(rows), autopilot=Autopilot.PX4)
    assert [i.current for i in mission.items] == [1, 0, 0]
    said = [n for n in mission.extras["notes"] if "marked current" in n]
    assert len(said) == 1


def test_mission_planner_home_command_0_is_read_as_nav_waypoint():
    text = _wpl(
        "0\t1\t0\t0\t0\t0\t0\t0\t-35.3632620\t149.1652300\t584.09\t1",
        "1\t0\t3\t22\t0\t0\t0\t0\t0\t0\t20\t1",
    )
    mission = qgc_wpl.loads(text)
    assert mission.items[0].command == MavCmd.NAV_WAYPOINT
    assert mission.home_alt_amsl_m == 584.09
    assert any("command 0" in note for note in mission.extras["notes"])


FENCE_WPL = _wpl(
    "0\t0\t0\t5000\t0\t0\t0\t0\t-35.36\t149.16\t0\t1",
    *(
        f"{i}\t0\t0\t5001\t3\t0\t0\t0\t{lat}\t{lon}\t0\t1"
        for i, (lat, lon) in enumerate(
            [(-35.35, 149.15), (-35.37, 149.15), (-35.36, 149.17)], start=1
        )
    ),
)


def test_a_wpl_file_of_fence_items_reads_into_the_fence_list():
    mission = qgc_wpl.loads(FENCE_WPL)
    assert mission.items == () and mission.rally == ()
    assert [int(i.command) for i in mission.fence] == [5000, 5001, 5001, 5001]
    assert {i.mission_type for i in mission.fence} == {MissionType.FENCE}
    assert qgc_wpl.FENCE_FILE.loads(qgc_wpl.FENCE_FILE.dumps(mission)).fence == mission.fence


def test_a_wpl_file_of_rally_items_reads_into_the_rally_list_and_writes_back():
    text = _wpl(
        "0\t0\t3\t5100\t0\t0\t0\t0\t-35.36\t149.16\t50\t1",
        "1\t0\t3\t5100\t0\t0\t0\t0\t-35.37\t149.17\t60\t1",
    )
    mission = qgc_wpl.loads(text)
    assert [i.z for i in mission.rally] == [50.0, 60.0] and mission.items == ()
    written = qgc_wpl.RALLY_FILE.dumps(mission)
    assert written.startswith("QGC WPL 110\n0\t") and qgc_wpl.loads(written).rally == mission.rally


def test_a_fence_item_among_mission_items_is_refused_naming_its_line():
    text = TAKEOFF_FIRST + "3\t0\t0\t5001\t3\t0\t0\t0\t-35.35\t149.15\t0\t1\n"
    with pytest.raises(MissionFormatError, match=r"line 5: a fence item \(command 5001\)"):
        qgc_wpl.loads(text, "mixed.txt")


@given(missions(autopilot=Autopilot.PX4, with_fence=False))
def test_without_a_home_line_every_line_is_an_item(mission):
    lines = qgc_wpl.dumps(mission, options=FOR_QGC).split("\n")
    del lines[1]  # the home line
    renumbered = "\n".join(
        [lines[0], *("\t".join([str(i), *ln.split("\t")[1:]]) for i, ln in enumerate(lines[1:-1]))]
    )
    read = qgc_wpl.loads(renumbered, autopilot=Autopilot.PX4)
    first_is_home = bool(mission.items) and looks_like_home(mission.items[0])
    expected = mission.items[1:] if first_is_home else mission.items
    assert len(read.items) == len(expected)
    assert [(i.command, i.x, i.y) for i in read.items] == [(i.command, i.x, i.y) for i in expected]


def test_a_px4_download_with_an_unknown_home_reads_every_item_with_no_home():
    text = _wpl(
        "0\t1\t0\t16\t0\t0\t0\t0\tnan\tnan\tnan\t1",
        "1\t1\t3\t22\t0\t0\t0\tnan\t47.39\t8.54\t10\t1",
        "2\t0\t3\t16\t0\t0\t0\tnan\t47.40\t8.55\t10\t1",
    )
    mission = qgc_wpl.loads(text)
    assert not mission.has_home and [int(i.command) for i in mission.items] == [22, 16]
    ap = qgc_wpl.loads(text, autopilot=Autopilot.ARDUPILOT)
    assert (ap.items[0].x, ap.items[0].y) == (473900000, 85400000)
