"""`scoutgcs demo --task survey|sites|inspect|corridor`: plan, write, upload to a fake fleet,
verify each."""

from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path

import pytest

from scoutgcs.cli import main
from scoutgcs.mission.formats import read_mission
from scoutgcs.mission.items import MavCmd


@pytest.mark.timeout(90)
@pytest.mark.parametrize(
    ("task", "marker"),
    [
        ("survey", MavCmd.DO_SET_CAM_TRIGG_DIST),
        ("sites", MavCmd.IMAGE_START_CAPTURE),
        ("inspect", MavCmd.CONDITION_YAW),
        ("corridor", MavCmd.DO_SET_CAM_TRIGG_DIST),
    ],
)
def test_task_demo_verifies_every_vehicle_and_writes_its_files(
    tmp_path: Path, task: str, marker: MavCmd
) -> None:
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = main(["demo", "--task", task, "--outdir", str(tmp_path), "--json"])
    summary = json.loads(out.getvalue())
    assert code == 0
    assert [v["ok"] for v in summary["vehicles"]] == [True, True]
    for name in (f"{task}-v1.plan", f"{task}-v2.plan", f"{task}.png"):
        assert (tmp_path / name).stat().st_size > 0
    for v in (1, 2):
        items = read_mission(tmp_path / f"{task}-v{v}.plan").items
        assert any(it.command == marker for it in items)
        assert summary["vehicles"][v - 1]["items"] >= len(items)


def test_an_unknown_demo_task_is_a_usage_error(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["demo", "--task", "dance"]) == 2
    assert "--task" in capsys.readouterr().err
