"""What the link says is what the vehicle did: peers that close, fail or lie, over real sockets."""

from __future__ import annotations

import json
import socket
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

from scoutgcs.cli import main
from scoutgcs.errors import EXIT_LINK
from scoutgcs.mission.formats import write_mission
from scoutgcs.mission.items import MissionType
from sitl_fakes.hostile import Scenario, sample_mission
from tests.fakes_fixtures import fake_autopilot, raw_gcs

__all__ = ["fake_autopilot", "raw_gcs"]  # fixtures used by name below

pytestmark = pytest.mark.timeout(10)


@pytest.fixture
def accept_and_close() -> Iterator[int]:
    """A TCP server that accepts every client and closes at once; yields its port."""
    server = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    server.bind(("127.0.0.1", 0))
    server.listen()
    server.settimeout(0.1)
    stop = threading.Event()

    def serve() -> None:
        while not stop.is_set():
            try:
                client, _ = server.accept()
            except OSError:
                continue
            client.close()

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    yield server.getsockname()[1]
    stop.set()
    thread.join()
    server.close()


def _plan(tmp_path: Path) -> str:
    path = tmp_path / "m.plan"
    write_mission(path, sample_mission(Scenario("px4", "a PX4", honest=True)))
    return str(path)


def test_a_tcp_peer_that_closes_gives_one_json_error_and_no_library_output(
    tmp_path: Path, accept_and_close: int, capsys: pytest.CaptureFixture[str]
) -> None:
    started_s = time.monotonic()
    url = f"tcp:127.0.0.1:{accept_and_close}"
    code = main(["upload", _plan(tmp_path), "--connect", url, "--json", "--timeout", "3"])
    out, err = capsys.readouterr()
    assert code == EXIT_LINK and time.monotonic() - started_s < 3.0
    lines = out.splitlines()
    assert len(lines) == 1, out[:500]
    error = json.loads(lines[0])
    assert error["ok"] is False and error["exit_code"] == EXIT_LINK
    assert error["status"] == "link_failed" and "closed the connection" in error["error"]
    assert err.strip().splitlines()[-1] == f"scoutgcs: error: {error['error']}"


def test_upload_json_on_a_silent_link_prints_the_error_object(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as nobody:
        nobody.bind(("127.0.0.1", 0))
        url = f"udpout:127.0.0.1:{nobody.getsockname()[1]}"
        code = main(["upload", _plan(tmp_path), "--connect", url, "--json", "--timeout", "1"])
    out, _ = capsys.readouterr()
    error = json.loads(out)
    assert code == EXIT_LINK and error == {
        "ok": False,
        "status": "link_failed",
        "exit_code": EXIT_LINK,
        "error": error["error"],
    }
    assert "no vehicle heartbeat" in error["error"]


def test_a_download_another_station_never_acked_is_named_as_the_reason_px4_is_busy(
    fake_autopilot: Callable[..., Any], raw_gcs: Callable[..., Any]
) -> None:
    """MAVProxy's download ends without the final ACK; PX4 stays busy (protocol.md A3)."""
    from scoutgcs.config import LinkSettings
    from scoutgcs.errors import TransferFailed
    from scoutgcs.link.client import Session, upload
    from scoutgcs.link.connection import connect

    fake = fake_autopilot(flavor="px4")
    mission = sample_mission(Scenario("px4", "a PX4", honest=True))
    fake.set_stored(MissionType.MISSION, mission.items)
    other = raw_gcs(fake.address, sysid=254)
    other.heartbeat()
    other.send(other.mav.mission_request_list_encode(1, 1, 0))
    for seq in range(len(mission.items)):  # every item, then no ACK, as MAVProxy does
        assert other.recv("MISSION_COUNT" if seq == 0 else "MISSION_ITEM_INT") is not None
        other.send(other.mav.mission_request_int_encode(1, 1, seq, 0))
    assert other.recv("MISSION_ITEM_INT") is not None
    with connect(fake.connect_url, timeout_s=3.0) as conn, pytest.raises(TransferFailed) as info:
        upload(Session(conn, LinkSettings(busy_retries=0)), mission)
    text = str(info.value)
    assert "busy with another transfer" in text and "never ACKs a download" in text
    assert "then upload again" in text


@pytest.mark.timeout(30)
def test_a_second_home_left_by_mavsdks_waypoints_import_is_named_on_download(
    fake_autopilot: Callable[..., Any], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    mavsdk = pytest.importorskip("mavsdk")
    mission_raw = pytest.importorskip("mavsdk.plugins.mission_raw.mission_raw")
    fake = fake_autopilot(flavor="ardupilot")
    text = (
        "QGC WPL 110\n"
        "0\t1\t0\t16\t0\t0\t0\t0\t47.3977420\t8.5455940\t488.000000\t1\n"
        "1\t0\t3\t22\t0\t0\t0\t0\t0\t0\t20.000000\t1\n"
        "2\t0\t3\t16\t0\t0\t0\t0\t47.3987420\t8.5465940\t30.000000\t1\n"
    )
    config = mavsdk.Configuration.create_with_component_type(mavsdk.ComponentType.GROUND_STATION)
    gcs = mavsdk.Mavsdk(config)
    try:
        assert int(gcs.add_any_connection(f"udpout://127.0.0.1:{fake.port}")) == 0
        system = gcs.first_autopilot(5.0)
        assert system is not None
        raw = mission_raw.MissionRaw(system)
        raw.upload_mission(raw.import_mission_planner_mission_from_string(text).mission_items)
    finally:
        gcs.destroy()
    out = tmp_path / "got.waypoints"
    code = main(["download", "--connect", fake.connect_url, "-o", str(out), "--json"])
    stdout, err = capsys.readouterr()
    assert code == 0, err
    assert any("a second copy of the home" in n for n in json.loads(stdout)["notes"])
    assert "mission seq 1 is a waypoint at ground level" in err


def test_the_px4_summary_counts_no_home_for_a_file_written_for_ardupilot(
    fake_autopilot: Callable[..., Any], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    fake = fake_autopilot(flavor="px4")
    plan = tmp_path / "ap.plan"
    write_mission(plan, sample_mission(Scenario("ap", "an ArduPilot file", flavor="ardupilot")))
    argv = ["upload", str(plan), "--connect", fake.connect_url, "--mission-type", "mission"]
    assert main(argv) == 0
    held = len(fake.stored(MissionType.MISSION))
    last = capsys.readouterr().err.strip().splitlines()[-1]
    assert last.startswith(f"uploaded {held} mission items in ") and "home" not in last, last
