"""The fake autopilot, driven message by message from a raw pymavlink ground station on 127.0.0.1.

These tests pin the behaviours the uploader is tested against (protocol.md A8): if the fake drifts
from the real stacks, the uploader's tests stop meaning anything.
"""

from __future__ import annotations

import dataclasses
import math
import socket
import threading
import time
from collections.abc import Callable
from typing import Any

import pytest
from pymavlink.dialects.v20 import common as mavlink

from scoutgcs import cli
from scoutgcs.errors import EXIT_BAD_INPUT, EXIT_LINK, EXIT_OK
from scoutgcs.mission.items import MavCmd, MissionItem, MissionType
from sitl_fakes.autopilot import DEFAULT_HOME, FakeAutopilot
from tests.fakes_fixtures import RawGcs, fake_autopilot, raw_gcs

__all__ = ["fake_autopilot", "raw_gcs"]  # fixtures used by name below

pytestmark = pytest.mark.timeout(30)

FakeFactory = Callable[..., FakeAutopilot]
GcsFactory = Callable[..., RawGcs]
REQUESTS = ("MISSION_REQUEST", "MISSION_REQUEST_INT")
LAT0_E7, LON0_E7 = 473_977_420, 85_455_940
FLAVORS = ("ardupilot", "px4")
SHORT_S = 0.6


def wait_until(condition: Callable[[], bool], timeout_s: float = 5.0) -> bool:
    """Poll ``condition`` (a state change in the fake's thread) until true or timed out."""
    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.01)
    return True


def make_items(n: int, mission_type: int = MissionType.MISSION) -> list[MissionItem]:
    """n distinct items of ``mission_type`` (first one current), positions a few metres apart."""
    command = {
        MissionType.MISSION: MavCmd.NAV_WAYPOINT,
        MissionType.FENCE: MavCmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION,
        MissionType.RALLY: MavCmd.NAV_RALLY_POINT,
    }[MissionType(mission_type)]
    p1 = float(n) if mission_type == MissionType.FENCE else 0.0
    return [
        MissionItem(
            seq=i,
            frame=6,
            command=int(command),
            current=int(i == 0),
            param1=p1 if mission_type == MissionType.FENCE else float(i % 3),
            x=LAT0_E7 + 1000 * i,
            y=LON0_E7 - 700 * i,
            z=30.0 + i,
            mission_type=int(mission_type),
        )
        for i in range(n)
    ]


def item_msg(gcs: RawGcs, it: MissionItem, fake: FakeAutopilot) -> Any:
    s = fake.settings
    return gcs.mav.mission_item_int_encode(
        s.sysid, s.compid, it.seq, it.frame, it.command, it.current, it.autocontinue,
        it.param1, it.param2, it.param3, it.param4, it.x, it.y, it.z, it.mission_type,
    )  # fmt: skip


def upload(gcs: RawGcs, fake: FakeAutopilot, items: list[MissionItem], mtype: int = 0) -> Any:
    """Upload as a well-behaved GCS: COUNT, then answer every request; return the final ACK."""
    s = fake.settings
    gcs.send(gcs.mav.mission_count_encode(s.sysid, s.compid, len(items), mtype))
    deadline = time.monotonic() + 10.0
    while time.monotonic() < deadline:
        msg = gcs.recv((*REQUESTS, "MISSION_ACK"), timeout_s=3.0)
        if msg is None:
            return None
        if msg.get_type() == "MISSION_ACK":
            if msg.type == mavlink.MAV_MISSION_INVALID_SEQUENCE:
                continue
            return msg
        if 0 <= msg.seq < len(items):
            gcs.send(item_msg(gcs, items[msg.seq], fake))
    return None


def download(gcs: RawGcs, fake: FakeAutopilot, mtype: int = 0) -> list[Any] | None:
    """Download with REQUEST_INT, re-requesting on silence; ACK at the end."""
    s = fake.settings
    count_msg = None
    for _ in range(5):
        gcs.send(gcs.mav.mission_request_list_encode(s.sysid, s.compid, mtype))
        count_msg = gcs.recv("MISSION_COUNT", timeout_s=1.0)
        if count_msg is not None:
            break
    if count_msg is None:
        return None
    got: list[Any] = []
    for seq in range(count_msg.count):
        item = None
        for _ in range(10):
            gcs.send(gcs.mav.mission_request_int_encode(s.sysid, s.compid, seq, mtype))
            item = gcs.recv("MISSION_ITEM_INT", timeout_s=0.5, where=lambda m, q=seq: m.seq == q)
            if item is not None:
                break
        if item is None:
            return None
        got.append(item)
    gcs.send(gcs.mav.mission_ack_encode(s.sysid, s.compid, mavlink.MAV_MISSION_ACCEPTED, mtype))
    return got


