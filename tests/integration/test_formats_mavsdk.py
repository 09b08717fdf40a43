"""Interop: the files we write, parsed by independent readers (MAVSDK's C++ importers, pymavlink).

MAVSDK's importers need a System, and they behave by its autopilot type: for ArduPilot the .plan
``plannedHomePosition`` becomes seq 0. The ArduPilot peer is a thread sending real MAVLink 2
ArduPilot heartbeats over UDP; the other peer is a MAVSDK AUTOPILOT instance (reported as generic,
which MAVSDK treats like PX4). Everything runs on 127.0.0.1 with ephemeral ports.
"""

from __future__ import annotations

import math
import os
import socket
import threading
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from scoutgcs.config import MissionSettings
from scoutgcs.mission.fence import FenceShapes, fence_items, fence_shapes
from scoutgcs.mission.formats import qgc_plan, qgc_wpl, write_mission
from scoutgcs.mission.formats.options import WriteOptions
from scoutgcs.mission.items import Mission, MissionItem, expand_mission
from tests import loader_rules
from tests.strategies import enu_points, fence_lists, geo_origins, scout_mission

pytestmark = pytest.mark.mavsdk

HEARTBEAT_PERIOD_S = 0.2
DISCOVERY_TIMEOUT_S = 5.0
MAV_TYPE_QUADROTOR = 2
MAV_AUTOPILOT_ARDUPILOTMEGA = 3
MAV_STATE_ACTIVE = 4
FRAME_CLASS = {0: 0, 5: 0, 3: 3, 6: 3, 10: 10, 11: 10, 2: 2}


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


class _ArduPilotHeartbeat:
    """Sends ArduPilot heartbeats (real MAVLink 2 bytes) to a UDP port until stopped."""

    def __init__(self, port: int) -> None:
        os.environ.setdefault("MAVLINK20", "1")
        from pymavlink.dialects.v20 import common

        self._msg = common.MAVLink_heartbeat_message(
            MAV_TYPE_QUADROTOR, MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 0, MAV_STATE_ACTIVE, 3
        )
        self._mav = common.MAVLink(None, srcSystem=1, srcComponent=1)
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._port = port
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        while not self._stop.is_set():
            self._sock.sendto(self._msg.pack(self._mav), ("127.0.0.1", self._port))
            self._stop.wait(HEARTBEAT_PERIOD_S)

    def __enter__(self) -> _ArduPilotHeartbeat:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()
        self._sock.close()


def _ground_station(port: int) -> Any:
    from mavsdk import ComponentType, Configuration, Mavsdk

    gs = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    assert int(gs.add_any_connection(f"udpin://127.0.0.1:{port}")) == 0
    return gs


@pytest.fixture(scope="module")
def importers() -> Iterator[dict[str, Any]]:
    """MissionRaw importers bound to an ArduPilot system and to a generic (PX4-like) one."""
    from mavsdk import ComponentType, Configuration, Mavsdk
    from mavsdk.autopilot import Autopilot as MavsdkAutopilot
    from mavsdk.plugins.mission_raw import MissionRaw

    ap_port, px4_port = _free_udp_port(), _free_udp_port()
    instances = [_ground_station(ap_port), _ground_station(px4_port)]
    try:
        peer = Mavsdk(Configuration.create_with_component_type(ComponentType.AUTOPILOT))
        instances.append(peer)
        assert int(peer.add_any_connection(f"udpout://127.0.0.1:{px4_port}")) == 0
        with _ArduPilotHeartbeat(ap_port):
            ap_system = instances[0].first_autopilot(DISCOVERY_TIMEOUT_S)
            px4_system = instances[1].first_autopilot(DISCOVERY_TIMEOUT_S)
            assert ap_system is not None and px4_system is not None
            assert ap_system.autopilot_type() == MavsdkAutopilot.ARDUPILOT
            assert px4_system.autopilot_type() != MavsdkAutopilot.ARDUPILOT
            yield {"ardupilot": MissionRaw(ap_system), "px4": MissionRaw(px4_system)}
    finally:
        for instance in instances:
            instance.destroy()


def _f32(value: float) -> float:
    return float(np.float32(value))


def _assert_same(ours: MissionItem, theirs: Any, seq_offset: int = 0, current: bool = True) -> None:
    """Equal on the wire: seq, frame class, command, params and z at float32, degE7 x/y."""
    where = f"seq {ours.seq}"
    assert theirs.seq == ours.seq + seq_offset, where
    assert FRAME_CLASS[theirs.frame] == FRAME_CLASS[int(ours.frame)], where
    assert theirs.command == ours.command, where
    # Fence and rally items do not sequence the flight; MAVSDK leaves their autocontinue at 0.
    if ours.mission_type == 0:
        assert theirs.autocontinue == ours.autocontinue, where
    assert theirs.mission_type == ours.mission_type, where
    assert (theirs.x, theirs.y) == (ours.x, ours.y), where
    mine = (*ours.params, ours.z)
    got = (theirs.param1, theirs.param2, theirs.param3, theirs.param4, theirs.z)
    for a, b in zip(mine, got, strict=True):
        assert (math.isnan(a) and math.isnan(b)) or _f32(a) == b, (where, mine, got)
    if current:
        assert theirs.current == ours.current, where


