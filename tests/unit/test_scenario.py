"""Scenario TOML: tables map onto settings, typos and bad values are named, paths resolve."""

from __future__ import annotations

from pathlib import Path

import pytest

from scoutgcs.app.scenario import load_scenario, loads_scenario, validate_settings
from scoutgcs.config import PlannerSettings, VehicleLimits
from scoutgcs.errors import ConfigError

MINIMAL = """
[map]
source = "builtin:random?size=30&seed=2"
[start]
x = 1
y = 2.5
[target]
x = 20.0
y = 21.0
z = 40.0
"""

REPO_MISSIONS = Path(__file__).resolve().parents[2] / "missions"


def test_minimal_scenario_gets_defaults() -> None:
    sc = loads_scenario(MINIMAL)
    assert sc.map_source == "builtin:random?size=30&seed=2"
    assert sc.start == (1.0, 2.5, None) and sc.target == (20.0, 21.0, 40.0)
    assert sc.vehicle == VehicleLimits() and sc.planner == PlannerSettings()
    assert sc.origin is None and sc.via == () and sc.tables == {}


def test_all_tables_map_onto_settings_and_unknown_tables_stay_raw() -> None:
    text = (
        MINIMAL
        + """
[vehicle]
radius_m = 2.0
max_alt_m = 90
[planner]
method = "seed"
projection = "all"
unknown_is_free = true
[origin]
lat_deg = 47.0
lon_deg = 8.0
[[via]]
x = 10.0
y = 3.0
[mission]
end = "rtl"
speed_m_s = 7.5
rally_points_m = [[5, 6], [7, 8, 40]]
[camera_rig]
model = "anything"
"""
    )
    sc = loads_scenario(text)
    assert sc.vehicle.radius_m == 2.0 and sc.vehicle.max_alt_m == 90.0
    assert sc.planner.method == "seed" and sc.planner.projection == "all"
    assert sc.planner.unknown_is_free is True
    assert sc.origin is not None and sc.origin.lat_deg == 47.0 and sc.origin.alt_amsl_m == 0.0
    assert sc.via == ((10.0, 3.0),)
    assert sc.mission.end == "rtl" and sc.mission.speed_m_s == 7.5
    assert sc.mission.rally_points_m == ((5.0, 6.0), (7.0, 8.0, 40.0))
    assert sc.tables == {"camera_rig": {"model": "anything"}}


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        ("[vehicle]\nradius = 1.0\n", r"s\.toml: \[vehicle\]: unknown key 'radius'"),
        ("[planner]\nmethd = 'seed'\n", r"\[planner\]: unknown key 'methd'"),
        ("[vehicle]\nradius_m = 'big'\n", r"\[vehicle\] radius_m: expected a number"),
        ("[vehicle]\nradius_m = -1.0\n", r"vehicle radius_m = -1, expected >= 0"),
        ("[vehicle]\nmax_climb_m = 0\n", r"vehicle max_climb_m = 0, expected > 0"),
        ("[planner]\nmethod = 'astar'\n", r"planner method 'astar'"),
        ("[planner]\nprojection = 'prism'\n", r"planner projection 'prism'"),
        ("[planner]\nunknown_is_free = 1\n", r"unknown_is_free: expected true or false"),
        ("[origin]\nlat_deg = 91.0\nlon_deg = 0.0\n", r"\[origin\]: .*latitude 91\.0"),
        ("[origin]\nlat = 1.0\n", r"\[origin\]: unknown key 'lat'"),
        ("[[via]]\nx = 1.0\n", r"\[\[via\]\] 0: needs x and y"),
        ("[mission]\nend = 'crash'\n", r"mission end 'crash' is not one of"),
        ("[mission]\nspeed = 5\n", r"\[mission\]: unknown key 'speed'"),
        ("[mission]\ntrigger_distance_m = 'far'\n", r"trigger_distance_m: expected a number"),
        ("[mission]\nrally_points_m = [[1, 'a']]\n", r"rally_points_m\[0\]: expected a number"),
        ("[mission]\nrally_points_m = [1, 2]\n", r"rally_points_m: expected a list of"),
    ],
)
def test_bad_table_content_is_named(extra: str, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        loads_scenario(MINIMAL + extra, "s.toml")


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("[start]\nx = 1\ny = 1\n", r"\[map\] is missing"),
        ('[map]\nsource = "a.npz"\n[target]\nx = 1\ny = 1\n', r"\[start\] is missing"),
        (
            '[map]\nsource = "a.npz"\n[start]\nx = 1\n[target]\nx=1\ny=1\n',
            r"\[start\]: missing key 'y'",
        ),
        ('[map]\nsource = "a.npz"\n[start]\nx = 1\ny = 1\nw = 3\n', r"\[start\]: unknown key 'w'"),
        ("[map\n", r"not valid TOML"),
        ('height = 3\n[map]\nsource = "a.npz"\n', r"top-level key 'height'"),
    ],
)
def test_structural_errors_are_named(text: str, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        loads_scenario(text, "s.toml")


def test_relative_map_path_resolves_against_the_toml_directory(tmp_path: Path) -> None:
    sub = tmp_path / "scen"
    sub.mkdir()
    toml = sub / "s.toml"
    toml.write_text(MINIMAL.replace("builtin:random?size=30&seed=2", "maps/m.npz"))
    sc = load_scenario(toml)
    assert Path(sc.map_source) == sub / "maps" / "m.npz"


def test_missing_file_is_a_config_error(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"nope\.toml: cannot read scenario"):
        load_scenario(tmp_path / "nope.toml")


def test_validate_settings_accepts_defaults_and_rejects_zero_spacing() -> None:
    validate_settings(VehicleLimits(), PlannerSettings(), "flags")
    with pytest.raises(ConfigError, match="flags: planner sample_spacing_m = 0"):
        validate_settings(VehicleLimits(), PlannerSettings(sample_spacing_m=0.0), "flags")


@pytest.mark.parametrize("name", ["city-block.toml", "random-grid.toml"])
def test_shipped_scenarios_fly_between_two_points_inside_their_builtin_map_from_an_origin(
    name: str,
) -> None:
    from scoutgcs.maps import load_map

    sc = load_scenario(REPO_MISSIONS / name)
    assert sc.map_source.startswith("builtin:")
    x_min, y_min, x_max, y_max = load_map(
        sc.map_source, resolution_m=sc.map_resolution_m
    ).grid.bounds_m
    for x, y, _ in (sc.start, sc.target):
        assert x_min <= x <= x_max and y_min <= y <= y_max, (x, y)
    assert sc.start[:2] != sc.target[:2]
    assert sc.origin is not None and -90.0 <= sc.origin.lat_deg <= 90.0


def test_a_sample_spacing_finer_than_the_stated_minimum_is_refused_not_left_to_run() -> None:
    # 1e-4 m once ran past 300 s in the altitude QP.
    text = MINIMAL + "[planner]\nsample_spacing_m = 1e-4\n"
    with pytest.raises(ConfigError, match=r"planner sample_spacing_m = 0.0001, expected >= 0.1 m"):
        loads_scenario(text, "s.toml")
    assert loads_scenario(MINIMAL + "[planner]\nsample_spacing_m = 0.1\n").planner.sample_spacing_m
