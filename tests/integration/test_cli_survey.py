"""`scoutgcs survey` in-process: files written, camera items per lane, sorties, fleet, bad input."""

from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path

import numpy as np
import pytest

from scoutgcs.app.pathfile import read_path_json
from scoutgcs.cli import main
from scoutgcs.mission.formats import read_mission
from scoutgcs.mission.items import MavCmd

CITY = "builtin:city-block"
AREA = "20,20;200,20;200,200;20,200"
ORIGIN = "47.3977,8.5456,488"


def _survey(tmp_path: Path, *extra: str) -> tuple[int, dict[str, object]]:
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = main(
            [
                "survey",
                "--map",
                CITY,
                "--area",
                AREA,
                "--start",
                "5,5",
                "--origin",
                ORIGIN,
                "--json",
                *extra,
            ]
        )
    return code, (json.loads(out.getvalue()) if out.getvalue() else {})


def test_survey_writes_a_mission_with_the_camera_on_only_along_lanes(tmp_path: Path) -> None:
    plan = tmp_path / "s.plan"
    code, summary = _survey(tmp_path, "-o", str(plan), "-o", str(tmp_path / "s.json"))
    assert code == 0
    cov = summary["coverage"]
    assert isinstance(cov, dict)
    # Every square metre is either covered or named (the city's low roofs, seen from close by,
    # fall between the pictures at the ground's spacing).
    assert cov["covered_m2"] + sum(cov["uncovered_m2"].values()) == pytest.approx(cov["area_m2"])
    assert cov["overlap"]["ground"]["side"] == pytest.approx(0.6)
    assert cov["overlap"]["roofs"]["side"] < 0.6
    mission = read_mission(plan)
    cmds = [it.command for it in mission.items]
    triggers = [it.param1 for it in mission.items if it.command == MavCmd.DO_SET_CAM_TRIGG_DIST]
    lanes = int(summary["lane_count"])  # type: ignore[arg-type]
    # One on and one off per lane, alternating, and each "on" right after a waypoint.
    assert len(triggers) == 2 * lanes
    assert all(t > 0 for t in triggers[::2]) and all(t == 0 for t in triggers[1::2])
    assert triggers[0] == pytest.approx(summary["trigger_distance_m"], rel=1e-6)
    on = [i for i, it in enumerate(mission.items) if it.command == MavCmd.DO_SET_CAM_TRIGG_DIST]
    assert all(cmds[i - 1] == MavCmd.NAV_WAYPOINT for i in on)
    # param3 = 1: a picture at every lane entry and exit, as QGroundControl writes it.
    assert all(mission.items[i].param3 == 1.0 for i in on)
    assert cov["photos"] > 2 * lanes
    assert cmds[-1] == MavCmd.NAV_LAND
    path = read_path_json(tmp_path / "s.json")
    assert path.waypoints_m[0, :2].tolist() == [5.0, 5.0] == path.waypoints_m[-1, :2].tolist()


def test_hover_capture_holds_and_takes_one_picture_per_stop(tmp_path: Path) -> None:
    plan = tmp_path / "h.plan"
    code, _ = _survey(tmp_path, "--capture", "hover", "--side-overlap", "0.2", "-o", str(plan))
    assert code == 0
    items = read_mission(plan).items
    shots = [i for i, it in enumerate(items) if it.command == MavCmd.IMAGE_START_CAPTURE]
    assert shots and all(items[i - 1].command == MavCmd.NAV_WAYPOINT for i in shots)
    assert all(items[i - 1].param1 > 0 for i in shots)  # the hold before the picture
    assert not any(it.command == MavCmd.DO_SET_CAM_TRIGG_DIST for it in items)


def test_max_distance_splits_the_survey_into_sorties_each_within_it(tmp_path: Path) -> None:
    out = tmp_path / "s.json"
    plan = tmp_path / "s.plan"
    code, summary = _survey(tmp_path, "--max-distance", "1500", "-o", str(out), "-o", str(plan))
    assert code == 0
    flights = summary["flights"]
    assert isinstance(flights, list) and len(flights) >= 2
    assert all(f["length_m"] <= 1500 for f in flights)
    files = sorted(tmp_path.glob("s-*.json"))
    assert [p.name for p in files] == [f"s-{k + 1}.json" for k in range(len(flights))]
    assert not out.exists()
    # Each sortie is its own mission, ending with a return to launch.
    for k in range(len(flights)):
        items = read_mission(tmp_path / f"s-{k + 1}.plan").items
        assert items[-1].command == MavCmd.NAV_RETURN_TO_LAUNCH


