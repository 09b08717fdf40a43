"""Every mission the README tour's planning commands write passes ``scoutgcs check``.

The tour's ``plan`` and ``survey`` lines that write mission files are run as written (in a
scratch folder), and each file they wrote is checked on its own against the map and origin the
command used: the planner's missions must survive a check that shares none of its code.
"""

from __future__ import annotations

import re
import shlex
import shutil
from pathlib import Path

import pytest

from scoutgcs.cli import main

ROOT = Path(__file__).resolve().parents[2]
README = (ROOT / "README.md").read_text(encoding="utf-8")
MISSION_SUFFIXES = (".plan", ".waypoints", ".geojson")


def _tour_commands() -> list[list[str]]:
    match = re.search(r"^## A five-minute tour\n(.*?)(?=^## |\Z)", README, re.S | re.M)
    assert match
    lines = [
        line.strip()
        for block in re.findall(r"```bash\n(.*?)```", match.group(1), re.S)
        for line in block.replace("\\\n", " ").splitlines()
        if line.strip()
    ]
    return [shlex.split(line) for line in lines if line.startswith("scoutgcs ")]


def _writes_missions(argv: list[str]) -> bool:
    return argv[1] in ("plan", "survey") and any(a.endswith(MISSION_SUFFIXES) for a in argv[2:])


def _flag(argv: list[str], name: str) -> str:
    return argv[argv.index(name) + 1]


@pytest.mark.timeout(120)
def test_every_mission_the_tour_plans_passes_check(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    shutil.copytree(ROOT / "missions", tmp_path / "missions")
    monkeypatch.chdir(tmp_path)
    planning = [argv for argv in _tour_commands() if _writes_missions(argv)]
    assert len(planning) >= 3  # the route, the survey, the sites
    checked = 0
    for argv in planning:
        before = {p.name for p in tmp_path.iterdir()}
        assert main(argv[1:]) == 0, capsys.readouterr().err[-500:]
        written = sorted(
            p for p in tmp_path.iterdir() if p.name not in before and p.suffix in MISSION_SUFFIXES
        )
        assert written, argv
        for mission in written:
            code = main(
                [
                    "check",
                    str(mission),
                    "--map",
                    _flag(argv, "--map"),
                    "--origin",
                    _flag(argv, "--origin"),
                ]
            )
            assert code == 0, f"{mission.name}: {capsys.readouterr().err[-800:]}"
            checked += 1
    assert checked >= 6
