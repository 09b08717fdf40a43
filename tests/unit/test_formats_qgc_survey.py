"""--qgc-survey: the survey as a QGroundControl ``survey`` ComplexItem around our own items.

QGC cannot run here, so its loader's rules are written down as a table, key by key, and every
file we write is checked against it. Provenance (mavlink/qgroundcontrol, src/MissionManager/):

- ``SurveyComplexItem::load`` / ``_loadV4V5``: version 2..5 (5 current), type, complexItemType,
  entryLocation, angle, flyAlternateTransects (optional), splitConcavePolygons (version 5);
  ``_saveCommon`` writes version 5.
- ``QGCMapPolygon::loadFromJson`` (required): ``polygon``, an array of [lat, lon]: one polygon,
  no holes, so a multi-polygon area is one survey item per polygon (a plan holds any number).
- ``TransectStyleComplexItem::_load``: ``TransectStyleComplexItem`` object, version 2 (``_save``
  writes 2), TurnAroundDistance, CameraTriggerInTurnAround, HoverAndCapture, Refly90Degrees,
  CameraCalc, VisualTransectPoints and Items (required unless a preset), CameraShots; with
  DistanceMode 3 also TerrainAdjustTolerance/MaxClimbRate/MaxDescentRate.
- ``CameraCalc::load``: version 2 (1 is converted), CameraName, AdjustedFootprintSide,
  AdjustedFootprintFrontal, DistanceToSurface, DistanceMode; a camera other than
  "Manual (no camera specs)" also needs ValueSetIsDistance, ImageDensity, FrontalOverlap,
  SideOverlap and the CameraSpec keys.
- ``MissionItem::load`` (each of Items): type "SimpleItem", frame, command, autoContinue, params
  (7 values, null for NaN), doJumpId (optional).
"""

from __future__ import annotations

import json
import math
from dataclasses import replace
from typing import Any

import pytest

from scoutgcs.mission.formats import qgc_plan
from scoutgcs.mission.formats.options import TransectArea, WriteOptions, qgc_grid_angle_deg
from scoutgcs.mission.items import MavCmd
from tests.strategies import scout_mission

NUMBER, STRING, BOOL, ARRAY, OBJECT = "number", "string", "bool", "array", "object"

SURVEY_KEYS = {  # key: (type, required)
    "version": (NUMBER, True),
    "type": (STRING, True),
    "complexItemType": (STRING, True),
    "entryLocation": (NUMBER, True),
    "angle": (NUMBER, True),
    "flyAlternateTransects": (BOOL, False),
    "splitConcavePolygons": (BOOL, True),
    "polygon": (ARRAY, True),
    "TransectStyleComplexItem": (OBJECT, True),
}
TRANSECT_KEYS = {
    "version": (NUMBER, True),
    "TurnAroundDistance": (NUMBER, True),
    "CameraTriggerInTurnAround": (BOOL, True),
    "HoverAndCapture": (BOOL, True),
    "Refly90Degrees": (BOOL, True),
    "CameraCalc": (OBJECT, True),
    "VisualTransectPoints": (ARRAY, True),
    "Items": (ARRAY, True),
    "CameraShots": (NUMBER, True),
}
CAMERA_CALC_KEYS = {
    "version": (NUMBER, True),
    "CameraName": (STRING, True),
    "AdjustedFootprintSide": (NUMBER, True),
    "AdjustedFootprintFrontal": (NUMBER, True),
    "DistanceToSurface": (NUMBER, True),
    "DistanceMode": (NUMBER, True),
}
ITEM_KEYS = {
    "type": (STRING, True),
    "frame": (NUMBER, True),
    "command": (NUMBER, True),
    "autoContinue": (BOOL, True),
    "params": (ARRAY, True),
    "doJumpId": (NUMBER, False),
}
SUPPORTED = {"survey": (2, 5), "transect": (2, 2), "camera_calc": (1, 2)}
MANUAL_CAMERA = "Manual (no camera specs)"
CALC_ABOVE_TERRAIN = 3


