"""Public files written by other tools (tests/data/field, provenance in tests/data/README.md).

Each file is read, or refused with one line and exit 3 where QGroundControl or MAVSDK refuse it
too; exported to every format and read back unchanged; compared item by item with MAVSDK's
importers and pymavlink's loaders, the two independent readers; and uploaded to the fake
autopilot of each flavour (retargeted to the other one's conventions), downloaded, compared.
One fake per flavour serves the whole module, so the suite stays quick.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import scoutgcs.link  # noqa: F401  (MAVLink 2 before pymavlink's loaders are imported)
from scoutgcs.cli import main
from scoutgcs.errors import EXIT_BAD_INPUT, EXIT_OK
from scoutgcs.mission.formats import dropped_lists, lists_in_file, read_mission
from scoutgcs.mission.items import Autopilot, Mission, MissionItem, MissionType
from scoutgcs.mission.retarget import retarget
from sitl_fakes.autopilot import FakeAutopilot
from tests.integration.test_formats_mavsdk import FRAME_CLASS, importers

__all__ = ["importers"]  # fixture used by name below

pytestmark = pytest.mark.timeout(60)

FIELD = Path(__file__).resolve().parents[1] / "data" / "field"
FILES = sorted(p.name for p in FIELD.iterdir())
LISTS = (MissionType.MISSION, MissionType.FENCE, MissionType.RALLY)

REFUSED = {
    # file: (what our one line says, whether MAVSDK's importer refuses it as well)
    "mavsdk_qgc_structured_scan.plan": "ComplexItem 'StructureScan'): carries no expanded items",
    "mavsdk_qgc_survey_missing_items.plan": "no TransectStyleComplexItem.Items",
    "mavsdk_qgc_without_mission.plan": "no 'mission' section",
    "mavsdk_qgc_wrong_mission_version.plan": "mission: version 7 is not supported",
    "px4_fw_mission_with_comments.plan": "not valid JSON",
}
LEGACY_SECTIONS = {"mavsdk_qgc_sample.plan", "qgc_section_test.plan"}
"""Version-1 geoFence/rallyPoints: QGC ignores them (so do we, with a note); MAVSDK refuses."""

UPLOAD_REFUSED = {
    # (file, flavour): what the one line says. PX4 flies no terrain frames, and a file that is
    # only ArduPilot's home is an empty mission anywhere else.
    ("ardupilot_ap_terrain.txt", "px4"): "terrain frame 10",
    ("mavproxy_copter_mission_geometry.txt", "px4"): "terrain frame 10",
    ("ardupilot_justhome.txt", "px4"): "holds no mission, fence or rally items",
}
READABLE = [name for name in FILES if name not in REFUSED]


def test_the_corpus_holds_at_least_25_public_files_each_with_provenance() -> None:
    provenance = (FIELD.parent / "README.md").read_text(encoding="utf-8")
    assert len(FILES) >= 25
    assert [name for name in FILES if f"| {name} |" not in provenance] == []


@pytest.mark.parametrize("name", sorted(REFUSED))
def test_files_other_tools_refuse_are_refused_with_one_line_and_exit_3(
    name: str, tmp_path: Path, capsys: pytest.CaptureFixture[str], importers: dict[str, Any]
) -> None:
    out = tmp_path / "out.plan"
    assert main(["export", str(FIELD / name), "-o", str(out)]) == EXIT_BAD_INPUT
    lines = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith(f"scoutgcs: error: {FIELD / name}: ")
    assert REFUSED[name] in lines[0]
    assert not out.exists()
    with pytest.raises(Exception, match="FAILED_TO_PARSE_QGC_PLAN"):
        importers["px4"].import_qgroundcontrol_mission_from_string((FIELD / name).read_text())


def _lists(mission: Mission, kinds: Sequence[MissionType] = LISTS) -> dict[MissionType, object]:
    """The lists as they travel; fence and rally items do not sequence the flight, so their
    current/autocontinue flags (which a .plan does not keep) are left out."""
    out: dict[MissionType, object] = {}
    for kind in kinds:
        items = mission.items_of(kind)
        out[kind] = (
            items
            if kind == MissionType.MISSION
            else [(i.frame, i.command, i.params, i.x, i.y, i.z) for i in items]
        )
    return out


def _wpl_output(mission: Mission) -> str:
    if mission.items:
        return "out.waypoints"
    return "out.fence.txt" if mission.fence else "out.rally.txt"


@pytest.mark.parametrize("name", READABLE)
def test_export_to_every_format_reads_back_the_same_lists(
    name: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    mission = read_mission(FIELD / name)
    outputs = [tmp_path / "out.plan", tmp_path / "out.geojson", tmp_path / _wpl_output(mission)]
    assert main(["export", str(FIELD / name), *(f"-o{out}" for out in outputs)]) == EXIT_OK
    capsys.readouterr()
    stack = Autopilot.PX4 if mission.autopilot == Autopilot.PX4 else None
    for out in outputs:
        back = read_mission(out, autopilot=stack)
        held = [k for k in LISTS if k.name.lower() not in dropped_lists(out, mission)]
        assert back.autopilot == mission.autopilot or out.suffix == ".txt", out.name
        assert _lists(back, held) == _lists(mission, held), out.name


def _f32(value: float) -> float:
    return float(np.float32(value))


def _same_item(ours: MissionItem, theirs: Any, where: str) -> None:
    """Equal on the wire: frame class, command, degE7 x/y, params and z at float32."""
    assert theirs.command == ours.command, where
    assert FRAME_CLASS[theirs.frame] == FRAME_CLASS[int(ours.frame)], where
    assert (theirs.x, theirs.y) == (ours.x, ours.y), where
    mine = (*ours.params, ours.z)
    got = (theirs.param1, theirs.param2, theirs.param3, theirs.param4, theirs.z)
    for a, b in zip(mine, got, strict=True):
        assert (math.isnan(a) and math.isnan(b)) or _f32(a) == b, (where, mine, got)


def _same_list(ours: Sequence[MissionItem], theirs: Sequence[Any], what: str) -> None:
    assert len(theirs) == len(ours), what
    for index, (a, b) in enumerate(zip(ours, theirs, strict=True)):
        _same_item(a, b, f"{what} item {index}")


WPL_FILES = [n for n in READABLE if (FIELD / n).read_text().lstrip().startswith("QGC WPL")]
PLAN_FILES = [n for n in READABLE if n.endswith(".plan")]
FENCE_TEXT = [n for n in READABLE if n.endswith(".fence.txt")]
RALLY_TEXT = [n for n in READABLE if n.endswith(".rally.txt")]


@pytest.mark.parametrize("name", PLAN_FILES)
def test_plans_read_item_by_item_as_mavsdk_reads_them(name: str, importers: dict[str, Any]) -> None:
    mission = read_mission(FIELD / name)
    text = (FIELD / name).read_text()
    importer = importers["px4" if mission.autopilot != Autopilot.ARDUPILOT else "ardupilot"]
    if name in LEGACY_SECTIONS:
        with pytest.raises(Exception, match="FAILED_TO_PARSE_QGC_PLAN"):
            importer.import_qgroundcontrol_mission_from_string(text)
        return
    theirs = importer.import_qgroundcontrol_mission_from_string(text)
    _same_list(mission.items, theirs.mission_items, "mission")
    _same_list(mission.fence, theirs.geofence_items, "fence")
    _same_list(mission.rally, theirs.rally_items, "rally")


@pytest.mark.parametrize("name", WPL_FILES)
def test_wpl_files_read_item_by_item_as_mavsdk_and_pymavlink_read_them(
    name: str, importers: dict[str, Any]
) -> None:
    from pymavlink import mavwp

    mission = read_mission(FIELD / name)
    (items,) = [mission.items_of(k) for k in LISTS if mission.items_of(k)]
    text = (FIELD / name).read_text()
    # MAVSDK (for a non-ArduPilot system) keeps every line as an item; so does our ArduPilot
    # reading (line 0 is the home slot) and our reading of a file whose line 0 is no home.
    theirs = importers["px4"].import_mission_planner_mission_from_string(text).mission_items
    home_line = len(theirs) == len(items) + 1
    _same_list(items, theirs[1:] if home_line else theirs, "MAVSDK")
    loader = mavwp.MAVWPLoader()
    loader.load(str(FIELD / name))
    theirs_py = [loader.wp(i) for i in range(loader.count())][1 if home_line else 0 :]
    assert len(theirs_py) == len(items)
    for index, (ours, wp) in enumerate(zip(items, theirs_py, strict=True)):
        where = f"pymavlink item {index}"
        assert (wp.command, FRAME_CLASS[wp.frame]) == (ours.command, FRAME_CLASS[ours.frame]), where
        if ours.has_position:
            assert (round(wp.x * 1e7), round(wp.y * 1e7)) == (ours.x, ours.y), where
        assert _f32(wp.z) == _f32(ours.z) and _f32(wp.param1) == _f32(ours.param1), where


@pytest.mark.parametrize("name", FENCE_TEXT)
def test_fence_point_files_read_as_pymavlink_reads_them(name: str) -> None:
    from pymavlink import mavwp

    ours = read_mission(FIELD / name).fence
    loader = mavwp.MissionItemProtocol_Fence()
    loader.load(str(FIELD / name))
    theirs = [loader.item(i) for i in range(loader.count())]
    assert [t.command for t in theirs] == [o.command for o in ours]
    assert [t.param1 for t in theirs] == [o.param1 for o in ours]
    # pymavlink truncates degrees x 1e7 (int()); we round: at most one degE7 apart.
    assert all(
        abs(t.x - o.x) <= 1 and abs(t.y - o.y) <= 1 for t, o in zip(theirs, ours, strict=True)
    )
    legacy = mavwp.MAVFenceLoader()
    legacy.load(str(FIELD / name))
    # the legacy loader keeps the closing point, which we (and MissionItemProtocol_Fence) drop
    assert legacy.count() == len(ours) + 1


@pytest.mark.parametrize("name", RALLY_TEXT)
def test_rally_files_read_as_pymavlink_reads_them(name: str) -> None:
    from pymavlink import mavwp

    ours = read_mission(FIELD / name).rally
    loader = mavwp.MAVRallyLoader()
    loader.load(str(FIELD / name))
    theirs = [loader.rally_point(i) for i in range(loader.rally_count())]
    assert len(theirs) == len(ours)
    for t, o in zip(theirs, ours, strict=True):
        assert abs(t.lat - o.x) <= 1 and abs(t.lng - o.y) <= 1
        assert t.alt == int(o.z)


@pytest.fixture(scope="module")
def fakes() -> Iterator[dict[str, FakeAutopilot]]:
    """One fake per flavour for every upload in the module (uploads replace what they send)."""
    started = {flavor: FakeAutopilot(flavor=flavor).start() for flavor in ("ardupilot", "px4")}
    try:
        yield started
    finally:
        for fake in started.values():
            fake.stop()


PX4_INT_FRAMES = {0: 5, 3: 6}
"""PX4 holds a global frame as its _INT variant (mavlink_mission.cpp, the int protocol)."""
YAW_COMMANDS = {16, 21, 22}
"""NAV_WAYPOINT, NAV_LAND, NAV_TAKEOFF: param4 is a yaw PX4 flies and ArduPilot ignores."""


def stack_conventions(mission: Any, stack: Autopilot) -> list[tuple[Any, ...]]:
    """The list ``stack`` holds for ``mission`` as (command, frame, params, x, y, z) per item:
    ArduPilot keeps a home in seq 0 and refuses NaN parameters (sent as 0); PX4 has no home item
    and takes a yaw of 0 from an ArduPilot file as unset (NaN, since 0 means north). DO_JUMP
    targets count the home slot where there is one; PX4 holds global frames as _INT ones."""
    items = list(mission.items)
    src_has_home = mission.autopilot == Autopilot.ARDUPILOT
    flight = items[1:] if src_has_home else items
    out: list[tuple[Any, ...]] = []
    shift = 0
    if stack == Autopilot.ARDUPILOT:
        out.append((16, 0, (0.0, 0.0, 0.0, 0.0), None, None, None))  # the home placeholder
        shift = 0 if src_has_home else 1
    else:
        shift = -1 if src_has_home else 0
    for it in flight:
        params = list(it.params)
        if it.command == 177 and math.isfinite(params[0]):  # DO_JUMP: its target's seq
            params[0] += shift
        if stack == Autopilot.ARDUPILOT:
            params = [0.0 if math.isnan(p) else p for p in params]
        elif src_has_home and it.command in YAW_COMMANDS and params[3] == 0.0:
            params[3] = math.nan
        frame = PX4_INT_FRAMES.get(it.frame, it.frame) if stack == Autopilot.PX4 else it.frame
        out.append((it.command, frame, tuple(params), it.x, it.y, it.z))
    return out


def _error_line(err: str) -> str:
    lines = [line for line in err.splitlines() if line.startswith("scoutgcs: error:")]
    assert len(lines) == 1, err
    return lines[0]


@pytest.mark.parametrize("flavor", ["ardupilot", "px4"])
@pytest.mark.parametrize("name", READABLE)
def test_upload_to_each_flavour_then_download_gives_the_retargeted_lists(
    name: str,
    flavor: str,
    fakes: dict[str, FakeAutopilot],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    fake = fakes[flavor]
    url = fake.connect_url
    code = main(["upload", str(FIELD / name), "--connect", url, "--json"])
    err = capsys.readouterr().err
    if (name, flavor) in UPLOAD_REFUSED:
        assert code == EXIT_BAD_INPUT
        assert UPLOAD_REFUSED[(name, flavor)] in _error_line(err)
        return
    assert code == EXIT_OK, err
    stack = Autopilot.PX4 if flavor == "px4" else Autopilot.ARDUPILOT
    mission = read_mission(FIELD / name, autopilot=Autopilot.PX4 if flavor == "px4" else None)
    # What the vehicle holds, field by field, against the conventions as the stacks state them
    # (written here, not taken from the uploader's own retargeting).
    if mission.items:
        held = fake.stored(MissionType.MISSION)
        want = stack_conventions(mission, stack)
        skip = 1 if stack == Autopilot.ARDUPILOT else 0  # the placeholder holds the vehicle's home
        assert len(held) == len(want)
        for got_item, (command, frame, params, x, y, z) in zip(
            held[skip:], want[skip:], strict=True
        ):
            assert (got_item.command, got_item.frame, got_item.x, got_item.y) == (
                command, frame, x, y,
            ), got_item.seq  # fmt: skip
            assert (math.isnan(got_item.z) and math.isnan(z)) or float(
                np.float32(got_item.z)
            ) == float(np.float32(z)), got_item.seq
            for got_p, want_p in zip(got_item.params, params, strict=True):
                assert (math.isnan(got_p) and math.isnan(want_p)) or float(
                    np.float32(got_p)
                ) == float(np.float32(want_p)), got_item.seq
    expected, _ = retarget(mission, stack) if mission.items else (mission, [])
    back = tmp_path / "back.plan"
    assert main(["download", "--connect", url, "-o", str(back)]) == EXIT_OK, capsys.readouterr().err
    got = read_mission(back)
    for kind in lists_in_file(FIELD / name, mission):  # a WPL file leaves the other lists alone
        sent, stored = expected.items_of(kind), got.items_of(kind)
        first = 1 if kind == MissionType.MISSION and stack == Autopilot.ARDUPILOT else 0
        assert [(i.command, i.x, i.y) for i in stored[first:]] == [
            (i.command, i.x, i.y) for i in sent[first:]
        ], kind.name
