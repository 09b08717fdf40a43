"""Start a mission on the fake autopilot and follow its simulated flight to the end."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import pytest

from scoutgcs.errors import TransferFailed
from scoutgcs.link.client import Session, upload
from scoutgcs.link.connection import connect
from scoutgcs.link.flight import start_mission, watch_mission
from scoutgcs.link.messages import MAV_CMD_MISSION_START
from scoutgcs.mission.items import Autopilot, MavCmd, MavFrame, Mission, MissionItem
from tests.fakes_fixtures import fake_autopilot, link_proxy

__all__ = ["fake_autopilot", "link_proxy"]  # fixtures used by name below

pytestmark = pytest.mark.timeout(60)

HOME_DEG = (47.3977, 8.5456, 488.0)


def _short_flight() -> Mission:
    lat, lon = round(HOME_DEG[0] * 1e7), round(HOME_DEG[1] * 1e7)
    rel = MavFrame.GLOBAL_RELATIVE_ALT
    items = [
        MissionItem(0, MavFrame.GLOBAL, MavCmd.NAV_WAYPOINT, current=1, x=lat, y=lon, z=488.0),
        MissionItem(1, rel, MavCmd.NAV_TAKEOFF, z=20.0),
        MissionItem(2, rel, MavCmd.NAV_WAYPOINT, x=lat + 3000, y=lon, z=20.0),
        MissionItem(3, rel, MavCmd.NAV_WAYPOINT, x=lat + 3000, y=lon + 4000, z=25.0),
        MissionItem(4, rel, MavCmd.NAV_LAND, x=lat + 3000, y=lon + 4000, z=0.0),
    ]
    return Mission(items=tuple(items), autopilot=Autopilot.ARDUPILOT)


@pytest.mark.parametrize("loss", [0.0, 0.2])
def test_started_mission_is_followed_to_its_landing(
    fake_autopilot: Callable[..., Any], link_proxy: Callable[..., Any], loss: float
) -> None:
    # Slow enough (about 1 s) that a start whose first ACK was lost still sees the climb.
    fake = fake_autopilot(flavor="ardupilot", home=HOME_DEG, speedup=10.0)
    url = link_proxy(fake.connect_url, loss=loss, seed=3).connect_url if loss else fake.connect_url
    mission = _short_flight()
    with connect(url, timeout_s=5.0) as conn:
        session = Session(conn)  # the start reuses the upload's round trip: a lost ACK costs 0.1 s
        upload(session, mission)
        assert fake.pilot_arm()
        start_mission(session)
        report = watch_mission(session, mission.items, timeout_s=30.0)
    assert report.finished and report.last_seq == 4
    assert fake.flight_finished.wait(5.0) and fake.flight_state == "landed"
    assert report.max_rel_alt_m >= 20.0 - 0.5
    if loss == 0.0:
        assert report.reached == [1, 2, 3, 4]


def test_start_without_a_mission_is_refused_by_name(fake_autopilot: Callable[..., Any]) -> None:
    fake = fake_autopilot(flavor="ardupilot")
    assert fake.pilot_arm()
    with (
        connect(fake.connect_url, timeout_s=5.0) as conn,
        pytest.raises(TransferFailed, match="refused MISSION_START"),
    ):
        start_mission(conn)


@pytest.mark.parametrize("flavor", ["ardupilot", "px4"])
def test_a_disarmed_vehicle_is_never_sent_mission_start(
    fake_autopilot: Callable[..., Any], flavor: str
) -> None:
    # PX4 arms itself on MISSION_START; scoutgcs leaves arming to the pilot on every stack.
    fake = fake_autopilot(flavor=flavor, home=HOME_DEG)
    mission = _short_flight()
    with connect(fake.connect_url, timeout_s=5.0) as conn:
        upload(conn, mission)
        with pytest.raises(TransferFailed, match=r"disarmed\. scoutgcs never arms"):
            start_mission(conn)
    assert not fake.armed and fake.flight_state == "idle"
    assert fake.counters.commands[MAV_CMD_MISSION_START] == 0


def test_watch_gives_up_with_the_last_item_reached(fake_autopilot: Callable[..., Any]) -> None:
    fake = fake_autopilot(flavor="ardupilot", home=HOME_DEG, speedup=30.0)
    mission = _short_flight()
    with connect(fake.connect_url, timeout_s=5.0) as conn:
        upload(conn, mission)  # uploaded but never started: nothing will be reached
        with pytest.raises(TransferFailed, match=r"did not end within 1 s; last item reached -?\d"):
            watch_mission(conn, mission.items, timeout_s=1.0)
