"""MAVProxy as a second, independent ground station against the fake autopilot, and as the router
between scoutgcs and the vehicle (the common field set-up).

MAVProxy's console is driven through a pty (pexpect), as a person would type: ``wp load``,
``wp list``, ``wp save``, ``fence load``, ``rally load``. At 0 % loss only: MAVProxy itself does
not re-send a lost COUNT, last item or request list, so under loss it shows how a GCS fails
rather than what to aim for. Uploads through the router under loss are measured in
``bench/mavproxy_router.py``.
"""

from __future__ import annotations

import re
import shutil
import socket
import sys
from collections.abc import Iterator
from pathlib import Path

import pexpect
import pytest

from scoutgcs.cli import main
from scoutgcs.errors import EXIT_OK
from scoutgcs.mission.formats import read_mission
from scoutgcs.mission.items import MissionItem, MissionType
from sitl_fakes.autopilot import FakeAutopilot

pytestmark = [pytest.mark.mavproxy, pytest.mark.timeout(90)]

# MAVProxy is in the test extra: its script sits beside this interpreter even when that folder is
# not on PATH (a venv's python run by its full name). Missing, the tests fail: a broken install.
MAVPROXY = shutil.which("mavproxy.py") or str(Path(sys.executable).with_name("mavproxy.py"))

FIELD = Path(__file__).resolve().parents[1] / "data" / "field"
MAVPROXY_SYSID = 250
"""Not scoutgcs's 255, so the two ground stations stay apart on a shared link."""
PROMPT_WAIT_S = 20.0
SETTLE_S = 2.0


class MavProxy:
    """``mavproxy.py`` on a pty, connected to ``master``; ``run`` types one command."""

    def __init__(self, master: str, workdir: Path, *extra: str) -> None:
        args = ["--master", master, "--source-system", str(MAVPROXY_SYSID), "--mav20"]
        args += ["--default-modules", "wp,fence,rally", "--state-basedir", str(workdir)]
        args += ["--streamrate", "-1", *extra]
        self.child = pexpect.spawn(
            MAVPROXY, args, cwd=str(workdir), encoding="utf-8", timeout=PROMPT_WAIT_S
        )
        self.child.expect(r"online system \d+")

    def run(self, command: str, expect: str) -> str:
        """Type ``command``; return the line matching ``expect`` (a regex)."""
        self.child.sendline(command)
        self.child.expect(expect)
        return str(self.child.after)

    def close(self) -> None:
        self.child.sendline("exit")
        self.child.close(force=True)


@pytest.fixture
def mavproxy(tmp_path: Path) -> Iterator[object]:
    started: list[MavProxy] = []

    def factory(master: str, *extra: str) -> MavProxy:
        proxy = MavProxy(master, tmp_path, *extra)
        started.append(proxy)
        return proxy

    yield factory
    for proxy in started:
        proxy.close()


def _same(ours: tuple[MissionItem, ...], theirs: list[MissionItem]) -> None:
    """Same commands and positions; MAVProxy truncates degrees x 1e7, so one degE7 apart at most."""
    assert [t.command for t in theirs] == [o.command for o in ours]
    for o, t in zip(ours, theirs, strict=True):
        assert abs(t.x - o.x) <= 1 and abs(t.y - o.y) <= 1, (o, t)
        assert abs(t.z - o.z) <= 0.01


def _wait_stored(fake: FakeAutopilot, kind: MissionType, count: int) -> list[MissionItem]:
    import time

    deadline = time.monotonic() + SETTLE_S * 3
    while len(fake.stored(kind)) != count and time.monotonic() < deadline:
        time.sleep(0.05)
    return fake.stored(kind)


@pytest.mark.parametrize("flavor", ["ardupilot", "px4"])
def test_mavproxy_wp_load_list_save_agrees_with_our_reading(
    flavor: str, mavproxy: object, tmp_path: Path
) -> None:
    name = "ardupilot_cmac_toff_land.txt"
    with FakeAutopilot(flavor=flavor) as fake:
        proxy = mavproxy(fake.connect_url)  # type: ignore[operator]
        proxy.run(f"wp load {FIELD / name}", r"Loaded \d+ waypoints")
        ours = read_mission(FIELD / name).items
        # MAVProxy sends every line, home line included; ArduPilot keeps its own home in slot 0.
        stored = _wait_stored(fake, MissionType.MISSION, len(ours))
        _same(ours[1:], stored[1:])
        saved = tmp_path / "saved.txt"
        proxy.run("wp list", r"Requesting \d+ waypoints")
        proxy.run(f"wp save {saved}", rf"Saved \d+ waypoints to {re.escape(str(saved))}")
        back = read_mission(saved)
        _same(tuple(stored[1:]), list(back.items[1:]))


