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


def test_bad_url_exits_5_with_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "m.plan"
    write_mission(path, px4_mission(2))
    assert main(["upload", str(path), "--connect", "carrier-pigeon:1"]) == EXIT_LINK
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


def test_px4_waypoints_file_for_an_ardupilot_vehicle_names_the_flag(
    fake_autopilot: Callable[..., Any], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    fake = fake_autopilot(flavor="ardupilot")
    path = tmp_path / "px4.waypoints"
    write_mission(path, px4_mission(3))
    args = ["upload", str(path), "--connect", fake.connect_url, "--autopilot", "px4"]
    assert main(args) == EXIT_BAD_INPUT
    assert "--autopilot ardupilot" in _one_line_error(capsys.readouterr().err)
    assert fake.stored()[1:] == []  # nothing but the vehicle's home at seq 0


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
    assert code == EXIT_LINK
    line = _one_line_error(capsys.readouterr().err)
    assert "mission list is empty" in line and "nothing written" in line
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
    fence = tuple(
        MissionItem(seq, MavFrame.GLOBAL, MavCmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION, param1=3,
                    x=HOME_E7[0] + dx, y=HOME_E7[1] + dy, mission_type=MissionType.FENCE)
        for seq, (dx, dy) in enumerate([(0, 0), (900, 0), (0, 900)])
    )  # fmt: skip
    write_mission(path, dataclasses.replace(px4_mission(3), fence=fence))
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
    assert "cleared the vehicle's mission list (vehicle sysid 7 compid 1, PX4)" in err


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