def _assert_list(ours: Sequence[MissionItem], theirs: Sequence[Any], current: bool = True) -> None:
    assert len(theirs) == len(ours)
    for a, b in zip(ours, theirs, strict=True):
        _assert_same(a, b, current=current)


def _check_plan(importers: dict[str, Any], mission: Mission, autopilot: str) -> None:
    data = importers[autopilot].import_qgroundcontrol_mission_from_string(qgc_plan.dumps(mission))
    # MAVSDK flags its first imported item as current, after the home it inserts for ArduPilot
    # (MAVSDK-Python #644): so current is compared for PX4 only.
    _assert_list(mission.items, data.mission_items, current=autopilot == "px4")
    _assert_list(mission.fence, data.geofence_items)
    _assert_list(mission.rally, data.rally_items)


def _check_wpl(importers: dict[str, Any], mission: Mission, autopilot: str) -> None:
    """Every loader reads the file written for it item by item; where the loaders' rules differ
    (line 0 of a PX4 file) each gets its own form (``--for``)."""
    text = qgc_wpl.dumps(mission)
    theirs = importers[autopilot].import_mission_planner_mission_from_string(text).mission_items
    if autopilot == "ardupilot":
        # MAVSDK keeps line 0 (the home item) and, for ArduPilot, also puts a copy of it in front.
        assert len(theirs) == len(mission.items) + 1
        for ours, got in zip(mission.items, theirs[1:], strict=True):
            _assert_same(ours, got, seq_offset=1, current=False)
    else:
        # The default PX4 form is MAVSDK's (and MAVProxy's): no invented home waypoint.
        _assert_list(mission.items, theirs)
    for_qgc = qgc_wpl.dumps(mission, options=WriteOptions(loader="qgc"))
    for_mp = qgc_wpl.dumps(mission, options=WriteOptions(loader="mp"))
    assert for_mp == for_qgc
    flown = mission.items[1:] if autopilot == "ardupilot" else mission.items
    for reader in (loader_rules.qgc_reads, loader_rules.mission_planner_reads):
        home, items = reader(for_qgc)
        if mission.has_home:
            assert [float(v) for v in home[8:11]] == pytest.approx(
                [mission.home_lat_deg, mission.home_lon_deg, mission.home_alt_amsl_m], abs=1e-7
            )
        assert len(items) == len(flown)
        assert sum(row[-1] for row in items) + int(home[1]) == 1  # one current line
        for ours, (frame, command, params, lat, lon, alt, _) in zip(flown, items, strict=True):
            assert (frame, command) == (ours.frame, ours.command)
            mine = (*ours.params, ours.z)
            assert all(
                (math.isnan(a) and math.isnan(b)) or a == b
                for a, b in zip(mine, (*params, alt), strict=True)
            )
            if ours.has_position:
                assert (round(lat * 1e7), round(lon * 1e7)) == (ours.x, ours.y)


@pytest.mark.parametrize("autopilot", ["ardupilot", "px4"])
def test_mavsdk_reads_our_golden_plan_as_exactly_our_items(importers, autopilot):
    golden = Path(__file__).resolve().parents[1] / "data" / "missions" / f"scout_{autopilot}.plan"
    mission = qgc_plan.loads(golden.read_text(encoding="utf-8"))
    assert mission == scout_mission(autopilot)
    _check_plan(importers, mission, autopilot)
    assert len(mission.fence) > 0 and len(mission.rally) == 2


@pytest.mark.parametrize("autopilot", ["ardupilot", "px4"])
def test_mavsdk_reads_our_waypoints_as_exactly_our_items(importers, autopilot):
    _check_wpl(importers, scout_mission(autopilot, with_fence=False), autopilot)


@settings(
    max_examples=20, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    origin=geo_origins(),
    points=st.lists(enu_points(3_000.0), min_size=2, max_size=10),
    fence=fence_lists(),
    autopilot=st.sampled_from(["ardupilot", "px4"]),
    end=st.sampled_from(["land", "rtl"]),
    alt_frame=st.sampled_from(["relative", "amsl"]),
)
def test_mavsdk_reads_every_mission_we_write(
    importers, origin, points, fence, autopilot, end, alt_frame
):
    pts = np.array(points)
    pts[:, 2] = np.abs(pts[:, 2]) + 1.0
    # MAVSDK ignores the fence return point (breachReturn), so it is left out here.
    shapes = fence_shapes(fence)
    fence = fence_items(FenceShapes(shapes.polygons, shapes.circles))
    settings_ = MissionSettings(autopilot=autopilot, end=end, alt_frame=alt_frame)
    mission = expand_mission(pts, origin, settings_, fence=fence)
    _check_plan(importers, mission, autopilot)
    _check_wpl(
        importers,
        Mission(
            items=mission.items,
            home_lat_deg=mission.home_lat_deg,
            home_lon_deg=mission.home_lon_deg,
            home_alt_amsl_m=mission.home_alt_amsl_m,
            autopilot=mission.autopilot,
        ),
        autopilot,
    )


