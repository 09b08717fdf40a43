"""The fake autopilot says what happens (on stderr from the CLI; quiet in-process unless asked)."""

from __future__ import annotations

import logging
import socket
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from pymavlink.dialects.v20 import common as mavlink

from scoutgcs.cli import main
from scoutgcs.errors import TransferFailed
from scoutgcs.link.client import download, upload
from scoutgcs.link.connection import connect
from scoutgcs.link.flight import start_mission, watch_mission
from scoutgcs.mission.formats import write_mission
from tests.fakes_fixtures import fake_autopilot
from tests.integration.test_flight_fake import HOME_DEG, _short_flight

__all__ = ["fake_autopilot"]  # fixture used by name below

pytestmark = pytest.mark.timeout(60)
FAKE_LOGGER = "sitl_fakes.autopilot"


def _messages(caplog: pytest.LogCaptureFixture) -> list[str]:
    return [r.getMessage() for r in caplog.records if r.name == FAKE_LOGGER]


def test_the_fake_logs_the_connection_the_transfers_and_the_flight(
    fake_autopilot: Callable[..., Any], caplog: pytest.LogCaptureFixture
) -> None:
    caplog.set_level(logging.INFO, logger=FAKE_LOGGER)
    fake = fake_autopilot(flavor="ardupilot", home=HOME_DEG, speedup=30.0)
    mission = _short_flight()
    with connect(fake.connect_url, timeout_s=5.0) as conn:
        upload(conn, mission)
        assert fake.pilot_arm()
        start_mission(conn)
        watch_mission(conn, mission.items, timeout_s=30.0)
    assert fake.flight_finished.wait(5.0)
    said = _messages(caplog)
    assert any(m.startswith("ground station connected from 127.0.0.1:") for m in said)
    assert "upload of 5 mission items started" in said
    assert "upload complete: stored 5 mission items" in said
    assert "download of the mission list: 5 items" in said  # the verify readback
    assert "armed in STABILIZE" in said  # the pilot's switch
    assert "disarmed in AUTO" not in said[: said.index("armed in STABILIZE")]
    assert "mission started at item 1 of 4: taking off" in said
    assert said.index("armed in STABILIZE") < said.index(
        "mission started at item 1 of 4: taking off"
    )
    assert [m for m in said if m.startswith("reached item")][-1] == "reached item 4 of 4"
    assert "mission finished: landed" in said
    # A sensible rate: one line per event, not per message (heartbeats, positions, items).
    assert len(said) < 20


def test_the_fake_logs_the_faults_it_injects(
    fake_autopilot: Callable[..., Any], caplog: pytest.LogCaptureFixture
) -> None:
    caplog.set_level(logging.INFO, logger=FAKE_LOGGER)
    fake = fake_autopilot(
        flavor="ardupilot", reject_with=mavlink.MAV_MISSION_INVALID_PARAM1, reject_at_seq=1
    )
    mission = _short_flight()
    with connect(fake.connect_url, timeout_s=5.0) as conn, pytest.raises(TransferFailed):
        upload(conn, mission)
    said = _messages(caplog)
    assert "fault injected: refusing item 1 with MAV_MISSION_INVALID_PARAM1" in said
    assert "upload of the mission list refused: MAV_MISSION_INVALID_PARAM1" in said


def test_the_fake_sums_up_the_packets_its_lossy_radio_dropped(
    fake_autopilot: Callable[..., Any], caplog: pytest.LogCaptureFixture
) -> None:
    caplog.set_level(logging.INFO, logger=FAKE_LOGGER)
    fake = fake_autopilot(flavor="ardupilot", loss_in=0.3, loss_out=0.3, seed=2)
    with connect(fake.connect_url, timeout_s=5.0) as conn:
        upload(conn, _short_flight())
    fake.stop()  # the summary is due every few seconds: take the last one now
    fake.log_fault_summary()
    inbound, outbound = fake.inbound_stats, fake.outbound_stats
    assert inbound.dropped + outbound.dropped > 0
    summaries = [m for m in _messages(caplog) if m.startswith("radio faults so far")]
    assert summaries[-1] == (
        f"radio faults so far: dropped {inbound.dropped} of {inbound.pushed} packets to the "
        f"vehicle, {outbound.dropped} of {outbound.pushed} from it"
    )
    assert len(summaries) == len(set(summaries))  # said again only when it changed


def test_in_process_the_fake_is_quiet_unless_asked(
    fake_autopilot: Callable[..., Any], capfd: pytest.CaptureFixture[str]
) -> None:
    fake = fake_autopilot(flavor="px4")
    with connect(fake.connect_url, timeout_s=5.0) as conn:
        download(conn)
    captured = capfd.readouterr()
    assert captured.err == "" and captured.out == ""


def test_the_cli_fake_autopilot_shows_activity_on_stderr(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    argv = ["fake-autopilot", "--listen", f"udpin:127.0.0.1:{port}", "--duration", "3"]
    fake = threading.Thread(target=main, args=(argv,))
    fake.start()
    plan = tmp_path / "m.plan"
    write_mission(plan, _short_flight())
    try:
        assert main(["upload", str(plan), "--connect", f"udpout:127.0.0.1:{port}"]) == 0
    finally:
        fake.join(10)
    err = capsys.readouterr().err
    assert "fake-autopilot: " in err and "ground station connected" in err
    assert "upload complete: stored 5 mission items" in err
    assert not logging.getLogger(FAKE_LOGGER).handlers  # the CLI took its handler away again