def wire_to_item(m: Any) -> MissionItem:
    return MissionItem(
        seq=m.seq, frame=m.frame, command=m.command, current=m.current,
        autocontinue=m.autocontinue, param1=m.param1, param2=m.param2, param3=m.param3,
        param4=m.param4, x=m.x, y=m.y, z=m.z, mission_type=m.mission_type,
    )  # fmt: skip


def same_position(a: MissionItem, b: MissionItem) -> bool:
    return (a.command, a.x, a.y) == (b.command, b.x, b.y) and math.isclose(a.z, b.z, abs_tol=0.01)


# --------------------------------------------------------------------------- heartbeat & transports
@pytest.mark.parametrize(
    ("flavor", "autopilot"),
    [("ardupilot", mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA), ("px4", mavlink.MAV_AUTOPILOT_PX4)],
)
def test_heartbeat_names_flavour_type_and_ids(
    fake_autopilot: FakeFactory, raw_gcs: GcsFactory, flavor: str, autopilot: int
) -> None:
    fake = fake_autopilot(flavor=flavor, sysid=7, compid=3)
    gcs = raw_gcs(fake.address)
    gcs.heartbeat()
    hb = gcs.recv("HEARTBEAT")
    assert hb is not None
    assert (hb.type, hb.autopilot) == (mavlink.MAV_TYPE_QUADROTOR, autopilot)
    assert (hb.get_srcSystem(), hb.get_srcComponent()) == (7, 3)


def test_udpout_fake_sends_heartbeats_to_a_listening_gcs() -> None:
    listener = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    listener.bind(("127.0.0.1", 0))
    listener.settimeout(3.0)
    port = listener.getsockname()[1]
    parser = mavlink.MAVLink(None)
    types: list[str] = []
    with FakeAutopilot(f"udpout:127.0.0.1:{port}", sysid=5, heartbeat_period_s=0.1):
        while "HEARTBEAT" not in types:
            data, _ = listener.recvfrom(4096)  # times out (fails) if the fake never sends
            msgs = parser.parse_buffer(data) or []
            types += [m.get_type() for m in msgs]
            assert all(m.get_srcSystem() == 5 for m in msgs)
    listener.close()


def test_tcpin_fake_serves_a_download_over_tcp(fake_autopilot: FakeFactory) -> None:
    fake = fake_autopilot("tcpin:127.0.0.1:0", flavor="px4")
    fake.set_stored(MissionType.MISSION, make_items(3))
    conn = socket.create_connection(fake.address, timeout=3.0)
    mav = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
    parser = mavlink.MAVLink(None)
    conn.sendall(mav.mission_request_list_encode(1, 1, 0).pack(mav))
    count = None
    deadline = time.monotonic() + 3.0
    while count is None and time.monotonic() < deadline:
        for m in parser.parse_buffer(conn.recv(4096)) or []:
            if m.get_type() == "MISSION_COUNT":
                count = m.count
    conn.close()
    assert count == 3
    assert fake.connect_url.startswith("tcp:127.0.0.1:")


# --------------------------------------------------------------------------- round trips
@pytest.mark.parametrize("flavor", FLAVORS)
@pytest.mark.parametrize("mtype", [MissionType.MISSION, MissionType.FENCE, MissionType.RALLY])
def test_upload_then_download_round_trips_each_list(
    fake_autopilot: FakeFactory, raw_gcs: GcsFactory, flavor: str, mtype: int
) -> None:
    fake = fake_autopilot(flavor=flavor)
    gcs = raw_gcs(fake.address)
    items = make_items(6, mtype)
    ack = upload(gcs, fake, items, mtype)
    assert ack is not None and ack.type == mavlink.MAV_MISSION_ACCEPTED
    assert ack.mission_type == mtype
    got = download(gcs, fake, mtype)
    assert got is not None
    back = [wire_to_item(m) for m in got]
    ap_mission = flavor == "ardupilot" and mtype == MissionType.MISSION
    expected = items[1:] if ap_mission else items
    if flavor == "ardupilot" and mtype == MissionType.FENCE:  # AP keeps no fence altitude
        expected = [dataclasses.replace(e, z=0.0) for e in expected]
    assert all(same_position(a, b) for a, b in zip(back[-len(expected) :], expected, strict=True))
    assert [b.seq for b in back] == list(range(len(back)))
    others = {0, 1, 2} - {int(mtype)}
    baseline = {0: 1 if flavor == "ardupilot" else 0, 1: 0, 2: 0}
    for other in others:  # the three lists are stored separately
        assert len(fake.stored(other)) == baseline[other]
    assert fake.counters.uploads_completed[mtype] == 1


