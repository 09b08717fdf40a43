"""formats.geojson: RFC 7946 FeatureCollection <-> Mission."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from hypothesis import given

from scoutgcs.errors import InputError
from scoutgcs.mission.formats import geojson
from tests.strategies import missions, scout_mission

DATA = Path(__file__).resolve().parents[1] / "data" / "missions"
FIELD = DATA.parent / "field"


@given(missions())
def test_loads_dumps_round_trips_exactly_nan_included(mission):
    assert geojson.loads(geojson.dumps(mission)) == mission


@pytest.mark.parametrize("autopilot", ["ardupilot", "px4"])
def test_writer_matches_the_golden_file(autopilot):
    golden = (DATA / f"scout_{autopilot}.geojson").read_text(encoding="utf-8")
    assert geojson.dumps(scout_mission(autopilot)) == golden
    assert geojson.loads(golden, "golden") == scout_mission(autopilot)


def _features(role: str, body: dict) -> list[dict]:
    return [f for f in body["features"] if f["properties"]["role"] == role]


def test_flight_path_is_a_lon_lat_amsl_linestring_of_the_positional_items():
    mission = scout_mission("px4")
    body = json.loads(geojson.dumps(mission))
    assert body["type"] == "FeatureCollection"
    (path,) = _features("flight_path", body)
    positional = [i for i in mission.items if i.has_position]
    assert path["geometry"]["type"] == "LineString"
    home_m = mission.home_alt_amsl_m
    expected = [[i.lon_deg, i.lat_deg, i.z + (home_m if i.frame == 3 else 0.0)] for i in positional]
    assert path["geometry"]["coordinates"] == expected
    assert expected[0][2] == home_m + 35.0  # take-off altitude, relative to home


def test_every_item_is_a_feature_with_its_wire_fields():
    mission = scout_mission("ardupilot")
    body = json.loads(geojson.dumps(mission))
    items = _features("mission_item", body)
    assert len(items) == len(mission.items) + len(mission.fence) + len(mission.rally)
    takeoff = next(f for f in items if f["properties"]["command_name"] == "NAV_TAKEOFF")
    assert takeoff["geometry"]["type"] == "Point"
    props = takeoff["properties"]
    assert (props["seq"], props["command"], props["frame"], props["list"]) == (1, 22, 3, "mission")
    assert len(props["params"]) == 4
    speed = next(f for f in items if f["properties"]["command_name"] == "DO_CHANGE_SPEED")
    assert speed["geometry"] is None  # no position, still restored on reading


def test_fence_polygons_are_closed_polygon_features():
    body = json.loads(geojson.dumps(scout_mission("ardupilot")))
    polygons = _features("fence_polygon", body)
    assert [p["properties"]["inclusion"] for p in polygons] == [True, False]
    ring = polygons[0]["geometry"]["coordinates"][0]
    assert ring[0] == ring[-1] and len(ring) == 5


def _error(text: str) -> str:
    with pytest.raises(InputError) as info:
        geojson.loads(text, "bad.geojson")
    message = str(info.value)
    assert message.startswith("bad.geojson: ") and "\n" not in message
    return message


def test_a_moved_point_is_refused_because_properties_and_geometry_disagree():
    body = json.loads(geojson.dumps(scout_mission("px4")))
    feature = _features("mission_item", body)[3]
    feature["geometry"]["coordinates"][1] += 0.001
    assert "disagrees" in _error(json.dumps(body))


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("", "empty"),
        ('{"type": "FeatureCollection", "features": [', "not valid JSON"),
        ('{"type": "Feature"}', "'Feature' is not 'FeatureCollection'"),
        ('{"type": "FeatureCollection", "features": []}', "not a mission written by scoutgcs"),
    ],
)
def test_malformed_files_are_refused(text, expected):
    assert expected in _error(text)


def test_latitude_out_of_range_is_refused_naming_the_feature():
    body = json.loads(geojson.dumps(scout_mission("px4")))
    feature = _features("mission_item", body)[0]
    feature["properties"]["x"] = 910_000_000
    assert "latitude" in _error(json.dumps(body))


def test_items_without_a_place_get_null_geometry_and_stay_out_of_the_flight_line():
    from scoutgcs.mission.formats import read_mission

    mission = read_mission(FIELD / "ardupilot_copter_do_change_speed.txt")
    body = json.loads(geojson.dumps(mission))
    items = [f for f in body["features"] if f["properties"]["role"] == "mission_item"]
    by_command = {(f["properties"]["seq"], f["properties"]["command"]): f for f in items}
    # TAKEOFF at 0,0 ("here"), DO_CHANGE_SPEED in frame 3 at 0,0, RTL: none is a point on a map.
    for seq, command in [(1, 22), (2, 178), (4, 178), (10, 20)]:
        assert by_command[(seq, command)]["geometry"] is None
    line = next(f for f in body["features"] if f["properties"]["role"] == "flight_path")
    assert [0.0, 0.0] not in [c[:2] for c in line["geometry"]["coordinates"]]
    assert len(line["geometry"]["coordinates"]) == sum(1 for i in mission.items if i.located)
    assert geojson.loads(geojson.dumps(mission)) == mission


def test_current_flags_in_a_geojson_file_are_advisory():
    body = json.loads(geojson.dumps(scout_mission("px4")))
    for feature in body["features"]:
        if feature["properties"].get("role") == "mission_item":
            feature["properties"]["current"] = 1
    mission = geojson.loads(json.dumps(body))
    assert [i.current for i in mission.items] == [1] + [0] * (len(mission.items) - 1)
    assert any("marked current" in n for n in mission.extras["notes"])
