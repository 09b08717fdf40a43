"""mission: items, the Mission container, and the one expansion from a planned path."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from scoutgcs.config import MissionSettings
from scoutgcs.errors import ConfigError, InputError, MissionLimitError
from scoutgcs.mission.geo import GeoOrigin, geodetic2enu
from scoutgcs.mission.items import (
    Autopilot,
    MavCmd,
    MavFrame,
    Mission,
    MissionItem,
    MissionType,
    Waypoint,
    camera_trigger_distance_m,
    deg2e7,
    e72deg,
    expand_mission,
    waypoints_from_enu,
    wire_float,
)
from tests.strategies import enu_points, geo_origins

ORIGIN = GeoOrigin(47.397742, 8.545594, 488.0)
PATH = np.array([[0.0, 0.0, 35.0], [120.0, 40.0, 42.5], [250.0, -30.0, 35.0]])


def _commands(mission: Mission) -> list[int]:
    return [int(item.command) for item in mission.items]


def test_ardupilot_mission_has_home_takeoff_speed_camera_legs_and_land():
    mission = expand_mission(PATH, ORIGIN, MissionSettings())
    assert _commands(mission) == [
        MavCmd.NAV_WAYPOINT,  # home placeholder
        MavCmd.NAV_TAKEOFF,
        MavCmd.DO_CHANGE_SPEED,
        MavCmd.DO_SET_CAM_TRIGG_DIST,
        MavCmd.NAV_WAYPOINT,
        MavCmd.NAV_WAYPOINT,
        MavCmd.DO_SET_CAM_TRIGG_DIST,
        MavCmd.NAV_LAND,
    ]
    home = mission.items[0]
    assert home.frame == MavFrame.GLOBAL
    assert (home.x, home.y) == (deg2e7(ORIGIN.lat_deg), deg2e7(ORIGIN.lon_deg))
    assert home.z == ORIGIN.alt_amsl_m
    assert (mission.home_lat_deg, mission.home_lon_deg) == (home.lat_deg, home.lon_deg)
    assert mission.home_alt_amsl_m == ORIGIN.alt_amsl_m
    assert mission.autopilot == Autopilot.ARDUPILOT


def test_px4_mission_has_no_home_item_and_starts_with_takeoff():
    mission = expand_mission(PATH, ORIGIN, MissionSettings(autopilot="px4"))
    assert mission.items[0].command == MavCmd.NAV_TAKEOFF
    assert mission.items[0].current == 1
    assert mission.autopilot == Autopilot.PX4
    # PX4 takes NaN yaw as "default heading"; the home is still known for the formats.
    assert math.isnan(mission.items[0].param4)
    assert mission.has_home


def test_only_seq_0_is_current_and_seq_is_contiguous():
    for autopilot in ("ardupilot", "px4"):
        mission = expand_mission(PATH, ORIGIN, MissionSettings(autopilot=autopilot))
        assert [i.seq for i in mission.items] == list(range(len(mission.items)))
        assert [i.current for i in mission.items] == [1] + [0] * (len(mission.items) - 1)


def test_ardupilot_mission_has_no_nan_parameters():
    mission = expand_mission(PATH, ORIGIN, MissionSettings(autopilot="ardupilot"))
    for item in mission.items:
        assert all(math.isfinite(v) for v in (*item.params, item.z)), item


def test_relative_frame_altitudes_are_local_z_and_amsl_adds_the_origin_altitude():
    rel = expand_mission(PATH, ORIGIN, MissionSettings())
    amsl = expand_mission(PATH, ORIGIN, MissionSettings(alt_frame="amsl"))
    rel_wps = [i for i in rel.items if i.command == MavCmd.NAV_WAYPOINT][1:]
    amsl_wps = [i for i in amsl.items if i.command == MavCmd.NAV_WAYPOINT][1:]
    assert {i.frame for i in rel_wps} == {MavFrame.GLOBAL_RELATIVE_ALT}
    assert {i.frame for i in amsl_wps} == {MavFrame.GLOBAL}
    assert [i.z for i in rel_wps] == [42.5, 35.0]
    assert [i.z for i in amsl_wps] == [wire_float(488.0 + 42.5), wire_float(488.0 + 35.0)]
    takeoff = rel.items[1]
    assert takeoff.z == 35.0
    land = rel.items[-1]
    assert land.z == 0.0
    assert amsl.items[-1].z == 488.0


def test_waypoints_sit_at_the_path_positions():
    mission = expand_mission(PATH, ORIGIN, MissionSettings())
    legs = [i for i in mission.items if i.command == MavCmd.NAV_WAYPOINT][1:]
    enu = np.array([geodetic2enu(i.lat_deg, i.lon_deg, 0.0, ORIGIN) for i in legs])
    assert np.allclose(enu[:, :2], PATH[1:, :2], atol=0.02)  # degE7 is about 1 cm
    assert [i.param2 for i in legs] == [MissionSettings().acceptance_radius_m] * 2


def test_rtl_end_replaces_landing():
    mission = expand_mission(PATH, ORIGIN, MissionSettings(end="rtl"))
    assert mission.items[-1].command == MavCmd.NAV_RETURN_TO_LAUNCH
    assert mission.items[-1].frame == MavFrame.MISSION
    assert MavCmd.NAV_LAND not in _commands(mission)


def test_speed_item_sets_ground_speed():
    mission = expand_mission(PATH, ORIGIN, MissionSettings(speed_m_s=7.5))
    speed = next(i for i in mission.items if i.command == MavCmd.DO_CHANGE_SPEED)
    assert (speed.param1, speed.param2, speed.param3) == (1.0, 7.5, -1.0)


def test_camera_trigger_distance_comes_from_field_of_view_and_overlap():
    settings = MissionSettings(camera_hfov_deg=90.0, overlap=0.5, scout_height_m=40.0)
    # footprint = 2 * 40 * tan(45 deg) = 80 m; spacing = 80 * (1 - 0.5) = 40 m
    assert camera_trigger_distance_m(settings, 40.0) == pytest.approx(40.0)
    mission = expand_mission(PATH, ORIGIN, settings)
    triggers = [i for i in mission.items if i.command == MavCmd.DO_SET_CAM_TRIGG_DIST]
    assert [t.param1 for t in triggers] == [pytest.approx(40.0), 0.0]


def test_camera_takes_a_picture_where_triggering_starts_and_where_it_stops():
    mission = expand_mission(PATH, ORIGIN, MissionSettings(trigger_distance_m=12.0))
    triggers = [i for i in mission.items if i.command == MavCmd.DO_SET_CAM_TRIGG_DIST]
    # param3 = 1: trigger once as the item runs (QGroundControl writes its surveys so).
    assert [(t.param1, t.param3) for t in triggers] == [(12.0, 1.0), (0.0, 1.0)]


def test_camera_trigger_uses_the_lowest_flight_altitude_by_default():
    settings = MissionSettings(camera_hfov_deg=90.0, overlap=0.5)
    mission = expand_mission(PATH, ORIGIN, settings)
    start = next(i for i in mission.items if i.command == MavCmd.DO_SET_CAM_TRIGG_DIST)
    assert start.param1 == pytest.approx(35.0)  # 2 * 35 * 1 * 0.5


def test_given_trigger_distance_wins_and_camera_can_be_off():
    mission = expand_mission(PATH, ORIGIN, MissionSettings(trigger_distance_m=12.0))
    assert next(i for i in mission.items if i.command == 206).param1 == 12.0
    quiet = expand_mission(PATH, ORIGIN, MissionSettings(camera=False))
    assert MavCmd.DO_SET_CAM_TRIGG_DIST not in _commands(quiet)


@given(geo_origins(), st.lists(enu_points(5_000.0), min_size=2, max_size=8))
def test_degE7_error_is_at_most_half_a_unit_and_lists_stay_valid(origin, points):
    pts = np.array(points)
    pts[:, 2] = np.abs(pts[:, 2]) + 1.0
    settings = MissionSettings(autopilot="px4", camera=False, end="rtl")
    wps = waypoints_from_enu(pts, origin, settings)
    mission = expand_mission(pts, origin, settings)
    legs = [i for i in mission.items if i.command == MavCmd.NAV_WAYPOINT]
    for wp, item in zip(wps[1:], legs, strict=True):
        assert abs(e72deg(item.x) - wp.lat_deg) <= 0.5e-7 + 1e-15
        assert abs(e72deg(item.y) - wp.lon_deg) <= 0.5e-7 + 1e-15
    assert [i.seq for i in mission.items] == list(range(len(mission.items)))
    assert sum(i.current for i in mission.items) == 1


def test_deg2e7_rounds_to_nearest_instead_of_truncating():
    assert deg2e7(47.39999999) == 474000000  # int() would give 473999999
    assert deg2e7(0.99999999) == 10000000
    assert deg2e7(-0.99999999) == -10000000
    assert deg2e7(1.23456785e-1) == 1234568


def test_mission_over_the_px4_limit_is_refused_naming_the_limit():
    pts = np.column_stack([np.arange(600.0), np.zeros(600), np.full(600, 30.0)])
    with pytest.raises(MissionLimitError, match="500"):
        expand_mission(pts, ORIGIN, MissionSettings(autopilot="px4"))
    # ArduPilot's limit (700) takes the same path.
    assert len(expand_mission(pts, ORIGIN, MissionSettings()).items) > 600


def test_bad_path_is_refused_naming_the_waypoint():
    with pytest.raises(InputError, match="waypoint 1"):
        expand_mission(np.array([[0, 0, 10.0], [1, 1, -5.0]]), ORIGIN, MissionSettings())
    with pytest.raises(InputError, match="waypoint 2"):
        expand_mission(
            np.array([[0, 0, 10], [1, 1, 10], [np.nan, 0, 10]]), ORIGIN, MissionSettings()
        )
    with pytest.raises(InputError, match="ground level"):
        expand_mission(np.zeros((3, 3)), ORIGIN, MissionSettings())
    with pytest.raises(InputError, match=r"\(N, 3\)"):
        expand_mission(np.zeros((3, 2)), ORIGIN, MissionSettings())


def test_path3d_like_objects_are_accepted():
    class Carrier:
        points_m = PATH

    assert expand_mission(Carrier(), ORIGIN, MissionSettings()) == expand_mission(
        PATH, ORIGIN, MissionSettings()
    )


def test_fence_and_rally_are_carried_as_given():
    fence = tuple(
        MissionItem(
            seq=i,
            frame=0,
            command=5001,
            current=int(i == 0),
            param1=3.0,
            x=i,
            y=i,
            mission_type=MissionType.FENCE,
        )
        for i in range(3)
    )
    mission = expand_mission(PATH, ORIGIN, MissionSettings(), fence=fence)
    assert mission.fence == fence
    assert mission.rally == ()


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("end", "crash"),
        ("alt_frame", "ground"),
        ("autopilot", "inav"),
        ("speed_m_s", 0.0),
        ("overlap", 1.0),
        ("camera_hfov_deg", 180.0),
        ("trigger_distance_m", -1.0),
        ("rally_points_m", ((1.0,),)),
    ],
)
def test_mission_settings_reject_bad_values_naming_the_field(field, value):
    with pytest.raises(ConfigError, match=field):
        MissionSettings(**{field: value})


def test_waypoint_altitude_follows_the_frame():
    wp = Waypoint(1.0, 2.0, rel_alt_m=30.0, amsl_m=530.0)
    assert wp.alt_m(MavFrame.GLOBAL_RELATIVE_ALT) == 30.0
    assert wp.alt_m(MavFrame.GLOBAL) == 530.0
    assert math.isnan(wp.yaw_deg)


def test_mission_rejects_two_current_items_and_gaps():
    a = MissionItem(seq=0, frame=2, command=178, current=1)
    b = MissionItem(seq=1, frame=2, command=178, current=1)
    with pytest.raises(InputError, match="current"):
        Mission(items=(a, b))
    with pytest.raises(InputError, match="seq"):
        Mission(items=(a, MissionItem(seq=2, frame=2, command=178)))


def test_item_equality_treats_nan_as_equal():
    a = MissionItem(seq=0, frame=2, command=16, param4=math.nan)
    assert a == MissionItem(seq=0, frame=2, command=16, param4=math.nan)
    assert a != MissionItem(seq=0, frame=2, command=16, param4=0.0)


def test_wire_fields_and_from_wire_round_trip_through_a_pymavlink_message() -> None:
    import os

    os.environ.setdefault("MAVLINK20", "1")
    from pymavlink.dialects.v20 import common

    from scoutgcs.mission.items import WIRE_FIELDS, MissionItem

    item = MissionItem(3, 6, 16, 0, 1, 2.5, 1.0, 0.0, 90.0, 473977420, 85455940, 35.25, 2)
    assert tuple(item.wire_fields()) == WIRE_FIELDS
    mav = common.MAVLink(None, srcSystem=1, srcComponent=1)
    wire = mav.mission_item_int_encode(1, 1, *item.wire_fields().values())
    decoded = mav.decode(bytearray(wire.pack(mav)))
    assert MissionItem.from_wire(decoded) == item


def test_from_wire_uses_the_given_list_where_the_source_has_no_mission_type() -> None:
    from types import SimpleNamespace

    from scoutgcs.mission.items import WIRE_FIELDS, MissionItem, MissionType

    item = MissionItem(0, 0, 5001, param1=3.0, x=1, y=2, mission_type=MissionType.FENCE)
    mavlink1 = SimpleNamespace(
        **{k: v for k, v in item.wire_fields().items() if k in WIRE_FIELDS[:-1]}
    )
    assert MissionItem.from_wire(mavlink1, mission_type=MissionType.FENCE) == item
    assert MissionItem.from_wire(mavlink1).mission_type == MissionType.MISSION
