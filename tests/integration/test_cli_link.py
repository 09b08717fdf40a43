"""``scoutgcs upload | download | clear`` in-process against the fake autopilot."""

from __future__ import annotations

import dataclasses
import json
import socket
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from scoutgcs.cli import main
from scoutgcs.errors import EXIT_BAD_INPUT, EXIT_LINK, EXIT_OK
from scoutgcs.link.readback import readback_differences
from scoutgcs.mission.formats import read_mission, write_mission
from scoutgcs.mission.items import Autopilot, MavCmd, MavFrame, Mission, MissionItem, MissionType
from tests.fakes_fixtures import fake_autopilot

__all__ = ["fake_autopilot"]  # fixture used by name below

pytestmark = pytest.mark.timeout(30)
HOME_E7 = (473977420, 85455940)
HOME_ALT_AMSL_M = 488.0


def px4_mission(n: int) -> Mission:
    items = tuple(
        MissionItem(seq, MavFrame.GLOBAL_RELATIVE_ALT, MavCmd.NAV_WAYPOINT,
                    current=int(seq == 0), x=HOME_E7[0] + 50 * seq, y=HOME_E7[1] + 20 * seq,
                    z=25.0 + seq)
        for seq in range(n)
    )  # fmt: skip
    return Mission(
        items=items,
        home_lat_deg=HOME_E7[0] / 1e7,
        home_lon_deg=HOME_E7[1] / 1e7,
        home_alt_amsl_m=HOME_ALT_AMSL_M,
        autopilot=Autopilot.PX4,
    )