def test_two_vehicles_get_separate_lanes_and_altitude_bands(tmp_path: Path) -> None:
    code, summary = _survey(tmp_path, "--vehicles", "2", "-o", str(tmp_path / "f.plan"))
    assert code == 0
    flights = summary["flights"]
    assert isinstance(flights, list) and [f["vehicle"] for f in flights] == [1, 2]
    assert flights[0]["scout_height_m"] < flights[1]["scout_height_m"]
    lanes = [f["metrics"]["lane_count"] for f in flights]
    assert sum(lanes) == summary["lane_count"]
    assert (tmp_path / "f-v1.plan").exists() and (tmp_path / "f-v2.plan").exists()


def test_a_fleet_output_that_cannot_land_leaves_every_file_of_the_job_as_it_was(
    tmp_path: Path,
) -> None:
    # The second vehicle's path file meets a directory when the files are renamed into place:
    # the first vehicle's mission (already there) keeps its old text, and nothing new is left.
    (tmp_path / "f-v1.plan").write_text("old v1")
    (tmp_path / "f-v2.json").mkdir()
    outputs = ("-o", str(tmp_path / "f.plan"), "-o", str(tmp_path / "f.json"))
    code, summary = _survey(tmp_path, "--vehicles", "2", *outputs, "-o", str(tmp_path / "f.html"))
    assert code == 3 and summary["ok"] is False and "f-v2.json" in str(summary["error"])
    assert (tmp_path / "f-v1.plan").read_text() == "old v1"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f-v1.plan", "f-v2.json"]


