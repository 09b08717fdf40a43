"""Where the fake follows its sources (ArduPilot MissionItemProtocol*.cpp, PX4 mavlink_mission.cpp)
in the details that differ between the two stacks: a test per difference, driven by a raw GCS."""

from __future__ import annotations

from collections.abc import Callable

import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mavlink

from scoutgcs.mission.items import MavCmd, MissionItem, MissionType
from sitl_fakes.autopilot import FakeAutopilot
from tests.fakes_fixtures import RawGcs, fake_autopilot, raw_gcs
from tests.integration.test_fake_autopilot import (
    LAT0_E7,
    LON0_E7,
    REQUESTS,
    download,
    item_msg,
    make_items,
    upload,
    wait_until,
)

__all__ = ["fake_autopilot", "raw_gcs"]  # fixtures used by name below

pytestmark = pytest.mark.timeout(30)

FakeFactory = Callable[..., FakeAutopilot]
GcsFactory = Callable[..., RawGcs]
QUIET_S = 0.4


def test_ardupilot_fence_count_does_not_end_a_mission_upload_in_progress(
    fake_autopilot: FakeFactory, raw_gcs: GcsFactory
) -> None:
    fake = fake_autopilot(flavor="ardupilot")
    gcs = raw_gcs(fake.address)
    mission = make_items(3)
    gcs.send(gcs.mav.mission_count_encode(1, 1, 3, MissionType.MISSION))
    first = gcs.recv(REQUESTS, where=lambda m: m.mission_type == MissionType.MISSION)
    assert first is not None and first.seq == 0
    fence = make_items(3, MissionType.FENCE)
    assert upload(gcs, fake, fence, MissionType.FENCE).type == mavlink.MAV_MISSION_ACCEPTED
    for seq in range(3):  # the mission upload carries on where it was
        gcs.send(item_msg(gcs, mission[seq], fake))
        if seq < 2:
            req = gcs.recv(REQUESTS, where=lambda m: m.mission_type == MissionType.MISSION)
            assert req is not None and req.seq == seq + 1
    ack = gcs.recv("MISSION_ACK", where=lambda m: m.mission_type == MissionType.MISSION)
    assert ack is not None and ack.type == mavlink.MAV_MISSION_ACCEPTED
    assert len(fake.stored(MissionType.FENCE)) == 3 and len(fake.stored()) == 3


def test_px4_refuses_a_count_of_another_list_while_an_upload_is_open(
    fake_autopilot: FakeFactory, raw_gcs: GcsFactory
) -> None:
    fake = fake_autopilot(flavor="px4")
    gcs = raw_gcs(fake.address)
    gcs.send(gcs.mav.mission_count_encode(1, 1, 3, MissionType.MISSION))
    assert gcs.recv(REQUESTS) is not None
    gcs.send(gcs.mav.mission_count_encode(1, 1, 3, MissionType.FENCE))
    ack = gcs.recv("MISSION_ACK", where=lambda m: m.mission_type == MissionType.FENCE)
    assert ack is not None and ack.type == mavlink.MAV_MISSION_ERROR


def test_ardupilot_fence_download_says_frame_0_autocontinue_0_and_z_0(
    fake_autopilot: FakeFactory, raw_gcs: GcsFactory
) -> None:
    fake = fake_autopilot(flavor="ardupilot")
    gcs = raw_gcs(fake.address)
    fence = make_items(3, MissionType.FENCE)  # frame 6, autocontinue 1, z 30..32
    assert upload(gcs, fake, fence, MissionType.FENCE).type == mavlink.MAV_MISSION_ACCEPTED
    got = download(gcs, fake, MissionType.FENCE)
    assert got is not None
    assert [(m.frame, m.autocontinue, m.z) for m in got] == [(0, 0, 0.0)] * 3
    assert [(m.x, m.y) for m in got] == [(i.x, i.y) for i in fence]


