"""Footprint files as they come: odd heights, broken OSM topology, coordinates that are not
degrees, data across the antimeridian. No obstacle may vanish without the reader saying so."""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import numpy as np
import pymap3d
import pytest
from scipy import ndimage

from scoutgcs.cli import main
from scoutgcs.config import BUILDING_DEFAULT_HEIGHT_M, FEET_TO_M
from scoutgcs.errors import EXIT_BAD_INPUT, CoordinateError, MapError
from scoutgcs.geodata.footprints import read_buildings, read_footprints
from scoutgcs.maps import load_map

LAT0, LON0 = 48.1355, 10.0700


def _ring(
    enu: list[tuple[float, float]], lat0: float = LAT0, lon0: float = LON0
) -> list[list[float]]:
    """ENU metres around (lat0, lon0) as a closed GeoJSON ring of [lon, lat]."""
    e, n = np.array(enu, dtype=float).T
    lat, lon, _ = pymap3d.enu2geodetic(e, n, 0.0, lat0, lon0, 0.0)
    lon = (np.asarray(lon) + 180.0) % 360.0 - 180.0  # east of 180 is written negative
    ring = [[float(a), float(b)] for a, b in zip(lon, lat, strict=True)]
    return [*ring, ring[0]]


def _box(x0: float, y0: float, x1: float, y1: float) -> list[tuple[float, float]]:
    return [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]


def _geojson(path: Path, rings: list[list[list[float]]], props: list[dict[str, object]]) -> Path:
    features = [
        {"type": "Feature", "properties": p, "geometry": {"type": "Polygon", "coordinates": [r]}}
        for r, p in zip(rings, props, strict=True)
    ]
    path.write_text(json.dumps({"type": "FeatureCollection", "features": features}))
    return path


@pytest.mark.parametrize(
    ("height", "metres"),
    [("150 ft", 150 * FEET_TO_M), ("45;50", 50.0), ("45,5", 45.5), ("4.5e1", 45.0)],
)
def test_a_geojson_height_in_units_lists_commas_or_exponents_is_not_the_default(
    tmp_path: Path, height: str, metres: float
) -> None:
    path = _geojson(tmp_path / "b.geojson", [_ring(_box(0, 0, 10, 10))], [{"height": height}])
    (building,) = read_buildings(path)
    assert building.height_m == pytest.approx(metres) and not building.defaulted
    m = load_map(path)
    assert m.heightmap_m.max() == pytest.approx(metres)
    assert not any("no height" in n for n in m.notes)


