"""Every job's flight plan, judged from the files it writes with arithmetic of our own.

Home is the ground at take-off (read from the DTM with rasterio, not from the planner), each
sortie's time recomputed from the .plan items at ArduPilot's default rates stays within
--max-flight-time, a fleet's take-off points are apart on the ground, and every --json parses
strictly.
"""

from __future__ import annotations

import contextlib
import io
import itertools
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from scoutgcs.cli import main
from tests.geotiffs import SW_CORNER_UTM, UTM32N, ridge_terrain, write_tif

CITY = "builtin:city-block"
AREA = "20,20;200,20;200,200;20,200"
ORIGIN = "47.3977,8.5456,488"
EARTH_RADIUS_M = 6_378_137.0
# ArduPilot Copter defaults: WPNAV_SPEED_UP, WPNAV_SPEED_DN, WPNAV_ACCEL, LAND_SPEED, LAND_ALT_LOW
UP_M_S, DOWN_M_S, ACCEL_M_S2, LAND_M_S, LAND_LOW_M = 2.5, 1.5, 2.5, 0.5, 10.0
NAV_WAYPOINT, NAV_RTL, NAV_LAND, NAV_TAKEOFF, CHANGE_SPEED = 16, 20, 21, 22, 178


def _strict(text: str) -> Any:
    def refuse(name: str) -> Any:
        raise ValueError(f"not strict JSON: {name}")

    return json.loads(text, parse_constant=refuse)


def _run(argv: list[str]) -> tuple[int, str]:
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = main(argv)
    return code, out.getvalue()


def _plan_doc(path: Path) -> dict[str, Any]:
    doc: dict[str, Any] = json.loads(path.read_text(encoding="utf-8"))
    return doc


def _metres(lat: float, lon: float, lat0: float, lon0: float) -> tuple[float, float]:
    """East, north of (lat0, lon0): an equirectangular projection, fine over a few hundred m."""
    east = math.radians(lon - lon0) * EARTH_RADIUS_M * math.cos(math.radians(lat0))
    return east, math.radians(lat - lat0) * EARTH_RADIUS_M


def _sortie_time_s(doc: dict[str, Any]) -> float:
    """A .plan's flight time from its items: vertical take-off, legs (the longer of the
    horizontal time at the mission speed and the climb or descent), the time lost turning,
    holds, and the landing (fast, then slow for the last metres)."""
    lat0, lon0, _ = doc["mission"]["plannedHomePosition"]
    speed_m_s, hold_s = 5.0, 0.0
    points: list[tuple[float, float, float]] = []
    ends_with_rtl = False
    for item in doc["mission"]["items"]:
        cmd, p = item["command"], item["params"]
        if cmd == CHANGE_SPEED:
            speed_m_s = p[1]
        elif cmd in (NAV_TAKEOFF, NAV_WAYPOINT):
            points.append((*_metres(p[4], p[5], lat0, lon0), p[6]))
            hold_s += p[0] if cmd == NAV_WAYPOINT else 0.0
        elif cmd == NAV_RTL:
            ends_with_rtl = True
    if ends_with_rtl and math.hypot(points[-1][0], points[-1][1]) > 0.05:
        points.append((0.0, 0.0, points[-1][2]))
    total_s = points[0][2] / UP_M_S + hold_s
    for a, b in itertools.pairwise(points):
        dz = b[2] - a[2]
        vertical_s = dz / UP_M_S if dz > 0 else -dz / DOWN_M_S
        total_s += max(math.hypot(b[0] - a[0], b[1] - a[1]) / speed_m_s, vertical_s)
    for a, b, c in zip(points, points[1:], points[2:], strict=False):
        u, w = (b[0] - a[0], b[1] - a[1]), (c[0] - b[0], c[1] - b[1])
        nu, nw = math.hypot(*u), math.hypot(*w)
        if nu > 1e-9 and nw > 1e-9:
            cos = max(-1.0, min(1.0, (u[0] * w[0] + u[1] * w[1]) / (nu * nw)))
            total_s += (speed_m_s / ACCEL_M_S2) * (1.0 - cos) / 2.0
    height_m = points[-1][2]
    slow_m = min(height_m, LAND_LOW_M)
    return total_s + (height_m - slow_m) / DOWN_M_S + slow_m / LAND_M_S


