"""fence: geofence polygons from a height map, rally points, and fence lists <-> shapes."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given

from scoutgcs.config import MissionSettings
from scoutgcs.errors import ConfigError, MissionFormatError, MissionLimitError
from scoutgcs.mission.fence import (
    FencePolygon,
    FenceShapes,
    fence_items,
    fence_shapes,
    geofence_from_heightmap,
    rally_for_settings,
    rally_items,
)
from scoutgcs.mission.geo import GeoOrigin, geodetic2enu
from scoutgcs.mission.items import Autopilot, MavCmd, MavFrame, Mission, MissionItem, MissionType
from scoutgcs.trajectory import GridSpec
from tests.strategies import fence_lists

ORIGIN = GeoOrigin(47.397742, 8.545594, 488.0)
GRID = GridSpec((50, 40), 2.0)  # 100 m x 80 m
CEILING_M = 120.0


def _polygons_enu(items: tuple[MissionItem, ...]) -> list[tuple[bool, np.ndarray]]:
    out = []
    for polygon in fence_shapes(items).polygons:
        lat = np.array([v[0] for v in polygon.vertices_deg])
        lon = np.array([v[1] for v in polygon.vertices_deg])
        out.append((polygon.inclusion, geodetic2enu(lat, lon, ORIGIN.alt_amsl_m, ORIGIN)[:, :2]))
    return out


def _inside(polygon: np.ndarray, points: np.ndarray, tol_m: float = 0.02) -> np.ndarray:
    """Points inside a counter-clockwise convex polygon, with a small tolerance for degE7."""
    a, b = polygon, np.roll(polygon, -1, axis=0)
    edge = b - a
    rel = points[:, None, :] - a[None]
    cross = edge[None, :, 0] * rel[..., 1] - edge[None, :, 1] * rel[..., 0]
    return np.all(cross / np.linalg.norm(edge, axis=1)[None] >= -tol_m, axis=1)


def test_empty_map_gives_one_inclusion_polygon_inside_the_boundary_by_the_margin():
    fence = geofence_from_heightmap(
        np.zeros(GRID.shape), GRID, ORIGIN, MissionSettings(fence_margin_m=3.0), CEILING_M
    )
    assert fence.notes == ()
    assert [i.command for i in fence.items] == [MavCmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION] * 4
    assert {i.param1 for i in fence.items} == {4.0}
    assert {i.mission_type for i in fence.items} == {MissionType.FENCE}
    assert {i.frame for i in fence.items} == {MavFrame.GLOBAL}
    ((inclusion, ring),) = _polygons_enu(fence.items)
    assert inclusion
    expected = [[3.0, 3.0], [97.0, 3.0], [97.0, 77.0], [3.0, 77.0]]
    assert np.allclose(ring, expected, atol=0.02)


def test_obstacle_above_the_ceiling_gets_an_exclusion_polygon_around_all_its_cells():
    heights = np.zeros(GRID.shape)
    heights[10:15, 10:20] = 200.0  # x 20..30 m, y 20..40 m
    heights[12, 20:23] = 150.0  # an arm, so the outline is not a plain box
    heights[40:45, 30:35] = 20.0  # low: overflown, no fence
    fence = geofence_from_heightmap(heights, GRID, ORIGIN, MissionSettings(), CEILING_M)
    polygons = _polygons_enu(fence.items)
    assert [p[0] for p in polygons] == [True, False]
    exclusion = polygons[1][1]
    cells = np.argwhere(heights > CEILING_M)
    corners = np.concatenate([cells * 2.0 + off for off in ([0, 0], [2, 0], [0, 2], [2, 2])])
    assert np.all(_inside(exclusion, corners.astype(float)))
    assert not np.any(_inside(exclusion, np.array([[85.0, 65.0]])))  # the low block


def test_2d_map_obstacles_respect_the_px4_fence_limit():
    heights = np.zeros((100, 100))
    for i in range(0, 100, 8):
        for j in range(0, 100, 8):
            heights[i : i + 3, j : j + 3] = np.inf  # 169 unbounded blocks
    settings = MissionSettings(autopilot="px4")
    fence = geofence_from_heightmap(heights, GridSpec((100, 100), 1.0), ORIGIN, settings, 120.0)
    assert len(fence.items) <= 64
    assert any("limit" in note for note in fence.notes)
    shapes = fence_shapes(fence.items)
    assert all(len(p.vertices_deg) >= 3 for p in shapes.polygons)
    Mission(fence=fence.items, autopilot=Autopilot.PX4)  # fits, so no MissionLimitError


def test_polygon_covering_the_path_is_left_out_with_a_note():
    heights = np.zeros(GRID.shape)
    heights[10:30, 10:12] = np.inf  # a U open to the north
    heights[10:12, 10:30] = np.inf
    heights[28:30, 10:30] = np.inf
    path = np.array([[40.0, 70.0, 30.0], [40.0, 35.0, 30.0]])  # into the mouth of the U
    fence = geofence_from_heightmap(heights, GRID, ORIGIN, MissionSettings(), CEILING_M, path)
    assert len(_polygons_enu(fence.items)) == 1
    assert len(fence.notes) == 1
    assert "covers the path" in fence.notes[0]


def test_path_outside_the_boundary_fence_is_refused():
    path = np.array([[0.5, 0.5, 30.0], [50.0, 40.0, 30.0]])
    with pytest.raises(ConfigError, match="fence_margin_m"):
        geofence_from_heightmap(
            np.zeros(GRID.shape), GRID, ORIGIN, MissionSettings(), CEILING_M, path
        )


def test_margin_larger_than_the_map_is_refused():
    with pytest.raises(ConfigError, match="no room"):
        geofence_from_heightmap(
            np.zeros(GRID.shape), GRID, ORIGIN, MissionSettings(fence_margin_m=40.0), CEILING_M
        )


@given(fence_lists())
def test_fence_items_and_shapes_round_trip(items):
    assert fence_items(fence_shapes(items)) == items


def test_fence_shapes_refuse_a_polygon_with_a_wrong_vertex_count():
    items = fence_items(FenceShapes(polygons=(FencePolygon(True, ((0, 0), (0, 1), (1, 1))),)))
    broken = (*items[:2], MissionItem(**{**items[2].__dict__, "param1": 4.0}))
    with pytest.raises(MissionFormatError, match="fence item 0"):
        fence_shapes(broken)
    with pytest.raises(MissionFormatError, match="at least 3"):
        fence_items(FenceShapes(polygons=(FencePolygon(True, ((0, 0), (0, 1))),)))


def test_fence_shapes_refuse_non_fence_commands():
    item = MissionItem(seq=0, frame=0, command=16, current=1, mission_type=MissionType.FENCE)
    with pytest.raises(MissionFormatError, match="command 16"):
        fence_shapes((item,))


def test_rally_points_are_relative_5100_items_at_their_local_positions():
    items = rally_items([(10.0, 20.0), (-30.0, 5.0, 45.0)], ORIGIN, default_alt_m=25.0)
    assert [i.command for i in items] == [MavCmd.NAV_RALLY_POINT] * 2
    assert {i.mission_type for i in items} == {MissionType.RALLY}
    assert {i.frame for i in items} == {MavFrame.GLOBAL_RELATIVE_ALT}
    assert [i.z for i in items] == [25.0, 45.0]
    assert [i.current for i in items] == [1, 0]
    enu = np.array([geodetic2enu(i.lat_deg, i.lon_deg, 0.0, ORIGIN) for i in items])
    assert np.allclose(enu[:, :2], [[10.0, 20.0], [-30.0, 5.0]], atol=0.02)


def test_rally_from_settings_uses_the_rally_altitude():
    settings = MissionSettings(rally_points_m=((1.0, 2.0),), rally_alt_m=33.0)
    assert [i.z for i in rally_for_settings(ORIGIN, settings)] == [33.0]
    assert rally_for_settings(ORIGIN, MissionSettings()) == ()


def test_px4_rally_limit_is_enforced_by_the_mission():
    rally = rally_items([(float(i), 0.0) for i in range(33)], ORIGIN, 30.0)
    with pytest.raises(MissionLimitError, match="32"):
        Mission(rally=rally, autopilot=Autopilot.PX4)
