"""`scoutgcs demo` does the whole job: plans, files, upload through a lossy radio, flight."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from scoutgcs.cli import main
from scoutgcs.mission.formats import read_mission
from scoutgcs.mission.items import MavCmd


@pytest.mark.timeout(120)
def test_demo_plans_writes_uploads_and_flies(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    outdir = tmp_path / "demo"
    assert main(["demo", "--outdir", str(outdir), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["ok"] is True
    for name in ("city.json", "city.plan", "city.waypoints", "city.geojson", "city.png"):
        assert (outdir / name).stat().st_size > 0, name
    assert summary["plans"]["default"]["result"] == "reached"
    assert summary["plans"]["seed"]["result"] in {"reached", "stuck", "collided"}
    mission = read_mission(outdir / "city.plan")
    assert mission.items[-1].command == MavCmd.NAV_LAND
    lists = {lst["mission_type"]: lst for lst in summary["upload"]["lists"]}
    assert lists["mission"]["verified"] and lists["mission"]["items"] == len(mission.items)
    assert lists["fence"]["items"] == len(mission.fence) > 0
    assert summary["radio"]["up_dropped"] + summary["radio"]["down_dropped"] > 0
    flight = summary["flight"]
    assert flight["finished"] and flight["last_item"] == len(mission.items) - 1
    assert flight["vehicle_state"] == "landed"


def test_demo_refuses_an_impossible_loss_rate(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["demo", "--outdir", str(tmp_path / "d"), "--loss", "1.5"]) == 3
    assert "--loss 1.5: expected a probability" in capsys.readouterr().err
    assert not (tmp_path / "d").exists()