# --- home on the ground, over a sloped DSM/DTM ----------------------------------------------------


@pytest.fixture(scope="module")
def slope(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """A 300 m DSM/DTM pair whose ground falls 35 m from west to east (the south-west corner
    is the highest ground), in UTM 32N, with a low building and a tall tower."""
    pytest.importorskip("rasterio")
    folder = tmp_path_factory.mktemp("slope")
    terrain = ridge_terrain(size_px=150, pixel_m=2.0, relief_m=35.0, base_m=400.0)
    dtm = terrain.dtm_m[:, ::-1].copy()
    dsm = dtm.copy()
    dsm[60:70, 20:30] += 12.0  # a low building in the west, around (50, 170)
    dsm[100:110, 100:110] += 80.0  # a tower too tall to overfly, around (210, 90)
    return write_tif(folder / "dsm.tif", dsm), write_tif(folder / "dtm.tif", dtm)


def _dtm_at(dtm: Path, lat: float, lon: float) -> float:
    import rasterio
    from pyproj import Transformer

    east, north = Transformer.from_crs("EPSG:4326", UTM32N, always_xy=True).transform(lon, lat)
    with rasterio.open(dtm) as ds:
        return float(next(ds.sample([(east, north)]))[0])


@pytest.mark.parametrize(
    "job",
    [
        ["survey", "--area", "120,60;260,60;260,200;120,200"],
        ["plan", "--visit", "200,150", "--visit", "150,220"],
        ["plan", "--target", "150,220"],
    ],
    ids=["survey", "visit", "route"],
)
def test_every_job_puts_home_on_the_dtm_at_take_off(
    job: list[str], slope: tuple[Path, Path], tmp_path: Path
) -> None:
    dsm, dtm = slope
    plan = tmp_path / "job.plan"
    argv = [*job, "--map", str(dsm), "--ground", str(dtm), "--start", "260,30", "-o", str(plan)]
    code, _ = _run(argv)
    assert code == 0
    doc = _plan_doc(plan)
    lat, lon, alt = doc["mission"]["plannedHomePosition"]
    assert alt == pytest.approx(_dtm_at(dtm, lat, lon), abs=1.0)
    # Take-off is at the start: 260 m east and 30 m north (true north, as the local frame is
    # ENU) of the raster's south-west corner.
    from pyproj import Transformer

    lon0, lat0 = Transformer.from_crs(UTM32N, "EPSG:4326", always_xy=True).transform(*SW_CORNER_UTM)
    assert _metres(lat, lon, lat0, lon0) == pytest.approx((260, 30), abs=0.5)
    items = doc["mission"]["items"]
    takeoff = next(it for it in items if it["command"] == NAV_TAKEOFF)
    assert takeoff["frame"] == 3 and takeoff["params"][6] == pytest.approx(35.0, abs=0.5)
    # Every waypoint flies above the DTM beneath it (relative altitudes are from home).
    for it in items:
        if it["command"] == NAV_WAYPOINT and it["frame"] == 3:
            wlat, wlon, rel = it["params"][4:7]
            assert rel + alt - _dtm_at(dtm, wlat, wlon) > 5.0


def test_a_path_file_exported_later_takes_off_from_the_same_home(
    slope: tuple[Path, Path], tmp_path: Path
) -> None:
    dsm, dtm = slope
    area = "120,60;260,60;260,200;120,200"
    argv = ["survey", "--map", str(dsm), "--ground", str(dtm), "--area", area, "--start", "260,30"]
    path_file, plan, exported = tmp_path / "s.json", tmp_path / "s.plan", tmp_path / "e.plan"
    assert _run([*argv, "-o", str(path_file), "-o", str(plan)])[0] == 0
    assert _run(["export", str(path_file), "-o", str(exported)])[0] == 0
    home = _plan_doc(plan)["mission"]["plannedHomePosition"]
    assert _plan_doc(exported)["mission"]["plannedHomePosition"] == pytest.approx(home, abs=1e-6)
    assert home[2] == pytest.approx(_dtm_at(dtm, home[0], home[1]), abs=1.0)


def test_map_info_reads_the_obstacles_over_the_ground_model_a_job_would(
    slope: tuple[Path, Path],
) -> None:
    dsm, dtm = slope
    code, out = _run(["map", "info", str(dsm), "--ground", str(dtm), "--json"])
    assert code == 0
    assert _strict(out)["max_obstacle_height_m"] == pytest.approx(80.0, abs=0.5)  # the tower
    code, out = _run(["map", "info", str(dsm), "--json"])
    assert code == 0 and _strict(out)["max_obstacle_height_m"] == pytest.approx(0.0, abs=0.5)


# --- honest endurance -----------------------------------------------------------------------


def test_every_survey_sortie_flies_within_max_flight_time_by_its_own_items(
    tmp_path: Path,
) -> None:
    plan = tmp_path / "s.plan"
    argv = ["survey", "--map", CITY, "--area", AREA, "--start", "5,5", "--origin", ORIGIN]
    code, out = _run([*argv, "--max-flight-time", "300", "-o", str(plan), "--json"])
    assert code == 0
    flights = _strict(out)["flights"]
    files = sorted(tmp_path.glob("s-*.plan"))
    assert len(files) == len(flights) >= 2
    for flight, path in zip(flights, files, strict=True):
        own_s = _sortie_time_s(_plan_doc(path))
        assert own_s <= 300.0
        assert flight["flight_time_s"] == pytest.approx(own_s, abs=1.0)
        parts = flight["time"]
        assert parts["takeoff_s"] > 0 and parts["landing_s"] > 0
        assert sum(v for k, v in parts.items() if k != "total_s") == pytest.approx(parts["total_s"])


def test_site_sorties_with_loiters_fly_within_max_flight_time_by_their_own_items(
    tmp_path: Path,
) -> None:
    sites = [a for s in ("100,5", "5,100", "105,105", "205,5") for a in ("--visit", s)]
    plan = tmp_path / "v.plan"
    argv = ["plan", "--map", CITY, "--start", "5,5", *sites, "--at-site", "loiter:20"]
    code, _ = _run([*argv, "--origin", ORIGIN, "--max-flight-time", "200", "-o", str(plan)])
    assert code == 0
    files = sorted(tmp_path.glob("v-*.plan"))
    assert len(files) >= 2
    assert all(_sortie_time_s(_plan_doc(p)) <= 200.0 for p in files)


def test_a_route_over_max_flight_time_is_infeasible_and_writes_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    plan = tmp_path / "r.plan"
    argv = ["plan", "--map", CITY, "--start", "5,5", "--target", "215,215", "--origin", ORIGIN]
    assert main([*argv, "--max-flight-time", "60", "-o", str(plan), "--json"]) == 4
    out, err = capsys.readouterr()
    assert _strict(out)["status"] == "infeasible" and "over --max-flight-time 60 s" in err
    assert not plan.exists()
    assert main([*argv, "--max-flight-time", "200", "-o", str(plan)]) == 0
    assert _sortie_time_s(_plan_doc(plan)) <= 200.0


# --- a fleet on the ground ------------------------------------------------------------------


def _home_m(path: Path, lat0: float, lon0: float) -> tuple[float, float]:
    lat, lon, _ = _plan_doc(path)["mission"]["plannedHomePosition"]
    return _metres(lat, lon, lat0, lon0)


def test_a_fleet_takes_off_from_points_the_stated_distance_apart(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["survey", "--map", CITY, "--area", AREA, "--start", "5,5", "--origin", ORIGIN]
    assert main([*argv, "--vehicles", "3", "-o", str(tmp_path / "f.plan")]) == 0
    err = capsys.readouterr().err
    assert "spread 10 m apart around --start" in err
    lat0, lon0 = 47.3977, 8.5456
    homes = [_home_m(tmp_path / f"f-v{k}.plan", lat0, lon0) for k in (1, 2, 3)]
    for a in range(3):
        for b in range(a + 1, 3):
            assert math.dist(homes[a], homes[b]) >= 10.0 - 0.05
    # Each vehicle lands where it took off: its last item is a landing on its own home.
    for k, home in zip((1, 2, 3), homes, strict=True):
        last = _plan_doc(tmp_path / f"f-v{k}.plan")["mission"]["items"][-1]
        assert last["command"] == NAV_LAND
        assert math.dist(_metres(last["params"][4], last["params"][5], lat0, lon0), home) < 0.05


def test_given_launch_points_are_each_vehicles_home_and_too_close_ones_are_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["survey", "--map", CITY, "--area", AREA, "--start", "5,5", "--origin", ORIGIN]
    launches = ["--launch", "5,5", "--launch", "5,35"]
    assert main([*argv, "--vehicles", "2", *launches, "-o", str(tmp_path / "g.plan")]) == 0
    homes = [_home_m(tmp_path / f"g-v{k}.plan", 47.3977, 8.5456) for k in (1, 2)]
    assert homes[0] == pytest.approx((5.0, 5.0), abs=0.05)
    assert homes[1] == pytest.approx((5.0, 35.0), abs=0.05)
    capsys.readouterr()
    close = ["--launch", "5,5", "--launch", "8,5"]
    assert main([*argv, "--vehicles", "2", *close, "-o", str(tmp_path / "h.plan")]) == 3
    err = capsys.readouterr().err
    assert "at least 10 m" in err and len(err.strip().splitlines()) == 1
    assert not list(tmp_path.glob("h*"))


# --- the origin needs its altitude ---------------------------------------------------------------


@pytest.mark.parametrize(
    "job",
    [
        ["survey", "--area", AREA, "--start", "5,5"],
        ["plan", "--start", "5,5", "--visit", "100,5"],
        ["plan", "--start", "5,5", "--target", "100,5"],
    ],
    ids=["survey", "visit", "route"],
)
def test_an_origin_without_altitude_is_refused_in_one_line(
    job: list[str], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "x.plan"
    code = main([*job, "--map", CITY, "--origin", "47.39,8.54", "-o", str(out)])
    err = capsys.readouterr().err
    assert code == 3
    assert "--origin 47.39,8.54" in err and "altitude" in err
    assert len(err.strip().splitlines()) == 1 and not out.exists()


# --- strict JSON, every command ------------------------------------------------------------------


def _low_block_map(tmp_path: Path) -> str:
    """A low block the plan flies over: nothing beside the path (an infinite clearance)."""
    heights = np.zeros((30, 10))
    heights[10:20, :] = 20.0
    path = tmp_path / "low-block.npz"
    np.savez(path, heightmap_m=heights, resolution_m=1.0)
    return str(path)


def test_every_commands_json_is_strict(tmp_path: Path) -> None:
    low = _low_block_map(tmp_path)
    path_file = tmp_path / "p.json"
    runs = [
        ["plan", "--map", low, "--start", "4,5", "--target", "26,5", "-o", str(path_file)],
        ["plan", "--map", CITY, "--start", "5,5", "--visit", "100,5", "--visit", "5,100"],
        ["survey", "--map", CITY, "--area", AREA, "--start", "5,5"],
        ["map", "info", "builtin:random?size=40&seed=1"],
        ["map", "info", low, "--origin", ORIGIN, "--coords", "wgs84"],
        ["export", str(path_file), "-o", str(tmp_path / "p.plan"), "--origin", ORIGIN],
        # Failures print their summary too.
        ["plan", "--map", CITY, "--start", "5,5", "--visit", "215,215", "--max-distance", "50"],
        ["survey", "--map", CITY, "--area", "900,900;950,900;950,950", "--start", "5,5"],
        ["plan", "--map", CITY, "--start", "-50,5", "--target", "100,5"],
    ]
    for argv in runs:
        code, out = _run([*argv, "--json"])
        doc = _strict(out)
        assert isinstance(doc, dict), argv
        assert (code == 0) == (doc.get("status", "ok") == "ok"), (argv, code, doc)


def test_local_input_on_a_georeferenced_route_is_answered_in_the_same_metres(
    slope: tuple[Path, Path],
) -> None:
    dsm, dtm = slope
    argv = ["plan", "--map", str(dsm), "--ground", str(dtm), "--start", "260,30"]
    code, out = _run([*argv, "--target", "150,220", "--json"])
    assert code == 0
    doc = _strict(out)
    # The plan is framed at home, but the answer counts from the map's south-west corner.
    assert doc["waypoints"][0][:2] == pytest.approx([260, 30], abs=0.01)
    assert doc["waypoints"][-1][:2] == pytest.approx([150, 220], abs=0.01)
    assert doc["flights"][0]["home"]["position"] == pytest.approx([260, 30], abs=0.01)


def test_a_route_picture_is_drawn_in_the_maps_own_metres(slope: tuple[Path, Path]) -> None:
    from scoutgcs.app.georoute import user_frame_for
    from scoutgcs.app.pictures import in_map_metres, plan_picture
    from scoutgcs.app.pipeline import TerrainOptions, plan_path
    from scoutgcs.mission.geo import GeoOrigin

    dsm, dtm = slope
    planned = plan_path(str(dsm), (260, 30), (150, 220), terrain=TerrainOptions(ground=str(dtm)))
    geo = planned.map.geo
    assert geo is not None and planned.start_m[:2] == pytest.approx((0, 0))  # framed at home
    frame = user_frame_for(str(dsm), "local", GeoOrigin(geo.lat_deg, geo.lon_deg, geo.alt_amsl_m))
    pic = in_map_metres(plan_picture(planned), frame.map_offset_m)
    assert pic.start_m[:2] == pytest.approx((260, 30), abs=0.01)
    assert pic.target_m[:2] == pytest.approx((150, 220), abs=0.01)
    x0, y0, x1, y1 = pic.grid.bounds_m
    assert min(x0, y0) >= -3 and max(x1, y1) <= 303  # the raster's 300 m, not home's


def test_wgs84_input_is_answered_in_wgs84(slope: tuple[Path, Path], tmp_path: Path) -> None:
    from pyproj import Transformer

    dsm, dtm = slope
    to_lonlat = Transformer.from_crs(UTM32N, "EPSG:4326", always_xy=True)
    lon_s, lat_s = to_lonlat.transform(SW_CORNER_UTM[0] + 260, SW_CORNER_UTM[1] + 30)
    lon_t, lat_t = to_lonlat.transform(SW_CORNER_UTM[0] + 150, SW_CORNER_UTM[1] + 220)
    argv = ["plan", "--map", str(dsm), "--ground", str(dtm), "--coords", "wgs84"]
    code, out = _run(
        [*argv, "--start", f"{lat_s},{lon_s}", "--target", f"{lat_t},{lon_t}", "--json"]
    )
    assert code == 0
    doc = _strict(out)
    first, last = doc["waypoints"][0], doc["waypoints"][-1]
    assert first[:2] == pytest.approx([lat_s, lon_s], abs=2e-7)
    assert last[:2] == pytest.approx([lat_t, lon_t], abs=2e-7)
    home = doc["flights"][0]["home"]
    assert home["alt_amsl_m"] == pytest.approx(_dtm_at(dtm, lat_s, lon_s), abs=1.0)
    # An error quotes the point as it was typed: degrees, not metres from home.
    lon_x, lat_x = to_lonlat.transform(SW_CORNER_UTM[0] + 210, SW_CORNER_UTM[1] + 90)
    code, out = _run([*argv, "--start", f"{lat_s},{lon_s}", "--target", f"{lat_x},{lon_x}",
                      "--json"])  # fmt: skip
    error = _strict(out)["error"]
    assert code in (3, 4) and f"target ({lat_x:.5f}" in error and f"{lon_x:.5f}" in error