def test_ardupilot_keeps_home_at_seq0_and_reports_it_when_empty(
    fake_autopilot: FakeFactory, raw_gcs: GcsFactory
) -> None:
    fake = fake_autopilot(flavor="ardupilot")
    gcs = raw_gcs(fake.address)
    got = download(gcs, fake)
    assert got is not None and len(got) == 1  # an "empty" ArduPilot mission counts 1: home
    home_lat_deg, home_lon_deg, home_alt_m = DEFAULT_HOME
    assert got[0].x == round(home_lat_deg * 1e7) and got[0].y == round(home_lon_deg * 1e7)
    assert got[0].z == pytest.approx(home_alt_m)
    items = make_items(4)  # a GCS that (wrongly) puts its real first item at seq 0 loses it
    assert upload(gcs, fake, items).type == mavlink.MAV_MISSION_ACCEPTED
    stored = fake.stored()
    assert len(stored) == 4
    assert stored[0].x == round(home_lat_deg * 1e7)
    assert [s.x for s in stored[1:]] == [i.x for i in items[1:]]


def test_ardupilot_readback_rounds_altitude_to_centimetres_and_sets_autocontinue(
    fake_autopilot: FakeFactory, raw_gcs: GcsFactory
) -> None:
    fake = fake_autopilot(flavor="ardupilot")
    gcs = raw_gcs(fake.address)
    items = [*make_items(1), MissionItem(seq=1, frame=6, command=16, autocontinue=0,
                                         x=LAT0_E7, y=LON0_E7, z=12.3456)]  # fmt: skip
    assert upload(gcs, fake, items).type == mavlink.MAV_MISSION_ACCEPTED
    got = download(gcs, fake)
    assert got is not None
    assert got[1].autocontinue == 1
    assert got[1].z == pytest.approx(12.35, abs=1e-4)


def test_ardupilot_answers_mission_request_40_during_upload_and_accepts_float_items(
    fake_autopilot: FakeFactory, raw_gcs: GcsFactory
) -> None:
    fake = fake_autopilot(flavor="ardupilot")
    gcs = raw_gcs(fake.address)
    gcs.send(gcs.mav.mission_count_encode(1, 1, 2, 0))
    req = gcs.recv(REQUESTS)
    assert req is not None and req.get_type() == "MISSION_REQUEST"
    for seq in (0, 1):
        gcs.send(gcs.mav.mission_item_encode(1, 1, seq, 3, 16, 0, 1, 0, 0, 0, 0, 47.5, 8.5, 20.0))
        if seq == 0:
            assert gcs.recv(REQUESTS) is not None
    ack = gcs.recv("MISSION_ACK")
    assert ack is not None and ack.type == mavlink.MAV_MISSION_ACCEPTED
    assert fake.stored()[1].x == 475_000_000
    assert any("MISSION_ITEM_INT" in t for t in fake.counters.statustexts)


def test_px4_readback_reports_int_frames_and_drops_pass_radius(
    fake_autopilot: FakeFactory, raw_gcs: GcsFactory
) -> None:
    fake = fake_autopilot(flavor="px4")
    gcs = raw_gcs(fake.address)
    items = [MissionItem(seq=0, frame=3, command=16, current=1, param3=5.0, x=LAT0_E7, y=LON0_E7,
                         z=10.0)]  # fmt: skip
    assert upload(gcs, fake, items).type == mavlink.MAV_MISSION_ACCEPTED
    got = download(gcs, fake)
    assert got is not None
    assert (got[0].frame, got[0].param3) == (6, 0.0)


# --------------------------------------------------------------------------- ArduPilot quirks
def test_ardupilot_nacks_stray_item_with_invalid_sequence_and_keeps_waiting(
    fake_autopilot: FakeFactory, raw_gcs: GcsFactory
) -> None:
    fake = fake_autopilot(flavor="ardupilot")
    gcs = raw_gcs(fake.address)
    items = make_items(3)
    gcs.send(gcs.mav.mission_count_encode(1, 1, 3, 0))
    assert gcs.recv(REQUESTS, where=lambda m: m.seq == 0) is not None
    gcs.send(item_msg(gcs, items[2], fake))  # stray: seq 2 while 0 is wanted
    nack = gcs.recv("MISSION_ACK")
    assert nack is not None and nack.type == mavlink.MAV_MISSION_INVALID_SEQUENCE
    assert fake.busy  # still receiving
    ack = upload_rest(gcs, fake, items)
    assert ack is not None and ack.type == mavlink.MAV_MISSION_ACCEPTED


def upload_rest(gcs: RawGcs, fake: FakeAutopilot, items: list[MissionItem]) -> Any:
    """Keep answering requests (the fake re-requests) until an ACK other than INVALID_SEQUENCE."""
    deadline = time.monotonic() + 10.0
    while time.monotonic() < deadline:
        msg = gcs.recv((*REQUESTS, "MISSION_ACK"), timeout_s=3.0)
        if msg is None:
            return None
        if msg.get_type() == "MISSION_ACK":
            if msg.type != mavlink.MAV_MISSION_INVALID_SEQUENCE:
                return msg
        elif 0 <= msg.seq < len(items):
            gcs.send(item_msg(gcs, items[msg.seq], fake))
    return None