def _is(kind: str, value: Any) -> bool:
    """QJsonValue's types: a JSON number is Double (bool is not a number in JSON)."""
    return {
        NUMBER: isinstance(value, int | float) and not isinstance(value, bool),
        STRING: isinstance(value, str),
        BOOL: isinstance(value, bool),
        ARRAY: isinstance(value, list),
        OBJECT: isinstance(value, dict),
    }[kind]


def _validate(obj: dict[str, Any], table: dict[str, tuple[str, bool]], where: str) -> None:
    """JsonHelper::validateKeys: required keys present, every listed key of its type."""
    for key, (kind, required) in table.items():
        if key not in obj:
            assert not required, f"{where}: missing required key {key!r}"
            continue
        assert _is(kind, obj[key]), f"{where}: {key!r} is not a {kind}: {obj[key]!r}"


def qgc_loads_survey(item: dict[str, Any]) -> list[dict[str, Any]]:
    """What QGC's loaders accept of a survey ComplexItem; returns its Items."""
    _validate(item, SURVEY_KEYS, "survey")
    lo, hi = SUPPORTED["survey"]
    assert lo <= item["version"] <= hi and item["version"] == 5
    assert (item["type"], item["complexItemType"]) == ("ComplexItem", "survey")
    polygon = item["polygon"]
    assert len(polygon) >= 3 and all(len(v) in (2, 3) for v in polygon)
    assert all(-90 <= v[0] <= 90 and -180 <= v[1] <= 180 for v in polygon)
    transect = item["TransectStyleComplexItem"]
    _validate(transect, TRANSECT_KEYS, "TransectStyleComplexItem")
    assert transect["version"] == 2
    camera = transect["CameraCalc"]
    _validate(camera, CAMERA_CALC_KEYS, "CameraCalc")
    assert camera["version"] == 2
    assert camera["CameraName"] == MANUAL_CAMERA  # else the camera-spec keys are needed
    if camera["DistanceMode"] == CALC_ABOVE_TERRAIN:
        for key in ("TerrainAdjustTolerance", "TerrainAdjustMaxClimbRate"):
            assert _is(NUMBER, transect.get(key))
    assert camera["DistanceMode"] in (1, 2, 3, 4)
    assert all(len(p) in (2, 3) for p in transect["VisualTransectPoints"])
    for i, sub in enumerate(transect["Items"]):
        _validate(sub, ITEM_KEYS, f"Items[{i}]")
        assert sub["type"] == "SimpleItem" and len(sub["params"]) == 7
        assert all(p is None or _is(NUMBER, p) for p in sub["params"])
    return list(transect["Items"])


def _area() -> TransectArea:
    return TransectArea(
        outline_deg=((47.3978, 8.5457), (47.3986, 8.5457), (47.3986, 8.5480), (47.3978, 8.5480)),
        holes_deg=(((47.3981, 8.5465), (47.3983, 8.5465), (47.3983, 8.5470)),),
        angle_deg=qgc_grid_angle_deg(0.0),
        spacing_m=22.4,
        trigger_distance_m=12.5,
        distance_to_surface_m=40.0,
    )


def _plan(autopilot: str) -> tuple[Any, dict[str, Any]]:
    mission = scout_mission(autopilot)
    text = qgc_plan.dumps(mission, options=WriteOptions(area=_area(), qgc_complex=True))
    return mission, json.loads(text)


@pytest.mark.parametrize("autopilot", ["ardupilot", "px4"])
def test_every_key_qgc_reads_is_there_with_its_type(autopilot):
    _, plan = _plan(autopilot)
    complex_items = [it for it in plan["mission"]["items"] if it["type"] == "ComplexItem"]
    assert len(complex_items) == 1
    wrapped = qgc_loads_survey(complex_items[0])
    assert wrapped and all(sub["command"] != MavCmd.NAV_TAKEOFF for sub in wrapped)


