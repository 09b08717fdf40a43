"""The shipped examples in missions/ are what the planner produces today, so they cannot rot.

Each scenario is re-planned into tmp_path with the command missions/make_examples.py uses; the
mission files must equal the shipped ones item for item and the path file's waypoints must agree.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

from scoutgcs.app.pathfile import read_path_json
from scoutgcs.cli import main
from scoutgcs.maps import load_map, resolve_map_source
from scoutgcs.mission.formats import read_mission

MISSIONS = Path(__file__).resolve().parents[2] / "missions"
WAYPOINT_TOLERANCE_M = 1e-6
MAX_PICTURE_BYTES = 400_000
MAX_MESH_BYTES = 200_000


def _make_examples() -> ModuleType:
    spec = importlib.util.spec_from_file_location("make_examples", MISSIONS / "make_examples.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


EXAMPLES = _make_examples()
SCENARIOS = EXAMPLES.scenarios(MISSIONS)


def test_the_examples_cover_the_grid_the_city_its_prism_rule_and_the_mesh_city() -> None:
    names = {p.stem for p in SCENARIOS}
    assert {"random-grid", "city-block", "city-block-prism", "mesh-city"} <= names


@pytest.mark.parametrize("scenario", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_a_shipped_example_equals_what_its_scenario_plans_now(
    scenario: Path, tmp_path: Path
) -> None:
    assert main(EXAMPLES.plan_argv(scenario, tmp_path)) == 0
    for suffix in (".plan", ".waypoints", ".geojson"):
        shipped = read_mission(MISSIONS / f"{scenario.stem}{suffix}")
        assert read_mission(tmp_path / f"{scenario.stem}{suffix}") == shipped, suffix
    shipped_path = read_path_json(MISSIONS / f"{scenario.stem}.json")
    now = read_path_json(tmp_path / f"{scenario.stem}.json")
    np.testing.assert_allclose(
        now.waypoints_m, shipped_path.waypoints_m, rtol=0, atol=WAYPOINT_TOLERANCE_M
    )
    assert now.start_m == shipped_path.start_m and now.target_m == shipped_path.target_m
    assert now.origin == shipped_path.origin and now.settings == shipped_path.settings
    assert shipped_path.map is not None and now.map is not None
    # The shipped file names its map relative to missions/, the new one relative to tmp_path.
    shipped_map = Path(resolve_map_source(shipped_path.map.source, MISSIONS)).resolve()
    assert shipped_map == Path(resolve_map_source(now.map.source, tmp_path)).resolve()


@pytest.mark.parametrize("scenario", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_a_scenario_ships_its_files_and_a_small_picture(scenario: Path) -> None:
    for suffix in (*EXAMPLES.OUTPUT_SUFFIXES, EXAMPLES.PICTURE_SUFFIX):
        assert (MISSIONS / f"{scenario.stem}{suffix}").is_file(), suffix
    picture = MISSIONS / f"{scenario.stem}{EXAMPLES.PICTURE_SUFFIX}"
    assert 0 < picture.stat().st_size < MAX_PICTURE_BYTES
    text = scenario.read_text()
    assert "[origin]" in text and "[mission]" in text


def test_the_shipped_mesh_city_is_the_one_its_box_table_builds(tmp_path: Path) -> None:
    shipped = MISSIONS / EXAMPLES.MESH_CITY_OBJ
    assert 0 < shipped.stat().st_size < MAX_MESH_BYTES
    rebuilt = EXAMPLES.write_mesh_city(tmp_path / EXAMPLES.MESH_CITY_OBJ)
    a, b = load_map(shipped, resolution_m=1.0), load_map(rebuilt, resolution_m=1.0)
    assert a.grid == b.grid
    np.testing.assert_array_equal(a.heightmap_m, b.heightmap_m)
    assert (a.heightmap_m > 120.0).any()  # towers above the ceiling
