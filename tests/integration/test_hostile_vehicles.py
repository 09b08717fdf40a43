"""The ground station against misbehaving vehicles (sitl_fakes.hostile), over real sockets.

Every dishonest vehicle must end in a one-line diagnosis and a link or input exit code, never a
false "verified"; every honest one must verify. bench/hostile_vehicles.py runs the catalogue.
"""

from __future__ import annotations

import dataclasses
import json
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from bench.hostile_vehicles import run_scenario, run_scenarios
from scoutgcs.cli import main
from scoutgcs.config import LinkSettings
from scoutgcs.errors import EXIT_BAD_INPUT, EXIT_LINK, EXIT_OK, TransferFailed
from scoutgcs.link.client import Session, upload
from scoutgcs.link.connection import connect
from scoutgcs.mission.formats import write_mission
from scoutgcs.mission.items import MissionItem, MissionType
from sitl_fakes.hostile import HostileVehicle, Scenario, catalogue, sample_mission
from tests.fakes_fixtures import fake_autopilot, raw_gcs

__all__ = ["fake_autopilot", "raw_gcs"]  # fixtures used by name below

pytestmark = pytest.mark.timeout(60)
BY_NAME = {s.name: s for s in catalogue()}

DISHONEST_FAST = [
    "premature-accept",
    "premature-accept-ap",
    "request-beyond-count",
    "other-gcs-requests",
    "other-gcs-count",
    "mission-replaced-after-ack",
    "readback-count-short",
    "altered-hold-time",
    "altered-hold-time-ap",
    "altered-altitude-ap",
    "altered-autocontinue",
    "nack-4",
    "never-acks-stores-less",
]


def test_catalogue_has_at_least_fifty_uniquely_named_scenarios() -> None:
    names = [s.name for s in catalogue()]
    assert len(names) >= 50 and len(set(names)) == len(names)
    assert any(s.honest for s in catalogue()) and any(not s.honest for s in catalogue())


def test_dishonest_vehicles_are_diagnosed_never_verified() -> None:
    rows = run_scenarios(DISHONEST_FAST)
    assert sorted(r["name"] for r in rows) == sorted(DISHONEST_FAST)
    for row in rows:
        assert not row["false_success"] and not row["traceback"], row
        assert row["exit_code"] == EXIT_LINK, row
        assert row["diagnosis"].startswith("scoutgcs: error: "), row


@pytest.mark.parametrize(
    "name", ["honest-px4", "ardupilot-normalises", "gcs-heartbeat-flood", "companion-camera-gimbal",
             "two-autopilots-sysid-given", "duplicating-radio", "invalid-sequence-once",
             "never-acks"],
)  # fmt: skip
def test_honest_vehicles_verify(name: str) -> None:
    row = run_scenario(BY_NAME[name])
    assert row["outcome"] == "verified" and row["exit_code"] == EXIT_OK, row
    assert "vehicle sysid 1 compid 1" in row["diagnosis"]


@pytest.mark.parametrize(
    ("name", "expected"),
    [
        ("altered-hold-time-ap", "seq 2: param1 (hold time) 6.5, sent 2.5"),
        ("altered-autocontinue", "seq 1: autocontinue 0, sent 1"),
        ("readback-count-short", "vehicle holds 5 items, sent 6"),
        ("premature-accept", "ACCEPTED after requesting only 2 of 6 items"),
        ("other-gcs-count", "sysid 254 compid 190 sent the vehicle MISSION_COUNT"),
        ("other-gcs-requests", "the vehicle sent MISSION_REQUEST_INT to sysid 254"),
        ("mission-replaced-after-ack", "reported 3 mission items (MISSION_CURRENT) after"),
    ],
)
def test_each_diagnosis_names_what_the_vehicle_did(name: str, expected: str) -> None:
    assert expected in run_scenario(BY_NAME[name])["diagnosis"]


def test_several_autopilots_are_refused_listing_them() -> None:
    row = run_scenario(BY_NAME["three-autopilots-mixed"])
    assert row["exit_code"] == EXIT_BAD_INPUT
    text = row["diagnosis"]
    for shown in ("sysid 1 compid 1 (PX4, quadrotor)", "sysid 7 compid 1 (ArduPilot, fixed wing)",
                  "sysid 9 compid 1 (ArduPilot, rover)", "use --sysid"):  # fmt: skip
        assert shown in text


def test_an_autopilot_heartbeat_flood_is_refused_not_guessed() -> None:
    row = run_scenario(BY_NAME["autopilot-heartbeat-flood"])
    assert row["exit_code"] == EXIT_BAD_INPUT and "several autopilots" in row["diagnosis"]


def test_timeout_bounds_a_vehicle_answering_one_request_every_0_9_s() -> None:
    slow = dataclasses.replace(BY_NAME["slow-601-items"], timeout_s=2.0)
    row = run_scenario(slow)
    assert row["exit_code"] == EXIT_LINK and row["seconds"] < 3.0, row
    assert "--timeout of 2 s ran out" in row["diagnosis"] and "seq" in row["diagnosis"]


