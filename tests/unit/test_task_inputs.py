"""Task inputs: area and site parsers (local and WGS84), and the camera actions of a task flight."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from scoutgcs.app.missions import lane_actions
from scoutgcs.app.task_inputs import parse_area, parse_point, parse_sites
from scoutgcs.errors import ConfigError, InputError
from scoutgcs.mission.geo import GeoOrigin, enu2geodetic

ORIGIN = GeoOrigin(47.3977, 8.5456, 488.0)


def _square(x: float, y: float, side: float) -> list[tuple[float, float]]:
    return [(x, y), (x + side, y), (x + side, y + side), (x, y + side)]


@settings(max_examples=60, deadline=None)
@given(st.floats(-2000, 2000), st.floats(-2000, 2000), st.floats(1, 1000))
def test_local_area_text_round_trips(x: float, y: float, side: float) -> None:
    ring = _square(x, y, side)
    text = ";".join(f"{a!r},{b!r}" for a, b in ring)
    poly = parse_area(text, "local", None)
    assert list(poly.exterior.coords)[:4] == ring


@settings(max_examples=40, deadline=None)
@given(st.floats(-3000, 3000), st.floats(-3000, 3000))
def test_wgs84_point_lands_where_it_was_taken_from(x: float, y: float) -> None:
    lat, lon, _ = enu2geodetic(np.array([x, y, 0.0]), ORIGIN)
    back = parse_point(f"{lat!r},{lon!r}", "--start", "wgs84", ORIGIN)
    # A point on the ground, not the tangent plane: the curvature drop moves it by < 1 cm here.
    assert np.allclose(back, (x, y), atol=0.01)


def test_geojson_area_and_sites_are_wgs84_lon_lat(tmp_path: Path) -> None:
    ring = _square(10.0, 20.0, 100.0)
    lonlat = []
    for x, y in ring:
        lat, lon, _ = enu2geodetic(np.array([x, y, 0.0]), ORIGIN)
        lonlat.append([float(lon), float(lat)])
    area = tmp_path / "area.geojson"
    feature = {"type": "Feature", "geometry": {"type": "Polygon", "coordinates": [lonlat]}}
    area.write_text(json.dumps({"type": "FeatureCollection", "features": [feature]}))
    poly = parse_area(str(area), "local", ORIGIN)
    assert np.allclose(np.asarray(poly.exterior.coords)[:4], ring, atol=0.01)
    pts = tmp_path / "sites.geojson"
    pts.write_text(
        json.dumps(
            {
                "type": "GeometryCollection",
                "geometries": [{"type": "Point", "coordinates": c} for c in lonlat],
            }
        )
    )
    assert np.allclose(
        parse_sites([str(pts), "1,2"], "local", ORIGIN), [*ring, (1.0, 2.0)], atol=0.01
    )
    with pytest.raises(ConfigError, match="--origin"):
        parse_area(str(area), "local", None)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("0,0;1,0", "at least 3"),
        ("0,0;2,2;2,0;0,2", "not a simple polygon"),
        ("0,0;1,x;2,2", "X,Y"),
    ],
)
def test_bad_area_text_names_what_is_wrong(text: str, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        parse_area(text, "local", None)


def test_geojson_without_a_polygon_is_refused_by_file(tmp_path: Path) -> None:
    f = tmp_path / "a.geojson"
    f.write_text(json.dumps({"type": "Point", "coordinates": [8.5, 47.3]}))
    with pytest.raises(InputError, match=r"a.geojson: no GeoJSON Polygon"):
        parse_area(str(f), "local", ORIGIN)


@settings(max_examples=80, deadline=None)
@given(st.lists(st.booleans(), min_size=1, max_size=30))
def test_camera_goes_on_where_work_starts_and_off_where_it_ends(work: list[bool]) -> None:
    actions = lane_actions(work, 12.5)
    on = sorted(j for j, a in actions.items() if a.camera_trigger_m == 12.5)
    off = sorted(j for j, a in actions.items() if a.camera_trigger_m == 0.0)
    flags = [False, *work, False]
    assert on == [j for j in range(len(work)) if work[j] and not flags[j]]
    assert off == [j for j in range(1, len(work) + 1) if flags[j] and not flags[j + 1]]
    assert len(on) == len(off)
