"""`scoutgcs export`: convert between mission formats, in-process through main(argv)."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import pytest

from scoutgcs.cli import main
from scoutgcs.errors import EXIT_BAD_INPUT, EXIT_OK
from scoutgcs.mission.formats import qgc_plan, read_mission
from scoutgcs.mission.items import Autopilot, MissionType
from tests.strategies import scout_mission

DATA = Path(__file__).resolve().parents[1] / "data" / "missions"


@pytest.fixture
def plan_file(tmp_path: Path) -> Path:
    target = tmp_path / "scout.plan"
    shutil.copy(DATA / "scout_ardupilot.plan", target)
    return target


def test_export_plan_to_every_format_keeps_the_mission(plan_file, tmp_path, capsys):
    outs = [tmp_path / "out.geojson", tmp_path / "out.plan", tmp_path / "out.waypoints"]
    argv = ["export", str(plan_file)] + [arg for o in outs for arg in ("-o", str(o))]
    assert main(argv) == EXIT_OK
    original = read_mission(plan_file)
    assert read_mission(outs[0]) == original
    assert read_mission(outs[1]) == original
    assert read_mission(outs[2]).items == original.items
    assert "cannot hold the fence and rally" in capsys.readouterr().err


def test_export_json_summary_goes_to_stdout(plan_file, tmp_path, capsys):
    out = tmp_path / "x.geojson"
    assert main(["export", str(plan_file), "-o", str(out), "--json"]) == EXIT_OK
    summary = json.loads(capsys.readouterr().out)
    assert summary["autopilot"] == "ardupilot"
    assert summary["fence_items"] > 0 and summary["outputs"] == [str(out)]


def test_strict_export_to_waypoints_refuses_to_drop_the_fence(plan_file, tmp_path, capsys):
    out = tmp_path / "x.waypoints"
    assert main(["export", str(plan_file), "-o", str(out), "--strict"]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(out) in err
    assert not out.exists()


def test_waypoints_input_takes_the_autopilot_option(tmp_path):
    src = tmp_path / "px4.waypoints"
    shutil.copy(DATA / "scout_px4.waypoints", src)
    out = tmp_path / "px4.plan"
    assert main(["export", str(src), "-o", str(out), "--autopilot", "px4"]) == EXIT_OK
    mission = read_mission(out)
    assert mission.autopilot == Autopilot.PX4
    assert mission.items == read_mission(src, autopilot=Autopilot.PX4).items


@pytest.mark.parametrize(
    ("name", "content", "expected"),
    [
        ("trunc.plan", '{"fileType": "Plan", "version": 1, "miss', "line 1"),
        ("empty.waypoints", "", "empty"),
        ("short.waypoints", "QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t1\t2\t3\n", "line 2"),
        ("complex.plan", None, "mission item 1"),
    ],
)
def test_bad_input_exits_3_with_one_line_and_leaves_outputs_untouched(
    tmp_path, capsys, name, content, expected
):
    src = tmp_path / name
    if content is None:
        body = json.loads((DATA / "scout_px4.plan").read_text(encoding="utf-8"))
        body["mission"]["items"][1] = {"type": "ComplexItem", "complexItemType": "StructureScan"}
        content = json.dumps(body)
    src.write_text(content, encoding="utf-8")
    out = tmp_path / "existing.geojson"
    out.write_text("precious", encoding="utf-8")
    assert main(["export", str(src), "-o", str(out)]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert str(src) in err and expected in err
    assert "Traceback" not in err
    assert out.read_text(encoding="utf-8") == "precious"
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([name, "existing.geojson"])


def test_unknown_suffix_and_missing_file_exit_3(plan_file, tmp_path, capsys):
    assert main(["export", str(plan_file), "-o", str(tmp_path / "x.gpx")]) == EXIT_BAD_INPUT
    assert "unknown mission file suffix '.gpx'" in capsys.readouterr().err
    assert main(["export", str(tmp_path / "nope.plan"), "-o", str(tmp_path / "x.plan")]) == 3
    assert "no such file" in capsys.readouterr().err


def test_one_bad_output_means_no_output_is_written(plan_file, tmp_path):
    good = tmp_path / "good.geojson"
    bad = tmp_path / "bad.waypoints"
    argv = ["export", str(plan_file), "-o", str(good), "-o", str(bad), "--strict"]
    assert main(argv) == EXIT_BAD_INPUT
    assert not good.exists() and not bad.exists()


def test_output_into_a_missing_directory_exits_3_naming_it_and_writes_nothing(
    plan_file, tmp_path, capsys
):
    first = tmp_path / "first.geojson"
    out = tmp_path / "no" / "such" / "dir.plan"
    assert main(["export", str(plan_file), "-o", str(first), "-o", str(out)]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip()
    assert f"directory {out.parent} does not exist" in err and len(err.splitlines()) == 1
    assert not first.exists()


def test_output_that_is_a_directory_exits_3_and_writes_nothing(plan_file, tmp_path, capsys):
    first = tmp_path / "first.waypoints"
    taken = tmp_path / "taken.plan"
    taken.mkdir()
    assert main(["export", str(plan_file), "-o", str(first), "-o", str(taken)]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip()
    assert "taken.plan: is a directory" in err and len(err.splitlines()) == 1
    assert not first.exists()


SMALL_CITY = "builtin:city-block?size=100&seed=2"
PLAN_ARGS = ["plan", "--map", SMALL_CITY, "--start", "5,5", "--target", "95,95"]
ORIGIN = "47.3977,8.5456,488"


def test_export_from_a_path_file_equals_planning_straight_to_a_mission(tmp_path, capsys):
    direct, path_json, exported = tmp_path / "d.plan", tmp_path / "p.json", tmp_path / "e.plan"
    argv = [*PLAN_ARGS, "--origin", ORIGIN, "-o", str(direct), "-o", str(path_json)]
    assert main(argv) == EXIT_OK
    assert main(["export", str(path_json), "-o", str(exported)]) == EXIT_OK
    assert read_mission(exported) == read_mission(direct)  # geofence from the named map included
    assert read_mission(exported).fence


def test_export_from_a_path_file_without_origin_needs_one(tmp_path, capsys):
    path_json, out = tmp_path / "p.json", tmp_path / "e.plan"
    assert main([*PLAN_ARGS, "-o", str(path_json)]) == EXIT_OK
    capsys.readouterr()
    assert main(["export", str(path_json), "-o", str(out)]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip()
    assert err.endswith(
        "the path file has no origin; give --origin LAT,LON,ALT to place it on Earth"
    )
    assert len(err.splitlines()) == 1 and not out.exists()
    assert main(["export", str(path_json), "--origin", ORIGIN, "-o", str(out)]) == EXIT_OK
    assert read_mission(out).has_home


def test_export_refuses_origin_for_a_mission_input(plan_file, tmp_path, capsys):
    out = tmp_path / "x.plan"
    assert main(["export", str(plan_file), "--origin", ORIGIN, "-o", str(out)]) == EXIT_BAD_INPUT
    assert "--origin applies to a path .json input" in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.parametrize(
    ("name", "text"),
    [
        ("empty.waypoints", "QGC WPL 110\n"),
        (
            "empty.plan",
            '{"fileType": "Plan", "version": 1, "groundStation": "x", "mission": {"version": 2, '
            '"firmwareType": 12, "plannedHomePosition": [47, 8, 400], "items": []}, '
            '"geoFence": {"version": 2, "polygons": [], "circles": []}, '
            '"rallyPoints": {"version": 2, "points": []}}',
        ),
    ],
)
def test_export_refuses_a_file_without_items(tmp_path, capsys, name, text):
    src, out = tmp_path / name, tmp_path / "out.geojson"
    src.write_text(text, encoding="utf-8")
    assert main(["export", str(src), "-o", str(out)]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip()
    assert err.endswith(f"{name}: the file holds no mission, fence or rally items")
    assert len(err.splitlines()) == 1 and not out.exists()


FIELD = DATA.parent / "field"


def test_export_autopilot_px4_retargets_an_ardupilot_plan_and_names_each_change(tmp_path, capsys):
    src = tmp_path / "ap.plan"
    src.write_text(qgc_plan.dumps(scout_mission("ardupilot")), encoding="utf-8")
    out = tmp_path / "px4.plan"
    assert main(["export", str(src), "--autopilot", "px4", "-o", str(out)]) == EXIT_OK
    err = capsys.readouterr().err
    assert "retargeted from ARDUPILOT to PX4" in err and "home placeholder" in err
    assert "yaw" in err
    written = read_mission(out)
    ap = scout_mission("ardupilot")
    assert written.autopilot == Autopilot.PX4 and len(written.items) == len(ap.items) - 1
    assert [i.command for i in written.items] == [i.command for i in ap.items[1:]]
    assert (written.home_lat_deg, written.home_lon_deg) == (
        ap.items[0].lat_deg,
        ap.items[0].lon_deg,
    )
    assert json.loads(out.read_text())["mission"]["firmwareType"] == 12


def test_export_autopilot_ardupilot_adds_the_home_placeholder_and_shifts_do_jump(tmp_path, capsys):
    src = tmp_path / "px4.txt"
    src.write_text(
        "QGC WPL 110\n"
        "0\t0\t3\t22\t0\t0\t0\tnan\t47.1\t8.1\t20\t1\n"
        "1\t0\t3\t16\t0\t0\t0\tnan\t47.2\t8.2\t20\t1\n"
        "2\t0\t2\t177\t1\t3\t0\t0\t0\t0\t0\t1\n",
        encoding="utf-8",
    )
    out = tmp_path / "ap.waypoints"
    assert main(["export", str(src), "--autopilot", "ardupilot", "-o", str(out)]) == EXIT_OK
    err = capsys.readouterr().err
    assert "seq 0 (command 22" in err and "first positioned item" in err
    mission = read_mission(out)
    assert [int(i.command) for i in mission.items] == [16, 22, 16, 177]
    assert mission.items[3].param1 == 2.0  # DO_JUMP to the waypoint, now at seq 2
    assert not any(math.isnan(p) for i in mission.items for p in i.params)


def test_export_for_px4_refuses_terrain_frames_with_one_line(tmp_path, capsys):
    out = tmp_path / "px4.plan"
    code = main(
        ["export", str(FIELD / "ardupilot_ap_terrain.txt"), "--autopilot", "px4", "-o", str(out)]
    )
    assert code == EXIT_BAD_INPUT and not out.exists()
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("scoutgcs: error: mission item 1: terrain frame 10")


@pytest.mark.parametrize(
    ("name", "suffix", "kind"),
    [
        ("ardupilot_dalby_obc2016.fence.txt", ".fence.txt", "fence"),
        ("mavproxy_cmac_foamy.rally.txt", ".rally.txt", "rally"),
        ("mavproxy_springvalleybottom_foamy_fence.txt", ".txt", "fence"),
    ],
)
def test_fence_and_rally_files_convert_to_their_own_wpl_files_and_to_a_plan(
    tmp_path, name, suffix, kind
):
    listed, plan = tmp_path / f"out{suffix}", tmp_path / "out.plan"
    assert main(["export", str(FIELD / name), "-o", str(listed), "-o", str(plan)]) == EXIT_OK
    original = read_mission(FIELD / name)
    for back in (read_mission(listed), read_mission(plan)):
        assert [(i.command, i.x, i.y) for i in back.items_of(MissionType[kind.upper()])] == [
            (i.command, i.x, i.y) for i in original.items_of(MissionType[kind.upper()])
        ]
    assert listed.read_text().startswith("QGC WPL 110\n0\t")


def test_a_fence_file_written_as_a_rally_file_is_refused_and_nothing_written(tmp_path, capsys):
    out = tmp_path / "out.rally.txt"
    code = main(["export", str(FIELD / "ardupilot_cmac.fence.txt"), "-o", str(out)])
    assert code == EXIT_BAD_INPUT and not out.exists()
    assert "no rally items to write" in capsys.readouterr().err
