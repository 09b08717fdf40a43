"""Path JSON: round trips, validation naming the bad field, atomic writes."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from scoutgcs.app.pathfile import (
    MapRef,
    PathFile,
    PathSettings,
    dumps_path_json,
    loads_path_json,
    read_path_json,
    write_path_json,
)
from scoutgcs.errors import MissionFormatError
from scoutgcs.mission.geo import GeoOrigin

coords = st.floats(-1e4, 1e4, allow_nan=False)


def _sample() -> PathFile:
    wps = np.array([[0.0, 0.0, 35.0], [10.0, 5.0, 40.0], [20.0, 5.0, 35.0]])
    return PathFile(
        wps,
        (0.0, 0.0, 35.0),
        (20.0, 5.0, 35.0),
        GeoOrigin(47.4, 8.5, 400.0),
        {"length_m": 21.2, "method": "default", "waypoint_count": 3, "min_clearance_m": np.inf},
    )


@given(
    arrays(np.float64, st.tuples(st.integers(1, 20), st.just(3)), elements=coords),
    st.one_of(st.none(), st.builds(GeoOrigin, st.floats(-80, 80), st.floats(-180, 180), coords)),
)
def test_loads_inverts_dumps(waypoints: np.ndarray, origin: GeoOrigin | None) -> None:
    start = tuple(float(v) for v in waypoints[0])
    target = tuple(float(v) for v in waypoints[-1])
    data = PathFile(waypoints, start, target, origin, {"length_m": 1.5})  # type: ignore[arg-type]
    back = loads_path_json(dumps_path_json(data))
    np.testing.assert_array_equal(back.waypoints_m, waypoints)
    assert back.start_m == start and back.target_m == target
    assert back.origin == origin
    assert back.metrics == {"length_m": 1.5}


positive = st.floats(0.01, 500.0, allow_nan=False)
map_refs = st.builds(
    MapRef,
    st.one_of(
        st.just("builtin:city-block?size=220&seed=0"),
        st.text("abcdefghij_-", min_size=1, max_size=12).map(lambda s: f"maps/{s}.npz"),
    ),
    positive,
)
path_settings = st.builds(
    PathSettings,
    st.floats(0.0, 50.0),
    st.floats(0.0, 50.0),
    positive,
    st.floats(0.0, 10.0),
    positive,
    st.sampled_from(["band", "all"]),
)


@given(st.one_of(st.none(), map_refs), st.one_of(st.none(), path_settings))
def test_optional_map_and_settings_survive_a_round_trip(
    map_ref: MapRef | None, settings: PathSettings | None
) -> None:
    base = _sample()
    data = PathFile(
        base.waypoints_m, base.start_m, base.target_m, base.origin, base.metrics, map_ref, settings
    )
    back = loads_path_json(dumps_path_json(data))
    assert back.map == map_ref and back.settings == settings


def test_dump_follows_the_documented_schema() -> None:
    doc = json.loads(dumps_path_json(_sample()))
    assert doc["frame"] == "local_enu" and doc["units"] == "m"
    assert doc["waypoints"][1] == [10.0, 5.0, 40.0]
    assert doc["origin"] == {"lat_deg": 47.4, "lon_deg": 8.5, "alt_amsl_m": 400.0}
    assert doc["metrics"]["min_clearance_m"] is None  # JSON has no infinity


@pytest.mark.parametrize(
    ("mutate", "field"),
    [
        (lambda d: d.pop("waypoints"), "missing field 'waypoints'"),
        (lambda d: d.update(frame="local_ned"), "frame 'local_ned'"),
        (lambda d: d.update(units="ft"), "units 'ft'"),
        (lambda d: d["waypoints"].__setitem__(1, [1.0, "x", 2.0]), r"waypoints\[1\]"),
        (lambda d: d.update(start=[1.0, 2.0]), "start: expected"),
        (lambda d: d.update(target=[1.0, 2.0, True]), "target: expected"),
        (lambda d: d.update(waypoints=[]), "waypoints must be a non-empty"),
        (lambda d: d.update(origin={"lat_deg": 95.0, "lon_deg": 0.0}), "latitude 95.0"),
        (lambda d: d.update(origin={"lat": 1.0}), "origin needs lat_deg"),
        (lambda d: d.update(metrics=[1]), "metrics must be an object"),
    ],
)
def test_bad_field_is_named(mutate: object, field: str) -> None:
    doc = json.loads(dumps_path_json(_sample()))
    mutate(doc)  # type: ignore[operator]
    with pytest.raises(MissionFormatError, match=f"plan.json: .*{field}"):
        loads_path_json(json.dumps(doc), "plan.json")


def test_non_json_text_is_reported_with_its_line() -> None:
    with pytest.raises(MissionFormatError, match=r"p\.json: not JSON .* line 2"):
        loads_path_json('{\n"frame": }', "p.json")


def test_write_then_read_round_trips_and_leaves_no_temporary(tmp_path: Path) -> None:
    out = tmp_path / "path.json"
    write_path_json(out, _sample())
    back = read_path_json(out)
    np.testing.assert_array_equal(back.waypoints_m, _sample().waypoints_m)
    assert back.metrics["method"] == "default"
    assert [p.name for p in tmp_path.iterdir()] == ["path.json"]


def test_failed_write_keeps_the_old_file(tmp_path: Path) -> None:
    out = tmp_path / "path.json"
    out.write_text("old")
    bad = PathFile(np.zeros((1, 3)), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), None, {"x": object()})  # type: ignore[dict-item]
    with pytest.raises(TypeError):
        write_path_json(out, bad)
    assert out.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["path.json"]


def test_missing_file_is_a_format_error_naming_it(tmp_path: Path) -> None:
    with pytest.raises(MissionFormatError, match=r"nope\.json: cannot read"):
        read_path_json(tmp_path / "nope.json")