def test_other_signing_key_fails_within_the_timeout_naming_signing() -> None:
    row = run_scenario(dataclasses.replace(BY_NAME["signing-other-key"], timeout_s=1.5))
    assert row["exit_code"] == EXIT_LINK and row["seconds"] < 2.5, row
    assert "signature" in row["diagnosis"]


def test_readback_notes_say_what_ardupilot_normalised(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    scenario = BY_NAME["ardupilot-normalises"]
    plan = tmp_path / "m.plan"
    write_mission(plan, sample_mission(scenario))
    with HostileVehicle(scenario) as vehicle:
        args = ["upload", str(plan), "--connect", vehicle.connect_url, "--mission-type", "mission"]
        code = main([*args, "--json"])
    out, err = capsys.readouterr()
    assert code == EXIT_OK, err
    notes = json.loads(out)["lists"][0]["readback_notes"]
    assert any("hold time" in n and "whole" in n for n in notes), notes
    assert any("does not store NAV_WAYPOINT param2 (acceptance radius)" in n for n in notes)
    assert "note: mission readback: ArduPilot Copter/Rover" in err
    assert json.loads(out)["vehicle"] == {"sysid": 1, "compid": 1}


def _fence(n: int) -> tuple[MissionItem, ...]:
    return tuple(
        MissionItem(seq, 0, 5001, param1=float(n), x=473977420 + 100 * (seq % 2),
                    y=85455940 + 100 * (seq // 2), mission_type=MissionType.FENCE)
        for seq in range(n)
    )  # fmt: skip


def test_busy_px4_after_a_lost_final_ack_gets_that_ack_again_and_the_fence_goes_up() -> None:
    scenario = Scenario(
        "busy-until-ack", "keeps the download open", honest=True, busy_until_ack=True
    )
    mission = dataclasses.replace(sample_mission(scenario), fence=_fence(4))
    with HostileVehicle(scenario) as vehicle, connect(vehicle.connect_url, timeout_s=3.0) as conn:
        report = upload(Session(conn), mission, (MissionType.MISSION, MissionType.FENCE))
        assert all(lst.verified for lst in report.lists)
        assert any("re-sent the final ACK" in w for w in report.lists[1].warnings)
        assert len(vehicle.stored(MissionType.FENCE)) == 4
    assert report.duration_s < 2.0  # no wait for PX4's 5 s timeout


def test_busy_px4_is_retried_after_its_timeout_within_a_stated_budget() -> None:
    settings = LinkSettings(busy_wait_s=0.3)
    scenario = BY_NAME["busy-forever"]
    with HostileVehicle(scenario) as vehicle, connect(vehicle.connect_url, timeout_s=3.0) as conn:
        started_s = time.monotonic()
        with pytest.raises(TransferFailed) as info:
            upload(Session(conn, settings), sample_mission(scenario))
        waited_s = time.monotonic() - started_s
        counts = vehicle.core.received.count("MISSION_COUNT")
    assert "busy with another transfer" in str(info.value)
    assert f"still busy after {settings.busy_retries} retries" in str(info.value)
    assert counts == settings.busy_retries + 1
    assert settings.busy_retries * 0.3 <= waited_s < 2.0


def test_fake_px4_refuses_a_count_while_a_download_waits_for_its_final_ack(
    fake_autopilot: Callable[..., Any], raw_gcs: Callable[..., Any]
) -> None:
    """As PX4's mavlink_mission.cpp: ERROR and "IGN MISSION_COUNT: Busy", until the ACK comes."""
    from pymavlink.dialects.v20 import common as mavlink

    fake = fake_autopilot(flavor="px4")
    fake.set_stored(MissionType.MISSION, sample_mission(BY_NAME["honest-px4"]).items)
    gcs = raw_gcs(fake.address)
    gcs.heartbeat()
    gcs.send(gcs.mav.mission_request_list_encode(1, 1, 0))
    assert gcs.recv("MISSION_COUNT") is not None  # the download is open; we never ACK it
    gcs.send(gcs.mav.mission_count_encode(1, 1, 3, 1))
    ack = gcs.recv("MISSION_ACK")
    assert ack is not None and ack.type == mavlink.MAV_MISSION_ERROR
    assert "WPM: IGN MISSION_COUNT: Busy" in fake.counters.statustexts
    gcs.send(gcs.mav.mission_ack_encode(1, 1, mavlink.MAV_MISSION_ACCEPTED, 0))
    gcs.send(gcs.mav.mission_count_encode(1, 1, 3, 1))
    assert gcs.recv("MISSION_REQUEST_INT", where=lambda m: m.mission_type == 1) is not None


@pytest.mark.parametrize(
    ("flavor", "held"),
    [("ardupilot", "may now hold a partial mission"), ("px4", "keeps its previous mission")],
)
def test_ctrl_c_during_an_upload_says_what_the_vehicle_may_hold(
    tmp_path: Path, flavor: str, held: str
) -> None:
    import os
    import signal
    import subprocess
    import sys

    scenario = Scenario("slow", "one request every 0.2 s", honest=True, flavor=flavor,
                        items=40, request_interval_s=0.2)  # fmt: skip
    plan = tmp_path / "m.plan"
    write_mission(plan, sample_mission(scenario))
    with HostileVehicle(scenario) as vehicle:
        url = vehicle.connect_url
        cmd = [sys.executable, "-c", "from scoutgcs.cli import run; run()", "upload", str(plan),
               "--connect", vehicle.connect_url, "--mission-type", "mission"]  # fmt: skip
        proc = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True, env=dict(os.environ))
        deadline = time.monotonic() + 10.0
        while len(vehicle.core.received) < 6 and time.monotonic() < deadline:
            time.sleep(0.05)  # a few items stored
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=10)
        cancelled = "MISSION_ACK" in vehicle.core.received
    assert proc.returncode == 130, err
    line = err.strip().splitlines()[-1]
    assert line.startswith("scoutgcs: interrupted: after the vehicle stored ")
    assert held in line and f"scoutgcs download --connect {url}" in line
    assert "Traceback" not in err
    assert cancelled  # the vehicle was told to drop the transfer


def test_a_lost_final_ack_is_settled_by_the_readback_not_a_second_upload() -> None:
    scenario = BY_NAME["never-acks"]
    with HostileVehicle(scenario) as vehicle, connect(vehicle.connect_url, timeout_s=3.0) as conn:
        report = upload(Session(conn), sample_mission(scenario))
        counts = vehicle.core.received.count("MISSION_COUNT")
    listed = report.lists[0]
    assert listed.verified and listed.attempts == 1 and counts == 1
    assert any("final ACK never came" in w and "holds the list" in w for w in listed.warnings)


@pytest.mark.parametrize(
    ("name", "code", "expected"),
    [
        ("clear-keeps-rally", EXIT_LINK, "ACCEPTED the clear but still holds 3 rally items"),
        ("clear-command-keeps-rally", EXIT_LINK, "still holds 3 rally items"),
        ("twin-autopilots-one-id", EXIT_BAD_INPUT, "more than one system answers as sysid 1"),
        ("one-vehicle-twice-in-a-fleet", EXIT_BAD_INPUT, "are the same endpoint"),
        ("offset-1e-7-and-9-mm", EXIT_LINK, "latitude 473977421 degE7, sent 473977420"),
        ("offset-1e-7-ap", EXIT_LINK, "latitude 473977461 degE7, sent 473977460"),
        ("altered-autocontinue-ap", EXIT_LINK, "seq 2: autocontinue 0, sent 1"),
        ("float-items-readback", EXIT_LINK, "with the float MISSION_ITEM (seq 0)"),
        ("float-items-download", EXIT_LINK, "with the float MISSION_ITEM (seq 0)"),
        ("fence-requests-in-a-mission-upload", EXIT_LINK, "MISSION_REQUEST_INT seq 0 (type 1)"),
        ("wrong-type-count", EXIT_LINK, "with MISSION_COUNT 4 (type 0), for its mission list"),
    ],
)
def test_what_verified_must_not_hide_is_diagnosed_in_one_line(
    name: str, code: int, expected: str
) -> None:
    row = run_scenario(BY_NAME[name])
    assert row["exit_code"] == code and not row["false_success"], row
    assert expected in row["diagnosis"], row
    assert row["seconds"] < 2.0, row


def test_nine_millimetres_alone_are_not_verified() -> None:
    scenario = dataclasses.replace(BY_NAME["offset-1e-7-and-9-mm"], offset_e7=0)
    row = run_scenario(scenario)
    assert (
        row["exit_code"] == EXIT_LINK and "altitude 30.0090 m, sent 30.0000 m" in row["diagnosis"]
    )


def test_a_terrain_request_off_the_globe_is_left_unanswered_and_the_upload_verifies(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from tests.geotiffs import ridge_terrain, write_tif

    dem = write_tif(tmp_path / "dem.tif", ridge_terrain(size_px=40, pixel_m=10.0).dtm_m, pixel=10.0)
    scenario = BY_NAME["terrain-request-off-the-globe"]
    plan = tmp_path / "m.plan"
    write_mission(plan, sample_mission(scenario))
    with HostileVehicle(scenario) as vehicle:
        argv = ["upload", str(plan), "--connect", vehicle.connect_url, "--mission-type", "mission"]
        code = main([*argv, "--terrain", str(dem), "--json"])
        stored = vehicle.stored()
    out, err = capsys.readouterr()
    assert code == EXIT_OK, err
    assert json.loads(out)["verified"] is True and len(stored) == scenario.items
