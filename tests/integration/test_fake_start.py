"""The fake vehicle starts the way a real one does, for MAVSDK and for QGroundControl's start-up.

MAVSDK is an independent ground station: its Action plugin arms with COMPONENT_ARM_DISARM and its
MissionRaw plugin starts the mission with DO_SET_MODE (AUTO on ArduPilot, AUTO.MISSION on PX4), the
calls a crew's script makes. QGroundControl's start-up requests (InitialConnectStateMachine:
autopilot version, protocol version, standard modes, component information, parameters, then the
three mission lists and home) are sent as QGC sends them, and each answer checked as QGC reads it.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from typing import Any

import pytest
from pymavlink.dialects.v20 import common as mavlink

from scoutgcs.mission.items import MissionItem, MissionType
from sitl_fakes.autopilot import DEFAULT_HOME, FakeAutopilot
from tests.fakes_fixtures import RawGcs, fake_autopilot, raw_gcs

mavsdk = pytest.importorskip("mavsdk")
mission_raw = pytest.importorskip("mavsdk.plugins.mission_raw.mission_raw")
action = pytest.importorskip("mavsdk.plugins.action.action")

__all__ = ["fake_autopilot", "raw_gcs"]  # fixtures used by name below

pytestmark = [pytest.mark.timeout(40)]

FakeFactory = Callable[..., FakeAutopilot]
DISCOVERY_TIMEOUT_S = 5.0
FLIGHT_TIMEOUT_S = 20.0
PROTOCOL_VERSION_ID = 300
AVAILABLE_MODES_ID = 435
COMPONENT_METADATA_ID = 397
LAT_E7, LON_E7 = round(DEFAULT_HOME[0] * 1e7), round(DEFAULT_HOME[1] * 1e7)


def short_mission(flavor: str) -> list[MissionItem]:
    """Take-off, two waypoints, land (ArduPilot: after its home at seq 0)."""
    body = [
        MissionItem(seq=0, frame=6, command=22, z=15.0),
        MissionItem(seq=0, frame=6, command=16, x=LAT_E7 + 2000, y=LON_E7, z=15.0),
        MissionItem(seq=0, frame=6, command=16, x=LAT_E7 + 2000, y=LON_E7 + 2000, z=15.0),
        MissionItem(seq=0, frame=6, command=21, x=LAT_E7 + 2000, y=LON_E7 + 2000, z=0.0),
    ]
    if flavor == "ardupilot":
        home = MissionItem(seq=0, frame=0, command=16, x=LAT_E7, y=LON_E7, z=DEFAULT_HOME[2])
        body = [home, *body]
    return [
        MissionItem(**{**i.wire_fields(), "seq": k, "current": int(k == 0)})
        for k, i in enumerate(body)
    ]


class MavsdkStation:
    """A MAVSDK ground station with the Action and MissionRaw plugins."""

    def __init__(self, url: str) -> None:
        config = mavsdk.Configuration.create_with_component_type(
            mavsdk.ComponentType.GROUND_STATION
        )
        self.mavsdk = mavsdk.Mavsdk(config)
        assert int(self.mavsdk.add_any_connection(url)) == 0
        system = self.mavsdk.first_autopilot(DISCOVERY_TIMEOUT_S)
        assert system is not None, "MAVSDK did not discover the fake autopilot"
        self.raw = mission_raw.MissionRaw(system)
        self.action = action.Action(system)


@pytest.fixture
def mavsdk_station() -> Iterator[Callable[[str], MavsdkStation]]:
    made: list[MavsdkStation] = []

    def factory(url: str) -> MavsdkStation:
        made.append(MavsdkStation(url))
        return made[-1]

    yield factory
    for station in reversed(made):
        station.mavsdk.destroy()


def _upload(station: MavsdkStation, items: list[MissionItem]) -> None:
    station.raw.upload_mission([mission_raw.MissionItem(**i.wire_fields()) for i in items])


@pytest.mark.mavsdk
@pytest.mark.parametrize("flavor", ["ardupilot", "px4"])
def test_mavsdk_arms_starts_and_follows_the_mission_to_its_last_item(
    fake_autopilot: FakeFactory, mavsdk_station: Callable[[str], MavsdkStation], flavor: str
) -> None:
    fake = fake_autopilot(flavor=flavor, speedup=30.0)
    station = mavsdk_station(f"udpout://127.0.0.1:{fake.port}")
    items = short_mission(flavor)
    _upload(station, items)
    station.action.arm()
    assert fake.armed and fake.flight_state == "idle"  # armed on the ground, not flying yet
    station.raw.start_mission()
    deadline = time.monotonic() + FLIGHT_TIMEOUT_S
    while time.monotonic() < deadline and not station.raw.is_mission_finished():
        time.sleep(0.1)
    progress = station.raw.mission_progress()
    assert station.raw.is_mission_finished()
    assert progress.current == progress.total
    assert fake.flight_finished.is_set() and fake.flight_state == "landed"
    assert fake.reached[-1] == len(items) - 1
    assert not fake.armed  # both stacks disarm themselves once landed


@pytest.mark.mavsdk
@pytest.mark.parametrize("flavor", ["ardupilot", "px4"])
def test_mavsdk_arm_is_refused_while_a_pre_arm_check_fails(
    fake_autopilot: FakeFactory, mavsdk_station: Callable[[str], MavsdkStation], flavor: str
) -> None:
    fake = fake_autopilot(flavor=flavor, prearm_failure="Compass not calibrated")
    station = mavsdk_station(f"udpout://127.0.0.1:{fake.port}")
    _upload(station, short_mission(flavor))
    with pytest.raises(action.ActionError):
        station.action.arm()
    assert not fake.armed and "Compass not calibrated" in fake.last_text


@pytest.mark.mavsdk
def test_arducopter_started_disarmed_waits_in_auto_and_refuses_to_arm_there(
    fake_autopilot: FakeFactory, mavsdk_station: Callable[[str], MavsdkStation]
) -> None:
    fake = fake_autopilot(flavor="ardupilot", speedup=30.0)
    station = mavsdk_station(f"udpout://127.0.0.1:{fake.port}")
    _upload(station, short_mission("ardupilot"))
    station.raw.start_mission()  # DO_SET_MODE AUTO: accepted, but nothing arms it
    time.sleep(0.5)
    assert fake.modes.name == "AUTO" and fake.flight_state == "idle" and not fake.armed
    with pytest.raises(action.ActionError):
        station.action.arm()  # AUTO_OPTIONS does not allow arming in AUTO by default
    assert "not armable" in fake.last_text


def _request_message(gcs: RawGcs, msg_id: int) -> Any:
    gcs.send(gcs.mav.command_long_encode(1, 1, 512, 0, msg_id, 0, 0, 0, 0, 0, 0))
    return gcs.recv("COMMAND_ACK", where=lambda m: m.command == 512)


@pytest.mark.parametrize("flavor", ["ardupilot", "px4"])
def test_qgc_start_up_sequence_gets_the_answers_qgc_expects(
    fake_autopilot: FakeFactory, raw_gcs: Callable[..., RawGcs], flavor: str
) -> None:
    fake = fake_autopilot(flavor=flavor)
    fake.set_stored(MissionType.MISSION, short_mission("px4"))  # ArduPilot keeps its own home
    gcs = raw_gcs(fake.address)
    gcs.heartbeat()
    assert gcs.recv("HEARTBEAT") is not None
    # 1. Autopilot version: capabilities decide whether QGC uses MISSION_ITEM_INT and fences.
    ack = _request_message(gcs, mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
    version = gcs.recv("AUTOPILOT_VERSION")
    assert ack is not None and ack.result == mavlink.MAV_RESULT_ACCEPTED and version is not None
    for cap in (
        mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_INT,
        mavlink.MAV_PROTOCOL_CAPABILITY_COMMAND_INT,
        mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2,
        mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE,
        mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY,
    ):
        assert version.capabilities & cap
    assert version.uid == fake.uid != 0 and version.flight_sw_version >> 24 >= 1
    # 2-3. Protocol version (which pymavlink's dialects lack, and ArduPilot NACKs too), standard
    # modes and component information: a NACK makes QGC fall back at once instead of waiting.
    for msg_id in (PROTOCOL_VERSION_ID, AVAILABLE_MODES_ID, COMPONENT_METADATA_ID):
        nack = _request_message(gcs, msg_id)
        assert nack is not None and nack.result == mavlink.MAV_RESULT_UNSUPPORTED
    # 4. Parameters: every index once, each PARAM_VALUE with the same count.
    gcs.send(gcs.mav.param_request_list_encode(1, 1))
    values = []
    while (value := gcs.recv("PARAM_VALUE", timeout_s=1.0)) is not None:
        values.append(value)
    assert values and {v.param_count for v in values} == {len(values)}
    assert sorted(v.param_index for v in values) == list(range(len(values)))
    sysid_name = "MAV_SYS_ID" if flavor == "px4" else "SYSID_THISMAV"
    assert {v.param_id: v.param_value for v in values}[sysid_name] == fake.settings.sysid
    # 5. Mission, fence and rally lists (int protocol), then home.
    counts = {}
    for mtype in (MissionType.MISSION, MissionType.FENCE, MissionType.RALLY):
        gcs.send(gcs.mav.mission_request_list_encode(1, 1, int(mtype)))
        count = gcs.recv("MISSION_COUNT", where=lambda m, t=int(mtype): m.mission_type == t)
        assert count is not None
        counts[int(mtype)] = count.count
        gcs.send(gcs.mav.mission_ack_encode(1, 1, 0, int(mtype)))
    assert counts[int(MissionType.MISSION)] == len(fake.stored(MissionType.MISSION)) >= 4
    gcs.send(gcs.mav.command_long_encode(1, 1, 410, 0, 0, 0, 0, 0, 0, 0, 0))  # GET_HOME_POSITION
    home = gcs.recv("HOME_POSITION")
    assert home is not None and home.latitude == LAT_E7


def test_a_fake_told_to_ignore_autopilot_version_requests_stays_silent(
    fake_autopilot: FakeFactory, raw_gcs: Callable[..., RawGcs]
) -> None:
    fake = fake_autopilot(answers_autopilot_version=False)
    gcs = raw_gcs(fake.address)
    gcs.heartbeat()
    assert _request_message(gcs, mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION) is None
    assert gcs.recv("AUTOPILOT_VERSION", timeout_s=0.3) is None


def test_every_fake_has_its_own_board_uid_unless_given_one(fake_autopilot: FakeFactory) -> None:
    a, b = fake_autopilot(), fake_autopilot()
    assert a.uid != b.uid
    assert fake_autopilot(uid=42).uid == fake_autopilot(uid=42).uid == 42
