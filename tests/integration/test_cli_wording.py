"""Link command messages read correctly: counts as QGroundControl shows them, real words, units."""

from __future__ import annotations

import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from scoutgcs.cli import main
from scoutgcs.errors import EXIT_OK
from scoutgcs.mission.formats import write_mission
from tests.fakes_fixtures import fake_autopilot
from tests.integration.test_cli_link import ardupilot_mission, px4_mission

__all__ = ["fake_autopilot"]  # fixture used by name below

pytestmark = pytest.mark.timeout(30)


def test_ardupilot_upload_counts_the_mission_items_and_names_the_home_apart(
    fake_autopilot: Callable[..., Any], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    fake = fake_autopilot(flavor="ardupilot")
    path = tmp_path / "one.plan"
    write_mission(path, ardupilot_mission(1))
    assert main(["upload", str(path), "--connect", fake.connect_url]) == EXIT_OK
    line = capsys.readouterr().err.strip().splitlines()[-1]
    assert line.startswith("uploaded 1 mission item (+ the home at seq 0: 2 on the vehicle)"), line
    assert not re.search(r"\b0\.00 s\b", line)
    vehicle = r" \(vehicle sysid 1 compid 1, ArduPilot\)"
    assert re.search(rf" in (under 1 ms|\d+ ms|\d+\.\d s){vehicle}: verified$", line), line


def test_px4_upload_and_download_count_every_item(
    fake_autopilot: Callable[..., Any], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    fake = fake_autopilot(flavor="px4")
    path = tmp_path / "three.plan"
    write_mission(path, px4_mission(3))
    assert main(["upload", str(path), "--connect", fake.connect_url]) == EXIT_OK
    assert capsys.readouterr().err.strip().startswith("uploaded 3 mission items")
    back = tmp_path / "back.plan"
    assert main(["download", "--connect", fake.connect_url, "-o", str(back)]) == EXIT_OK
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1] == (
        f"downloaded 3 mission items (no fence or rally on the vehicle) to {back}"
        " (vehicle sysid 1 compid 1, PX4)"
    )
    assert "home: the vehicle's HOME_POSITION" in err[0]  # PX4 has no home item


@pytest.mark.parametrize(
    ("mission_type", "said"),
    [("all", "mission, fence and rally lists"), ("fence", "fence list")],
)
def test_clear_names_the_lists_it_cleared_in_words(
    fake_autopilot: Callable[..., Any],
    capsys: pytest.CaptureFixture[str],
    mission_type: str,
    said: str,
) -> None:
    fake = fake_autopilot(flavor="px4")
    assert main(["clear", "--connect", fake.connect_url, "--mission-type", mission_type]) == 0
    said_of = f"cleared the vehicle's {said} (vehicle sysid 1 compid 1, PX4)"
    assert capsys.readouterr().err.strip() == said_of