@pytest.mark.parametrize("autopilot", ["ardupilot", "px4"])
def test_reading_our_survey_plan_back_gives_the_same_flight(autopilot):
    mission, plan = _plan(autopilot)
    read = qgc_plan.loads(json.dumps(plan))
    assert read == mission
    # and the doJumpIds run on through the survey, as QGC numbers them
    ids = [it.get("doJumpId") for it in plan["mission"]["items"] if it["type"] == "SimpleItem"]
    inner = [
        sub["doJumpId"]
        for it in plan["mission"]["items"]
        if it["type"] == "ComplexItem"
        for sub in it["TransectStyleComplexItem"]["Items"]
    ]
    assert sorted(ids + inner) == list(range(1, len(ids) + len(inner) + 1))


def test_the_survey_wraps_everything_between_the_speed_change_and_the_landing():
    mission, plan = _plan("px4")
    items = plan["mission"]["items"]
    assert [it.get("command") for it in items[:2]] == [MavCmd.NAV_TAKEOFF, MavCmd.DO_CHANGE_SPEED]
    assert items[2]["type"] == "ComplexItem" and items[-1]["command"] == MavCmd.NAV_LAND
    wrapped = items[2]["TransectStyleComplexItem"]["Items"]
    assert len(wrapped) == len(mission.items) - 3
    points = items[2]["TransectStyleComplexItem"]["VisualTransectPoints"]
    located = [s for s in wrapped if s["command"] == MavCmd.NAV_WAYPOINT]
    assert points == [s["params"][4:6] for s in located]


def test_the_camera_numbers_and_the_angle_are_qgcs_conventions():
    _, plan = _plan("px4")
    survey = next(it for it in plan["mission"]["items"] if it["type"] == "ComplexItem")
    camera = survey["TransectStyleComplexItem"]["CameraCalc"]
    assert (camera["AdjustedFootprintSide"], camera["AdjustedFootprintFrontal"]) == (22.4, 12.5)
    assert camera["DistanceToSurface"] == 40.0 and camera["DistanceMode"] == 1  # relative
    # lanes along east (0 deg counter-clockwise from east) run at bearing 90 in QGC
    assert math.isclose(survey["angle"], 90.0)
    assert math.isclose(qgc_grid_angle_deg(90.0), 0.0)
    assert survey["polygon"] == [list(v) for v in _area().outline_deg]


def test_a_mission_with_nothing_between_takeoff_and_landing_is_refused():
    from scoutgcs.errors import MissionFormatError
    from scoutgcs.mission.items import Mission

    mission = scout_mission("px4")
    kept = [it for it in mission.items if it.command != MavCmd.NAV_WAYPOINT]
    bare = Mission(
        items=tuple(replace(it, seq=i) for i, it in enumerate(kept)),
        home_lat_deg=mission.home_lat_deg,
        home_lon_deg=mission.home_lon_deg,
        home_alt_amsl_m=mission.home_alt_amsl_m,
        autopilot=mission.autopilot,
    )
    with pytest.raises(MissionFormatError, match="--qgc-survey: the mission has no waypoints"):
        qgc_plan.dumps(bare, options=WriteOptions(area=_area(), qgc_complex=True))


def test_the_default_stays_plain_items():
    mission = scout_mission("px4")
    plain = json.loads(qgc_plan.dumps(mission, options=WriteOptions(area=_area())))
    assert all(it["type"] == "SimpleItem" for it in plain["mission"]["items"])