@pytest.mark.parametrize("height", [-45, "-45", 0, 5000, "tall", "12 km", True])
def test_a_negative_absurd_or_unreadable_height_is_refused_naming_the_feature(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], height: object
) -> None:
    path = _geojson(
        tmp_path / "b.geojson",
        [_ring(_box(0, 0, 10, 10)), _ring(_box(20, 0, 30, 10))],
        [{"height": 12}, {"height": height}],
    )
    assert main(["map", "info", str(path)]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "feature 1" in err and "height" in err


def test_only_buildings_without_a_height_tag_are_said_to_have_none(tmp_path: Path) -> None:
    path = _geojson(
        tmp_path / "b.geojson",
        [_ring(_box(0, 0, 10, 10)), _ring(_box(20, 0, 30, 10)), _ring(_box(40, 0, 50, 10))],
        [{"height": "150 ft"}, {"building:levels": "4"}, {"name": "shed"}],
    )
    m = load_map(path)
    assert sorted(np.unique(m.heightmap_m)) == pytest.approx(
        [0.0, BUILDING_DEFAULT_HEIGHT_M, 12.0, 150 * FEET_TO_M]
    )
    (note,) = [n for n in m.notes if "no height" in n]
    assert "1 of 3 buildings" in note
    assert any("read 3 buildings, 0 repaired, 0 dropped" in n for n in m.notes)


def _sample_legs(waypoints: np.ndarray, step_m: float = 0.1) -> np.ndarray:
    out = [waypoints[:1]]
    for a, b in itertools.pairwise(waypoints):
        n = max(2, int(np.ceil(np.linalg.norm(b[:2] - a[:2]) / step_m)) + 1)
        t = np.linspace(0.0, 1.0, n)[:, None]
        out.append(a + (b - a) * t)
    return np.concatenate(out)


def test_a_plan_never_crosses_a_45_m_wall_given_in_feet(tmp_path: Path) -> None:
    wall = (40.0, -30.0, 44.0, 30.0)  # x0, y0, x1, y1 in metres east/north of the start
    path = _geojson(tmp_path / "wall.geojson", [_ring(_box(*wall))], [{"height": "150 ft"}])
    lat_t, lon_t, _ = pymap3d.enu2geodetic(80.0, 0.0, 0.0, LAT0, LON0, 0.0)
    out = tmp_path / "path.json"
    code = main(
        ["plan", "--map", str(path), "--coords", "wgs84", "--start", f"{LAT0},{LON0}",
         "--target", f"{lat_t},{lon_t}", "--height", "35", "--max-alt", "40", "-o", str(out)]
    )  # fmt: skip
    assert code == 0
    doc = json.loads(out.read_text())
    assert doc["origin"]["lat_deg"] == pytest.approx(LAT0)
    samples = _sample_legs(np.asarray(doc["waypoints"], dtype=float))
    x0, y0, x1, y1 = wall
    inside = (
        (samples[:, 0] >= x0)
        & (samples[:, 0] <= x1)
        & (samples[:, 1] >= y0)
        & (samples[:, 1] <= y1)
    )
    assert not np.any(inside & (samples[:, 2] <= 150 * FEET_TO_M))


def _osm(path: Path, body: str) -> Path:
    path.write_text(f'<?xml version="1.0"?>\n<osm version="0.6">\n{body}\n</osm>\n')
    return path


def _nodes(points: dict[int, tuple[float, float]]) -> str:
    out = []
    for ident, (e, n) in points.items():
        lat, lon, _ = pymap3d.enu2geodetic(e, n, 0.0, LAT0, LON0, 0.0)
        out.append(f'<node id="{ident}" lat="{lat:.8f}" lon="{lon:.8f}"/>')
    return "\n".join(out)


def _way(ident: int, refs: list[int], tags: dict[str, str] | None = None) -> str:
    nds = "".join(f'<nd ref="{r}"/>' for r in refs)
    tag = "".join(f'<tag k="{k}" v="{v}"/>' for k, v in (tags or {}).items())
    return f'<way id="{ident}">{nds}{tag}</way>'


NODES = {
    1: (0.0, 0.0), 2: (20.0, 0.0), 3: (20.0, 20.0), 4: (0.0, 20.0),  # a square
    11: (40.0, 0.0), 12: (60.0, 0.0), 13: (60.0, 20.0), 14: (40.0, 20.0),  # a bowtie / multi
    21: (80.0, 0.0), 22: (100.0, 0.0), 23: (100.0, 20.0), 24: (80.0, 20.0),  # an open way
}  # fmt: skip


def _components(m: object) -> int:
    heights = m.heightmap_m  # type: ignore[attr-defined]
    return int(ndimage.label(heights > 0)[1])


def test_osm_multipolygon_outer_ring_of_several_ways_is_one_building(tmp_path: Path) -> None:
    body = "\n".join(
        [
            _nodes(NODES),
            _way(100, [11, 12, 13]),
            _way(101, [13, 14, 11]),
            '<relation id="7"><member type="way" ref="100" role="outer"/>'
            '<member type="way" ref="101" role="outer"/>'
            '<tag k="type" v="multipolygon"/><tag k="building" v="yes"/>'
            '<tag k="height" v="30"/></relation>',
        ]
    )
    found = read_footprints(_osm(tmp_path / "m.osm", body))
    (building,) = found.buildings
    assert building.name == "relation 7" and building.height_m == 30.0
    # The 20 m square, in degrees: its area in m^2 through the local scale.
    lat_m = 111_200.0
    lon_m = lat_m * np.cos(np.radians(LAT0))
    assert building.footprint.area * lat_m * lon_m == pytest.approx(400.0, rel=0.02)
    assert "read 1 building, 0 repaired, 0 dropped" in found.summary


def test_osm_unclosed_crossing_and_clipped_ways_are_repaired_or_dropped_by_name(
    tmp_path: Path,
) -> None:
    body = "\n".join(
        [
            _nodes(NODES),
            _way(1, [1, 2, 3, 4, 1], {"building": "yes", "height": "12"}),
            _way(2, [11, 12, 14, 13, 11], {"building": "yes", "height": "15"}),  # a bowtie
            _way(3, [21, 22, 23, 24], {"building": "yes", "height": "18"}),  # not closed
            _way(4, [1, 2, 999, 1], {"building": "yes", "height": "20"}),  # node 999 missing
        ]
    )
    path = _osm(tmp_path / "m.osm", body)
    found = read_footprints(path)
    assert sorted(b.name for b in found.buildings) == ["way 1", "way 2", "way 3"]
    assert "read 3 buildings, 2 repaired" in found.summary
    assert "way 2" in found.summary and "way 3" in found.summary
    assert "1 dropped (1 ways referencing nodes missing from the file: way 4)" in found.summary
    m = load_map(path)
    assert found.summary in m.notes
    assert _components(m) == 3
    assert {12.0, 15.0, 18.0} <= set(np.unique(m.heightmap_m).tolist())


def test_an_osm_node_whose_latitude_is_no_number_is_one_line_naming_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    body = '<node id="5" lat="abc" lon="10.07"/>' + _way(1, [5, 5, 5, 5], {"building": "yes"})
    path = _osm(tmp_path / "m.osm", body)
    assert main(["map", "info", str(path)]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "node 5: lat 'abc' is not a number" in err


@pytest.mark.parametrize(
    ("swap", "scale", "offset", "cause"),
    [
        (True, 1.0, (170.0, 10.0), "swap them"),  # [lat, lon] of a point at lon 170
        (False, 1e5, (465_000.0, 5_247_000.0), "projected metres"),
        (False, 1.0, (10.0, 95.0), "latitude 95"),
    ],
)
def test_footprints_that_are_not_wgs84_degrees_name_the_likely_cause(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    swap: bool,
    scale: float,
    offset: tuple[float, float],
    cause: str,
) -> None:
    square = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0, 0]]) * 1e-4 * scale + offset
    ring = [[float(b), float(a)] if swap else [float(a), float(b)] for a, b in square]
    path = _geojson(tmp_path / "b.geojson", [ring], [{"height": 10}])
    with pytest.raises(CoordinateError, match=cause):
        read_buildings(path)
    assert main(["map", "info", str(path)]) == EXIT_BAD_INPUT
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


