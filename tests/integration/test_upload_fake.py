"""Our uploader against the fake autopilot over real UDP sockets, clean and through a lossy link."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from scoutgcs.config import LinkSettings
from scoutgcs.errors import TransferFailed
from scoutgcs.link.client import Session, clear, download, set_current, upload
from scoutgcs.link.connection import Connection, connect
from scoutgcs.link.readback import readback_differences
from scoutgcs.mission.items import Autopilot, MavCmd, MavFrame, Mission, MissionItem, MissionType
from tests.fakes_fixtures import fake_autopilot, link_proxy

__all__ = ["fake_autopilot", "link_proxy"]  # fixtures used by name below

pytestmark = pytest.mark.timeout(60)

HOME = (473977420, 85455940, 488.0)
SOAK_CONNECT_TIMEOUT_S = 15.0


def mission_for(autopilot: Autopilot, n: int, *, fence: int = 0) -> Mission:
    items = []
    for seq in range(n):
        if seq == 0 and autopilot == Autopilot.ARDUPILOT:
            items.append(
                MissionItem(0, MavFrame.GLOBAL, MavCmd.NAV_WAYPOINT, current=1, x=HOME[0],
                            y=HOME[1], z=HOME[2])
            )  # fmt: skip
            continue
        items.append(
            MissionItem(seq, MavFrame.GLOBAL_RELATIVE_ALT_INT, MavCmd.NAV_WAYPOINT,
                        current=int(seq == 0), param1=float(seq % 3), x=HOME[0] + 97 * seq,
                        y=HOME[1] - 31 * seq, z=30.0 + 0.37 * seq)
        )  # fmt: skip
    vertices = [
        MissionItem(i, MavFrame.GLOBAL, MavCmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION, param1=fence,
                    x=HOME[0] + 1000 * (i % 2), y=HOME[1] + 1000 * (i // 2),
                    mission_type=MissionType.FENCE)
        for i in range(fence)
    ]  # fmt: skip
    return Mission(items=tuple(items), fence=tuple(vertices), autopilot=autopilot)


def _connect(url: str, **kwargs: Any) -> Connection:
    return connect(url, timeout_s=5.0, **kwargs)


@pytest.mark.parametrize(
    ("flavor", "autopilot"), [("ardupilot", Autopilot.ARDUPILOT), ("px4", Autopilot.PX4)]
)
def test_upload_stores_the_mission_and_verifies_it(
    fake_autopilot: Callable[..., Any], flavor: str, autopilot: Autopilot
) -> None:
    fake = fake_autopilot(flavor=flavor)
    mission = mission_for(autopilot, 40)
    with _connect(fake.connect_url) as conn:
        report = upload(conn, mission)
    assert report.lists[0].verified and report.lists[0].attempts == 1
    assert readback_differences(mission.items, fake.stored(), autopilot) == []


def _survey_lane(trigger_once: float) -> Mission:
    """An ArduPilot mission flying one lane with the camera on along it, as surveys are written:
    DO_SET_CAM_TRIGG_DIST at both ends with param3 (trigger once now), and a shutter time."""
    lane = mission_for(Autopilot.ARDUPILOT, 3).items
    on = MissionItem(
        2,
        MavFrame.MISSION,
        MavCmd.DO_SET_CAM_TRIGG_DIST,
        param1=12.5,
        param2=40.0,
        param3=trigger_once,
    )
    off = MissionItem(4, MavFrame.MISSION, MavCmd.DO_SET_CAM_TRIGG_DIST, param3=trigger_once)
    items = [lane[0], lane[1], on, dataclasses.replace(lane[2], seq=3), off]  # fmt: skip
    return Mission(items=tuple(items), autopilot=Autopilot.ARDUPILOT)


def test_camera_trigger_with_trigger_once_verifies_as_ardupilot_stores_it(
    fake_autopilot: Callable[..., Any],
) -> None:
    fake = fake_autopilot(flavor="ardupilot")
    mission = _survey_lane(trigger_once=1.0)
    with _connect(fake.connect_url) as conn:
        report = upload(conn, mission)
    assert report.lists[0].verified
    # AP_Mission.cpp: the distance and param3 come back, the shutter (param2) as 0
    held = [(it.param1, it.param2, it.param3, it.param4) for it in fake.stored()[2::2]]
    assert held == [(12.5, 0.0, 1.0, 0.0), (0.0, 0.0, 1.0, 0.0)]


def test_camera_trigger_held_without_trigger_once_is_a_readback_difference(
    fake_autopilot: Callable[..., Any],
) -> None:
    fake = fake_autopilot(flavor="ardupilot")
    mission = _survey_lane(trigger_once=1.0)
    with _connect(fake.connect_url) as conn:
        session = Session(conn)
        upload(session, mission, verify=False)
        # as a vehicle that dropped param3 would hold it (ArduPilot 4.0 and older)
        fake.set_stored(MissionType.MISSION, _survey_lane(trigger_once=0.0).items[1:])
        got = download(session)
    assert readback_differences(mission.items, got, Autopilot.ARDUPILOT) == [
        "seq 2: param3 (trigger once now) 0, sent 1",
        "seq 4: param3 (trigger once now) 0, sent 1",
    ]


def test_upload_all_puts_fence_on_the_vehicle_and_clears_empty_rally(
    fake_autopilot: Callable[..., Any],
) -> None:
    fake = fake_autopilot(flavor="px4")
    fake.set_stored(MissionType.RALLY, [
        MissionItem(0, MavFrame.GLOBAL_RELATIVE_ALT, MavCmd.NAV_RALLY_POINT, x=HOME[0], y=HOME[1],
                    z=20.0, mission_type=MissionType.RALLY)
    ])  # fmt: skip
    mission = mission_for(Autopilot.PX4, 5, fence=4)
    with _connect(fake.connect_url) as conn:
        report = upload(conn, mission, (MissionType.ALL,))
    assert [r.mission_type for r in report.lists] == ["mission", "fence", "rally"]
    assert report.lists[2].cleared
    fence = fake.stored(MissionType.FENCE)
    assert readback_differences(mission.fence, fence, Autopilot.PX4, MissionType.FENCE) == []
    assert fake.stored(MissionType.RALLY) == []


def test_upload_through_thirty_percent_loss_still_verifies(
    fake_autopilot: Callable[..., Any], link_proxy: Callable[..., Any]
) -> None:
    fake = fake_autopilot(flavor="px4")
    proxy = link_proxy(fake.connect_url, loss=0.3, seed=11)
    mission = mission_for(Autopilot.PX4, 30)
    with _connect(proxy.connect_url) as conn:
        report = upload(conn, mission)
    assert report.lists[0].verified
    assert report.lists[0].retried > 0
    assert readback_differences(mission.items, fake.stored(), Autopilot.PX4) == []


def test_upload_nack_fails_naming_the_vehicle_answer(fake_autopilot: Callable[..., Any]) -> None:
    fake = fake_autopilot(flavor="px4", reject_with=4, reject_at_seq=3)
    with _connect(fake.connect_url) as conn, pytest.raises(TransferFailed) as info:
        upload(conn, mission_for(Autopilot.PX4, 10))
    assert "MAV_MISSION_NO_SPACE" in str(info.value)
    assert "seq 3" in str(info.value)


def test_an_ardupilot_mission_uploaded_to_px4_drops_its_home_placeholder_and_says_so(
    fake_autopilot: Callable[..., Any],
) -> None:
    fake = fake_autopilot(flavor="px4")
    mission = mission_for(Autopilot.ARDUPILOT, 4)
    with _connect(fake.connect_url) as conn:
        report = upload(conn, mission)
    assert report.changes[0] == "retargeted from ARDUPILOT to PX4"
    assert any("home placeholder" in c for c in report.changes)
    stored = fake.stored()
    assert [(i.x, i.y) for i in stored] == [(i.x, i.y) for i in mission.items[1:]]


def test_a_generic_mission_uploaded_to_ardupilot_gets_the_vehicles_home_in_front(
    fake_autopilot: Callable[..., Any],
) -> None:
    fake = fake_autopilot(flavor="ardupilot", home=(47.4, 8.5, 500.0))
    mission = mission_for(Autopilot.GENERIC, 3)
    with _connect(fake.connect_url) as conn:
        report = upload(conn, mission)
    assert any("HOME_POSITION (47.4000000, 8.5000000, 500 m AMSL)" in c for c in report.changes)
    stored = fake.stored()
    assert len(stored) == 4 and stored[0].command == MavCmd.NAV_WAYPOINT
    assert [(i.x, i.y) for i in stored[1:]] == [(i.x, i.y) for i in mission.items]


def test_download_returns_the_uploaded_mission_and_clear_empties_it(
    fake_autopilot: Callable[..., Any],
) -> None:
    fake = fake_autopilot(flavor="px4")
    mission = mission_for(Autopilot.PX4, 12)
    with _connect(fake.connect_url) as conn:
        session = Session(conn)
        upload(session, mission, verify=False)
        assert readback_differences(mission.items, download(session), Autopilot.PX4) == []
        clear(session)
        assert download(session) == []


def test_set_current_is_confirmed_by_the_vehicle(fake_autopilot: Callable[..., Any]) -> None:
    fake = fake_autopilot(flavor="ardupilot")
    with _connect(fake.connect_url) as conn:
        upload(conn, mission_for(Autopilot.ARDUPILOT, 6))
        set_current(conn, 4)
    assert fake.current_seq == 4


def test_upload_signed_link_works_and_unsigned_gcs_is_refused(
    fake_autopilot: Callable[..., Any],
) -> None:
    key = bytes(range(32))
    fake = fake_autopilot(flavor="px4", signing_key=key)
    with _connect(fake.connect_url, signing_key=key.hex()) as conn:
        report = upload(conn, mission_for(Autopilot.PX4, 5))
    assert report.lists[0].verified
    fake2 = fake_autopilot(flavor="px4", signing_key=key)
    with _connect(fake2.connect_url) as conn, pytest.raises(TransferFailed):
        upload(conn, mission_for(Autopilot.PX4, 5), settings=FAST_FAIL)
    assert fake2.counters.unsigned_rejected > 0


FAST_FAIL = LinkSettings(max_retries=3, upload_attempts=1, total_timeout_s=5.0)
SOAK_UPLOADS = 30


def test_random_fault_soak_never_reports_a_false_success(
    fake_autopilot: Callable[..., Any],
) -> None:
    """Seeded random faults; every upload either verifies identical or fails with a diagnosis."""
    rng = np.random.default_rng(2024)
    settings = LinkSettings(max_retries=8, upload_attempts=2, total_timeout_s=10.0)
    outcomes = {"verified": 0, "failed": 0}
    for trial in range(SOAK_UPLOADS):
        flavor = str(rng.choice(["ardupilot", "px4"]))
        autopilot = Autopilot.ARDUPILOT if flavor == "ardupilot" else Autopilot.PX4
        faults = {
            "loss_in": float(rng.choice([0.0, 0.1, 0.3])),
            "loss_out": float(rng.choice([0.0, 0.1, 0.3])),
            "duplicate": float(rng.choice([0.0, 0.1])),
            "reorder": float(rng.choice([0.0, 0.1])),
        }
        if rng.random() < 0.2:
            faults["reject_with"] = int(rng.choice([1, 2, 4, 5]))
            faults["reject_at_seq"] = int(rng.integers(1, 5))
        fake = fake_autopilot(flavor=flavor, seed=trial, **faults)
        mission = mission_for(autopilot, int(rng.integers(2, 15)))
        # At 30 % loss each way, one heartbeat round trip in five seconds fails about 1 in 40
        # connects: the soak is about uploads, so it gives discovery room.
        with connect(fake.connect_url, timeout_s=SOAK_CONNECT_TIMEOUT_S) as conn:
            try:
                upload(conn, mission, settings=settings)
            except TransferFailed as exc:
                outcomes["failed"] += 1
                assert "failed" in str(exc) and ("vehicle" in str(exc) or "retries" in str(exc))
                fake.stop()  # a finished trial's fake stops polling, so later ones see no load
                continue
        stored = fake.stored()
        assert readback_differences(mission.items, stored, autopilot) == [], faults
        outcomes["verified"] += 1
        fake.stop()
    assert outcomes["verified"] > 0 and outcomes["failed"] > 0  # both branches were exercised


@pytest.mark.timeout(30)
def test_px4_busy_with_an_unfinished_download_still_gets_its_clear(
    fake_autopilot: Callable[..., Any],
) -> None:
    # PX4 ignores MISSION_CLEAR_ALL without a word while a transfer is open, here a download of
    # ours whose items were never requested (as after a lost final ACK): it stays busy for its
    # 5 s operation timeout, longer than one clear's retries last.
    from scoutgcs.link.messages import Count, RequestList

    fake = fake_autopilot(flavor="px4")
    rally = MissionItem(0, MavFrame.GLOBAL_RELATIVE_ALT, MavCmd.NAV_RALLY_POINT, x=HOME[0],
                        y=HOME[1], z=20.0, mission_type=MissionType.RALLY)  # fmt: skip
    fake.set_stored(MissionType.RALLY, [rally])
    fake.set_stored(MissionType.MISSION, [
        MissionItem(seq, MavFrame.GLOBAL_RELATIVE_ALT_INT, MavCmd.NAV_WAYPOINT,
                    current=int(seq == 0), x=HOME[0], y=HOME[1], z=20.0) for seq in range(2)
    ])  # fmt: skip
    settings = LinkSettings(busy_wait_s=2.5)
    with connect(fake.connect_url, timeout_s=3.0) as conn:
        conn.send(RequestList(MissionType.MISSION))
        deadline_s = conn.now_s() + 2.0
        while conn.now_s() < deadline_s and not isinstance(conn.recv(0.2), Count):
            pass
        assert fake.busy
        warnings: list[str] = []
        clear(conn, MissionType.RALLY, settings=settings, warnings=warnings)
    assert fake.stored(MissionType.RALLY) == []
    assert any("timeout" in w for w in warnings)


@pytest.mark.parametrize(
    ("flavor", "autopilot"), [("ardupilot", Autopilot.ARDUPILOT), ("px4", Autopilot.PX4)]
)
def test_concurrent_uploads_from_five_stations_leave_the_last_verified_mission_on_the_vehicle(
    fake_autopilot: Callable[..., Any], flavor: str, autopilot: Autopilot
) -> None:
    """Five stations upload different missions at once: the vehicle serialises them (PX4 refuses
    a second count as busy), each verify reads back after its own final ACK, so whatever each
    says holds at its moment, and what the vehicle keeps is the mission verified last: never a
    mixture, never a station that verified a mission the vehicle did not hold after it."""
    import threading
    import time

    fake = fake_autopilot(flavor=flavor)
    base = mission_for(autopilot, 30)
    missions = [
        dataclasses.replace(
            base,
            items=tuple(
                dataclasses.replace(it, z=it.z + 10.0 * k) if it.seq > 0 else it
                for it in base.items
            ),
        )
        for k in range(5)
    ]
    start = threading.Barrier(len(missions))
    outcomes: dict[int, tuple[bool, float]] = {}

    def station(k: int) -> None:
        with _connect(fake.connect_url) as conn:
            start.wait()
            try:
                report = upload(conn, missions[k])
                outcomes[k] = (report.lists[0].verified, time.monotonic())
            except TransferFailed:
                outcomes[k] = (False, time.monotonic())

    threads = [threading.Thread(target=station, args=(k,)) for k in range(len(missions))]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=45)
    assert sorted(outcomes) == list(range(len(missions)))  # nobody hung
    verified = [k for k, (ok, _) in outcomes.items() if ok]
    assert verified, outcomes
    held = fake.stored()
    holders = [
        k
        for k in range(len(missions))
        if not readback_differences(missions[k].items, held, autopilot)
    ]
    assert len(holders) == 1  # one whole mission, not a mixture
    last_verified = max(verified, key=lambda k: outcomes[k][1])
    assert holders == [last_verified]
