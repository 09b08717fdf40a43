"""The CLI over georeferenced terrain: ``map info`` of a GeoTIFF, ``plan`` with heights above
ground, WGS84 endpoints and roof checks; bad georeferenced input is one line and exit 3."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from scoutgcs.cli import main
from scoutgcs.errors import EXIT_BAD_INPUT, EXIT_OK
from tests.geotiffs import ridge_terrain, write_tif


@pytest.fixture(scope="module")
def ridge(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    d = tmp_path_factory.mktemp("cli-ridge")
    t = ridge_terrain()
    return write_tif(d / "dsm.tif", t.dsm_m), write_tif(d / "dtm.tif", t.dtm_m)


def test_map_info_of_a_geotiff_states_crs_extent_ground_and_obstacles(
    ridge: tuple[Path, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    dsm, dtm = ridge
    assert main(["map", "info", str(dtm), "--json"]) == EXIT_OK
    out = json.loads(capsys.readouterr().out)
    assert out["crs"] == "EPSG:32632"
    lon0, lat0, lon1, lat1 = out["bounds_lonlat"]
    assert 47.37 < lat0 < lat1 < 47.39 and 8.53 < lon0 < lon1 < 8.55
    g0, g1 = out["ground_range_amsl_m"]
    t = ridge_terrain()
    assert g0 == pytest.approx(t.dtm_m.min(), abs=1.0)
    assert g1 == pytest.approx(t.dtm_m.max(), abs=1.0)
    assert main(["map", "info", str(dsm)]) == EXIT_OK
    table = capsys.readouterr().out
    assert "EPSG:32632" in table and "m AMSL" in table


def test_map_info_of_a_geotiff_without_crs_is_one_line_exit_3(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = write_tif(tmp_path / "plain.tif", np.zeros((10, 10)), crs=None)
    assert main(["map", "info", str(path)]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "coordinate reference system" in err


@pytest.fixture(scope="module")
def gentle(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """1.2 km of valley and ridge with slopes the climb limit allows."""
    d = tmp_path_factory.mktemp("cli-gentle")
    t = ridge_terrain(size_px=300, pixel_m=4.0)
    return write_tif(d / "dsm.tif", t.dsm_m, pixel=4.0), write_tif(
        d / "dtm.tif", t.dtm_m, pixel=4.0
    )


def _plan_over_ridge(dsm: Path, dtm: Path, out: Path, *extra: str) -> int:
    """``scoutgcs plan`` across the gentle DSM/DTM pair, valley to far slope, into ``out``."""
    argv = ["plan", "--map", str(dsm), "--ground", str(dtm), "--start", "30,150"]
    return main([*argv, "--target", "1150,1000", *extra, "-o", str(out)])


def _dtm_amsl_at(dtm: Path, lat: float, lon: float) -> float:
    """The DTM under a WGS84 point, read straight from the raster (an independent check)."""
    import rasterio
    from pyproj import Transformer

    with rasterio.open(dtm) as ds:
        x, y = Transformer.from_crs("EPSG:4326", ds.crs, always_xy=True).transform(lon, lat)
        return float(next(ds.sample([(x, y)]))[0])


def _positional(items: list[dict[str, object]]) -> list[dict[str, object]]:
    return [it for it in items if int(it["command"]) in (16, 22)]  # type: ignore[call-overload]


@pytest.mark.parametrize("frame", ["relative", "amsl"])
def test_mission_altitudes_over_terrain_are_the_height_above_the_dtm(
    gentle: tuple[Path, Path], tmp_path: Path, frame: str
) -> None:
    dsm, dtm = gentle
    out = tmp_path / "m.plan"
    assert _plan_over_ridge(dsm, dtm, out, "--alt-frame", frame) == EXIT_OK
    plan = json.loads(out.read_text())
    home_lat, home_lon, home_alt = plan["mission"]["plannedHomePosition"]
    assert home_alt == pytest.approx(_dtm_amsl_at(dtm, home_lat, home_lon), abs=0.5)
    wps = [it for it in _positional(plan["mission"]["items"]) if int(it["command"]) == 16]
    assert len(wps) >= 2
    for it in wps:
        lat, lon, z = it["params"][4:7]
        amsl = z + home_alt if frame == "relative" else z
        agl = amsl - _dtm_amsl_at(dtm, lat, lon)
        assert 30.0 <= agl <= 40.0, (it, agl)


def test_terrain_frame_items_carry_the_height_above_ground(
    gentle: tuple[Path, Path], tmp_path: Path
) -> None:
    dsm, dtm = gentle
    out = tmp_path / "t.plan"
    assert _plan_over_ridge(dsm, dtm, out, "--alt-frame", "terrain") == EXIT_OK
    items = json.loads(out.read_text())["mission"]["items"]
    flown = _positional(items)
    assert flown and all(it["frame"] == 10 and it["AltitudeMode"] == 4 for it in flown)
    assert all(30.0 <= float(it["Altitude"]) <= 40.0 for it in flown)  # type: ignore[arg-type]
    land = [it for it in items if it["command"] == 21]
    assert land and land[0]["params"][6] == 0.0


def test_terrain_frame_on_a_flat_map_is_bad_input(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = [
        "plan",
        "--map",
        "builtin:city-block",
        "--start",
        "5,5",
        "--target",
        "210,205",
        "--origin",
        "47.3977,8.5456,488",
        "--alt-frame",
        "terrain",
        "-o",
        str(tmp_path / "x.plan"),
    ]
    assert main(argv) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert "terrain" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "x.plan").exists()


def test_wgs84_endpoints_on_the_command_line(
    gentle: tuple[Path, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    dsm, dtm = gentle
    argv = [
        "plan",
        "--map",
        str(dsm),
        "--ground",
        str(dtm),
        "--coords",
        "wgs84",
        "--start",
        "47.3775,8.5390",
        "--target",
        "47.3850,8.5500",
        "--json",
    ]
    assert main(argv) == EXIT_OK
    out = json.loads(capsys.readouterr().out)
    assert out["origin"]["lat_deg"] == pytest.approx(47.3775)
    assert out["origin"]["lon_deg"] == pytest.approx(8.5390)


def test_origin_with_a_georeferenced_map_is_refused(
    gentle: tuple[Path, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    dsm, _ = gentle
    argv = [
        "plan",
        "--map",
        str(dsm),
        "--start",
        "30,150",
        "--target",
        "300,300",
        "--origin",
        "47,8,400",
    ]
    assert main(argv) == EXIT_BAD_INPUT
    assert "--origin is not used" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("extra", "needle"),
    [
        (
            ["--coords", "wgs84", "--start", "47.0,8.0", "--target", "47.3850,8.5500"],
            "outside the raster",
        ),
        (
            ["--start", "30,150", "--target", "300,300", "--ground", "FAR"],
            "is outside the ground model",
        ),
    ],
)
def test_bad_terrain_input_is_one_line_exit_3(
    gentle: tuple[Path, Path],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    extra: list[str],
    needle: str,
) -> None:
    dsm, _ = gentle
    far = write_tif(tmp_path / "far.tif", np.full((20, 20), 300.0), west=700_000.0)
    argv = ["plan", "--map", str(dsm), *[str(far) if e == "FAR" else e for e in extra]]
    assert main(argv) == EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip()
    assert needle in err and len(err.splitlines()) == 1


def test_a_start_on_a_roof_is_exit_3_naming_the_height(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from scoutgcs.maps.grid import heightmap_map, save_npz

    tops = np.zeros((40, 40))
    tops[5:15, 5:15] = 9.0
    path = tmp_path / "roof.npz"
    save_npz(path, heightmap_map(tops, 1.0))
    argv = ["plan", "--map", str(path), "--start", "10,10", "--target", "35,35"]
    assert main(argv) == EXIT_BAD_INPUT
    assert "roof 9.0 m above the ground" in capsys.readouterr().err
    assert main([*argv, "--start-on-roof"]) == EXIT_OK


def test_a_scenario_gives_wgs84_points_and_a_ground_model(
    gentle: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    dsm, dtm = gentle
    scenario = tmp_path / "ridge.toml"
    scenario.write_text(
        f'[map]\nsource = "{dsm.name}"\nground = "{dtm}"\ncoords = "wgs84"\n'
        "[start]\nlat_deg = 47.3775\nlon_deg = 8.5390\n"
        "[target]\nlat_deg = 47.3850\nlon_deg = 8.5500\n",
        encoding="utf-8",
    )
    (tmp_path / dsm.name).write_bytes(dsm.read_bytes())
    assert main(["plan", str(scenario), "--json"]) == EXIT_OK
    out = json.loads(capsys.readouterr().out)
    assert out["origin"]["lat_deg"] == pytest.approx(47.3775)


def test_a_scenario_mixing_lat_lon_into_local_points_is_refused(tmp_path: Path) -> None:
    from scoutgcs.app.scenario import loads_scenario
    from scoutgcs.errors import ConfigError

    text = (
        '[map]\nsource = "x.tif"\n[start]\nlat_deg = 47.0\nlon_deg = 8.0\n[target]\nx = 1\ny = 2\n'
    )
    with pytest.raises(ConfigError, match="coords = 'wgs84'"):
        loads_scenario(text)


def test_the_readme_terrain_commands_run_as_written(
    gentle: tuple[Path, Path],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    import re
    import shlex

    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text(encoding="utf-8")
    section = re.search(r"^## Real terrain\n(.*?)(?=^## )", readme, re.S | re.M)
    assert section is not None
    block = re.findall(r"```bash\n(.*?)```", section.group(1), re.S)[0]
    dsm, dtm = gentle
    (tmp_path / "dsm.tif").write_bytes(dsm.read_bytes())
    (tmp_path / "dtm.tif").write_bytes(dtm.read_bytes())
    monkeypatch.chdir(tmp_path)
    commands = [c for c in block.replace("\\\n", " ").splitlines() if c.strip()]
    assert len(commands) == 3
    for command in commands:
        argv = shlex.split(command)
        assert argv[0] == "scoutgcs"
        assert main(argv[1:]) == EXIT_OK, command
    assert (tmp_path / "ridge.plan").is_file() and (tmp_path / "ridge-terrain.plan").is_file()


def test_the_picture_of_a_terrain_plan_shows_ground_obstacles_and_limits(
    gentle: tuple[Path, Path], tmp_path: Path
) -> None:
    from scoutgcs.app.pictures import plan_picture
    from scoutgcs.app.pipeline import TerrainOptions, plan_path
    from scoutgcs.app.render import render_plan

    dsm, dtm = gentle
    planned = plan_path(dsm, (30.0, 150.0), (1150.0, 1000.0), terrain=TerrainOptions(ground=dtm))
    pic = plan_picture(planned)
    prof = pic.profile
    assert prof is not None and prof.ground_m is not None and pic.ground_m is not None
    assert prof.obstacle_top_m is not None and prof.ceiling_profile_m is not None
    assert np.ptp(prof.ground_m) > 100.0  # the profile climbs with the ridge
    assert np.all(prof.obstacle_top_m >= prof.ground_m)
    assert np.all(prof.ceiling_profile_m <= prof.ground_m + 120.0 + 1e-9)
    assert np.all(prof.floor_m >= prof.ground_m)
    out = render_plan(pic, tmp_path / "ridge.png")
    assert out.stat().st_size > 10_000


def test_geojson_of_a_terrain_frame_mission_says_what_its_altitudes_are(
    gentle: tuple[Path, Path], tmp_path: Path
) -> None:
    dsm, dtm = gentle
    out = tmp_path / "t.geojson"
    assert _plan_over_ridge(dsm, dtm, out, "--alt-frame", "terrain") == EXIT_OK
    line = next(
        f
        for f in json.loads(out.read_text())["features"]
        if f["geometry"] and f["geometry"]["type"] == "LineString"
    )
    assert "above the ground beneath" in line["properties"]["altitude"]


def test_a_take_off_from_a_roof_puts_home_on_the_roof(tmp_path: Path) -> None:
    """Relative altitudes are measured from where the vehicle stands: a 9 m roof raises home
    by 9 m and lowers every relative altitude by 9 m, so the flown AMSL altitudes are unchanged."""
    from scoutgcs.maps.grid import heightmap_map, save_npz
    from scoutgcs.mission.formats import read_mission

    tops = np.zeros((60, 60))
    tops[5:15, 5:15] = 9.0
    path = tmp_path / "roof.npz"
    save_npz(path, heightmap_map(tops, 1.0))
    out = tmp_path / "roof.waypoints"
    local = tmp_path / "roof.json"
    argv = [
        "plan",
        "--map",
        str(path),
        "--start",
        "10,10",
        "--target",
        "50,50",
        "--height",
        "30",
        "--origin",
        "47.3977,8.5456,488",
        "--start-on-roof",
        "--no-fence",
        "-o",
        str(out),
        "-o",
        str(local),
    ]
    assert main(argv) == EXIT_OK
    mission = read_mission(out)
    assert mission.home_alt_amsl_m == pytest.approx(488.0 + 9.0)
    takeoff = next(it for it in mission.items if it.command == 22)
    assert takeoff.z == pytest.approx(30.0 - 9.0, abs=0.01)
    flown = [it.z for it in mission.items if it.command == 16 and it.frame == 3]
    planned_z = [p[2] for p in json.loads(local.read_text())["waypoints"]][1:]
    assert flown == pytest.approx([z - 9.0 for z in planned_z], abs=0.01)


def test_a_path_file_over_a_geotiff_redraws_and_exports_in_its_own_frame(
    gentle: tuple[Path, Path], tmp_path: Path
) -> None:
    from scoutgcs.app.georoute import load_map_for_path
    from scoutgcs.app.pathfile import read_path_json
    from scoutgcs.mission.formats import read_mission

    dsm, dtm = gentle
    local = tmp_path / "ridge.json"
    assert _plan_over_ridge(dsm, dtm, local) == EXIT_OK
    pf = read_path_json(local)
    assert pf.origin is not None and pf.map is not None
    origin = (pf.origin.lat_deg, pf.origin.lon_deg, pf.origin.alt_amsl_m)
    m = load_map_for_path(str(dsm), pf.map.resolution_m, origin, np.asarray(pf.waypoints_m))
    # The map comes back in the path's frame: home (0, 0) on the map, every waypoint inside it.
    assert bool(np.all(m.grid.contains(np.asarray(pf.waypoints_m)[:, :2])))
    assert m.geo is not None and (m.geo.lat_deg, m.geo.lon_deg) == pytest.approx(origin[:2])
    assert main(["render", str(local), "-o", str(tmp_path / "again.png")]) == EXIT_OK
    assert main(["export", str(local), "-o", str(tmp_path / "again.plan")]) == EXIT_OK
    mission = read_mission(tmp_path / "again.plan")
    from shapely.geometry import Point, Polygon

    inclusion = [(it.y / 1e7, it.x / 1e7) for it in mission.fence if it.command == 5001]
    assert len(inclusion) >= 3
    ring = Polygon(inclusion)
    flown = [(it.y / 1e7, it.x / 1e7) for it in mission.items if it.command == 16 and it.seq > 0]
    assert flown and all(ring.contains(Point(p)) for p in flown)


def test_a_path_file_records_its_ground_model_so_a_redraw_reads_the_same_ground(
    gentle: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from scoutgcs.app.georoute import load_map_for_path, route_map
    from scoutgcs.app.pathfile import read_path_json
    from scoutgcs.maps import resolve_map_source

    dsm, dtm = gentle
    local = tmp_path / "ridge.json"
    assert _plan_over_ridge(dsm, dtm, local) == EXIT_OK
    doc = json.loads(local.read_text())
    assert doc["map"]["ground"] == "dtm.tif" or Path(doc["map"]["ground"]).name == "dtm.tif"
    pf = read_path_json(local)
    assert pf.origin is not None and pf.map is not None and pf.map.ground is not None
    origin = (pf.origin.lat_deg, pf.origin.lon_deg, pf.origin.alt_amsl_m)
    ground = resolve_map_source(pf.map.ground, local.parent)
    again = load_map_for_path(
        str(dsm), pf.map.resolution_m, origin, np.asarray(pf.waypoints_m), ground
    )
    planned = route_map(dsm, (30.0, 150.0), (1150.0, 1000.0), (), ground=dtm).map
    # Same ground under the path as when it was planned (the DSM would stand on the roofs).
    xy = np.asarray(pf.waypoints_m)[:, :2]
    home_shift = planned.geo.alt_amsl_m - again.geo.alt_amsl_m  # type: ignore[union-attr]
    np.testing.assert_allclose(
        again.ground_at_m(xy), planned.ground_at_m(xy) + home_shift, atol=0.5
    )
    capsys.readouterr()
    assert main(["render", str(local), "-o", str(tmp_path / "again.png")]) == EXIT_OK
    assert "ground model" not in capsys.readouterr().err
    # A path file from before the ground was recorded still redraws, noting what it assumed.
    del doc["map"]["ground"]
    old = tmp_path / "old.json"
    old.write_text(json.dumps(doc))
    assert main(["render", str(old), "-o", str(tmp_path / "old.png")]) == EXIT_OK
    old_ref = read_path_json(old).map
    assert old_ref is not None and not old_ref.ground_recorded
    unknown = load_map_for_path(
        str(dsm), old_ref.resolution_m, origin, np.asarray(pf.waypoints_m), ground_recorded=False
    )
    assert any("without the ground model" in n for n in unknown.notes)
    assert not any("ground model" in n for n in again.notes)


def test_wgs84_via_points_are_visited(gentle: tuple[Path, Path], tmp_path: Path) -> None:
    import pymap3d

    from scoutgcs.app.pathfile import read_path_json

    dsm, dtm = gentle
    out = tmp_path / "via.json"
    via = (47.3800, 8.5480)
    argv = [
        "plan",
        "--map",
        str(dsm),
        "--ground",
        str(dtm),
        "--coords",
        "wgs84",
        "--start",
        "47.3775,8.5390",
        "--target",
        "47.3850,8.5500",
        "--via",
        f"{via[0]},{via[1]}",
        "-o",
        str(out),
    ]
    assert main(argv) == EXIT_OK
    pf = read_path_json(out)
    assert pf.origin is not None
    e, n, _ = pymap3d.geodetic2enu(
        *via, pf.origin.alt_amsl_m, pf.origin.lat_deg, pf.origin.lon_deg, pf.origin.alt_amsl_m
    )
    xy = np.asarray(pf.waypoints_m)[:, :2]
    assert float(np.min(np.hypot(xy[:, 0] - e, xy[:, 1] - n))) < 0.5


def test_render_draws_a_wgs84_terrain_scenario(gentle: tuple[Path, Path], tmp_path: Path) -> None:
    dsm, dtm = gentle
    scenario = tmp_path / "ridge.toml"
    scenario.write_text(
        f'[map]\nsource = "{dsm}"\nground = "{dtm}"\ncoords = "wgs84"\n'
        "[start]\nlat_deg = 47.3775\nlon_deg = 8.5390\n"
        "[target]\nlat_deg = 47.3850\nlon_deg = 8.5500\n",
        encoding="utf-8",
    )
    out = tmp_path / "ridge.png"
    assert main(["render", str(scenario), "-o", str(out)]) == EXIT_OK
    assert out.stat().st_size > 10_000