def test_scoutgcs_survey_qgc_survey_writes_what_qgc_loads_and_says_what_editing_does(
    tmp_path, capsys
):
    from scoutgcs.cli import main
    from scoutgcs.mission.formats import read_mission

    plan, kml = tmp_path / "s.plan", tmp_path / "s.kml"
    argv = ["survey", "--map", "builtin:city-block", "--area", "20,20;200,20;200,120;20,120"]
    argv += ["--start", "5,5", "--height", "40", "--origin", "47.3977,8.5456,488"]
    assert main([*argv, "--qgc-survey", "-o", str(plan), "-o", str(kml)]) == 0
    err = capsys.readouterr().err
    assert "editing it in QGroundControl regenerates QGC's own lanes" in err
    body = json.loads(plan.read_text(encoding="utf-8"))
    (survey,) = [it for it in body["mission"]["items"] if it["type"] == "ComplexItem"]
    wrapped = qgc_loads_survey(survey)
    mission = read_mission(plan)
    assert len(wrapped) == len(mission.items) - 4  # home, take-off, speed ... land
    camera = survey["TransectStyleComplexItem"]["CameraCalc"]
    assert camera["DistanceToSurface"] == 40.0
    # the polygon is the --area, placed by --origin (first vertex 20 m east, 20 m north)
    from scoutgcs.mission.geo import GeoOrigin, geodetic2enu

    lat, lon = survey["polygon"][0]
    east, north, _ = geodetic2enu(lat, lon, 488.0, GeoOrigin(47.3977, 8.5456, 488.0))
    assert (east, north) == pytest.approx((20.0, 20.0), abs=1e-6)
    assert "<name>Survey area</name>" in kml.read_text(encoding="utf-8")


# --- a multi-polygon area: one QGC survey per polygon (QGC's survey holds one polygon) ---

ORIGIN = (47.3977, 8.5456, 488.0)
FIELD_A = ((10.0, 10.0), (90.0, 10.0), (90.0, 190.0), (10.0, 190.0))
FIELD_B = ((120.0, 10.0), (190.0, 10.0), (190.0, 190.0), (120.0, 190.0))
LANES = {
    "A": [((20.0, 20.0), (20.0, 180.0)), ((40.0, 180.0), (40.0, 20.0))],
    "B": [((130.0, 20.0), (130.0, 180.0)), ((150.0, 180.0), (150.0, 20.0))],
}


def _two_field_area(hole: bool = False) -> TransectArea:
    from shapely.geometry import MultiPolygon, Polygon

    from scoutgcs.mission.formats.options import transect_area_from_local
    from scoutgcs.mission.geo import GeoOrigin

    holes = [[(140.0, 60.0), (145.0, 60.0), (145.0, 70.0)]] if hole else []
    area_m = MultiPolygon([Polygon(FIELD_A), Polygon(FIELD_B, holes)])
    return transect_area_from_local(
        area_m, GeoOrigin(*ORIGIN), lane_angle_deg=90.0, spacing_m=20.0,
        trigger_distance_m=11.0, distance_to_surface_m=40.0, source="area fields.geojson",
    )  # fmt: skip


def _lanes_mission(order: list[tuple[str, int]]) -> Any:
    """Take-off at (5, 5), the lanes in ``order`` (field, lane) with the camera on along each
    (DO_SET_CAM_TRIGG_DIST after its first and last waypoint), back and land."""
    import numpy as np

    from scoutgcs.config import MissionSettings
    from scoutgcs.mission.geo import GeoOrigin
    from scoutgcs.mission.items import MavFrame, Mission, MissionItem, expand_mission

    ends = [end for field, lane in order for end in LANES[field][lane]]
    path = np.array([[x, y, 40.0] for x, y in [(5.0, 5.0), *ends, (5.0, 5.0)]])
    base = expand_mission(path, GeoOrigin(*ORIGIN), MissionSettings(autopilot="px4", camera=False))
    items, vertex = [], 0
    for item in base.items:
        items.append(item)
        if item.command == MavCmd.NAV_WAYPOINT:
            vertex += 1
            if vertex <= len(ends):
                on = vertex % 2 == 1  # odd vertices start a lane
                items.append(
                    MissionItem(0, MavFrame.MISSION, MavCmd.DO_SET_CAM_TRIGG_DIST,
                                param1=11.0 if on else 0.0, param3=1.0)
                )  # fmt: skip
    return Mission(
        items=tuple(replace(it, seq=i) for i, it in enumerate(items)),
        home_lat_deg=base.home_lat_deg, home_lon_deg=base.home_lon_deg,
        home_alt_amsl_m=base.home_alt_amsl_m, autopilot=base.autopilot,
    )  # fmt: skip