def test_buildings_either_side_of_the_antimeridian_make_one_small_map(tmp_path: Path) -> None:
    lat0, lon0 = -16.5, 179.99995  # Fiji, 5 m west of the antimeridian
    west = _ring(_box(-30.0, 0.0, -10.0, 20.0), lat0, lon0)
    east = _ring(_box(10.0, 0.0, 30.0, 20.0), lat0, lon0)  # beyond 180: negative longitudes
    assert min(p[0] for p in east) < 0.0 < min(p[0] for p in west)
    path = _geojson(tmp_path / "fiji.geojson", [west, east], [{"height": 20}, {"height": 30}])
    m = load_map(path)
    x0, _, x1, _ = m.bounds_m
    assert 60.0 + 2 * 50.0 - 2.0 <= x1 - x0 <= 60.0 + 2 * 50.0 + 2.0
    assert _components(m) == 2 and set(np.unique(m.heightmap_m)) == {0.0, 20.0, 30.0}


def test_a_geojson_with_a_projected_crs_member_is_reprojected(tmp_path: Path) -> None:
    from pyproj import Transformer

    to_utm = Transformer.from_crs("EPSG:4326", "EPSG:32632", always_xy=True)
    ring = [list(to_utm.transform(lon, lat)) for lon, lat in _ring(_box(0, 0, 10, 10))]
    path = tmp_path / "utm.geojson"
    path.write_text(
        json.dumps(
            {
                "type": "FeatureCollection",
                "crs": {"type": "name", "properties": {"name": "EPSG:32632"}},
                "features": [
                    {
                        "type": "Feature",
                        "properties": {"height": 25},
                        "geometry": {"type": "Polygon", "coordinates": [ring]},
                    }
                ],
            }
        )
    )
    (building,) = read_buildings(path)
    lon, lat = building.footprint.exterior.coords[0]
    assert lon == pytest.approx(LON0, abs=1e-7) and lat == pytest.approx(LAT0, abs=1e-7)


def test_a_file_whose_only_buildings_are_dropped_says_why(tmp_path: Path) -> None:
    body = _nodes(NODES) + _way(4, [1, 2, 999, 1], {"building": "yes"})
    with pytest.raises(MapError, match="way 4"):
        read_buildings(_osm(tmp_path / "m.osm", body))


@pytest.mark.timeout(30)
def test_a_way_running_round_its_nodes_thousands_of_times_is_repaired_in_seconds(
    tmp_path: Path,
) -> None:
    body = _nodes(NODES) + _way(1, [1, 2, 3, 4] * 2500 + [1], {"building": "yes"})
    found = read_footprints(_osm(tmp_path / "m.osm", body))
    (building,) = found.buildings
    assert "taken as their convex hull: way 1" in found.summary
    lat_m = 111_200.0
    lon_m = lat_m * np.cos(np.radians(LAT0))
    assert building.footprint.area * lat_m * lon_m == pytest.approx(400.0, rel=0.02)


def test_footprints_a_continent_apart_are_refused_as_no_local_map(tmp_path: Path) -> None:
    far = [_ring(_box(0, 0, 10, 10)), _ring(_box(0, 0, 10, 10), -40.0, -120.0)]
    path = _geojson(tmp_path / "b.geojson", far, [{"height": 10}, {"height": 10}])
    with pytest.raises(MapError, match="one local frame holds for 500 km"):
        load_map(path)
