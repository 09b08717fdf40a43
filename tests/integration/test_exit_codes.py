"""The README's table of exit codes holds: each code is what the command it describes returns."""

from __future__ import annotations

import json
import re
import socket
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from scoutgcs.cli import main
from scoutgcs.errors import EXIT_BAD_INPUT, EXIT_INFEASIBLE, EXIT_LINK, EXIT_OK, EXIT_USAGE
from tests.fakes_fixtures import fake_autopilot

__all__ = ["fake_autopilot"]  # fixture used by name below

pytestmark = pytest.mark.timeout(30)
README = (Path(__file__).resolve().parents[2] / "README.md").read_text(encoding="utf-8")
SMALL = "builtin:random?size=30&seed=3&fill=0.1"
PLAN = ["plan", "--map", SMALL, "--start", "0.5,0.5", "--target", "29.5,29.5"]


def _readme_codes() -> dict[int, str]:
    rows = re.findall(r"^\| (\d) \| ([^|]+) \|", README, re.M)
    return {int(code): meaning.strip() for code, meaning in rows}


def _silent_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _walled_in_target(tmp_path: Path) -> str:
    occ = np.zeros((20, 20))
    occ[8:16, 8] = occ[8:16, 15] = occ[8, 8:16] = occ[15, 8:16] = 1.0
    path = tmp_path / "walled.npz"
    np.savez(path, occupancy=occ, resolution_m=1.0)
    return str(path)


def test_the_readme_table_lists_every_exit_code_with_its_meaning() -> None:
    assert _readme_codes() == {
        EXIT_OK: "done",
        EXIT_USAGE: "usage",
        EXIT_BAD_INPUT: "bad input",
        EXIT_INFEASIBLE: "no feasible plan",
        EXIT_LINK: "link failure",
    }


def test_download_of_an_empty_vehicle_is_done_not_a_link_failure(
    fake_autopilot: Callable[..., Any], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    fake = fake_autopilot(flavor="ardupilot")
    out = tmp_path / "empty.plan"
    assert main(["download", "--connect", fake.connect_url, "-o", str(out), "--json"]) == EXIT_OK
    printed = capsys.readouterr()
    assert "nothing written" in printed.err
    assert json.loads(printed.out) == {
        "ok": True, "file": None, "empty": True, "autopilot": "ardupilot",
        "vehicle": {"sysid": 1, "compid": 1},
    }  # fmt: skip
    assert not out.exists()


@pytest.mark.parametrize("argv", [["plan", "--no-such-flag"], ["download", "-o", "x.plan"]])
def test_usage_errors_exit_2(argv: list[str]) -> None:
    assert main(argv) == EXIT_USAGE


@pytest.mark.parametrize(
    "url", ["garbage", "udpout:127.0.0.1:notaport", "udp:", "tcp::5760", "bogus://127.0.0.1:1"]
)
def test_a_malformed_connect_url_is_bad_input_not_a_link_failure(
    url: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["download", "--connect", url, "-o", str(tmp_path / "m.plan")]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip()
    assert err.startswith("scoutgcs: error: --connect") and len(err.splitlines()) == 1


@pytest.mark.parametrize("command", [["fake-autopilot", "--listen"], ["link-proxy", "--listen"]])
def test_a_malformed_listen_url_is_bad_input(command: list[str]) -> None:
    extra = ["--target", "udpout:127.0.0.1:9"] if command[0] == "link-proxy" else []
    assert main([*command, "udpin:127.0.0.1:x", *extra, "--duration", "0"]) == EXIT_BAD_INPUT


def test_a_height_above_the_ceiling_is_bad_input_naming_both_flags(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main([*PLAN, "--height", "150"]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip()
    assert "above the ceiling 120 m" in err and "--height" in err and "--max-alt" in err


def test_a_walled_off_target_is_no_feasible_plan(tmp_path: Path) -> None:
    argv = ["plan", "--map", _walled_in_target(tmp_path), "--start", "2,2", "--target", "11.5,11.5"]
    assert main(argv) == EXIT_INFEASIBLE


def test_a_vehicle_that_never_answers_is_a_link_failure(tmp_path: Path) -> None:
    url = f"udpout:127.0.0.1:{_silent_udp_port()}"
    argv = ["download", "--connect", url, "--timeout", "0.3", "-o", str(tmp_path / "m.plan")]
    assert main(argv) == EXIT_LINK


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (
            ["fake-autopilot", "--listen", "udpin:127.0.0.1:0", "--sysid", "0"],
            "--sysid 0: expected 1..255",
        ),
        (
            ["fake-autopilot", "--listen", "udpin:127.0.0.1:0", "--compid", "300"],
            "--compid 300: expected 0..255",
        ),
        (
            [*PLAN, "--fence-margin", "20", "--origin", "47,8,400", "-o", "x.plan"],
            "geofence margin 20 m (--fence-margin",
        ),
    ],
)
def test_bad_values_are_named_by_the_flag_the_user_typed(
    argv: list[str],
    needle: str,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(argv) == EXIT_BAD_INPUT
    assert needle in capsys.readouterr().err
    assert not (tmp_path / "x.plan").exists()
