"""Plan outputs by suffix: one mission for all mission files, checked before anything is written."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from scoutgcs.app.pathfile import read_path_json
from scoutgcs.app.pipeline import PlannedPath, plan_path
from scoutgcs.app.route_job import mission_for_plan, write_plan_outputs
from scoutgcs.config import MissionSettings, VehicleLimits
from scoutgcs.errors import InputError
from scoutgcs.maps.base import ObstacleMap
from scoutgcs.mission.formats import read_mission
from scoutgcs.mission.geo import GeoOrigin
from scoutgcs.mission.items import MavCmd, MissionType
from scoutgcs.trajectory import GridSpec

ORIGIN = GeoOrigin(47.3977, 8.5456, 488.0)
VEHICLE = VehicleLimits(radius_m=1.0, vertical_clearance_m=5.0, max_alt_m=60.0)


@pytest.fixture(scope="module")
def planned() -> PlannedPath:
    """60 x 40 m: a low block (overflown) and a tower above the ceiling (flown around)."""
    heights = np.zeros((60, 40))
    heights[15:20, 0:40] = 20.0
    heights[35:42, 8:40] = 80.0
    return plan_path(
        ObstacleMap(GridSpec((60, 40), 1.0), heights), (3, 20), (57, 20), vehicle=VEHICLE
    )


def test_every_output_is_written_and_the_mission_files_agree(
    planned: PlannedPath, tmp_path: Path
) -> None:
    names = ["p.json", "p.plan", "p.waypoints", "p.geojson", "p.png"]
    result = write_plan_outputs([tmp_path / n for n in names], planned, origin=ORIGIN)
    assert [p.name for p in result.written] == names
    assert all((tmp_path / n).stat().st_size > 0 for n in names)
    assert result.mission is not None
    from_plan = read_mission(tmp_path / "p.plan")
    from_geojson = read_mission(tmp_path / "p.geojson")
    from_wpl = read_mission(tmp_path / "p.waypoints")
    assert from_plan == result.mission and from_geojson == result.mission
    assert from_wpl.items == result.mission.items  # .waypoints carries the mission list only
    assert any("cannot hold the fence" in w for w in result.warnings)
    back = read_path_json(tmp_path / "p.json")
    assert back.origin == ORIGIN
    np.testing.assert_array_equal(back.waypoints_m, planned.path3d.points_m)


def test_mission_flies_the_path_and_fences_the_tower(planned: PlannedPath) -> None:
    # The path passes the tower at the vehicle radius (1 m): a smaller fence margin keeps it out.
    mission, notes = mission_for_plan(planned, ORIGIN, MissionSettings(fence_margin_m=0.5))
    assert notes == ()
    commands = [item.command for item in mission.items]
    assert commands[1] == MavCmd.NAV_TAKEOFF and commands[-1] == MavCmd.NAV_LAND
    legs = [i for i in mission.items if i.command == MavCmd.NAV_WAYPOINT][1:]  # [0] is home
    assert len(legs) == len(planned.path3d) - 1
    exclusion = [i for i in mission.fence if i.command == MavCmd.NAV_FENCE_POLYGON_VERTEX_EXCLUSION]
    inclusion = [i for i in mission.fence if i.command == MavCmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION]
    assert inclusion and exclusion  # the map boundary, and the tower above the 60 m ceiling
    assert all(i.mission_type == MissionType.FENCE for i in mission.fence)


def test_no_fence_when_not_asked(planned: PlannedPath) -> None:
    mission, _ = mission_for_plan(planned, ORIGIN, MissionSettings(fence=False))
    assert mission.fence == ()


def test_mission_output_without_origin_writes_nothing(planned: PlannedPath, tmp_path: Path) -> None:
    with pytest.raises(
        InputError, match=r"p\.plan: a mission file needs the map's geodetic origin"
    ):
        write_plan_outputs([tmp_path / "p.json", tmp_path / "p.plan"], planned)
    assert list(tmp_path.iterdir()) == []


def test_unknown_suffix_writes_nothing(planned: PlannedPath, tmp_path: Path) -> None:
    with pytest.raises(InputError, match=r"unsupported suffix '\.gpx'"):
        write_plan_outputs([tmp_path / "p.json", tmp_path / "p.gpx"], planned, origin=ORIGIN)
    assert list(tmp_path.iterdir()) == []


def test_missing_directory_is_named(planned: PlannedPath, tmp_path: Path) -> None:
    with pytest.raises(InputError, match="does not exist"):
        write_plan_outputs([tmp_path / "nowhere" / "p.json"], planned)


def test_output_that_is_a_directory_writes_nothing(planned: PlannedPath, tmp_path: Path) -> None:
    (tmp_path / "taken.json").mkdir()
    with pytest.raises(InputError, match=r"taken\.json: is a directory"):
        write_plan_outputs([tmp_path / "p.plan", tmp_path / "taken.json"], planned, origin=ORIGIN)
    assert [p.name for p in tmp_path.iterdir()] == ["taken.json"]


def test_path_json_metrics_are_plain_json(planned: PlannedPath, tmp_path: Path) -> None:
    write_plan_outputs([tmp_path / "p.json"], planned)
    doc = json.loads((tmp_path / "p.json").read_text())
    assert doc["metrics"]["status"] == "ok" and doc["origin"] is None


def test_the_picture_of_a_plan_draws_the_fence_its_mission_gets(planned: PlannedPath) -> None:
    from scoutgcs.app.pictures import plan_picture
    from scoutgcs.mission.fence import fence_outlines_m

    pic = plan_picture(planned)
    expected = fence_outlines_m(
        planned.map.heightmap_m, planned.map.grid, MissionSettings(), 60.0, planned.path3d.points_m
    )
    assert pic.fence_boundary_m is not None
    np.testing.assert_array_equal(pic.fence_boundary_m, expected.boundary_m)
    assert len(pic.fence_exclusions_m) == len(expected.exclusions_m)
    unfenced = plan_picture(planned, mission_settings=MissionSettings(fence=False))
    assert unfenced.fence_boundary_m is None and unfenced.fence_exclusions_m == ()


def test_the_picture_of_a_plan_marks_its_via_points() -> None:
    heights = np.zeros((40, 20))
    planned = plan_path(
        ObstacleMap(GridSpec((40, 20), 1.0), heights), (2, 2), (38, 2), via=[(20, 15)],
        vehicle=VEHICLE,
    )  # fmt: skip
    from scoutgcs.app.pictures import plan_picture

    assert plan_picture(planned).via_m == ((20.0, 15.0),)
