"""``scoutgcs check`` on public mission, fence and rally files others wrote (tests/data/field,
with provenance in tests/data/README.md) and on our own golden files: every file the readers
accept is flown and judged (exit 0 or 4, strict JSON, findings naming items the file holds), and
every file they refuse is one line and exit 3."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from scoutgcs.cli import main
from scoutgcs.errors import InputError
from scoutgcs.mission.formats import read_mission

DATA = Path(__file__).resolve().parents[1] / "data"
FILES = sorted([*(DATA / "field").iterdir(), *(DATA / "missions").iterdir()])


@pytest.mark.parametrize("path", FILES, ids=[p.name for p in FILES])
def test_check_flies_or_refuses_every_public_file(
    path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    try:
        mission = read_mission(path)
    except InputError:
        assert main(["check", str(path)]) == 3
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and path.name in err[0]
        return
    code = main(["check", str(path), "--json"])
    out = capsys.readouterr().out

    def refuse(name: str) -> None:
        raise AssertionError(f"non-strict JSON constant {name}")

    summary = json.loads(out, parse_constant=refuse)
    assert code in (0, 4) and summary["exit_code"] == code
    seqs = {i.seq for i in (*mission.items, *mission.fence, *mission.rally)}
    for finding in summary["files"][0]["findings"]:
        assert finding["item"] is None or finding["item"] in seqs, finding


def test_a_qgc_survey_flies_its_transects_at_their_altitude(
    capsys: pytest.CaptureFixture[str],
) -> None:
    # QGroundControl's sample survey: relative altitudes above its planned home, no map.
    path = DATA / "field" / "mavsdk_qgc_survey.plan"
    assert main(["check", str(path), "--json"]) in (0, 4)
    figures = json.loads(capsys.readouterr().out)["files"][0]["figures"]
    mission = read_mission(path)
    flown = [i.z for i in mission.items if i.command == 16 and i.frame in (3, 6)]
    assert figures["max_agl_m"] == pytest.approx(max(flown), abs=1e-3)
    assert figures["flight_time_s"] > figures["length_m"] / 15.0  # no faster than QGC's cruise


def test_px4s_fence_avoidance_mission_is_found_crossing_its_exclusion_zones(
    capsys: pytest.CaptureFixture[str],
) -> None:
    # PX4's test mission is laid straight through an exclusion polygon and circle, for the
    # vehicle's fence avoidance to steer around them: flown as written, it enters both.
    path = DATA / "field" / "px4_multicopter_mission_geofence_avoid.plan"
    assert main(["check", str(path), "--json"]) == 4
    findings = json.loads(capsys.readouterr().out)["files"][0]["findings"]
    entered = sorted(f["message"] for f in findings if f["check"] == "geofence")
    assert entered == [
        "the flight enters the fence's exclusion circle 1",
        "the flight enters the fence's exclusion polygon 1",
    ]


def test_fence_and_rally_files_given_beside_a_mission_apply_to_it(
    capsys: pytest.CaptureFixture[str],
) -> None:
    field = DATA / "field"
    # MAVProxy keeps fence and rally points in files of their own: its Spring Valley rally
    # points lie inside its Spring Valley fence, and nowhere near ArduPilot's CMAC fence.
    rally = str(field / "mavproxy_springvalley_foamy.rally.txt")
    assert main(["check", rally, str(field / "mavproxy_springvalley_foamy.fence.txt")]) == 0
    capsys.readouterr()
    code = main(["check", rally, str(field / "ardupilot_cmac.fence.txt"), "--json"])
    assert code == 4
    findings = json.loads(capsys.readouterr().out)["files"][0]["findings"]
    assert findings and all(f["check"] == "rally" for f in findings)
    assert "ardupilot_cmac.fence.txt" in findings[0]["message"]
    # ArduPilot's CMAC copter mission flies inside the CMAC fence, not inside Spring Valley's.
    mission = str(field / "ardupilot_cmac_copter_navtest.txt")
    assert main(["check", mission, str(field / "ardupilot_cmac.fence.txt")]) == 0
    fence = str(field / "mavproxy_springvalley_foamy.fence.txt")
    assert main(["check", mission, fence]) == 4
    assert "leaves the fence's inclusion polygon 1 (" in capsys.readouterr().err
