"""Shared test setup: Hypothesis profiles (``ci`` is derandomised so CI runs are repeatable)."""

from __future__ import annotations

import os
import sys

import pytest
from hypothesis import HealthCheck, settings

settings.register_profile(
    "dev", max_examples=50, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
settings.register_profile(
    "ci",
    max_examples=80,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.load_profile("ci" if os.environ.get("CI") else "dev")


def quiet_mavsdk() -> None:
    """Route MAVSDK's C++ log lines into the ``mavsdk`` Python logger instead of the terminal.

    MAVSDK prints every info and debug line straight to the process's stdout; in a test run those
    leak past pytest's capture whenever they come from a thread after a test ends. As log records
    they are kept with the test that caused them and shown only when it fails.
    """
    import logging

    from mavsdk import LogLevel, log_subscribe

    logger = logging.getLogger("mavsdk")
    levels = {
        LogLevel.DEBUG: logging.DEBUG,
        LogLevel.INFO: logging.INFO,
        LogLevel.WARN: logging.WARNING,
        LogLevel.ERROR: logging.ERROR,
    }

    def forward(level: LogLevel, message: str, file: str | None, line: int) -> bool:
        where = f" ({file}:{line})" if file else ""
        logger.log(levels.get(level, logging.INFO), "%s%s", message, where)
        return True  # the default printer stays quiet

    log_subscribe(forward)


@pytest.fixture(scope="session", autouse=True)
def _mavsdk_logs_to_logging() -> None:
    """The MAVSDK test modules import mavsdk at collection; only then is there anything to quiet."""
    if "mavsdk" in sys.modules:
        quiet_mavsdk()
