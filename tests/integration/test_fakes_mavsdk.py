"""MAVSDK 4.x as a real, independent ground station against the fake autopilot.

If MAVSDK's own C++ mission client can upload to and download from the fake, the fake speaks the
protocol the way a real vehicle does, not just the way our tests expect (style.md rule 12).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import replace
from typing import Any

import mavsdk
import pytest
from mavsdk.plugins.mission_raw import mission_raw

from scoutgcs.mission.items import MissionItem, MissionType
from sitl_fakes.autopilot import FakeAutopilot
from sitl_fakes.proxy import LinkProxy
from tests.fakes_fixtures import fake_autopilot, link_proxy

__all__ = ["fake_autopilot", "link_proxy"]  # fixtures used by name below

pytestmark = [pytest.mark.mavsdk, pytest.mark.timeout(30)]

FakeFactory = Callable[..., FakeAutopilot]
DISCOVERY_TIMEOUT_S = 5.0
LAT0_E7, LON0_E7 = 473_977_420, 85_455_940


class MavsdkGcs:
    """A MAVSDK ground station dialling ``url``; ``raw`` is its MissionRaw plugin."""

    def __init__(self, url: str) -> None:
        config = mavsdk.Configuration.create_with_component_type(
            mavsdk.ComponentType.GROUND_STATION
        )
        self.mavsdk = mavsdk.Mavsdk(config)
        result = self.mavsdk.add_any_connection(url)
        assert int(result) == 0, f"MAVSDK refused {url}: {result}"
        system = self.mavsdk.first_autopilot(DISCOVERY_TIMEOUT_S)
        assert system is not None, "MAVSDK did not discover the fake autopilot"
        self.raw = mission_raw.MissionRaw(system)

    def close(self) -> None:
        self.mavsdk.destroy()


@pytest.fixture
def mavsdk_gcs() -> Iterator[Callable[[str], MavsdkGcs]]:
    made: list[MavsdkGcs] = []

    def factory(url: str) -> MavsdkGcs:
        made.append(MavsdkGcs(url))
        return made[-1]

    yield factory
    for gcs in reversed(made):
        gcs.close()


def to_mavsdk(items: list[MissionItem]) -> list[Any]:
    return [mission_raw.MissionItem(**i.wire_fields()) for i in items]


def from_mavsdk(items: list[Any]) -> list[MissionItem]:
    return [MissionItem.from_wire(i) for i in items]


def waypoints(n: int, first_seq: int = 0) -> list[MissionItem]:
    return [
        MissionItem(
            seq=first_seq + k,
            frame=6,
            command=16,
            current=int(k == 0),
            param1=float(k % 4),
            x=LAT0_E7 + 1300 * k,
            y=LON0_E7 + 900 * k,
            z=35.0 + 0.25 * k,
        )
        for k in range(n)
    ]


def test_mavsdk_uploads_and_downloads_px4_mission_unchanged(
    fake_autopilot: FakeFactory, mavsdk_gcs: Callable[[str], MavsdkGcs]
) -> None:
    fake = fake_autopilot(flavor="px4")
    gcs = mavsdk_gcs(f"udpout://127.0.0.1:{fake.port}")
    items = waypoints(60)
    gcs.raw.upload_mission(to_mavsdk(items))
    assert fake.stored() == items
    assert from_mavsdk(gcs.raw.download_mission()) == items
    assert fake.counters.uploads_completed[MissionType.MISSION] == 1


def test_mavsdk_round_trips_ardupilot_mission_behind_the_home_slot(
    fake_autopilot: FakeFactory, mavsdk_gcs: Callable[[str], MavsdkGcs]
) -> None:
    fake = fake_autopilot(flavor="ardupilot")
    gcs = mavsdk_gcs(f"udpout://127.0.0.1:{fake.port}")
    home = MissionItem(seq=0, frame=0, command=16, current=1, x=LAT0_E7 - 5, y=LON0_E7, z=400.0)
    body = [replace(i, current=0) for i in waypoints(20, first_seq=1)]  # only seq 0 is current
    gcs.raw.upload_mission(to_mavsdk([home, *body]))
    assert fake.counters.sent["MISSION_REQUEST"] > 0  # MAVSDK coped with AP's request style
    back = from_mavsdk(gcs.raw.download_mission())
    assert len(back) == 21
    assert back[0].x == fake.stored()[0].x != home.x  # seq 0 is the vehicle's home, not ours
    assert back[1:] == body


def test_mavsdk_fence_goes_to_the_fence_list_only(
    fake_autopilot: FakeFactory, mavsdk_gcs: Callable[[str], MavsdkGcs]
) -> None:
    fake = fake_autopilot(flavor="px4")
    gcs = mavsdk_gcs(f"udpout://127.0.0.1:{fake.port}")
    fence = [
        MissionItem(
            seq=k,
            frame=5,
            command=5001,
            param1=4.0,
            x=LAT0_E7 + dx,
            y=LON0_E7 + dy,
            mission_type=MissionType.FENCE,
        )
        for k, (dx, dy) in enumerate([(0, 0), (9000, 0), (9000, 9000), (0, 9000)])
    ]
    gcs.raw.upload_mission(to_mavsdk(waypoints(3)))
    gcs.raw.upload_geofence(to_mavsdk(fence))
    assert fake.stored(MissionType.FENCE) == fence
    assert len(fake.stored(MissionType.MISSION)) == 3  # the mission is untouched
    assert [i.x for i in from_mavsdk(gcs.raw.download_geofence())] == [f.x for f in fence]


def test_mavsdk_sees_no_space_from_px4_limits(
    fake_autopilot: FakeFactory, mavsdk_gcs: Callable[[str], MavsdkGcs]
) -> None:
    fake = fake_autopilot(flavor="px4")
    gcs = mavsdk_gcs(f"udpout://127.0.0.1:{fake.port}")
    with pytest.raises(mission_raw.MissionRawError) as caught:
        gcs.raw.upload_mission(to_mavsdk(waypoints(501)))
    assert caught.value.result == mission_raw.MissionRawResult.TOO_MANY_MISSION_ITEMS
    assert fake.stored() == []  # nothing of the refused upload was kept


def test_mavsdk_clear_empties_the_px4_mission(
    fake_autopilot: FakeFactory, mavsdk_gcs: Callable[[str], MavsdkGcs]
) -> None:
    fake = fake_autopilot(flavor="px4")
    fake.set_stored(MissionType.MISSION, waypoints(5))
    gcs = mavsdk_gcs(f"udpout://127.0.0.1:{fake.port}")
    gcs.raw.clear_mission()
    assert fake.stored() == []


def test_mavsdk_upload_survives_a_lossy_proxy(
    fake_autopilot: FakeFactory,
    link_proxy: Callable[..., LinkProxy],
    mavsdk_gcs: Callable[[str], MavsdkGcs],
) -> None:
    fake = fake_autopilot(flavor="px4")
    proxy = link_proxy(fake.connect_url, loss=0.03, latency_s=0.002, seed=3)
    gcs = mavsdk_gcs(f"udpout://127.0.0.1:{proxy.address[1]}")
    items = waypoints(30)
    gcs.raw.upload_mission(to_mavsdk(items))
    assert fake.stored() == items
    assert proxy.up_stats.dropped + proxy.down_stats.dropped > 0  # it really was lossy