@pytest.mark.parametrize("autopilot", ["ardupilot", "px4"])
def test_pymavlink_loads_our_waypoints_with_the_same_items(tmp_path, autopilot):
    os.environ.setdefault("MAVLINK20", "1")
    from pymavlink import mavwp

    mission = scout_mission(autopilot, with_fence=False)
    path = tmp_path / f"scout_{autopilot}.waypoints"
    write_mission(path, mission)
    loader = mavwp.MAVWPLoader()
    # the default PX4 form is pymavlink's: every line an item, none invented
    assert loader.load(str(path)) == len(mission.items)
    loaded = [loader.wp(i) for i in range(loader.count())]
    for ours, got in zip(mission.items, loaded, strict=True):
        assert (got.frame, got.command, got.current, got.autocontinue) == (
            ours.frame,
            ours.command,
            ours.current,
            ours.autocontinue,
        )
        if ours.has_position:
            assert (round(got.x * 1e7), round(got.y * 1e7)) == (ours.x, ours.y)
        mine = (*ours.params, ours.z)
        theirs = (got.param1, got.param2, got.param3, got.param4, got.z)
        assert all(
            (math.isnan(a) and math.isnan(b)) or a == b for a, b in zip(mine, theirs, strict=True)
        )


def test_we_read_what_pymavlink_saves(tmp_path):
    os.environ.setdefault("MAVLINK20", "1")
    from pymavlink import mavwp

    from scoutgcs.mission.formats import read_mission

    mission = scout_mission("ardupilot", with_fence=False)
    ours = tmp_path / "ours.waypoints"
    theirs = tmp_path / "theirs.waypoints"
    write_mission(ours, mission)
    loader = mavwp.MAVWPLoader()
    loader.load(str(ours))
    loader.save(str(theirs))  # printf %f: 6 decimals
    read = read_mission(theirs)
    assert len(read.items) == len(mission.items)
    for a, b in zip(mission.items, read.items, strict=True):
        assert (a.seq, a.frame, a.command, a.current) == (b.seq, b.frame, b.command, b.current)
        assert abs(a.x - b.x) <= 5 and abs(a.y - b.y) <= 5  # 0.5e-6 deg from %f
        assert (*a.params, a.z) == pytest.approx((*b.params, b.z), abs=1e-6)


@pytest.mark.parametrize("autopilot", ["ardupilot", "px4"])
def test_files_from_scoutgcs_plan_are_read_by_mavsdk_and_pymavlink(tmp_path, importers, autopilot):
    """The missions issue's "done when": plan the city with an origin, and real readers agree."""
    os.environ.setdefault("MAVLINK20", "1")
    from pymavlink import mavwp

    from scoutgcs.cli import main
    from scoutgcs.mission.formats import read_mission

    plan, wpl = tmp_path / "city.plan", tmp_path / "city.waypoints"
    argv = ["plan", "--map", "builtin:city-block", "--start", "5,5", "--target", "215,215"]
    argv += ["--origin", "47.3977,8.5456,488", "--autopilot", autopilot]
    assert main([*argv, "-o", str(plan), "-o", str(wpl)]) == 0
    mission = read_mission(plan)
    assert mission.fence  # the city's boundary fence travels in the .plan
    _check_plan(importers, mission, autopilot)
    mission_only = read_mission(wpl, autopilot=mission.autopilot)
    assert mission_only.items == mission.items
    _check_wpl(importers, mission_only, autopilot)
    loader = mavwp.MAVWPLoader()
    assert loader.load(str(wpl)) == len(mission.items)


@pytest.mark.parametrize("autopilot", ["ardupilot", "px4"])
def test_mavsdk_flies_our_qgc_survey_items_as_they_are(tmp_path, importers, autopilot):
    """--qgc-survey: MAVSDK flattens the survey ComplexItem into exactly our planned items."""
    from scoutgcs.cli import main
    from scoutgcs.mission.formats import read_mission

    plain, survey = tmp_path / "plain.plan", tmp_path / "survey.plan"
    argv = ["survey", "--map", "builtin:city-block", "--area", "20,20;200,20;200,120;20,120"]
    argv += ["--start", "5,5", "--height", "40", "--origin", "47.3977,8.5456,488"]
    argv += ["--autopilot", autopilot, "--no-fence"]
    assert main([*argv, "-o", str(plain)]) == 0
    assert main([*argv, "--qgc-survey", "-o", str(survey)]) == 0
    text = survey.read_text(encoding="utf-8")
    assert '"complexItemType": "survey"' in text
    mission = read_mission(plain)
    assert read_mission(survey) == mission
    data = importers[autopilot].import_qgroundcontrol_mission_from_string(text)
    _assert_list(mission.items, data.mission_items, current=autopilot == "px4")
