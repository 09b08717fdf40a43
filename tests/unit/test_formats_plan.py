"""formats.qgc_plan: QGroundControl .plan JSON <-> Mission."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import pytest
from hypothesis import given

from scoutgcs.errors import InputError, MissionFormatError, MissionLimitError
from scoutgcs.mission.formats import qgc_plan
from scoutgcs.mission.items import Autopilot, MavCmd, MavFrame, Mission, MissionItem
from tests.strategies import missions, scout_mission

DATA = Path(__file__).resolve().parents[1] / "data" / "missions"


@given(missions())
def test_loads_dumps_round_trips_exactly_nan_included(mission):
    assert qgc_plan.loads(qgc_plan.dumps(mission)) == mission


@pytest.mark.parametrize("autopilot", ["ardupilot", "px4"])
def test_writer_matches_the_golden_file(autopilot):
    golden = (DATA / f"scout_{autopilot}.plan").read_text(encoding="utf-8")
    mission = scout_mission(autopilot)
    assert qgc_plan.dumps(mission) == golden
    assert qgc_plan.loads(golden, "golden") == mission


def test_ardupilot_home_placeholder_becomes_planned_home_and_comes_back_as_item_0():
    mission = scout_mission("ardupilot")
    body = json.loads(qgc_plan.dumps(mission))
    home = mission.items[0]
    assert body["mission"]["firmwareType"] == 3
    assert body["mission"]["plannedHomePosition"] == [home.lat_deg, home.lon_deg, home.z]
    assert len(body["mission"]["items"]) == len(mission.items) - 1
    assert body["mission"]["items"][0]["command"] == MavCmd.NAV_TAKEOFF
    assert [i["doJumpId"] for i in body["mission"]["items"]] == list(range(1, len(mission.items)))
    assert qgc_plan.loads(qgc_plan.dumps(mission)).items[0] == home


def test_px4_plan_keeps_every_item_and_writes_null_for_nan_yaw():
    mission = scout_mission("px4")
    body = json.loads(qgc_plan.dumps(mission))
    items = body["mission"]["items"]
    assert body["mission"]["firmwareType"] == 12
    assert len(items) == len(mission.items)
    assert items[0]["params"][3] is None
    assert all(len(i["params"]) == 7 for i in items)
    waypoint = next(i for i in items if i["command"] == 16)
    assert (waypoint["AltitudeMode"], waypoint["Altitude"]) == (1, waypoint["params"][6])


def test_writer_emits_all_three_sections_with_supported_versions():
    body = json.loads(qgc_plan.dumps(scout_mission("ardupilot")))
    assert (body["fileType"], body["version"], body["mission"]["version"]) == ("Plan", 1, 2)
    assert body["geoFence"]["version"] == 2
    assert body["rallyPoints"]["version"] == 2
    assert [p["inclusion"] for p in body["geoFence"]["polygons"]] == [True, False]
    assert len(body["rallyPoints"]["points"]) == 2


def test_latitudes_are_written_at_full_double_precision():
    mission = scout_mission("px4")
    body = json.loads(qgc_plan.dumps(mission))
    lat = body["mission"]["items"][3]["params"][4]
    assert lat == mission.items[3].lat_deg
    assert round(lat * 1e7) == mission.items[3].x


def test_do_jump_targets_are_written_as_do_jump_ids_and_read_back_as_seq():
    items = (
        MissionItem(seq=0, frame=3, command=22, current=1, x=1, y=1, z=10.0),
        MissionItem(seq=1, frame=3, command=16, x=2, y=2, z=10.0),
        MissionItem(seq=2, frame=2, command=MavCmd.DO_JUMP, param1=1.0, param2=3.0),
    )
    mission = Mission(items=items, autopilot=Autopilot.PX4)
    body = json.loads(qgc_plan.dumps(mission))
    assert body["mission"]["items"][2]["params"][0] == 2.0  # doJumpId of seq 1
    assert qgc_plan.loads(qgc_plan.dumps(mission)) == mission


def test_reader_accepts_crlf_unknown_keys_and_legacy_item_forms():
    mission = qgc_plan.loads((DATA / "legacy_forms_px4.plan").read_text(encoding="utf-8"))
    assert "\r\n" in (DATA / "legacy_forms_px4.plan").read_bytes().decode()
    assert mission.autopilot == Autopilot.PX4
    assert [i.command for i in mission.items] == [22, 16, 16, 20]
    assert math.isnan(mission.items[0].param4)  # v1 param4 null
    assert mission.items[1].param2 == 2.0  # v2 coordinate + 4 params
    assert (mission.items[1].x, mission.items[1].y, mission.items[1].z) == (
        473980000,
        85460000,
        40.5,
    )
    assert mission.items[2].autocontinue == 0  # "missionItem" type
    assert (mission.home_lat_deg, mission.home_alt_amsl_m) == (47.3977419, 488.0)


def _plan(**changes: object) -> dict[str, object]:
    body = json.loads(qgc_plan.dumps(scout_mission("px4")))
    body.update(changes)
    return body


def _load_error(text: str) -> str:
    with pytest.raises(InputError) as info:
        qgc_plan.loads(text, "bad.plan")
    message = str(info.value)
    assert message.startswith("bad.plan: ")
    assert "\n" not in message
    return message


def test_truncated_json_names_the_file_and_line():
    text = qgc_plan.dumps(scout_mission("px4"))
    message = _load_error(text[: len(text) // 2])
    assert "line " in message and "not valid JSON" in message


def test_empty_file_is_refused():
    assert "empty" in _load_error("  \n")


def test_wrong_file_type_is_refused():
    assert "fileType 'Mission'" in _load_error(json.dumps(_plan(fileType="Mission")))


@pytest.mark.parametrize("section", ["plan", "mission", "geoFence", "rallyPoints"])
def test_unsupported_versions_are_refused_naming_the_section(section):
    body = _plan()
    target = body if section == "plan" else body[section]
    target["version"] = 9  # type: ignore[index]
    assert f"{section}: version 9" in _load_error(json.dumps(body))


def test_a_survey_without_its_expanded_items_is_refused_naming_index_and_type():
    body = _plan()
    body["mission"]["items"].insert(2, {"type": "ComplexItem", "complexItemType": "survey"})  # type: ignore[index]
    message = _load_error(json.dumps(body))
    assert "mission item 2" in message and "'survey'" in message
    assert "TransectStyleComplexItem.Items" in message


def _survey(kind: str, inner: list[dict[str, object]]) -> dict[str, object]:
    return {
        "type": "ComplexItem",
        "complexItemType": kind,
        "version": 5,
        "TransectStyleComplexItem": {"Items": inner, "version": 1},
    }


@pytest.mark.parametrize("kind", ["survey", "CorridorScan"])
def test_a_transect_complex_item_reads_as_its_expanded_items_in_place(kind):
    body = _plan()
    items = body["mission"]["items"]  # type: ignore[index]
    plain = qgc_plan.loads(json.dumps(body))
    inner = [dict(item, doJumpId=100 + i) for i, item in enumerate(items[1:3])]
    body["mission"]["items"] = [items[0], _survey(kind, inner), *items[3:]]  # type: ignore[index]
    assert qgc_plan.loads(json.dumps(body)) == plain


def test_a_do_jump_into_a_survey_finds_its_expanded_item():
    body = _plan()
    items = body["mission"]["items"]  # type: ignore[index]
    inner = [dict(item, doJumpId=50 + i) for i, item in enumerate(items[1:3])]
    jump = {
        "type": "SimpleItem", "command": 177, "frame": 2, "autoContinue": True,
        "params": [51, 2, 0, 0, 0, 0, 0], "doJumpId": 60,
    }  # fmt: skip
    body["mission"]["items"] = [items[0], _survey("survey", inner), jump]  # type: ignore[index]
    mission = qgc_plan.loads(json.dumps(body))
    assert mission.items[-1].command == MavCmd.DO_JUMP and mission.items[-1].param1 == 2.0


@pytest.mark.parametrize("kind", ["StructureScan", "fwLandingPattern"])
def test_complex_items_without_expanded_items_stay_a_one_line_refusal(kind):
    body = _plan()
    body["mission"]["items"].insert(1, {"type": "ComplexItem", "complexItemType": kind})  # type: ignore[index]
    message = _load_error(json.dumps(body))
    assert f"mission item 1 (ComplexItem {kind!r})" in message and "no expanded items" in message


@pytest.mark.parametrize("section", ["geoFence", "rallyPoints"])
@pytest.mark.parametrize("version", [1, None])
def test_legacy_fence_and_rally_sections_are_ignored_with_a_note_as_qgc_does(section, version):
    body = json.loads(qgc_plan.dumps(scout_mission("px4")))
    body[section] = {"version": version, "polygon": [[1.0, 2.0]], "points": [[1.0, 2.0, 3.0]]}
    if version is None:
        del body[section]["version"]
    mission = qgc_plan.loads(json.dumps(body))
    kept = mission.rally if section == "geoFence" else mission.fence
    assert kept == (
        scout_mission("px4").rally if section == "geoFence" else scout_mission("px4").fence
    )
    assert (mission.fence if section == "geoFence" else mission.rally) == ()
    assert [n for n in mission.extras["notes"] if n.startswith(f"{section}: version")]


def _terrain_item(amsl: object) -> dict[str, object]:
    return {
        "type": "SimpleItem", "command": 16, "frame": 0, "autoContinue": True,
        "params": [0, 0, 0, None, 47.39, 8.54, None], "AltitudeMode": 3, "Altitude": 50,
        "AMSLAltAboveTerrain": amsl,
    }  # fmt: skip


def test_calc_above_terrain_without_a_computed_altitude_says_what_to_do():
    body = _plan()
    body["mission"]["items"].insert(2, _terrain_item(None))  # type: ignore[index]
    message = _load_error(json.dumps(body))
    assert "mission item 2" in message and "AltitudeMode 3 ('calc above terrain')" in message
    assert "save it again" in message


def test_calc_above_terrain_with_a_computed_amsl_altitude_uses_it():
    body = _plan()
    body["mission"]["items"].insert(2, _terrain_item(612.5))  # type: ignore[index]
    mission = qgc_plan.loads(json.dumps(body))
    assert mission.items[2].z == 612.5 and mission.items[2].frame == 0
    assert any("AMSLAltAboveTerrain" in n for n in mission.extras["notes"])


def test_latitude_91_is_refused_naming_the_item():
    body = _plan()
    body["mission"]["items"][3]["params"][4] = 91.0  # type: ignore[index]
    message = _load_error(json.dumps(body))
    assert "mission item 3" in message and "latitude" in message


def test_nan_altitude_on_a_positional_item_is_refused():
    body = _plan()
    body["mission"]["items"][3]["params"][6] = None  # type: ignore[index]
    message = _load_error(json.dumps(body))
    assert "mission item 3" in message and "altitude" in message


def test_params_of_the_wrong_length_or_type_are_refused():
    body = _plan()
    body["mission"]["items"][1]["params"] = [1, 2, 3]  # type: ignore[index]
    assert "7 values" in _load_error(json.dumps(body))
    body = _plan()
    body["mission"]["items"][1]["params"][1] = "5"  # type: ignore[index]
    assert "params[1]" in _load_error(json.dumps(body))


def test_mission_over_the_px4_limit_is_refused_with_a_limit_error():
    body = _plan()
    item = body["mission"]["items"][3]  # type: ignore[index]
    body["mission"]["items"] = [item] * 501  # type: ignore[index]
    with pytest.raises(MissionLimitError, match="500"):
        qgc_plan.loads(json.dumps(body), "big.plan")


def test_ardupilot_writer_refuses_a_mission_without_a_home_placeholder():
    items = (MissionItem(seq=0, frame=3, command=22, current=1, x=1, y=1, z=10.0),)
    with pytest.raises(MissionFormatError, match="home placeholder"):
        qgc_plan.dumps(Mission(items=items, autopilot=Autopilot.ARDUPILOT))


# --- the registry and the file edge (scoutgcs.mission.formats) ---


def test_registry_picks_the_format_by_suffix_case_insensitively():
    from scoutgcs.mission.formats import format_for, geojson, kml, qgc_wpl

    assert format_for("a/b/m.PLAN") is qgc_plan
    assert format_for("m.waypoints") is qgc_wpl
    assert format_for("m.geojson") is geojson
    assert format_for("m.TXT") is qgc_wpl
    assert format_for("m.Fence.txt") is qgc_wpl.FENCE_FILE
    assert format_for("m.rally.txt") is qgc_wpl.RALLY_FILE
    assert format_for("m.KMZ") is kml
    with pytest.raises(MissionFormatError, match=r"m\.gpx.*\.geojson, \.kml, .*\.waypoints"):
        format_for("m.gpx")


def test_write_then_read_gives_back_the_mission_with_ordinary_permissions(tmp_path):
    from scoutgcs.mission.formats import read_mission, write_mission

    mission = scout_mission("px4")
    target = tmp_path / "m.plan"
    write_mission(target, mission)
    assert read_mission(target) == mission
    assert target.stat().st_mode & 0o777 == 0o666 & ~_umask()
    assert [p.name for p in tmp_path.iterdir()] == ["m.plan"]  # no temp file left behind


def _umask() -> int:
    import os

    mask = os.umask(0)
    os.umask(mask)
    return mask


def test_a_refused_write_leaves_the_existing_file_untouched(tmp_path):
    from scoutgcs.mission.formats import write_mission

    target = tmp_path / "m.waypoints"
    target.write_text("precious", encoding="utf-8")
    with pytest.raises(MissionFormatError, match=r"m\.waypoints: .*cannot hold the fence"):
        write_mission(target, scout_mission("ardupilot"), strict=True)
    assert target.read_text(encoding="utf-8") == "precious"
    assert [p.name for p in tmp_path.iterdir()] == ["m.waypoints"]


def test_read_errors_name_the_file(tmp_path):
    from scoutgcs.mission.formats import read_mission

    with pytest.raises(MissionFormatError, match="no such file"):
        read_mission(tmp_path / "missing.plan")
    binary = tmp_path / "binary.plan"
    binary.write_bytes(b"\xff\xfe\x00junk")
    with pytest.raises(MissionFormatError, match=r"binary\.plan: not UTF-8"):
        read_mission(binary)


def test_dropped_lists_name_what_a_format_cannot_hold():
    from scoutgcs.mission.formats import dropped_lists

    mission = scout_mission("ardupilot")
    assert dropped_lists("m.waypoints", mission) == ("fence", "rally")
    assert dropped_lists("m.plan", mission) == ()
    assert dropped_lists("m.waypoints", scout_mission("ardupilot", with_fence=False)) == ()


def test_mission_from_path_is_the_expansion_of_an_array_or_a_path3d():
    import numpy as np

    from scoutgcs.config import MissionSettings
    from scoutgcs.mission.formats import mission_from_path
    from scoutgcs.mission.geo import GeoOrigin
    from scoutgcs.mission.items import expand_mission
    from scoutgcs.trajectory import Path3D

    pts = np.array([[0.0, 0.0, 30.0], [50.0, 20.0, 30.0]])
    origin = GeoOrigin(10.0, 20.0, 5.0)
    expected = expand_mission(pts, origin, MissionSettings())
    assert mission_from_path(Path3D(pts), origin, MissionSettings()) == expected
    assert mission_from_path(pts.tolist(), origin, MissionSettings()) == expected


def test_an_ardupilot_plan_without_a_planned_home_keeps_every_item_and_says_so():
    body = json.loads(qgc_plan.dumps(scout_mission("ardupilot")))
    body["mission"]["plannedHomePosition"] = [None, None, None]
    mission = qgc_plan.loads(json.dumps(body))
    assert mission.autopilot == Autopilot.GENERIC
    assert [i.command for i in mission.items] == [
        i.command for i in scout_mission("ardupilot").items[1:]
    ]
    assert any("without plannedHomePosition" in n for n in mission.extras["notes"])


@pytest.mark.parametrize(("alt_frame", "mode"), [("relative", 1), ("amsl", 2)])
def test_the_plan_altitude_mode_is_the_frame_every_item_flies(alt_frame, mode):
    """QGC gives a new item the plan's mode, and copies the previous item's only when the plan is
    Mixed (MissionController::_insertSimpleMissionItemWorker): an AMSL plan must say AMSL."""
    import json

    import numpy as np

    from scoutgcs.config import MissionSettings
    from scoutgcs.mission.geo import GeoOrigin
    from scoutgcs.mission.items import expand_mission

    pts = np.array([[0.0, 0.0, 30.0], [80.0, 10.0, 40.0], [120.0, 60.0, 30.0]])
    settings = MissionSettings(alt_frame=alt_frame, autopilot="px4", speed_m_s=7.5)
    mission = expand_mission(pts, GeoOrigin(47.0, 8.0, 500.0), settings)
    body = json.loads(qgc_plan.dumps(mission))["mission"]
    assert body["globalPlanAltitudeMode"] == mode
    assert {it["AltitudeMode"] for it in body["items"] if "AltitudeMode" in it} == {mode}
    # the speeds QGC copies into its settings are the ones the mission flies
    assert body["cruiseSpeed"] == body["hoverSpeed"] == 7.5


def test_a_plan_of_mixed_frames_says_mixed():
    import json

    mission = scout_mission("px4")
    items = list(mission.items)
    first = next(i for i, it in enumerate(items) if it.command == MavCmd.NAV_WAYPOINT)
    items[first] = replace(items[first], frame=MavFrame.GLOBAL, z=items[first].z + 488.0)
    mixed = replace(mission, items=tuple(items))
    assert json.loads(qgc_plan.dumps(mixed))["mission"]["globalPlanAltitudeMode"] == 0


def test_fence_and_rally_items_do_not_autocontinue_as_qgc_and_mavsdk_send_them():
    mission = scout_mission("ardupilot")
    assert mission.fence and mission.rally
    assert {it.autocontinue for it in (*mission.fence, *mission.rally)} == {0}
    back = qgc_plan.loads(qgc_plan.dumps(mission))
    assert {it.autocontinue for it in (*back.fence, *back.rally)} == {0}
