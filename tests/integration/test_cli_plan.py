"""`scoutgcs plan` in-process: scenario and flag runs, outputs, the exit code of each failure."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from scoutgcs.app.pathfile import read_path_json
from scoutgcs.cli import main

MISSIONS = Path(__file__).resolve().parents[2] / "missions"
SMALL = "builtin:random?size=30&seed=3&fill=0.1"


def _enclosed_map(tmp_path: Path) -> Path:
    occ = np.zeros((20, 20))
    occ[8:16, 8] = occ[8:16, 15] = occ[8, 8:16] = occ[15, 8:16] = 1.0
    path = tmp_path / "enclosed.npz"
    np.savez(path, occupancy=occ, resolution_m=1.0)
    return path


def test_city_block_scenario_writes_a_verified_path_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "city.json"
    assert main(["plan", str(MISSIONS / "city-block.toml"), "-o", str(out)]) == 0
    data = read_path_json(out)
    assert data.waypoints_m[0].tolist() == [5.0, 5.0, 35.0]
    assert data.waypoints_m[-1].tolist() == [215.0, 215.0, 35.0]
    assert data.origin is not None and data.origin.lat_deg == pytest.approx(47.3977)
    assert data.metrics["status"] == "ok"
    err = capsys.readouterr().err
    assert "planned" in err and str(out) in err


def test_flags_override_the_scenario_method(capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["plan", str(MISSIONS / "city-block.toml"), "--method", "seed", "--json"])
    summary = json.loads(capsys.readouterr().out)
    assert summary["metrics"]["method"] == "seed"
    assert code == (0 if summary["status"] == "ok" else 4)


def test_flag_run_prints_a_json_summary(capsys: pytest.CaptureFixture[str]) -> None:
    code = main(
        ["plan", "--map", SMALL, "--start", "0.5,0.5", "--target", "29.5,29.5,40", "--json"]
    )
    assert code == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["status"] == "ok"
    assert summary["waypoints"][0] == [0.5, 0.5, 35.0]
    assert summary["waypoints"][-1] == [29.5, 29.5, 40.0]
    assert summary["metrics"]["waypoint_count"] == len(summary["waypoints"])


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--start", "1,x", "--target", "9,9"], "--start '1,x'"),
        (["--start", "1,1", "--target", "99,9"], "target (99.00, 9.00) m is outside"),
        (["--start", "1,1", "--target", "9,9", "--origin", "95,0,0"], "latitude 95"),
        (["--start", "-1,1", "--target", "9,9"], "start (-1.00, 1.00) m is outside"),
        (["--start", "1,1", "--target", "-9.5,-1e1"], "target (-9.50, -10.00) m is outside"),
    ],
)
def test_bad_input_exits_3_with_one_line(
    argv: list[str], needle: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["plan", "--map", SMALL, *argv]) == 3
    err = capsys.readouterr().err.strip()
    assert needle in err and len(err.splitlines()) == 1


def test_negative_origin_is_a_value_not_an_option(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "south.plan"
    argv = ["plan", "--map", SMALL, "--start", "0.5,0.5", "--target", "29.5,29.5"]
    assert main([*argv, "--origin", "-33.86,-151.2,10", "--no-fence", "-o", str(out)]) == 0
    home = json.loads(out.read_text())["mission"]["plannedHomePosition"]
    # Home is the start, half a metre north-east of the origin: well within 1e-4 degrees of it.
    assert home == pytest.approx([-33.86, -151.2, 10.0], abs=1e-4)


def test_ceiling_below_the_scouting_height_exits_3_naming_the_start_and_the_ceiling(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "p.json"
    argv = ["plan", "--map", SMALL, "--start", "0.5,0.5", "--target", "29.5,29.5"]
    assert main([*argv, "--height", "35", "--max-alt", "20", "-o", str(out)]) == 3
    err = capsys.readouterr().err.strip()
    assert "start altitude 35 m" in err and "ceiling 20 m" in err and "--max-alt" in err
    assert len(err.splitlines()) == 1
    assert not out.exists()


def test_json_summary_is_printed_for_an_unusable_map_too(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "nan.npz"
    np.savez(bad, occupancy=np.array([[np.nan, 0.0]]), resolution_m=1.0)
    argv = ["plan", "--map", str(bad), "--start", "0.5,0.5", "--target", "1.5,0.5", "--json"]
    assert main(argv) == 3
    captured = capsys.readouterr()
    summary = json.loads(captured.out)
    assert summary["status"] == "invalid_input" and "NaN" in summary["error"]
    assert summary["ok"] is False and summary["exit_code"] == 3 and summary["map"] == str(bad)
    assert len(captured.err.strip().splitlines()) == 1


def test_unreachable_target_exits_4_naming_start_and_target(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code = main(
        ["plan", "--map", str(_enclosed_map(tmp_path)), "--start", "2,2", "--target", "12,12"]
    )
    assert code == 4
    assert "target (12.00, 12.00) is unreachable from start (2.00, 2.00)" in capsys.readouterr().err


def test_unsupported_output_suffix_exits_3_and_writes_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out_json, out_txt = tmp_path / "p.json", tmp_path / "p.gpx"
    argv = ["plan", "--map", SMALL, "--start", "0.5,0.5", "--target", "29.5,29.5"]
    assert main([*argv, "-o", str(out_json), "-o", str(out_txt)]) == 3
    assert "unsupported suffix '.gpx'" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_mission_output_without_origin_exits_3_and_writes_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out_json, out_plan = tmp_path / "p.json", tmp_path / "p.plan"
    argv = ["plan", "--map", SMALL, "--start", "0.5,0.5", "--target", "29.5,29.5"]
    assert main([*argv, "-o", str(out_json), "-o", str(out_plan)]) == 3
    err = capsys.readouterr().err
    assert "p.plan: a mission file needs the map's geodetic origin" in err
    assert len(err.strip().splitlines()) == 1
    assert list(tmp_path.iterdir()) == []


def test_plan_writes_mission_files_that_read_back_alike(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from scoutgcs.mission.formats import read_mission
    from scoutgcs.mission.items import MavCmd

    outs = [tmp_path / n for n in ("c.plan", "c.waypoints", "c.geojson", "c.json")]
    argv = ["plan", "--map", SMALL, "--start", "0.5,0.5", "--target", "29.5,29.5"]
    argv += ["--origin", "47.3977,8.5456,488", "--end", "rtl", "--speed", "7", "--no-fence"]
    argv += [x for o in outs for x in ("-o", str(o))]
    argv += ["--png", str(tmp_path / "c.png")]
    assert main(argv) == 0
    plan, wpl, geojson = (read_mission(o) for o in outs[:3])
    assert plan == geojson and plan.items == wpl.items and plan.fence == ()
    assert plan.items[-1].command == MavCmd.NAV_RETURN_TO_LAUNCH
    speed = [i for i in plan.items if i.command == MavCmd.DO_CHANGE_SPEED]
    assert speed and speed[0].param2 == 7.0
    assert (tmp_path / "c.png").stat().st_size > 10_000


def test_scenario_typo_exits_3_naming_the_table_and_key(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    toml = tmp_path / "s.toml"
    toml.write_text(
        '[map]\nsource = "builtin:random?size=30"\n[start]\nx = 1\ny = 1\n'
        "[target]\nx = 9\ny = 9\n[vehicle]\nradiuss_m = 2\n"
    )
    assert main(["plan", str(toml)]) == 3
    assert "[vehicle]: unknown key 'radiuss_m'" in capsys.readouterr().err


def test_missing_map_or_points_is_a_usage_error(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["plan", "--map", SMALL, "--start", "1,1"]) == 2
    assert "--target" in capsys.readouterr().err


def test_via_points_are_flown_through(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "via.json"
    argv = ["plan", "--map", str(_enclosed_map(tmp_path)), "--start", "2,2", "--target", "18,2"]
    assert main([*argv, "--via", "2,18", "18,18", "-o", str(out)]) == 0
    xy = [tuple(p[:2]) for p in read_path_json(out).waypoints_m.tolist()]
    assert xy.index((2.0, 18.0)) < xy.index((18.0, 18.0)) < len(xy) - 1


def test_plan_writes_txt_as_wpl_and_fence_txt_as_the_fence_list(tmp_path, capsys):
    from scoutgcs.mission.formats import read_mission

    wpl, fence = tmp_path / "city.txt", tmp_path / "city.fence.txt"
    argv = ["plan", "--map", "builtin:city-block?size=100&seed=2", "--start", "5,5"]
    argv += [
        "--target",
        "95,95",
        "--origin",
        "47.3977,8.5456,488",
        "-o",
        str(wpl),
        "-o",
        str(fence),
    ]
    assert main(argv) == 0
    assert wpl.read_text().startswith("QGC WPL 110\n") and read_mission(wpl).items
    back = read_mission(fence)
    assert back.fence and back.items == ()
    assert ".fence.txt files cannot hold the mission" in capsys.readouterr().err
