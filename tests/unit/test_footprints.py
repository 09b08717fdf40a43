"""Building footprints (GeoJSON, OSM XML) rasterised with their heights onto a local ENU grid."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pymap3d
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from scoutgcs.app.pipeline import TerrainOptions, plan_path
from scoutgcs.cli import main
from scoutgcs.errors import EXIT_BAD_INPUT, InvalidEndpointError, MapError
from scoutgcs.geodata import GeoRequest, load_georeferenced
from scoutgcs.geodata.footprints import read_buildings
from scoutgcs.maps import load_map
from tests.geotiffs import WGS84, write_tif

OSM = Path(__file__).resolve().parents[1] / "data" / "terrain" / "kirchberg-buildings.osm"
LON0, LAT0 = 10.0700, 48.1355


def _square(lon: float, lat: float, size_deg: float = 0.0001) -> list[list[float]]:
    return [
        [lon, lat],
        [lon + size_deg, lat],
        [lon + size_deg, lat + size_deg],
        [lon, lat + size_deg],
        [lon, lat],
    ]


def _geojson(tmp_path: Path, features: list[dict[str, object]]) -> Path:
    path = tmp_path / "buildings.geojson"
    path.write_text(json.dumps({"type": "FeatureCollection", "features": features}))
    return path


def test_an_osm_extract_gives_levels_times_three_metres_and_defaults_with_a_note() -> None:
    buildings = read_buildings(OSM)
    assert sorted(b.height_m for b in buildings) == [6.0, 6.0, 10.0, 10.0]
    m = load_map(OSM)
    assert any("2 of 4 buildings" in n and "10 m" in n for n in m.notes)
    assert m.geo is not None
    # Each footprint's centroid, placed by pymap3d, falls on a cell of that building's height.
    for b in buildings:
        c = b.footprint.representative_point()
        e, n, _ = pymap3d.geodetic2enu(c.y, c.x, 0.0, m.geo.lat_deg, m.geo.lon_deg, 0.0)
        ix, iy = m.grid.metres2cell(np.array([e, n]))
        assert m.heightmap_m[ix, iy] == b.height_m


def test_geojson_polygons_and_multipolygons_take_height_or_levels_and_points_are_ignored(
    tmp_path: Path,
) -> None:
    path = _geojson(
        tmp_path,
        [
            {
                "type": "Feature",
                "properties": {"height": "12 m"},
                "geometry": {"type": "Polygon", "coordinates": [_square(LON0, LAT0)]},
            },
            {
                "type": "Feature",
                "properties": {"building:levels": 5},
                "geometry": {
                    "type": "MultiPolygon",
                    "coordinates": [[_square(LON0 + 0.0003, LAT0)], [_square(LON0 + 0.0006, LAT0)]],
                },
            },
            {
                "type": "Feature",
                "properties": {"height": 99},
                "geometry": {"type": "Point", "coordinates": [LON0, LAT0]},
            },
        ],
    )
    m = load_map(path)
    tops = np.unique(m.heightmap_m)
    assert tops.tolist() == [0.0, 12.0, 15.0]
    # Every touched cell counts: the 11 m x 7.4 m square covers at least its own area in cells.
    assert np.count_nonzero(m.heightmap_m == 12.0) >= 7 * 11


def test_footprints_stand_on_a_ground_model(tmp_path: Path) -> None:
    path = _geojson(
        tmp_path,
        [
            {
                "type": "Feature",
                "properties": {"height": 20},
                "geometry": {"type": "Polygon", "coordinates": [_square(LON0, LAT0)]},
            },
        ],
    )
    slope = np.tile(np.linspace(400.0, 460.0, 120), (120, 1))
    dtm = write_tif(
        tmp_path / "dtm.tif", slope, crs=WGS84, pixel=2e-5, west=LON0 - 0.0012, south=LAT0 - 0.0012
    )
    m = load_georeferenced(path, GeoRequest(ground=dtm, home_lonlat=(LON0 - 0.0004, LAT0)))
    assert m.has_terrain and m.geo is not None
    assert 400.0 < m.geo.alt_amsl_m < 460.0
    assert np.ptp(m.ground) > 20.0
    assert m.heightmap_m.max() == 20.0


def test_a_geojson_without_polygons_is_one_line_exit_3(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = _geojson(
        tmp_path,
        [
            {
                "type": "Feature",
                "properties": {},
                "geometry": {"type": "Point", "coordinates": [LON0, LAT0]},
            }
        ],
    )
    assert main(["map", "info", str(path)]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip()
    assert "no building footprints" in err and len(err.splitlines()) == 1
    with pytest.raises(MapError, match="not valid GeoJSON"):
        (tmp_path / "bad.geojson").write_text("{")
        load_map(tmp_path / "bad.geojson")


def test_a_plan_over_the_osm_town_flies_over_the_houses_and_refuses_a_roof_landing() -> None:
    start = (48.13500, 10.06930)  # lat, lon on the track south-west of the houses
    target = (48.13600, 10.07060)
    planned = plan_path(OSM, start, target, terrain=TerrainOptions(coords="wgs84"))
    assert planned.report.ok
    assert planned.map.heightmap_m.max() == 10.0
    roof = (48.13594, 10.06979)  # inside house no. 6 (Haydnstrasse), no height: 10 m
    with pytest.raises(InvalidEndpointError, match=r"roof 10\.0 m"):
        plan_path(OSM, start, roof, terrain=TerrainOptions(coords="wgs84"))


@settings(max_examples=12, deadline=None)
@given(
    east_m=st.floats(20.0, 80.0),
    north_m=st.floats(20.0, 80.0),
    width_m=st.floats(4.0, 30.0),
    depth_m=st.floats(4.0, 30.0),
    levels=st.integers(1, 30),
)
def test_a_footprint_covers_its_own_cells_at_its_height_and_nothing_far_from_it(
    tmp_path_factory: pytest.TempPathFactory,
    east_m: float,
    north_m: float,
    width_m: float,
    depth_m: float,
    levels: int,
) -> None:
    frame_lat, frame_lon = LAT0, LON0
    corners_enu = np.array(
        [
            [east_m, north_m],
            [east_m + width_m, north_m],
            [east_m + width_m, north_m + depth_m],
            [east_m, north_m + depth_m],
        ]
    )
    lat, lon, _ = pymap3d.enu2geodetic(
        corners_enu[:, 0], corners_enu[:, 1], 0.0, frame_lat, frame_lon, 0.0
    )
    ring = [[float(a), float(b)] for a, b in zip(lon, lat, strict=True)]
    path = _geojson(
        tmp_path_factory.mktemp("fp"),
        [
            {
                "type": "Feature",
                "properties": {"building:levels": str(levels)},
                "geometry": {"type": "Polygon", "coordinates": [[*ring, ring[0]]]},
            },
        ],
    )
    m = load_georeferenced(
        path,
        GeoRequest(home_lonlat=(frame_lon, frame_lat), points=(("start", frame_lon, frame_lat),)),
    )
    centre = corners_enu.mean(axis=0)
    ix, iy = m.grid.metres2cell(centre)
    assert m.heightmap_m[ix, iy] == 3.0 * levels
    cells = np.argwhere(m.heightmap_m > 0)
    xy = m.grid.cell2metres(cells)
    # Every marked cell touches the footprint: its centre is within half a cell diagonal of it.
    slack = m.resolution_m * 0.7072 + 0.05
    assert np.all(xy[:, 0] >= east_m - slack) and np.all(xy[:, 0] <= east_m + width_m + slack)
    assert np.all(xy[:, 1] >= north_m - slack) and np.all(xy[:, 1] <= north_m + depth_m + slack)
    assert len(cells) >= int(width_m - 1) * int(depth_m - 1)