def test_ardupilot_denies_a_second_gcs_mid_upload(
    fake_autopilot: FakeFactory, raw_gcs: GcsFactory
) -> None:
    fake = fake_autopilot(flavor="ardupilot")
    first = raw_gcs(fake.address)
    second = raw_gcs(fake.address, sysid=254)
    first.send(first.mav.mission_count_encode(1, 1, 3, 0))
    assert first.recv(REQUESTS) is not None
    second.send(second.mav.mission_count_encode(1, 1, 2, 0))
    denied = second.recv("MISSION_ACK", where=lambda m: m.target_system == 254)
    assert denied is not None and denied.type == mavlink.MAV_MISSION_DENIED
    ack = upload_rest(first, fake, make_items(3))
    assert ack is not None and ack.type == mavlink.MAV_MISSION_ACCEPTED


def test_ardupilot_aborted_upload_leaves_new_items_over_old_ones(
    fake_autopilot: FakeFactory, raw_gcs: GcsFactory
) -> None:
    old = make_items(6)
    fake = fake_autopilot(
        flavor="ardupilot", reject_with=mavlink.MAV_MISSION_ERROR, reject_at_seq=3
    )
    fake.set_stored(MissionType.MISSION, old[1:])
    gcs = raw_gcs(fake.address)
    new = [MissionItem(seq=i, frame=6, command=16, x=LAT0_E7 + 5, y=LON0_E7 + i, z=50.0)
           for i in range(6)]  # fmt: skip
    ack = upload(gcs, fake, new)
    assert ack is not None and ack.type == mavlink.MAV_MISSION_ERROR
    stored = fake.stored()
    assert [s.y for s in stored[1:3]] == [LON0_E7 + 1, LON0_E7 + 2]  # new items landed...
    assert [s.x for s in stored[3:]] == [o.x for o in old[3:]]  # ...in front of the old tail


def test_ardupilot_upload_times_out_with_operation_cancelled(
    fake_autopilot: FakeFactory, raw_gcs: GcsFactory
) -> None:
    fake = fake_autopilot(flavor="ardupilot", timer_scale=0.05)  # 8 s -> 0.4 s, 1 s -> 0.05 s
    gcs = raw_gcs(fake.address)
    gcs.send(gcs.mav.mission_count_encode(1, 1, 3, 0))
    ack = gcs.recv("MISSION_ACK", timeout_s=5.0)
    assert ack is not None and ack.type == mavlink.MAV_MISSION_OPERATION_CANCELLED
    assert fake.counters.sent["MISSION_REQUEST"] > 2  # it re-requested while it waited
    assert "Mission upload timeout" in fake.counters.statustexts


# --------------------------------------------------------------------------- PX4 quirks
def test_px4_count_after_items_is_error_and_the_old_transfer_stays(
    fake_autopilot: FakeFactory, raw_gcs: GcsFactory
) -> None:
    fake = fake_autopilot(flavor="px4")
    gcs = raw_gcs(fake.address)
    items = make_items(4)
    gcs.send(gcs.mav.mission_count_encode(1, 1, 4, 0))
    assert gcs.recv("MISSION_REQUEST_INT", where=lambda m: m.seq == 0) is not None
    gcs.send(item_msg(gcs, items[0], fake))
    assert gcs.recv("MISSION_REQUEST_INT", where=lambda m: m.seq == 1) is not None
    gcs.send(gcs.mav.mission_count_encode(1, 1, 2, 0))
    err = gcs.recv("MISSION_ACK")
    assert err is not None and err.type == mavlink.MAV_MISSION_ERROR
    ack = upload_rest(gcs, fake, items)
    assert ack is not None and ack.type == mavlink.MAV_MISSION_ACCEPTED
    assert len(fake.stored()) == 4


def test_px4_repeated_count_before_any_item_requests_seq0_again(
    fake_autopilot: FakeFactory, raw_gcs: GcsFactory
) -> None:
    fake = fake_autopilot(flavor="px4", timer_scale=100.0)  # no timer re-requests in this test
    gcs = raw_gcs(fake.address)
    gcs.send(gcs.mav.mission_count_encode(1, 1, 2, 0))
    assert gcs.recv("MISSION_REQUEST_INT", where=lambda m: m.seq == 0) is not None
    gcs.send(gcs.mav.mission_count_encode(1, 1, 2, 0))
    again = gcs.recv(("MISSION_REQUEST_INT", "MISSION_ACK"))
    assert again is not None and again.get_type() == "MISSION_REQUEST_INT" and again.seq == 0