def test_ardupilot_refuses_fence_items_in_frame_2(
    fake_autopilot: FakeFactory, raw_gcs: GcsFactory
) -> None:
    fake = fake_autopilot(flavor="ardupilot")
    gcs = raw_gcs(fake.address)
    fence = [
        MissionItem(seq=i, frame=2, command=MavCmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION, param1=3,
                    x=LAT0_E7 + i, y=LON0_E7, mission_type=MissionType.FENCE)
        for i in range(3)
    ]  # fmt: skip
    ack = upload(gcs, fake, fence, MissionType.FENCE)
    assert ack is not None and ack.type == mavlink.MAV_MISSION_UNSUPPORTED_FRAME
    assert fake.stored(MissionType.FENCE) == []


def test_ardupilot_warns_use_mission_request_int_once_per_link(
    fake_autopilot: FakeFactory, raw_gcs: GcsFactory
) -> None:
    fake = fake_autopilot(flavor="ardupilot")
    gcs = raw_gcs(fake.address)
    for _ in range(3):
        gcs.send(gcs.mav.mission_request_encode(1, 1, 0, MissionType.MISSION))
        assert gcs.recv("MISSION_ITEM") is not None
    warnings = [t for t in fake.counters.statustexts if "use MISSION_REQUEST_INT" in t]
    assert len(warnings) == 1
    other = raw_gcs(fake.address)  # a second link is warned too
    other.send(other.mav.mission_request_encode(1, 1, 0, MissionType.MISSION))
    assert other.recv("MISSION_ITEM") is not None
    assert len([t for t in fake.counters.statustexts if "use MISSION_REQUEST_INT" in t]) == 2


def test_px4_legacy_download_reports_frames_0_and_3(
    fake_autopilot: FakeFactory, raw_gcs: GcsFactory
) -> None:
    fake = fake_autopilot(flavor="px4")
    gcs = raw_gcs(fake.address)
    items = [
        MissionItem(seq=0, frame=6, command=16, current=1, x=LAT0_E7, y=LON0_E7, z=10.0),
        MissionItem(seq=1, frame=5, command=16, x=LAT0_E7 + 9, y=LON0_E7, z=500.0),
    ]
    assert upload(gcs, fake, items).type == mavlink.MAV_MISSION_ACCEPTED
    gcs.send(gcs.mav.mission_request_list_encode(1, 1, MissionType.MISSION))
    assert gcs.recv("MISSION_COUNT") is not None
    frames = []
    for seq in range(2):
        gcs.send(gcs.mav.mission_request_encode(1, 1, seq, MissionType.MISSION))
        got = gcs.recv("MISSION_ITEM", where=lambda m, q=seq: m.seq == q)
        assert got is not None
        frames.append(got.frame)
    assert frames == [3, 0]
    assert int_frames(download(gcs, fake)) == [6, 5]


def int_frames(got: list[object] | None) -> list[int]:
    assert got is not None
    return [int(m.frame) for m in got]  # type: ignore[attr-defined]


def test_px4_switches_to_mission_request_after_a_float_item(
    fake_autopilot: FakeFactory, raw_gcs: GcsFactory
) -> None:
    fake = fake_autopilot(flavor="px4")
    gcs = raw_gcs(fake.address)
    gcs.send(gcs.mav.mission_count_encode(1, 1, 3, MissionType.MISSION))
    first = gcs.recv(REQUESTS)
    assert first is not None and first.get_type() == "MISSION_REQUEST_INT"
    gcs.send(gcs.mav.mission_item_encode(1, 1, 0, 3, 16, 1, 1, 0, 0, 0, 0, 47.5, 8.5, 20.0))
    second = gcs.recv(REQUESTS, where=lambda m: m.seq == 1)
    assert second is not None and second.get_type() == "MISSION_REQUEST"
    items = make_items(3)
    gcs.send(item_msg(gcs, items[1], fake))  # an INT item switches it back
    third = gcs.recv(REQUESTS, where=lambda m: m.seq == 2)
    assert third is not None and third.get_type() == "MISSION_REQUEST_INT"


