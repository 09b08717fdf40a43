"""What the link says is what the vehicle did: peers that close, fail or lie, over real sockets."""

from __future__ import annotations

import json
import socket
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from scoutgcs.cli import main
from scoutgcs.errors import EXIT_LINK
from scoutgcs.mission.formats import write_mission
from sitl_fakes.hostile import Scenario, sample_mission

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
    assert "closed the connection" in error["error"]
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
        "exit_code": EXIT_LINK,
        "error": error["error"],
    }
    assert "no vehicle heartbeat" in error["error"]
