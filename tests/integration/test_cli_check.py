"""``scoutgcs check`` on hand-made missions with one known defect each, and their clean twins.

Every defect case is written out by hand (tests/check_missions.py), so the check is judged
against geometry computed here, never against the planner's own code.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from scoutgcs.cli import main
from scoutgcs.mission.geo import GeoOrigin
from scoutgcs.mission.items import MavFrame
from tests.check_missions import ORIGIN_FLAG, box_map, hand_mission, write
from tests.geotiffs import SW_CORNER_UTM, UTM32N, write_tif

PIXEL_M = 2.0
SIZE_PX = 200


def _strict(text: str) -> Any:
    def refuse(name: str) -> None:
        raise AssertionError(f"non-strict JSON constant {name}")

    return json.loads(text, parse_constant=refuse)


def run_check(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, dict[str, Any], str]:
    code = main(["check", *argv, "--json"])
    captured = capsys.readouterr()
    return code, _strict(captured.out), captured.err


def checks_of(summary: dict[str, Any], severity: str = "error") -> set[str]:
    found = [f for r in summary["files"] for f in r["findings"]] + summary["fleet"]
    return {f["check"] for f in found if f["severity"] == severity}


# --- local map: a tower --------------------------------------------------------------------


def test_a_leg_through_a_tower_is_a_collision_and_the_detour_is_clean(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    tower = box_map(tmp_path / "tower.npz")  # cells 25..35 both ways, 60 m tall
    through = write(tmp_path / "through.plan", hand_mission([(5, 5, 35), (55, 55, 35)]))
    around = write(
        tmp_path / "around.waypoints", hand_mission([(5, 5, 35), (5, 55, 35), (55, 55, 35)])
    )
    code, summary, err = run_check(capsys, through, "--map", tower, "--origin", ORIGIN_FLAG)
    assert code == 4
    (hit,) = [f for f in summary["files"][0]["findings"] if f["check"] == "collision"]
    assert hit["item"] == 3  # the leg toward the second waypoint
    assert 24 <= hit["x_m"] <= 36 and 24 <= hit["y_m"] <= 36  # said in local metres too
    assert "collision item 3 at 47." in err and "(local " in err
    code, summary, _ = run_check(capsys, around, "--map", tower, "--origin", ORIGIN_FLAG)
    assert code == 0, summary
    assert summary["files"][0]["figures"]["min_agl_m"] == pytest.approx(35.0, abs=0.01)


def test_a_wider_vehicle_touches_the_tower_a_narrow_one_passes(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    tower = box_map(tmp_path / "tower.npz")
    # The leg runs 3 m west of the tower's west face (x = 22 against x = 25).
    beside = write(tmp_path / "beside.plan", hand_mission([(22, 5, 35), (22, 55, 35)]))
    common = ("--map", tower, "--origin", ORIGIN_FLAG)
    assert run_check(capsys, beside, *common, "--radius", "2.5")[0] == 0
    code, summary, _ = run_check(capsys, beside, *common, "--radius", "3.5")
    assert code == 4 and "collision" in checks_of(summary)


# --- GeoTIFF terrain: a ridge, a cliff, home ---------------------------------------------------


def _utm_origin(east_m: float, north_m: float, alt_m: float) -> GeoOrigin:
    from pyproj import Transformer

    t = Transformer.from_crs(UTM32N, "EPSG:4326", always_xy=True)
    lon, lat = t.transform(SW_CORNER_UTM[0] + east_m, SW_CORNER_UTM[1] + north_m)
    return GeoOrigin(lat, lon, alt_m)


def _terrain(tmp_path: Path, name: str, ground_of_x: Any) -> str:
    """A DTM (and the same DSM) of 400 m x 400 m whose height depends on the east coordinate."""
    x_m = (np.arange(SIZE_PX) + 0.5) * PIXEL_M
    heights = np.tile(ground_of_x(x_m), (SIZE_PX, 1))
    return str(write_tif(tmp_path / f"{name}.tif", heights, pixel=PIXEL_M))


# The missions' local frame: its origin on the raster's west edge, half-way up, on the ground.
WEST_MID = (0.0, 200.0)


def _over_terrain(altitudes_m: list[float], frame: int, ground_m: float, **kw: Any) -> Any:
    origin = _utm_origin(*WEST_MID, ground_m)
    points = [(50.0, 0.0, altitudes_m[0]), (350.0, 0.0, altitudes_m[1])]
    return hand_mission(points, home_m=(50.0, 0.0), frame=frame, origin=origin, **kw)


def test_a_dip_below_min_agl_over_a_ridge_between_two_waypoints(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    ridge = _terrain(tmp_path, "ridge", lambda x: 400.0 + 25.0 * np.exp(-(((x - 200) / 15) ** 2)))
    low = write(
        tmp_path / "low.plan", _over_terrain([30.0, 30.0], MavFrame.GLOBAL_RELATIVE_ALT, 400)
    )
    high = write(
        tmp_path / "high.plan", _over_terrain([50.0, 50.0], MavFrame.GLOBAL_RELATIVE_ALT, 400)
    )
    common = ("--map", ridge, "--ground", ridge, "--min-agl", "10")
    code, summary, _ = run_check(capsys, low, *common)
    assert code == 4
    (dip,) = [f for f in summary["files"][0]["findings"] if f["check"] == "min-agl"]
    assert dip["item"] == 3  # between waypoint 2 (item 2) and waypoint 3 (item 3)
    assert summary["files"][0]["figures"]["min_agl_m"] == pytest.approx(5.0, abs=0.3)
    code, summary, _ = run_check(capsys, high, *common)
    assert code == 0, summary
    assert summary["files"][0]["figures"]["min_agl_m"] == pytest.approx(25.0, abs=0.3)
    # A DTM alone is the ground with nothing on it: the dip is found all the same.
    code, summary, _ = run_check(capsys, low, "--ground", ridge, "--min-agl", "10")
    assert code == 4 and checks_of(summary) == {"min-agl"}


def test_home_thirty_metres_above_the_dtm_is_an_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    flat = _terrain(tmp_path, "flat", lambda x: np.full_like(x, 400.0))
    raised = write(
        tmp_path / "raised.plan",
        _over_terrain([30.0, 30.0], MavFrame.GLOBAL_RELATIVE_ALT, 400, home_amsl_m=430.0),
    )
    grounded = write(
        tmp_path / "grounded.plan",
        _over_terrain([30.0, 30.0], MavFrame.GLOBAL_RELATIVE_ALT, 400, home_amsl_m=400.0),
    )
    code, summary, err = run_check(capsys, raised, "--map", flat)
    assert code == 4 and "home" in checks_of(summary)
    assert "30.0 m above the ground" in err
    code, summary, _ = run_check(capsys, grounded, "--map", flat)
    assert code == 0, summary


def test_a_terrain_frame_leg_up_a_cliff_demands_too_steep_a_climb(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cliff = _terrain(tmp_path, "cliff", lambda x: np.where(x < 200, 400.0, 440.0))
    slope = _terrain(tmp_path, "slope", lambda x: 400.0 + 20.0 * x / 400.0)
    legs = [30.0, 30.0]
    up_cliff = write(tmp_path / "cliff.plan", _over_terrain(legs, MavFrame.GLOBAL_TERRAIN_ALT, 400))
    up_slope = write(
        tmp_path / "slope.plan", _over_terrain(legs, MavFrame.GLOBAL_TERRAIN_ALT, 402.5)
    )
    code, summary, _ = run_check(capsys, up_cliff, "--map", cliff, "--ground", cliff)
    assert code == 4
    (steep,) = [f for f in summary["files"][0]["findings"] if f["check"] == "terrain-follow"]
    assert steep["item"] == 3
    code, summary, _ = run_check(capsys, up_slope, "--map", slope, "--ground", slope)
    assert code == 0, summary
    figures = summary["files"][0]["figures"]
    # Held 30 m above a slope rising 20 m in 400 m: the climb is the slope's, about 2.9 deg.
    assert figures["max_climb_deg"] == pytest.approx(math.degrees(math.atan(20 / 400)), abs=0.2)
    assert figures["min_agl_m"] == pytest.approx(30.0, abs=0.2)


# --- no map: climb, time, fence, rally -------------------------------------------------------


def test_a_sixty_degree_climb_is_over_the_limit_twenty_is_not(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    steep_z = 10.0 + 10.0 * math.tan(math.radians(60))
    gentle_z = 10.0 + 10.0 * math.tan(math.radians(20))
    steep = write(tmp_path / "steep.plan", hand_mission([(10, 0, 10), (20, 0, steep_z)]))
    gentle = write(tmp_path / "gentle.plan", hand_mission([(10, 0, 10), (20, 0, gentle_z)]))
    code, summary, _ = run_check(capsys, steep)
    assert code == 4 and "climb" in checks_of(summary)
    assert summary["files"][0]["figures"]["max_climb_deg"] == pytest.approx(
        60.0, abs=0.05
    )  # degE7 positions
    code, summary, _ = run_check(capsys, gentle)
    assert code == 0, summary
    # The limit can be given as an angle instead of --max-climb/--step.
    assert run_check(capsys, steep, "--climb-angle", "61")[0] == 0


def test_a_sortie_over_the_time_limit_computed_by_hand(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    sortie = write(tmp_path / "long.plan", hand_mission([(500, 0, 20)], takeoff_z=20))
    # By hand, at ArduPilot's default rates: climb 20 m at 2.5 m/s; 500 m at 5 m/s; land from
    # 20 m: 10 m at 1.5 m/s, then the last 10 m at 0.5 m/s. No turns (one straight leg).
    expected_s = 20 / 2.5 + 500 / 5.0 + 10 / 1.5 + 10 / 0.5
    code, summary, _ = run_check(capsys, sortie, "--max-flight-time", str(expected_s - 5))
    assert code == 4 and checks_of(summary) == {"flight-time"}
    # Within 0.02 s: the file holds positions to 1e-7 deg, and the ground is not a plane.
    assert summary["files"][0]["figures"]["flight_time_s"] == pytest.approx(expected_s, abs=0.02)
    code, summary, _ = run_check(capsys, sortie, "--max-flight-time", str(expected_s + 5))
    assert code == 0, summary
    # A faster cruise (DO_CHANGE_SPEED in the file) shortens the legs, and only them.
    fast = write(tmp_path / "fast.plan", hand_mission([(500, 0, 20)], takeoff_z=20, speed_m_s=10.0))
    code, summary, _ = run_check(capsys, fast)
    assert summary["files"][0]["figures"]["flight_time_s"] == pytest.approx(
        expected_s - 50.0, abs=0.02
    )


def test_a_waypoint_outside_the_fence_breaks_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    square = (0.0, 0.0, 100.0, 100.0)
    out = write(
        tmp_path / "out.plan", hand_mission([(10, 10, 30), (150, 50, 30)], fence_square_m=square)
    )
    inside = write(
        tmp_path / "in.plan", hand_mission([(10, 10, 30), (50, 50, 30)], fence_square_m=square)
    )
    code, summary, _ = run_check(capsys, out)
    assert code == 4 and checks_of(summary) == {"geofence"}
    assert run_check(capsys, inside)[0] == 0


def test_a_rally_point_outside_the_fence_is_an_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    square = (0.0, 0.0, 100.0, 100.0)
    path = [(10, 10, 30), (50, 50, 30)]
    out = write(
        tmp_path / "out.plan", hand_mission(path, fence_square_m=square, rally_m=[(150, 50)])
    )
    inside = write(
        tmp_path / "in.plan", hand_mission(path, fence_square_m=square, rally_m=[(60, 50)])
    )
    code, summary, _ = run_check(capsys, out)
    assert code == 4 and checks_of(summary) == {"rally"}
    (rally,) = summary["files"][0]["findings"]
    assert rally["item"] == 0
    assert run_check(capsys, inside)[0] == 0


# --- fleets ----------------------------------------------------------------------------------


def test_two_vehicles_sharing_a_take_off_spot(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    a = write(tmp_path / "a.plan", hand_mission([(100, 5, 30)], home_m=(5, 5)))
    b = write(tmp_path / "b.plan", hand_mission([(5, 100, 40)], home_m=(5, 5)))
    c = write(tmp_path / "c.plan", hand_mission([(5, 100, 40)], home_m=(5, 55)))
    code, summary, _ = run_check(capsys, a, b)
    assert code == 4 and "fleet-home" in checks_of(summary)
    code, summary, _ = run_check(capsys, a, c)
    assert code == 0, summary


def test_two_vehicles_crossing_at_one_height_at_one_time(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    a = write(tmp_path / "a.plan", hand_mission([(100, 60, 30)], home_m=(5, 5)))
    b = write(tmp_path / "b.plan", hand_mission([(5, 60, 30)], home_m=(100, 5)))
    b_higher = write(tmp_path / "b_high.plan", hand_mission([(5, 60, 50)], home_m=(100, 5)))
    code, summary, _ = run_check(capsys, a, b)
    assert code == 4 and checks_of(summary) == {"fleet-separation"}
    (meet,) = summary["fleet"]
    assert meet["item"] == 2 and meet["file"] == a
    code, summary, _ = run_check(capsys, a, b_higher)
    assert code == 0, summary


# --- input the check cannot read ---------------------------------------------------------------


def test_an_unreadable_mission_exits_3_with_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "bad.plan"
    bad.write_text("{not json", encoding="utf-8")
    assert main(["check", str(bad)]) == 3
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "bad.plan" in err[0] and "Traceback" not in err[0]


def test_a_local_map_without_origin_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    tower = box_map(tmp_path / "tower.npz")
    mission = write(tmp_path / "m.plan", hand_mission([(5, 5, 35)]))
    assert main(["check", mission, "--map", tower]) == 3
    assert "--origin" in capsys.readouterr().err