def test_px4_failed_upload_keeps_the_old_mission(
    fake_autopilot: FakeFactory, raw_gcs: GcsFactory
) -> None:
    old = make_items(3)
    fake = fake_autopilot(flavor="px4", reject_with=mavlink.MAV_MISSION_ERROR, reject_at_seq=2)
    fake.set_stored(MissionType.MISSION, old)
    gcs = raw_gcs(fake.address)
    new = [MissionItem(seq=i, frame=6, command=16, x=LAT0_E7 + 9, y=LON0_E7, z=5.0)
           for i in range(5)]  # fmt: skip
    ack = upload(gcs, fake, new)
    assert ack is not None and ack.type == mavlink.MAV_MISSION_ERROR
    assert [s.x for s in fake.stored()] == [o.x for o in old]


def test_px4_reacks_a_repeat_of_the_last_item_while_idle(
    fake_autopilot: FakeFactory, raw_gcs: GcsFactory
) -> None:
    fake = fake_autopilot(flavor="px4")
    gcs = raw_gcs(fake.address)
    items = make_items(3)
    assert upload(gcs, fake, items).type == mavlink.MAV_MISSION_ACCEPTED
    gcs.send(item_msg(gcs, items[-1], fake))  # as if our final ACK had been lost
    ack = gcs.recv("MISSION_ACK")
    assert ack is not None and ack.type == mavlink.MAV_MISSION_ACCEPTED
    gcs.send(item_msg(gcs, items[0], fake))  # any other item while idle
    err = gcs.recv("MISSION_ACK")
    assert err is not None and err.type == mavlink.MAV_MISSION_ERROR


@pytest.mark.parametrize(
    ("mtype", "limit"),
    [(MissionType.MISSION, 500), (MissionType.FENCE, 64), (MissionType.RALLY, 32)],
)
def test_px4_refuses_counts_over_its_limits_with_no_space(
    fake_autopilot: FakeFactory, raw_gcs: GcsFactory, mtype: int, limit: int
) -> None:
    fake = fake_autopilot(flavor="px4")
    gcs = raw_gcs(fake.address)
    gcs.send(gcs.mav.mission_count_encode(1, 1, limit + 1, mtype))
    ack = gcs.recv("MISSION_ACK")
    assert ack is not None and ack.type == mavlink.MAV_MISSION_NO_SPACE
    assert ack.mission_type == mtype


@pytest.mark.parametrize(("flavor", "ok"), [("px4", False), ("ardupilot", True)])
def test_terrain_frame_is_unsupported_on_px4_only(
    fake_autopilot: FakeFactory, raw_gcs: GcsFactory, flavor: str, ok: bool
) -> None:
    fake = fake_autopilot(flavor=flavor)
    gcs = raw_gcs(fake.address)
    items = [MissionItem(seq=i, frame=11, command=16, current=int(i == 0), x=LAT0_E7, y=LON0_E7,
                         z=20.0) for i in range(2)]  # fmt: skip
    ack = upload(gcs, fake, items)
    expected = mavlink.MAV_MISSION_ACCEPTED if ok else mavlink.MAV_MISSION_UNSUPPORTED_FRAME
    assert ack is not None and ack.type == expected


def test_px4_ignores_clear_while_busy_and_clears_when_idle(
    fake_autopilot: FakeFactory, raw_gcs: GcsFactory
) -> None:
    fake = fake_autopilot(flavor="px4")
    fake.set_stored(MissionType.MISSION, make_items(3))
    gcs = raw_gcs(fake.address)
    gcs.send(gcs.mav.mission_count_encode(1, 1, 2, 1))
    assert gcs.recv("MISSION_REQUEST_INT") is not None
    gcs.send(gcs.mav.mission_clear_all_encode(1, 1, 0))
    assert gcs.recv("MISSION_ACK", timeout_s=SHORT_S) is None
    gcs.send(gcs.mav.mission_ack_encode(1, 1, mavlink.MAV_MISSION_OPERATION_CANCELLED, 1))
    assert wait_until(lambda: not fake.busy)
    gcs.send(gcs.mav.mission_clear_all_encode(1, 1, 0))
    ack = gcs.recv("MISSION_ACK")
    assert ack is not None and ack.type == mavlink.MAV_MISSION_ACCEPTED
    assert fake.stored() == []


def test_ardupilot_clear_leaves_only_home(fake_autopilot: FakeFactory, raw_gcs: GcsFactory) -> None:
    fake = fake_autopilot(flavor="ardupilot")
    fake.set_stored(MissionType.MISSION, make_items(3))
    gcs = raw_gcs(fake.address)
    gcs.send(gcs.mav.mission_clear_all_encode(1, 1, 0))
    ack = gcs.recv("MISSION_ACK")
    assert ack is not None and ack.type == mavlink.MAV_MISSION_ACCEPTED
    stored = fake.stored()
    assert len(stored) == 1 and stored[0].x == round(DEFAULT_HOME[0] * 1e7)  # home, not item 0