def _surveys(mission: Any, area: TransectArea) -> list[dict[str, Any]]:
    text = qgc_plan.dumps(mission, options=WriteOptions(area=area, qgc_complex=True))
    return json.loads(text)["mission"]["items"]


def _local(lat_lon: list[float]) -> tuple[float, float]:
    from scoutgcs.mission.geo import GeoOrigin, geodetic2enu

    east, north, _ = geodetic2enu(lat_lon[0], lat_lon[1], ORIGIN[2], GeoOrigin(*ORIGIN))
    return float(east), float(north)


def test_a_two_polygon_area_is_one_qgc_survey_per_polygon_each_with_its_own_lanes():
    from shapely.geometry import Point, Polygon

    mission = _lanes_mission([("B", 0), ("B", 1), ("A", 0), ("A", 1)])
    items = _surveys(mission, _two_field_area())
    kinds = [it["type"] for it in items]
    assert kinds == ["SimpleItem", "SimpleItem", "ComplexItem", "ComplexItem", "SimpleItem"]
    first, second = items[2], items[3]
    # in flight order: field B (the area's second polygon) first, then field A
    for survey, field in ((first, FIELD_B), (second, FIELD_A)):
        wrapped = qgc_loads_survey(survey)
        corners = [_local(v) for v in survey["polygon"]]
        assert corners == [pytest.approx(c, abs=1e-6) for c in field]
        shape = Polygon(field)
        lane_points = [
            _local(sub["params"][4:6])
            for k, sub in enumerate(wrapped)
            if sub["command"] == MavCmd.NAV_WAYPOINT
            and k + 1 < len(wrapped)
            and wrapped[k + 1]["command"] == MavCmd.DO_SET_CAM_TRIGG_DIST
        ]
        assert len(lane_points) == 4 and all(shape.contains(Point(p)) for p in lane_points)
    # every item flown once, in order, ids running on through both surveys
    options = WriteOptions(area=_two_field_area(), qgc_complex=True)
    assert qgc_plan.loads(qgc_plan.dumps(mission, options=options)) == mission
    ids = [
        sub["doJumpId"] for s in (first, second) for sub in s["TransectStyleComplexItem"]["Items"]
    ]
    assert ids == list(range(3, 3 + len(ids)))  # after the take-off (1) and speed change (2)


def test_a_flight_that_goes_back_to_a_polygon_is_refused_naming_the_area_and_its_polygons():
    from scoutgcs.errors import MissionFormatError

    mission = _lanes_mission([("A", 0), ("B", 0), ("B", 1), ("A", 1)])
    with pytest.raises(MissionFormatError) as refused:
        _surveys(mission, _two_field_area())
    message = str(refused.value)
    assert "area fields.geojson has 2 polygons" in message and "\n" not in message
    assert "without --qgc-survey" in message


def test_the_plan_note_says_which_polygons_each_file_surveys_and_that_qgc_shows_no_holes():
    from scoutgcs.mission.formats import loader_notes

    mission = _lanes_mission([("A", 0), ("A", 1), ("B", 0), ("B", 1)])
    options = WriteOptions(area=_two_field_area(hole=True), qgc_complex=True)
    (note,) = loader_notes("fields.plan", mission, options)
    assert "2 QGC survey items, one per polygon of area fields.geojson" in note
    assert "(polygons 1, 2 of 2)" in note
    assert "QGC's survey has no holes: it shows the hole in area fields.geojson" in note
    only_b = _lanes_mission([("B", 0), ("B", 1)])
    (note,) = loader_notes("fields-2.plan", only_b, options)
    assert "1 QGC survey item, one per polygon" in note and "(polygon 2 of 2)" in note
    assert loader_notes("plain.plan", mission, WriteOptions(area=_area())) == []