def test_px4_keeps_one_current_item_the_last_flagged(
    fake_autopilot: FakeFactory, raw_gcs: GcsFactory
) -> None:
    fake = fake_autopilot(flavor="px4")
    gcs = raw_gcs(fake.address)
    items = [
        MissionItem(seq=i, frame=6, command=16, current=int(i in (0, 2)), x=LAT0_E7 + i,
                    y=LON0_E7, z=20.0)
        for i in range(4)
    ]  # fmt: skip
    assert upload(gcs, fake, items).type == mavlink.MAV_MISSION_ACCEPTED
    assert fake.current_seq == 2
    got = download(gcs, fake)
    assert got is not None and [m.current for m in got] == [0, 0, 1, 0]


def test_px4_ignores_requests_when_no_transfer_is_open(
    fake_autopilot: FakeFactory, raw_gcs: GcsFactory
) -> None:
    fake = fake_autopilot(flavor="px4")
    fake.set_stored(MissionType.MISSION, make_items(2))
    gcs = raw_gcs(fake.address)
    gcs.send(gcs.mav.mission_request_int_encode(1, 1, 0, MissionType.MISSION))
    assert gcs.recv(("MISSION_ITEM_INT", "MISSION_ACK"), timeout_s=QUIET_S) is None
    assert any("No active transfer" in t for t in fake.counters.statustexts)


@pytest.mark.parametrize("flavor", ["ardupilot", "px4"])
def test_mission_messages_to_system_0_are_ignored_by_px4_only(
    fake_autopilot: FakeFactory, raw_gcs: GcsFactory, flavor: str
) -> None:
    fake = fake_autopilot(flavor=flavor)
    gcs = raw_gcs(fake.address)
    gcs.send(gcs.mav.mission_request_list_encode(0, 0, MissionType.MISSION))
    answered = gcs.recv("MISSION_COUNT", timeout_s=QUIET_S) is not None
    assert answered == (flavor == "ardupilot")
    assert fake.counters.ignored["MISSION_REQUEST_LIST"] == (flavor == "px4")


def test_px4_heartbeat_custom_mode_reads_as_loiter_then_mission(
    fake_autopilot: FakeFactory, raw_gcs: GcsFactory
) -> None:
    fake = fake_autopilot(flavor="px4", speedup=1.0)
    gcs = raw_gcs(fake.address)
    gcs.heartbeat()
    idle = gcs.recv("HEARTBEAT")
    assert idle is not None and mavutil.mode_string_v10(idle) == "LOITER"
    assert upload(gcs, fake, make_items(4)).type == mavlink.MAV_MISSION_ACCEPTED
    gcs.send(gcs.mav.command_long_encode(1, 1, 300, 0, 0, 0, 0, 0, 0, 0, 0))  # MISSION_START
    assert wait_until(lambda: fake.flight_state == "flying")
    gcs.inbox.clear()
    flying = gcs.recv("HEARTBEAT", timeout_s=3.0)
    assert flying is not None and mavutil.mode_string_v10(flying) == "MISSION"


@pytest.mark.parametrize("flavor", ["ardupilot", "px4"])
def test_home_position_is_sent_on_request_and_streamed_by_px4(
    fake_autopilot: FakeFactory, raw_gcs: GcsFactory, flavor: str
) -> None:
    fake = fake_autopilot(flavor=flavor, home=(47.25, 8.5, 420.0))
    gcs = raw_gcs(fake.address)
    gcs.heartbeat()
    streamed = gcs.recv("HOME_POSITION", timeout_s=2.5)
    assert (streamed is not None) == (flavor == "px4")
    gcs.send(gcs.mav.command_long_encode(1, 1, 512, 0, 242, 0, 0, 0, 0, 0, 0))
    ack = gcs.recv("COMMAND_ACK", where=lambda m: m.command == 512)
    home = gcs.recv("HOME_POSITION")
    assert ack is not None and ack.result == mavlink.MAV_RESULT_ACCEPTED
    assert home is not None and (home.latitude, home.longitude, home.altitude) == (
        472500000,
        85000000,
        420000,
    )