@pytest.mark.parametrize(
    ("area", "message"),
    [
        ("0,0;10,10;10,0;0,10", "not a simple polygon"),
        ("0,0;1,1", "at least 3"),
        ("900,900;950,900;950,950", "does not overlap the map"),
        ("0,0;x,1;2,2", "--area vertex"),
    ],
)
def test_bad_area_exits_3_with_one_line_and_writes_nothing(
    tmp_path: Path, area: str, message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "s.plan"
    code = main(
        [
            "survey",
            "--map",
            CITY,
            "--area",
            area,
            "--start",
            "5,5",
            "--origin",
            ORIGIN,
            "-o",
            str(out),
        ]
    )
    err = capsys.readouterr().err
    assert code == 3
    assert message in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_a_start_inside_a_tower_is_named(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import numpy as np

    from scoutgcs.maps import load_map

    ix, iy = np.argwhere(load_map(CITY).heightmap_m > 60)[0]
    code = main(["survey", "--map", CITY, "--area", AREA, "--start", f"{ix + 0.5},{iy + 0.5}"])
    err = capsys.readouterr().err
    assert code == 3
    assert "start (" in err and "inside an obstacle" in err


def test_wgs84_area_needs_an_origin(capsys: pytest.CaptureFixture[str]) -> None:
    code = main(
        [
            "survey",
            "--map",
            CITY,
            "--coords",
            "wgs84",
            "--area",
            "47.1,8.1;47.2,8.1;47.2,8.2",
            "--start",
            "47.1,8.1",
        ]
    )
    assert code == 3
    assert "--origin" in capsys.readouterr().err


def test_wgs84_area_and_start_plan_the_same_lanes_as_local_metres(tmp_path: Path) -> None:
    from scoutgcs.mission.geo import GeoOrigin, enu2geodetic

    origin = GeoOrigin.parse(ORIGIN)

    def latlon(x: float, y: float) -> str:
        lat, lon, _ = enu2geodetic(np.array([x, y, 0.0]), origin)
        return f"{float(lat)!r},{float(lon)!r}"

    ring = [tuple(map(float, p.split(","))) for p in AREA.split(";")]
    area = ";".join(latlon(x, y) for x, y in ring)
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = main(
            ["survey", "--map", CITY, "--coords", "wgs84", "--area", area, "--start", latlon(5, 5),
             "--origin", ORIGIN, "--json"]
        )  # fmt: skip
    assert code == 0
    wgs = json.loads(out.getvalue())
    _, local = _survey(tmp_path)
    assert wgs["lane_count"] == local["lane_count"]
    assert wgs["coverage"]["flyable_m2"] == pytest.approx(local["coverage"]["flyable_m2"], rel=1e-3)  # type: ignore[index]


@pytest.mark.parametrize(
    ("argv", "status", "code"),
    [
        (
            ["survey", "--map", CITY, "--area", "900,900;950,900;950,950", "--start", "5,5"],
            "invalid_input",
            3,
        ),
        (
            ["plan", "--map", CITY, "--start", "5,5", "--visit", "215,215", "--max-distance", "50"],
            "infeasible",
            4,
        ),
    ],
)
def test_a_failed_task_still_prints_its_json_summary(
    argv: list[str], status: str, code: int, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main([*argv, "--json"]) == code
    out, err = capsys.readouterr()
    summary = json.loads(out)
    assert summary["ok"] is False
    assert summary["status"] == status and summary["exit_code"] == code
    assert err.strip().splitlines()[-1] == f"scoutgcs: error: {summary['error']}"


def _flat_utm_grid(tmp_path: Path) -> Path:
    """A flat 400 m ESRI ASCII grid in UTM 32N (near 47 N, 9 E): a georeferenced map."""
    from pyproj import CRS

    n = 40
    rows = "\n".join(" ".join("0" for _ in range(n)) for _ in range(n))
    header = f"ncols {n}\nnrows {n}\nxllcorner 500000\nyllcorner 5200000\ncellsize 10\n"
    path = tmp_path / "flat.asc"
    path.write_text(header + "nodata_value -9999\n" + rows + "\n")
    (tmp_path / "flat.prj").write_text(CRS.from_epsg(32632).to_wkt("WKT1_ESRI"))
    return path


def test_a_georeferenced_map_places_wgs84_input_and_the_mission_itself(tmp_path: Path) -> None:
    from scoutgcs.maps import load_map
    from scoutgcs.mission.geo import GeoOrigin, enu2geodetic

    grid = _flat_utm_grid(tmp_path)
    geo = load_map(str(grid)).geo
    assert geo is not None
    frame = GeoOrigin(geo.lat_deg, geo.lon_deg, geo.alt_amsl_m)

    def latlon(x: float, y: float) -> str:
        lat, lon, _ = enu2geodetic(np.array([x, y, 0.0]), frame)
        return f"{float(lat)!r},{float(lon)!r}"

    area = ";".join(latlon(x, y) for x, y in ((50, 50), (350, 50), (350, 350), (50, 350)))
    plan = tmp_path / "geo.plan"
    argv = ["survey", "--map", str(grid), "--coords", "wgs84", "--area", area]
    assert main([*argv, "--start", latlon(20, 20), "-o", str(plan)]) == 0
    mission = read_mission(plan)
    assert mission.home_lat_deg == pytest.approx(
        float(enu2geodetic(np.array([20, 20, 0.0]), frame)[0]), abs=1e-6
    )
    assert (
        main([*argv, "--start", latlon(20, 20), "--origin", ORIGIN]) == 3
    )  # the map places itself


def test_sorties_whose_last_file_cannot_be_written_leave_no_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """All or nothing: with the last sortie's name taken by a directory, no sortie is written."""
    out = tmp_path / "s.plan"
    argv = [
        *(
            "survey",
            "--map",
            "builtin:city-block?size=300",
            "--area",
            "20,20;280,20;280,280;20,280",
        ),
        *("--start", "5,5", "--origin", "47.39,8.54,488", "--max-flight-time", "300"),
    ]
    assert main([*argv, "--json", "-o", str(out)]) == 0
    count = len(json.loads(capsys.readouterr().out)["flights"])
    assert count > 1
    written = sorted(p.name for p in tmp_path.iterdir())
    for name in written:
        (tmp_path / name).unlink()
    (tmp_path / f"s-{count}.plan").mkdir()
    assert main([*argv, "-o", str(out)]) == 3
    assert f"s-{count}.plan" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == [f"s-{count}.plan"]
