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


def _hostile_plan(tmp_path: Path, name: str) -> str:
    from sitl_fakes.hostile import Scenario, sample_mission

    path = tmp_path / f"{name}.plan"
    write_mission(path, sample_mission(Scenario(name, "a PX4", honest=True)))
    return str(path)


@pytest.mark.timeout(10)
def test_upload_refuses_same_vehicle_twice_spelled_two_ways(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from sitl_fakes.hostile import HostileVehicle, Scenario

    plan = _hostile_plan(tmp_path, "m")
    with HostileVehicle(Scenario("px4", "a PX4", honest=True)) as vehicle:
        url = vehicle.connect_url
        again = url.replace("127.0.0.1", "localhost")
        code = main(["upload", plan, plan, "--connect", url, "--connect", again])
        counts = vehicle.core.received.count("MISSION_COUNT")
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 3 and counts == 0
    assert len(err) == 1 and "are the same endpoint" in err[0] and again in err[0]


@pytest.mark.timeout(10)
def test_upload_refuses_one_vehicle_reached_at_two_addresses_by_its_uid(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Two ports, one hardware uid (AUTOPILOT_VERSION): one vehicle, whatever the links say."""
    from sitl_fakes.hostile import HostileVehicle, Scenario

    plan = _hostile_plan(tmp_path, "m")
    scenario = Scenario("uid", "a PX4 with a uid", honest=True, uid=0xABCDEF)
    with HostileVehicle(scenario) as a, HostileVehicle(scenario) as b:
        code = main(["upload", plan, plan, "--connect", a.connect_url, "--connect", b.connect_url])
        counts = a.core.received.count("MISSION_COUNT") + b.core.received.count("MISSION_COUNT")
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 3 and counts == 0
    assert (
        len(err) == 1 and "are one vehicle (both report AUTOPILOT_VERSION uid 0xabcdef)" in err[0]
    )


@pytest.mark.timeout(10)
def test_a_dead_member_fails_alone_within_the_heartbeat_wait_with_progress_lines(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from sitl_fakes.hostile import HostileVehicle, Scenario

    plan = _hostile_plan(tmp_path, "m")
    with HostileVehicle(Scenario("px4", "a PX4", honest=True)) as vehicle:
        dead = "udpout:127.0.0.1:9"
        argv = ["upload", plan, plan, "--connect", vehicle.connect_url, "--connect", dead]
        code = main([*argv, "--timeout", "1.6"])
        stored = len(vehicle.stored())
    err = capsys.readouterr().err
    assert code == 5 and stored == 6
    assert f"vehicle 2 ({dead}): waiting for a heartbeat (1 of 1.6 s)" in err
    assert "vehicle 1 (" in err and ": verified" in err
    assert "no vehicle heartbeat within 1.6 s" in err


def test_a_fleet_too_large_is_refused_in_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from scoutgcs.config import FLEET_MAX_VEHICLES

    n = FLEET_MAX_VEHICLES + 1
    toml = "".join(
        f'[[vehicle]]\nfile = "m.plan"\nconnect = "udpout:127.0.0.1:{20000 + k}"\n\n'
        for k in range(n)
    )
    (tmp_path / "fleet.toml").write_text(toml)
    _hostile_plan(tmp_path, "m")
    assert main(["upload", "--fleet", str(tmp_path / "fleet.toml")]) == 3
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [
        f"scoutgcs: error: fleet: {n} vehicles, at most {FLEET_MAX_VEHICLES} per upload; "
        "split the fleet into several uploads"
    ]