def _fields_file(tmp_path: Any) -> Any:
    """Field A (with a hole) and field B as a GeoJSON area, and a flat map under them."""
    import numpy as np

    from scoutgcs.mission.geo import GeoOrigin, enu2geodetic

    def ring(points: tuple[tuple[float, float], ...]) -> list[list[float]]:
        lat, lon, _ = enu2geodetic(
            np.array([[x, y, 0.0] for x, y in (*points, points[0])]), GeoOrigin(*ORIGIN)
        )
        return [[float(b), float(a)] for a, b in zip(lat, lon, strict=True)]

    hole = ((20.0, 60.0), (80.0, 60.0), (80.0, 140.0), (20.0, 140.0))
    polygons = [[ring(FIELD_A), ring(hole)], [ring(FIELD_B)]]
    features = [
        {"type": "Feature", "properties": {}, "geometry": {"type": "Polygon", "coordinates": c}}
        for c in polygons
    ]
    area = tmp_path / "fields.geojson"
    area.write_text(json.dumps({"type": "FeatureCollection", "features": features}))
    flat = tmp_path / "flat.npz"
    np.savez(flat, heightmap_m=np.zeros((200, 200)), resolution_m=1.0)
    return area, flat


def _survey_fields(tmp_path: Any, lane_angle_deg: str) -> tuple[int, Any, Any]:
    from scoutgcs.cli import main

    area, flat = _fields_file(tmp_path)
    argv = ["survey", "--map", str(flat), "--area", str(area), "--start", "5,5"]
    argv += ["--origin", ",".join(map(str, ORIGIN)), "--lane-angle", lane_angle_deg]
    plan, kml = tmp_path / "f.plan", tmp_path / "f.kml"
    # the KML first: a refused .plan must take back what was written before it
    return main([*argv, "--qgc-survey", "-o", str(kml), "-o", str(plan)]), plan, kml


def test_scoutgcs_survey_qgc_survey_of_two_fields_writes_a_survey_for_each_and_says_so(
    tmp_path, capsys
):
    code, plan, kml = _survey_fields(tmp_path, "0")  # lanes along x: field A, then field B
    assert code == 0
    err = capsys.readouterr().err
    assert "2 QGC survey items, one per polygon of area" in err and "(polygons 1, 2 of 2)" in err
    assert "QGC's survey has no holes: it shows the hole in area" in err
    items = json.loads(plan.read_text(encoding="utf-8"))["mission"]["items"]
    surveys = [it for it in items if it["type"] == "ComplexItem"]
    assert len(surveys) == 2 and all(qgc_loads_survey(s) for s in surveys)
    assert [[_local(v) for v in s["polygon"]] for s in surveys] == [
        [pytest.approx(c, abs=1e-6) for c in field] for field in (FIELD_A, FIELD_B)
    ]
    drawn = kml.read_text(encoding="utf-8")
    assert "Survey area (polygon 1 of 2)" in drawn and "Survey area (polygon 2 of 2)" in drawn


def test_scoutgcs_survey_qgc_survey_refuses_a_flight_back_to_a_field_and_writes_nothing(
    tmp_path, capsys
):
    code, plan, kml = _survey_fields(tmp_path, "90")  # lanes along y: back to field A after B
    assert code == 3
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and err[0].endswith("read 2 polygons, 1 hole, 22200 m²")
    assert "fields.geojson has 2 polygons and the flight goes back to polygon 1" in err[1]
    assert "without --qgc-survey" in err[1] and "Traceback" not in err[1]
    assert not plan.exists() and not kml.exists()