def test_upload_json_summary_and_vehicle_holds_the_file(
    fake_autopilot: Callable[..., Any], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    fake = fake_autopilot(flavor="px4")
    path = tmp_path / "m.plan"
    write_mission(path, px4_mission(9))
    code = main(["upload", str(path), "--connect", fake.connect_url, "--json"])
    out, err = capsys.readouterr()
    assert code == EXIT_OK, err
    summary = json.loads(out)
    assert summary["ok"] and summary["verified"] and summary["items"] == 9
    assert summary["lists"][0]["attempts"] == 1
    mission = read_mission(path)
    assert readback_differences(mission.items, fake.stored(), Autopilot.PX4) == []
    assert "verified" in err


def test_download_writes_the_vehicle_mission_to_a_file(
    fake_autopilot: Callable[..., Any], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    fake = fake_autopilot(flavor="px4")
    mission = px4_mission(6)
    fake.set_stored(MissionType.MISSION, mission.items)
    out_path = tmp_path / "down.plan"
    code = main(["download", "--connect", fake.connect_url, "-o", str(out_path), "--json"])
    out, err = capsys.readouterr()
    assert code == EXIT_OK, err
    assert json.loads(out)["mission"] == 6
    got = read_mission(out_path)
    assert readback_differences(mission.items, got.items, Autopilot.PX4) == []


def test_clear_empties_the_vehicle_list(
    fake_autopilot: Callable[..., Any], capsys: pytest.CaptureFixture[str]
) -> None:
    fake = fake_autopilot(flavor="px4")
    fake.set_stored(MissionType.MISSION, px4_mission(4).items)
    assert main(["clear", "--connect", fake.connect_url]) == EXIT_OK
    assert fake.stored() == []
    assert "cleared" in capsys.readouterr().err


def _one_line_error(err: str) -> str:
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1, err
    return lines[0]


def test_bad_url_exits_3_with_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "m.plan"
    write_mission(path, px4_mission(2))
    assert main(["upload", str(path), "--connect", "carrier-pigeon:1"]) == EXIT_BAD_INPUT
    assert "unknown scheme" in _one_line_error(capsys.readouterr().err)


def test_port_in_use_exits_5_with_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as busy:
        busy.bind(("127.0.0.1", 0))
        port = busy.getsockname()[1]
        code = main(["clear", "--connect", f"udpin:127.0.0.1:{port}", "--timeout", "1"])
    assert code == EXIT_LINK
    assert "already in use" in _one_line_error(capsys.readouterr().err)


def test_silent_vehicle_exits_5_within_the_timeout(capsys: pytest.CaptureFixture[str]) -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as silent:
        silent.bind(("127.0.0.1", 0))
        port = silent.getsockname()[1]
        code = main(["clear", "--connect", f"udpout:127.0.0.1:{port}", "--timeout", "0.5"])
    assert code == EXIT_LINK
    assert "no vehicle heartbeat within 0.5 s" in _one_line_error(capsys.readouterr().err)


def test_bad_signing_key_exits_3(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["clear", "--connect", "udpout:127.0.0.1:9", "--signing-key", "xyz"])
    assert code == EXIT_BAD_INPUT
    assert "signing key" in _one_line_error(capsys.readouterr().err)


def test_upload_vehicle_nack_exits_5_naming_it(
    fake_autopilot: Callable[..., Any], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    fake = fake_autopilot(flavor="px4", reject_with=4, reject_at_seq=0)
    path = tmp_path / "m.plan"
    write_mission(path, px4_mission(3))
    assert main(["upload", str(path), "--connect", fake.connect_url]) == EXIT_LINK
    assert "MAV_MISSION_NO_SPACE" in _one_line_error(capsys.readouterr().err)


def test_upload_no_verify_says_so_in_the_summary(
    fake_autopilot: Callable[..., Any], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    fake = fake_autopilot(flavor="px4")
    path = tmp_path / "m.plan"
    write_mission(path, px4_mission(4))
    code = main(["upload", str(path), "--connect", fake.connect_url, "--no-verify", "--json"])
    out, err = capsys.readouterr()
    assert code == EXIT_OK, err
    assert json.loads(out)["verified"] is False
    assert "not verified" in err
    assert len(fake.stored()) == 4


def ardupilot_mission(n: int) -> Mission:
    """Home placeholder at seq 0, then ``n`` waypoints (what ``plan`` writes for ArduPilot)."""
    home = MissionItem(0, MavFrame.GLOBAL, MavCmd.NAV_WAYPOINT, current=1, x=HOME_E7[0],
                       y=HOME_E7[1], z=HOME_ALT_AMSL_M)  # fmt: skip
    rest = tuple(dataclasses.replace(item, seq=item.seq + 1) for item in px4_mission(n).items)
    return dataclasses.replace(
        px4_mission(0), items=(home, *(dataclasses.replace(i, current=0) for i in rest)),
        autopilot=Autopilot.ARDUPILOT,
    )  # fmt: skip


@pytest.mark.parametrize("suffix", [".waypoints", ".geojson", ".plan"])
def test_download_from_ardupilot_then_upload_round_trips(
    fake_autopilot: Callable[..., Any],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    suffix: str,
) -> None:
    # The vehicle marks no item current on download; the file must still be uploadable.
    fake = fake_autopilot(flavor="ardupilot")
    sent = ardupilot_mission(4)
    path = tmp_path / "sent.plan"
    write_mission(path, sent)
    assert main(["upload", str(path), "--connect", fake.connect_url]) == EXIT_OK
    back = tmp_path / f"back{suffix}"
    assert main(["download", "--connect", fake.connect_url, "-o", str(back)]) == EXIT_OK
    code = main(["upload", str(back), "--connect", fake.connect_url])
    err = capsys.readouterr().err
    assert code == EXIT_OK, err
    assert readback_differences(sent.items, fake.stored(), Autopilot.ARDUPILOT) == []


def test_px4_waypoints_file_is_read_for_the_px4_vehicle(
    fake_autopilot: Callable[..., Any], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    fake = fake_autopilot(flavor="px4")
    sent = px4_mission(5)
    path = tmp_path / "px4.waypoints"
    write_mission(path, sent)
    code = main(["upload", str(path), "--connect", fake.connect_url])
    assert code == EXIT_OK, capsys.readouterr().err
    assert readback_differences(sent.items, fake.stored(), Autopilot.PX4) == []


def test_a_px4_mission_for_an_ardupilot_vehicle_is_retargeted_and_the_changes_named(
    fake_autopilot: Callable[..., Any], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    fake = fake_autopilot(flavor="ardupilot")
    path = tmp_path / "px4.waypoints"
    sent = px4_mission(3)
    write_mission(path, sent)
    args = ["upload", str(path), "--connect", fake.connect_url, "--autopilot", "px4", "--json"]
    assert main(args) == EXIT_OK
    out, err = capsys.readouterr()
    assert "retargeted from PX4 to ARDUPILOT" in err and "home placeholder" in err
    assert "retargeted from PX4 to ARDUPILOT" in json.loads(out)["changes"]
    stored = fake.stored()
    assert [i.command for i in stored[1:]] == [i.command for i in sent.items]
    assert [(i.x, i.y) for i in stored[1:]] == [(i.x, i.y) for i in sent.items]


def test_a_mission_without_home_for_ardupilot_takes_the_vehicles_home_position(
    fake_autopilot: Callable[..., Any], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    fake = fake_autopilot(flavor="ardupilot", home=(47.5, 8.25, 410.0))
    path = tmp_path / "nohome.txt"
    path.write_text(
        "QGC WPL 110\n0\t0\t3\t22\t0\t0\t0\t0\t0\t0\t15\t1\n"
        "1\t0\t3\t16\t0\t0\t0\t0\t47.51\t8.26\t15\t1\n",
        encoding="utf-8",
    )
    assert main(["upload", str(path), "--connect", fake.connect_url]) == EXIT_OK
    err = capsys.readouterr().err
    assert "is a mission item, not a home line" in err
    assert "home: the vehicle's HOME_POSITION (47.5000000, 8.2500000" in err
    assert [int(i.command) for i in fake.stored()] == [16, 22, 16]  # the take-off is kept


@pytest.mark.parametrize("flavor", ["px4", "ardupilot"])
def test_download_of_an_empty_vehicle_writes_no_file(
    fake_autopilot: Callable[..., Any],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    flavor: str,
) -> None:
    fake = fake_autopilot(flavor=flavor)
    out_path = tmp_path / "empty.plan"
    code = main(["download", "--connect", fake.connect_url, "-o", str(out_path)])
    assert code == EXIT_OK  # an empty vehicle is an answer, not a link failure
    line = _one_line_error(capsys.readouterr().err)
    assert "mission, fence and rally lists are empty" in line and "nothing written" in line
    assert not out_path.exists()


def test_download_of_a_fence_to_waypoints_is_refused_before_connecting(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out_path = tmp_path / "fence.waypoints"
    args = ["download", "--connect", "udpout:127.0.0.1:9", "-o", str(out_path)]
    assert main([*args, "--mission-type", "fence", "--timeout", "0.2"]) == EXIT_BAD_INPUT
    assert "holds only the mission list" in _one_line_error(capsys.readouterr().err)


def test_download_all_to_waypoints_names_the_fence_it_leaves_out(
    fake_autopilot: Callable[..., Any], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    fake = fake_autopilot(flavor="px4")
    path = tmp_path / "m.plan"
    write_mission(path, dataclasses.replace(_fenced(3), rally=()))
    assert main(["upload", str(path), "--connect", fake.connect_url, "--mission-type", "all"]) == 0
    capsys.readouterr()
    out_path = tmp_path / "back.waypoints"
    args = ["download", "--connect", fake.connect_url, "-o", str(out_path), "--json"]
    assert main([*args, "--mission-type", "all"]) == EXIT_OK
    out, err = capsys.readouterr()
    assert json.loads(out)["left_out"] == ["fence"]
    assert "fence left out" in err


def test_upload_of_a_plan_puts_its_fence_on_the_vehicle_by_default(
    fake_autopilot: Callable[..., Any], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    fake = fake_autopilot(flavor="px4")
    plan = tmp_path / "city.plan"
    argv = ["plan", "--map", "builtin:city-block?size=100&seed=2", "--start", "5,5"]
    argv += ["--target", "95,95", "--origin", "47.3977,8.5456,488", "--autopilot", "px4"]
    assert main([*argv, "-o", str(plan)]) == EXIT_OK
    mission = read_mission(plan)
    assert mission.fence
    assert main(["upload", str(plan), "--connect", fake.connect_url]) == EXIT_OK
    assert len(fake.stored(MissionType.FENCE)) == len(mission.fence)
    assert len(fake.stored(MissionType.MISSION)) == len(mission.items)
    # A .waypoints file holds the mission only: by default the vehicle's fence is left alone.
    wpl = tmp_path / "city.waypoints"
    assert main(["export", str(plan), "-o", str(wpl)]) == EXIT_OK
    capsys.readouterr()
    assert main(["upload", str(wpl), "--connect", fake.connect_url, "--json"]) == EXIT_OK
    summary = json.loads(capsys.readouterr().out)
    assert [r["mission_type"] for r in summary["lists"]] == ["mission"]
    assert len(fake.stored(MissionType.FENCE)) == len(mission.fence)


def _fenced(n: int) -> Mission:
    fence = tuple(
        MissionItem(seq, MavFrame.GLOBAL, MavCmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION, param1=3,
                    current=int(seq == 0), x=HOME_E7[0] + dx, y=HOME_E7[1] + dy,
                    mission_type=MissionType.FENCE)
        for seq, (dx, dy) in enumerate([(0, 0), (900, 0), (0, 900)])
    )  # fmt: skip
    rally = (
        MissionItem(0, MavFrame.GLOBAL_RELATIVE_ALT, MavCmd.NAV_RALLY_POINT, current=1,
                    x=HOME_E7[0] + 300, y=HOME_E7[1], z=30.0, mission_type=MissionType.RALLY),
    )  # fmt: skip
    return dataclasses.replace(px4_mission(n), fence=fence, rally=rally)


@pytest.mark.parametrize("flavor", ["px4", "ardupilot"])
@pytest.mark.parametrize("suffix", [".plan", ".geojson"])
def test_download_then_upload_never_loses_a_list(
    fake_autopilot: Callable[..., Any],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    flavor: str,
    suffix: str,
) -> None:
    fake = fake_autopilot(flavor=flavor)
    path = tmp_path / "sent.plan"
    write_mission(path, _fenced(3))
    assert main(["upload", str(path), "--connect", fake.connect_url]) == EXIT_OK
    before = {k: fake.stored(k) for k in (MissionType.FENCE, MissionType.RALLY)}
    back = tmp_path / f"back{suffix}"
    assert main(["download", "--connect", fake.connect_url, "-o", str(back)]) == EXIT_OK
    assert read_mission(back).fence and read_mission(back).rally
    assert main(["clear", "--connect", fake.connect_url]) == EXIT_OK
    assert fake.stored(MissionType.FENCE) == [] and fake.stored(MissionType.RALLY) == []
    assert main(["upload", str(back), "--connect", fake.connect_url]) == EXIT_OK, (
        capsys.readouterr().err
    )
    assert {k: fake.stored(k) for k in (MissionType.FENCE, MissionType.RALLY)} == before


def test_clear_clears_fence_and_rally_by_default_and_the_flag_narrows_it(
    fake_autopilot: Callable[..., Any], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    fake = fake_autopilot(flavor="px4")
    path = tmp_path / "sent.plan"
    write_mission(path, _fenced(3))
    assert main(["upload", str(path), "--connect", fake.connect_url]) == EXIT_OK
    assert main(["clear", "--connect", fake.connect_url, "--mission-type", "fence"]) == EXIT_OK
    assert fake.stored(MissionType.FENCE) == [] and len(fake.stored(MissionType.RALLY)) == 1
    assert len(fake.stored()) == 3
    assert main(["clear", "--connect", fake.connect_url, "--json"]) == EXIT_OK
    assert json.loads(capsys.readouterr().out)["lists"] == ["mission", "fence", "rally"]
    assert [fake.stored(k) for k in MissionType if k != MissionType.ALL] == [[], [], []]


def test_px4_download_writes_the_vehicles_home_position_and_says_so(
    fake_autopilot: Callable[..., Any], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    fake = fake_autopilot(flavor="px4", home=(47.25, 8.5, 420.0))
    fake.set_stored(MissionType.MISSION, px4_mission(3).items)
    # a PX4 .waypoints keeps the planned home on line 0 only in QGC's form (--for qgc)
    for out, extra in (
        (tmp_path / "back.plan", []),
        (tmp_path / "back.waypoints", ["--for", "qgc"]),
    ):
        argv = ["download", "--connect", fake.connect_url, "-o", str(out), *extra]
        assert main(argv) == EXIT_OK
        mission = read_mission(out, autopilot=Autopilot.PX4)
        assert (mission.home_lat_deg, mission.home_lon_deg, mission.home_alt_amsl_m) == (
            47.25,
            8.5,
            420.0,
        )
        assert "home: the vehicle's HOME_POSITION" in capsys.readouterr().err


def test_download_to_a_fence_file_takes_the_fence_list(
    fake_autopilot: Callable[..., Any], tmp_path: Path
) -> None:
    fake = fake_autopilot(flavor="ardupilot")
    fake.set_stored(MissionType.FENCE, _fenced(0).fence)
    out = tmp_path / "back.fence.txt"
    assert main(["download", "--connect", fake.connect_url, "-o", str(out)]) == EXIT_OK
    back = read_mission(out)
    assert [(i.command, i.x, i.y) for i in back.fence] == [
        (i.command, i.x, i.y) for i in _fenced(0).fence
    ]


def test_a_plan_saved_as_txt_is_read_by_content_and_uploads_every_list(
    fake_autopilot: Callable[..., Any], tmp_path: Path
) -> None:
    fake = fake_autopilot(flavor="px4")
    plan = tmp_path / "sent.plan"
    write_mission(plan, _fenced(3))
    txt = tmp_path / "mission.txt"
    txt.write_text(plan.read_text(encoding="utf-8"), encoding="utf-8")
    assert main(["upload", str(txt), "--connect", fake.connect_url]) == EXIT_OK
    assert len(fake.stored()) == 3
    assert len(fake.stored(MissionType.FENCE)) == 3 and len(fake.stored(MissionType.RALLY)) == 1


def test_help_states_the_whole_command_timeout_and_the_retry_budget(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(["upload", "--help"]) == EXIT_OK
    text = " ".join(capsys.readouterr().out.split())
    assert "bound in seconds on the whole command" in text and "(default 120)" in text
    assert "up to 20 in a row without progress" in text
    assert "an upload restarts up to 4 times, a download 3 times" in text


def test_download_and_clear_summaries_name_the_vehicle(
    fake_autopilot: Callable[..., Any], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    fake = fake_autopilot(flavor="px4", sysid=7, compid=1)
    fake.set_stored(MissionType.MISSION, px4_mission(3).items)
    out_path = tmp_path / "down.plan"
    url = fake.connect_url
    assert main(["download", "--connect", url, "-o", str(out_path), "--json"]) == EXIT_OK
    out, err = capsys.readouterr()
    assert json.loads(out)["vehicle"] == {"sysid": 7, "compid": 1}
    assert "(vehicle sysid 7 compid 1, PX4)" in err
    assert main(["clear", "--connect", url, "--json"]) == EXIT_OK
    out, err = capsys.readouterr()
    assert json.loads(out)["vehicle"] == {"sysid": 7, "compid": 1}
    assert (
        "cleared the vehicle's mission, fence and rally lists (vehicle sysid 7 compid 1, PX4)"
        in err
    )


def test_waiting_for_a_heartbeat_shows_progress_each_second(
    capsys: pytest.CaptureFixture[str],
) -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as silent:
        silent.bind(("127.0.0.1", 0))
        port = silent.getsockname()[1]
        code = main(["clear", "--connect", f"udpout:127.0.0.1:{port}", "--timeout", "2.5"])
    err = capsys.readouterr().err
    assert code == EXIT_LINK
    assert f"waiting for a vehicle heartbeat on udpout:127.0.0.1:{port} (1 of 2.5 s)" in err
    assert err.strip().splitlines()[-1].endswith("no vehicle heartbeat within 2.5 s")