# --------------------------------------------------------------------------- set current
@pytest.mark.parametrize("flavor", FLAVORS)
def test_set_current_by_command_224_and_by_message_41_shows_in_mission_current(
    fake_autopilot: FakeFactory, raw_gcs: GcsFactory, flavor: str
) -> None:
    fake = fake_autopilot(flavor=flavor)
    fake.set_stored(MissionType.MISSION, make_items(4))
    gcs = raw_gcs(fake.address)
    gcs.send(gcs.mav.command_long_encode(1, 1, 224, 0, 2, 0, 0, 0, 0, 0, 0))
    ack = gcs.recv("COMMAND_ACK")
    assert ack is not None and ack.result == mavlink.MAV_RESULT_ACCEPTED
    assert gcs.recv("MISSION_CURRENT", where=lambda m: m.seq == 2) is not None
    gcs.send(gcs.mav.mission_set_current_encode(1, 1, 3))
    assert gcs.recv("MISSION_CURRENT", where=lambda m: m.seq == 3) is not None
    gcs.send(gcs.mav.command_long_encode(1, 1, 224, 0, 99, 0, 0, 0, 0, 0, 0))
    bad = gcs.recv("COMMAND_ACK")
    assert bad is not None and bad.result == mavlink.MAV_RESULT_FAILED


# --------------------------------------------------------------------------- faults
@pytest.mark.parametrize("flavor", FLAVORS)
def test_nack_injected_at_chosen_seq_with_chosen_result(
    fake_autopilot: FakeFactory, raw_gcs: GcsFactory, flavor: str
) -> None:
    fake = fake_autopilot(
        flavor=flavor, reject_with=mavlink.MAV_MISSION_INVALID_PARAM5_X, reject_at_seq=2,
        reject_times=1,
    )  # fmt: skip
    gcs = raw_gcs(fake.address)
    items = make_items(4)
    ack = upload(gcs, fake, items)
    assert ack is not None and ack.type == mavlink.MAV_MISSION_INVALID_PARAM5_X
    assert fake.counters.rejects_injected == 1
    if flavor == "px4":
        gcs.send(gcs.mav.mission_ack_encode(1, 1, mavlink.MAV_MISSION_OPERATION_CANCELLED, 0))
    ack = upload(gcs, fake, items)  # reject_times=1: the retry goes through
    assert ack is not None and ack.type == mavlink.MAV_MISSION_ACCEPTED


@pytest.mark.parametrize("flavor", FLAVORS)
def test_inbound_loss_makes_the_fake_rerequest_and_the_upload_still_completes(
    fake_autopilot: FakeFactory, raw_gcs: GcsFactory, flavor: str
) -> None:
    fake = fake_autopilot(flavor=flavor, loss_in=0.3, seed=4, timer_scale=0.5)
    gcs = raw_gcs(fake.address)
    items = make_items(12)
    ack = upload(gcs, fake, items)
    assert ack is not None and ack.type == mavlink.MAV_MISSION_ACCEPTED
    sent_requests = (
        fake.counters.sent["MISSION_REQUEST"] + fake.counters.sent["MISSION_REQUEST_INT"]
    )
    assert sent_requests > len(items)  # lost items were asked for again
    assert all(same_position(a, b) for a, b in zip(fake.stored()[1:], items[1:], strict=True))


def test_same_seed_drops_the_same_inbound_packets(
    fake_autopilot: FakeFactory, raw_gcs: GcsFactory
) -> None:
    n_sent = 60
    kept = []
    for seed in (11, 11, 12):
        fake = fake_autopilot(flavor="px4", loss_in=0.3, seed=seed)
        gcs = raw_gcs(fake.address)
        for _ in range(n_sent):
            gcs.heartbeat()
        deadline = time.monotonic() + 3.0
        while fake.counters.received["HEARTBEAT"] + fake.inbound_stats.dropped < n_sent:
            assert time.monotonic() < deadline
            time.sleep(0.02)
        fake.stop()
        kept.append(fake.counters.received["HEARTBEAT"])
    assert kept[0] == kept[1]  # same seed, same packets lost
    assert 0.5 * n_sent < kept[0] < 0.9 * n_sent  # about 70 % get through


def test_no_mission_int_nacks_item_int_with_unsupported(
    fake_autopilot: FakeFactory, raw_gcs: GcsFactory
) -> None:
    fake = fake_autopilot(flavor="px4", no_mission_int=True)
    gcs = raw_gcs(fake.address)
    gcs.send(gcs.mav.mission_count_encode(1, 1, 2, 0))
    req = gcs.recv(REQUESTS)
    assert req is not None and req.get_type() == "MISSION_REQUEST"
    gcs.send(item_msg(gcs, make_items(2)[0], fake))
    ack = gcs.recv("MISSION_ACK")
    assert ack is not None and ack.type == mavlink.MAV_MISSION_UNSUPPORTED
    assert not fake.busy


