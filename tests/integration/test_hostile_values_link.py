"""Values no mission file can hold, met on the link: refused before upload, named on download."""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from scoutgcs.cli import main
from scoutgcs.errors import EXIT_BAD_INPUT, EXIT_LINK
from scoutgcs.mission.items import MavCmd, MavFrame, MissionItem, MissionType
from tests.fakes_fixtures import fake_autopilot

__all__ = ["fake_autopilot"]  # fixture used by name below

pytestmark = pytest.mark.timeout(30)


def _plan_with_param(tmp_path: Path, value: object) -> Path:
    item = {"type": "SimpleItem", "autoContinue": True, "command": 178, "doJumpId": 1,
            "frame": 2, "params": [1, 5, -1, 0, 0, 0, 0]}  # fmt: skip
    item["params"][1] = value  # type: ignore[index]
    plan = {"fileType": "Plan", "version": 1, "groundStation": "test",
            "mission": {"version": 2, "firmwareType": 12, "vehicleType": 2,
                        "cruiseSpeed": 15, "hoverSpeed": 5,
                        "plannedHomePosition": [47.39, 8.54, 488.0], "items": [item]},
            "geoFence": {"version": 2, "polygons": [], "circles": []},
            "rallyPoints": {"version": 2, "points": []}}  # fmt: skip
    path = tmp_path / "bad.plan"
    path.write_text(json.dumps(plan).replace('"HUGE"', "1e39"))
    return path


def test_upload_of_a_param_beyond_float32_fails_before_any_transfer(
    fake_autopilot: Callable[..., Any], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    fake = fake_autopilot(flavor="px4")
    path = _plan_with_param(tmp_path, "HUGE")
    code = main(["upload", str(path), "--connect", fake.connect_url])
    err = capsys.readouterr().err
    assert code == EXIT_BAD_INPUT
    assert err.count("\n") == 1 and "param2 1e+39 does not fit a float32" in err
    assert str(path) in err and "item 0" in err
    assert fake.counters.received["MISSION_COUNT"] == 0
    assert fake.stored() == []


def test_download_of_an_infinite_value_names_the_vehicle_and_writes_nothing(
    fake_autopilot: Callable[..., Any], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    fake = fake_autopilot(flavor="px4")
    speed = MissionItem(0, MavFrame.MISSION, MavCmd.DO_CHANGE_SPEED, current=1,
                        param1=1.0, param2=math.inf)  # fmt: skip
    fake.set_stored(MissionType.MISSION, [speed])
    out = tmp_path / "got.plan"
    code = main(["download", "--connect", fake.connect_url, "-o", str(out)])
    err = capsys.readouterr().err
    assert code == EXIT_LINK
    assert err.count("\n") == 1
    assert f"the vehicle at {fake.connect_url} sent mission item 0: param2 is inf" in err
    assert not out.exists() and list(tmp_path.iterdir()) == []
