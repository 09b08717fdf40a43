"""Fleet upload: several missions to several fake vehicles at once, each verified on its own."""

from __future__ import annotations

import contextlib
import dataclasses
import io
import json
from pathlib import Path

import pytest

from scoutgcs.cli import main
from scoutgcs.mission.formats import write_mission
from scoutgcs.mission.items import MissionType
from sitl_fakes.fleet import FakeFleet
from tests.strategies import scout_mission


def _files(tmp_path: Path, n: int) -> tuple[list[str], list[object]]:
    files, missions = [], []
    for k in range(n):
        mission = scout_mission(with_fence=k % 2 == 0)
        path = tmp_path / f"m{k + 1}.plan"
        write_mission(path, mission)  # type: ignore[arg-type]
        files.append(str(path))
        missions.append(mission)
    return files, missions


def _run(argv: list[str]) -> tuple[int, dict[str, object]]:
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = main(argv)
    return code, (json.loads(out.getvalue()) if out.getvalue() else {})


@pytest.mark.timeout(60)
def test_three_vehicles_through_loss_each_store_their_own_mission(tmp_path: Path) -> None:
    files, missions = _files(tmp_path, 3)
    with FakeFleet.on_consecutive_ports("udpin:127.0.0.1:0", 3, loss_in=0.1, loss_out=0.1) as fleet:
        urls = fleet.urls()
        code, summary = _run(
            ["upload", *files, *[a for u in urls for a in ("--connect", u)], "--json"]
        )
        assert code == 0 and summary["ok"] is True
        for fake, mission in zip(fleet.fakes, missions, strict=True):
            stored = fake.stored(MissionType.MISSION)
            assert stored[1:] == list(mission.items[1:])  # type: ignore[attr-defined]
            # ArduPilot keeps fence items without the autocontinue flag (it does not apply to them).
            fence = [dataclasses.replace(i, autocontinue=0) for i in mission.fence]  # type: ignore[attr-defined]
            assert fake.stored(MissionType.FENCE) == fence
        assert [f.settings.sysid for f in fleet.fakes] == [1, 2, 3]
        assert all(fake.counters.received["MISSION_ITEM_INT"] > 0 for fake in fleet.fakes)


@pytest.mark.timeout(60)
def test_a_silent_vehicle_fails_alone_and_is_named(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    files, missions = _files(tmp_path, 2)
    with FakeFleet.on_consecutive_ports("udpin:127.0.0.1:0", 1) as fleet:
        urls = [fleet.urls()[0], "udpout:127.0.0.1:9"]
        argv = ["upload", *files, "--connect", urls[0], "--connect", urls[1], "--timeout", "0.5"]
        code = main(argv)
        err = capsys.readouterr().err
        assert code == 5
        assert "vehicle 1 (" in err and ": verified" in err
        assert "vehicle 2 (" in err and "FAILED" in err and "vehicle 2" in err.splitlines()[-1]
        assert fleet.fakes[0].stored(MissionType.MISSION)[1:] == list(missions[0].items[1:])  # type: ignore[attr-defined]


@pytest.mark.timeout(60)
def test_fleet_file_pairs_files_with_vehicles_relative_to_it(tmp_path: Path) -> None:
    files, missions = _files(tmp_path, 2)
    with FakeFleet.on_consecutive_ports("udpin:127.0.0.1:0", 2) as fleet:
        toml = "".join(
            f'[[vehicle]]\nfile = "{Path(f).name}"\nconnect = "{u}"\n\n'
            for f, u in zip(files, fleet.urls(), strict=True)
        )
        (tmp_path / "fleet.toml").write_text(toml)
        code, summary = _run(["upload", "--fleet", str(tmp_path / "fleet.toml"), "--json"])
        assert code == 0
        assert [v["ok"] for v in summary["vehicles"]] == [True, True]  # type: ignore[index]
        for fake, mission in zip(fleet.fakes, missions, strict=True):
            assert fake.stored(MissionType.MISSION)[1:] == list(mission.items[1:])  # type: ignore[attr-defined]


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["upload", "a.plan", "b.plan", "--connect", "udpout:127.0.0.1:9"], "2 files and 1"),
        (["upload", "a.plan", "b.xyz", "--connect", "u1", "--connect", "u2"], "b.xyz"),
    ],
)
def test_mismatched_fleet_arguments_exit_3_before_any_link(
    argv: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(argv) == 3
    assert message in capsys.readouterr().err


def test_fake_autopilot_serves_several_vehicles_on_consecutive_ports(
    capsys: pytest.CaptureFixture[str],
) -> None:
    code = main(
        ["fake-autopilot", "--listen", "udpin:127.0.0.1:0", "--vehicles", "3", "--duration", "0.2"]
    )
    err = capsys.readouterr().err
    assert code == 0
    assert [f"vehicle {k}: sysid {k}" in err for k in (1, 2, 3)] == [True] * 3