def test_reboot_mid_upload_drops_the_transfer_and_stops_heartbeats(
    fake_autopilot: FakeFactory, raw_gcs: GcsFactory
) -> None:
    fake = fake_autopilot(flavor="px4", reboot_at_seq=1, reboot_s=2.0, heartbeat_period_s=0.1)
    gcs = raw_gcs(fake.address)
    items = make_items(3)
    gcs.send(gcs.mav.mission_count_encode(1, 1, 3, 0))
    assert gcs.recv("MISSION_REQUEST_INT", where=lambda m: m.seq == 0) is not None
    gcs.send(item_msg(gcs, items[0], fake))
    assert gcs.recv("MISSION_REQUEST_INT", where=lambda m: m.seq == 1) is not None
    gcs.send(item_msg(gcs, items[1], fake))
    assert wait_until(lambda: fake.counters.reboots == 1)
    assert not fake.busy
    gcs.drain()
    assert gcs.recv("HEARTBEAT", timeout_s=0.5) is None  # silent while "rebooting"
    assert gcs.recv("HEARTBEAT", timeout_s=5.0) is not None  # back after reboot_s
    gcs.heartbeat()
    ack = upload(gcs, fake, items)
    assert ack is not None and ack.type == mavlink.MAV_MISSION_ACCEPTED


def test_signing_rejects_unsigned_traffic_and_accepts_signed(
    fake_autopilot: FakeFactory, raw_gcs: GcsFactory
) -> None:
    key = bytes(range(32))
    fake = fake_autopilot(flavor="px4", signing_key=key)
    fake.set_stored(MissionType.MISSION, make_items(2))
    unsigned = raw_gcs(fake.address)
    unsigned.send(unsigned.mav.mission_request_list_encode(1, 1, 0))
    assert unsigned.recv("MISSION_COUNT", timeout_s=SHORT_S) is None
    assert fake.counters.unsigned_rejected >= 1
    signed = raw_gcs(fake.address, sysid=250, signing_key=key)
    got = download(signed, fake)
    assert got is not None and len(got) == 2


def test_outbound_duplication_is_counted_and_harmless(
    fake_autopilot: FakeFactory, raw_gcs: GcsFactory
) -> None:
    fake = fake_autopilot(flavor="ardupilot", duplicate=0.5, reorder=0.2, seed=5)
    gcs = raw_gcs(fake.address)
    items = make_items(8)
    ack = upload(gcs, fake, items)
    assert ack is not None and ack.type == mavlink.MAV_MISSION_ACCEPTED
    assert fake.counters.duplicates > 0  # duplicated requests made the GCS resend stored items


def test_outbound_bandwidth_paces_what_the_fake_sends(
    fake_autopilot: FakeFactory, raw_gcs: GcsFactory
) -> None:
    rate_b_s = 2000.0
    fake = fake_autopilot(flavor="px4", bandwidth_bytes_s=rate_b_s, heartbeat_period_s=10.0)
    fake.set_stored(MissionType.MISSION, make_items(40))
    gcs = raw_gcs(fake.address)
    gcs.heartbeat()
    assert gcs.recv("HEARTBEAT") is not None
    before_b = fake.outbound_stats.bytes_delivered
    t0_s = time.monotonic()
    got = download(gcs, fake)
    elapsed_s = time.monotonic() - t0_s
    assert got is not None and len(got) == 40
    sent_b = fake.outbound_stats.bytes_delivered - before_b
    assert sent_b > 40 * 30  # forty MISSION_ITEM_INT frames went out...
    assert elapsed_s >= 0.9 * sent_b / rate_b_s  # ...no faster than the configured rate


# --------------------------------------------------------------------------- flight
def test_flight_sim_returns_home_on_rtl_and_lands() -> None:
    from sitl_fakes.flight import FlightSim, Position

    home = Position(47.0, 8.0, 0.0)
    items = [
        MissionItem(seq=0, frame=6, command=22, z=15.0),
        MissionItem(seq=1, frame=6, command=16, x=470_010_000, y=80_010_000, z=15.0),
        MissionItem(seq=2, frame=2, command=20),
    ]
    sim = FlightSim(items, home, 400.0, speed_m_s=10.0, start_seq=0)
    kinds = []
    while not sim.finished:
        kinds += [(e.kind, e.seq) for e in sim.step(1.0)]
    assert sim.state == "landed"
    assert (sim.position.lat_deg, sim.position.lon_deg) == pytest.approx((47.0, 8.0))
    assert sim.position.rel_alt_m == 0.0
    assert [s for k, s in kinds if k == "reached"] == [0, 1, 2]
    assert kinds[-1] == ("finished", 2)


