"""MAVSDK's log lines go to Python logging during tests, never straight to the terminal."""

from __future__ import annotations

import logging
import socket

import pytest

pytestmark = [pytest.mark.mavsdk, pytest.mark.timeout(30)]


def test_mavsdk_log_lines_become_log_records_not_terminal_output(
    capfd: pytest.CaptureFixture[str], caplog: pytest.LogCaptureFixture
) -> None:
    from mavsdk import ComponentType, Configuration, Mavsdk

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        port = int(probe.getsockname()[1])
    capfd.readouterr()
    with caplog.at_level(logging.DEBUG, logger="mavsdk"):
        sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.AUTOPILOT))
        sdk.add_any_connection(f"udpin://127.0.0.1:{port}")
        sdk.destroy()
    printed = capfd.readouterr()
    assert "MAVSDK" not in printed.out + printed.err
    assert any(r.name == "mavsdk" and "MAVSDK version" in r.getMessage() for r in caplog.records)
