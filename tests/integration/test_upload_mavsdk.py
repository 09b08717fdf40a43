"""Interop: our uploader against MAVSDK's MissionRawServer, an independent vehicle-side peer.

MAVSDK keeps one list for all mission types (protocol.md F), so only missions are tested here.
"""

from __future__ import annotations

import socket
import threading
from collections.abc import Callable, Iterator
from typing import Any

import pytest

from scoutgcs.link.client import download, upload
from scoutgcs.link.connection import connect
from scoutgcs.link.readback import readback_differences
from scoutgcs.mission.items import Autopilot, MavCmd, MavFrame, Mission, MissionItem
from tests.fakes_fixtures import link_proxy

__all__ = ["link_proxy"]  # fixture used by name below

pytestmark = [pytest.mark.mavsdk, pytest.mark.timeout(60)]
RECEIVE_WAIT_S = 10.0


class MavsdkVehicle:
    """MAVSDK as an autopilot (sysid 1, compid 1) listening on a UDP port, recording uploads."""

    def __init__(self) -> None:
        from mavsdk import ComponentType, Configuration, Mavsdk
        from mavsdk.plugins.mission_raw_server import MissionRawServer

        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
            probe.bind(("127.0.0.1", 0))
            self.port = int(probe.getsockname()[1])
        config = Configuration.create_with_component_type(ComponentType.AUTOPILOT)
        self.sdk = Mavsdk(config)
        result = self.sdk.add_any_connection(f"udpin://127.0.0.1:{self.port}")
        if int(result) != 0:
            pytest.skip(f"MAVSDK could not listen on UDP port {self.port}: {result}")
        self.server = MissionRawServer(self.sdk.server_component())
        self.received: list[list[Any]] = []
        self.arrived = threading.Event()
        self.server.subscribe_incoming_mission(self._on_mission)

    def _on_mission(self, result: Any, plan: Any, _user: Any) -> None:
        self.received.append(list(plan.mission_items))
        self.arrived.set()

    def close(self) -> None:
        self.server.destroy()
        self.sdk.destroy()


@pytest.fixture
def mavsdk_vehicle() -> Iterator[MavsdkVehicle]:
    vehicle = MavsdkVehicle()
    yield vehicle
    vehicle.close()


def generic_mission(n: int) -> Mission:
    items = []
    for seq in range(n):
        command = MavCmd.DO_CHANGE_SPEED if seq % 5 == 2 else MavCmd.NAV_WAYPOINT
        frame = (
            MavFrame.MISSION
            if command == MavCmd.DO_CHANGE_SPEED
            else MavFrame.GLOBAL_RELATIVE_ALT_INT
        )
        items.append(
            MissionItem(seq, frame, command, current=int(seq == 0),
                        param1=1.0 if command == MavCmd.DO_CHANGE_SPEED else 0.5,
                        param2=7.5 if command == MavCmd.DO_CHANGE_SPEED else 2.0,
                        x=0 if frame == MavFrame.MISSION else 473977420 + 113 * seq,
                        y=0 if frame == MavFrame.MISSION else 85455940 - 17 * seq,
                        z=0.0 if frame == MavFrame.MISSION else 30.25 + 0.1 * seq)
        )  # fmt: skip
    return Mission(items=tuple(items), autopilot=Autopilot.GENERIC)


def as_ours(item: Any) -> MissionItem:
    return MissionItem.from_wire(item)


def test_mavsdk_server_receives_exactly_our_items(mavsdk_vehicle: MavsdkVehicle) -> None:
    mission = generic_mission(25)
    with connect(f"udpout:127.0.0.1:{mavsdk_vehicle.port}", timeout_s=5.0) as conn:
        report = upload(conn, mission)
        readback = download(conn)
    assert report.lists[0].verified
    assert mavsdk_vehicle.arrived.wait(RECEIVE_WAIT_S)
    got = [as_ours(i) for i in mavsdk_vehicle.received[-1]]
    assert readback_differences(mission.items, got, Autopilot.GENERIC) == []
    assert [(i.seq, i.command, i.frame, i.current, i.x, i.y) for i in got] == [
        (i.seq, i.command, i.frame, i.current, i.x, i.y) for i in mission.items
    ]
    assert readback_differences(mission.items, readback, Autopilot.GENERIC) == []


def test_mavsdk_server_through_a_lossy_link_receives_our_items(
    mavsdk_vehicle: MavsdkVehicle, link_proxy: Callable[..., Any]
) -> None:
    proxy = link_proxy(f"udpout:127.0.0.1:{mavsdk_vehicle.port}", loss=0.1, seed=5)
    mission = generic_mission(30)
    with connect(proxy.connect_url, timeout_s=5.0) as conn:
        report = upload(conn, mission)
    assert report.lists[0].verified
    assert proxy.up_stats.dropped + proxy.down_stats.dropped > 0  # the link really was lossy
    assert mavsdk_vehicle.arrived.wait(RECEIVE_WAIT_S)
    got = [as_ours(i) for i in mavsdk_vehicle.received[-1]]
    assert readback_differences(mission.items, got, Autopilot.GENERIC) == []


class RequestScript:
    """A proxy ``drop`` hook: loses the server's first request for each seq in ``lose`` and
    counts every request it sends, so a re-request by its own 0.5 s timer shows up as a second."""

    def __init__(self, lose: set[int]) -> None:
        from pymavlink.dialects.v20 import common as mavlink2

        self._parser = mavlink2.MAVLink(None)
        self._lose = set(lose)
        self.requests: dict[int, int] = {}

    def __call__(self, direction: str, data: bytes) -> bool:
        if direction != "down":
            return False
        messages = self._parser.parse_buffer(data) or []
        seqs = [m.seq for m in messages if m.get_type() == "MISSION_REQUEST_INT"]
        for seq in seqs:
            self.requests[seq] = self.requests.get(seq, 0) + 1
        lost = [seq for seq in seqs if seq in self._lose]
        self._lose.difference_update(lost)
        return bool(lost)


def test_two_lost_requests_in_a_row_are_repaired_before_mavsdk_re_asks(
    mavsdk_vehicle: MavsdkVehicle, link_proxy: Callable[..., Any]
) -> None:
    # Lost: the request for 10 (we send 9 and 10 again) and then the one for 11. MAVSDK's server
    # re-asks only after 0.5 s without any item, and our stray 9s and 10s keep restarting that
    # timer: unless item 11 goes out unasked, the upload waits for our own backoff to pass 0.5 s.
    script = RequestScript(lose={10, 11})
    proxy = link_proxy(f"udpout:127.0.0.1:{mavsdk_vehicle.port}", latency_s=0.03, drop=script)
    mission = generic_mission(30)
    with connect(proxy.connect_url, timeout_s=5.0) as conn:
        report = upload(conn, mission)
    assert report.lists[0].verified
    assert mavsdk_vehicle.arrived.wait(RECEIVE_WAIT_S)
    got = [as_ours(i) for i in mavsdk_vehicle.received[-1]]
    assert readback_differences(mission.items, got, Autopilot.GENERIC) == []
    # Every item was asked for once: the server's own timer never had to re-ask (seq 0 is left
    # out, its request answers the count, which has no measured round trip to time it by yet).
    asked = {seq: n for seq, n in script.requests.items() if seq > 0}
    assert asked == dict.fromkeys(range(1, 30), 1)