def test_flight_sim_without_landing_ends_complete_in_the_air() -> None:
    from sitl_fakes.flight import FlightSim, Position

    items = [MissionItem(seq=0, frame=0, command=16, x=470_000_500, y=80_000_000, z=430.0)]
    sim = FlightSim(items, Position(47.0, 8.0, 0.0), 400.0, speed_m_s=5.0, start_seq=0)
    for _ in range(100):
        sim.step(0.5)
    assert sim.state == "complete"
    assert sim.position.rel_alt_m == pytest.approx(30.0)  # AMSL 430 m over a 400 m home


@pytest.mark.parametrize("flavor", FLAVORS)
def test_mission_start_flies_the_items_and_lands(
    fake_autopilot: FakeFactory, raw_gcs: GcsFactory, flavor: str
) -> None:
    fake = fake_autopilot(flavor=flavor, speedup=200.0)
    lat_e7, lon_e7 = round(DEFAULT_HOME[0] * 1e7), round(DEFAULT_HOME[1] * 1e7)
    body = [
        MissionItem(seq=0, frame=6, command=22, current=1, z=20.0),
        MissionItem(seq=1, frame=2, command=178, param1=1, param2=8.0),
        MissionItem(seq=2, frame=6, command=16, x=lat_e7 + 9000, y=lon_e7, z=20.0),
        MissionItem(seq=3, frame=6, command=16, x=lat_e7 + 9000, y=lon_e7 + 9000, z=25.0),
        MissionItem(seq=4, frame=6, command=21, x=lat_e7 + 9000, y=lon_e7 + 9000, z=0.0),
    ]
    fake.set_stored(MissionType.MISSION, body)
    if flavor == "ardupilot":  # ArduCopter's MISSION_START never arms; PX4's arms by itself
        assert fake.pilot_arm()
    gcs = raw_gcs(fake.address)
    gcs.send(gcs.mav.command_long_encode(1, 1, 300, 0, 0, 0, 0, 0, 0, 0, 0))
    ack = gcs.recv("COMMAND_ACK")
    assert ack is not None and ack.result == mavlink.MAV_RESULT_ACCEPTED
    assert gcs.recv("GLOBAL_POSITION_INT") is not None
    assert fake.flight_finished.wait(10.0)
    assert fake.flight_state == "landed"
    offset = 0 if flavor == "px4" else 1
    assert fake.reached == [s + offset for s in range(5)]
    assert fake.position.rel_alt_m == pytest.approx(0.0)
    assert fake.position.lat_deg == pytest.approx((lat_e7 + 9000) / 1e7, abs=1e-6)
    last = gcs.recv("MISSION_ITEM_REACHED", where=lambda m: m.seq == 4 + offset)
    assert last is not None


def test_mission_start_without_a_mission_fails(
    fake_autopilot: FakeFactory, raw_gcs: GcsFactory
) -> None:
    fake = fake_autopilot(flavor="ardupilot")
    gcs = raw_gcs(fake.address)
    gcs.send(gcs.mav.command_long_encode(1, 1, 300, 0, 0, 0, 0, 0, 0, 0, 0))
    ack = gcs.recv("COMMAND_ACK")
    assert ack is not None and ack.result == mavlink.MAV_RESULT_FAILED


# --------------------------------------------------------------------------- CLI
def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_cli_fake_autopilot_runs_for_duration_and_answers_heartbeat(
    raw_gcs: GcsFactory, capsys: pytest.CaptureFixture[str]
) -> None:
    port = _free_udp_port()
    result: list[int] = []
    argv = ["fake-autopilot", "--listen", f"udpin:127.0.0.1:{port}", "--flavor", "px4",
            "--sysid", "9", "--duration", "1.5"]  # fmt: skip
    runner = threading.Thread(target=lambda: result.append(cli.main(argv)))
    runner.start()
    gcs = raw_gcs(("127.0.0.1", port))
    hb = None
    for _ in range(10):
        gcs.heartbeat()
        hb = gcs.recv("HEARTBEAT", timeout_s=0.2)
        if hb is not None:
            break
    runner.join(10.0)
    assert hb is not None and hb.get_srcSystem() == 9
    assert result == [EXIT_OK]
    assert f"127.0.0.1:{port}" in capsys.readouterr().err


@pytest.mark.parametrize("url", ["bogus", "udpin:127.0.0.1:notaport", "serial:/dev/x:1"])
def test_cli_fake_autopilot_bad_url_exits_3_with_one_line(
    url: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert cli.main(["fake-autopilot", "--listen", url, "--duration", "0"]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and url in err[0]


def test_cli_fake_autopilot_port_in_use_exits_5(capsys: pytest.CaptureFixture[str]) -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as busy:
        busy.bind(("127.0.0.1", 0))
        port = busy.getsockname()[1]
        code = cli.main(
            ["fake-autopilot", "--listen", f"udpin:127.0.0.1:{port}", "--duration", "0"]
        )
    assert code == EXIT_LINK
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(port) in err[0]