@pytest.mark.parametrize(
    ("autopilot", "loader"), [("px4", "mavproxy"), ("px4", "qgc"), ("ardupilot", "mavproxy")]
)
def test_mavproxy_stores_a_waypoints_file_for_it_with_no_invented_waypoint(
    autopilot: str, loader: str, mavproxy: object, tmp_path: Path
) -> None:
    """The default PX4 .waypoints (--for mavproxy) is stored item for item; the QGC form's
    planned-home line would become a ground-level waypoint before the take-off. An ArduPilot
    file is one form for all: its line 0 is the home item the vehicle keeps as its own."""
    out = tmp_path / f"{autopilot}.waypoints"
    argv = ["plan", "--map", "builtin:city-block", "--start", "5,5", "--target", "215,215"]
    argv += ["--origin", "47.3977,8.5456,488", "--autopilot", autopilot, "--no-fence"]
    assert main([*argv, "--for", loader, "-o", str(out)]) == EXIT_OK
    ours = read_mission(out)
    with FakeAutopilot(flavor=autopilot) as fake:
        proxy = mavproxy(fake.connect_url)  # type: ignore[operator]
        proxy.run(f"wp load {out}", r"Loaded \d+ waypoints")
        if autopilot == "ardupilot":
            stored = _wait_stored(fake, MissionType.MISSION, len(ours.items))
            _same(ours.items[1:], stored[1:])
            assert stored[1].command == 22
        elif loader == "mavproxy":
            stored = _wait_stored(fake, MissionType.MISSION, len(ours.items))
            _same(ours.items, stored)
            assert stored[0].command == 22  # the take-off, not a home line
        else:
            stored = _wait_stored(fake, MissionType.MISSION, len(ours.items))
            # the invented waypoint: NAV_WAYPOINT at the ground's altitude AMSL, before take-off
            assert (stored[0].command, stored[0].frame, stored[0].z) == (16, 5, 488.0)
            assert stored[1].command == 22


def test_mavproxy_fence_and_rally_load_what_we_read_from_the_same_files(
    mavproxy: object, tmp_path: Path
) -> None:
    fence_file, rally_file = (
        FIELD / "ardupilot_cmac.fence.txt",
        FIELD / "mavproxy_cmac_foamy.rally.txt",
    )
    with FakeAutopilot(flavor="ardupilot") as fake:
        proxy = mavproxy(fake.connect_url)  # type: ignore[operator]
        proxy.run(f"fence load {fence_file}", r"Loaded \d+ (fence|geofence)")
        ours_fence = read_mission(fence_file).fence
        _same_fence = _wait_stored(fake, MissionType.FENCE, len(ours_fence))
        assert [t.command for t in _same_fence] == [o.command for o in ours_fence]
        assert all(
            abs(t.x - o.x) <= 1 and abs(t.y - o.y) <= 1
            for t, o in zip(_same_fence, ours_fence, strict=True)
        )
        proxy.run(f"rally load {rally_file}", r"Loaded \d+")
        ours_rally = read_mission(rally_file).rally
        stored_rally = _wait_stored(fake, MissionType.RALLY, len(ours_rally))
        assert [
            (t.command, abs(t.x - o.x) <= 1) for t, o in zip(stored_rally, ours_rally, strict=True)
        ] == [(o.command, True) for o in ours_rally]
        # and what MAVProxy saves back, scoutgcs reads into the same lists
        saved = tmp_path / "fence_saved.txt"
        proxy.run("fence list", r"Requesting \d+")
        proxy.run(f"fence save {saved}", rf"[Ss]aved \d+ \w+ \w+ to {re.escape(str(saved))}")
        assert [i.command for i in read_mission(saved).fence] == [o.command for o in ours_fence]


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


@pytest.mark.parametrize("flavor", ["ardupilot", "px4"])
def test_scoutgcs_uploads_a_plan_through_mavproxy_used_as_a_router(
    flavor: str, mavproxy: object, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    plan = FIELD / "px4_multicopter_mission_geofence_avoid.plan"
    port = _free_udp_port()
    with FakeAutopilot(flavor=flavor) as fake:
        mavproxy(fake.connect_url, "--out", f"udpin:127.0.0.1:{port}")  # type: ignore[operator]
        code = main(["upload", str(plan), "--connect", f"udpout:127.0.0.1:{port}"])
        assert code == EXIT_OK, capsys.readouterr().err
        mission = read_mission(plan)
        first = 1 if flavor == "ardupilot" else 0
        assert [i.command for i in fake.stored()[first:]] == [i.command for i in mission.items]
        assert len(fake.stored(MissionType.FENCE)) == len(mission.fence)
