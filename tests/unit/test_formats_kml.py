"""formats.kml: KML/KMZ drawings as QGC's saveToKml makes them, read back by GDAL (an independent
KML reader, the one Google Earth's files are most often converted with)."""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from scoutgcs.errors import MissionFormatError
from scoutgcs.mission.fence import fence_shapes
from scoutgcs.mission.formats import read_mission, write_mission
from scoutgcs.mission.formats.options import TransectArea, WriteOptions
from scoutgcs.mission.items import Autopilot, MavCmd
from tests.strategies import scout_mission

AREA = TransectArea(
    outline_deg=((47.3978, 8.5457), (47.3986, 8.5457), (47.3986, 8.5480), (47.3978, 8.5480)),
    holes_deg=(((47.3981, 8.5465), (47.3983, 8.5465), (47.3983, 8.5470)),),
    spacing_m=20.0,
    trigger_distance_m=10.0,
    distance_to_surface_m=40.0,
)


def _layers(path: Path) -> dict[str, list[tuple[str, object]]]:
    """Every layer (KML folder) as (name, shapely geometry) pairs, read by GDAL."""
    import pyogrio
    import shapely

    name = str(path)
    out: dict[str, list[tuple[str, object]]] = {}
    for layer, _ in pyogrio.list_layers(name):
        meta, _, wkb, fields = pyogrio.raw.read(name, layer=str(layer))
        names = list(fields[list(meta["fields"]).index("Name")])
        out[str(layer)] = [(str(n), shapely.from_wkb(g)) for n, g in zip(names, wkb, strict=True)]
    return out


@pytest.mark.parametrize("autopilot", ["ardupilot", "px4"])
@pytest.mark.parametrize("suffix", [".kml", ".kmz"])
def test_gdal_reads_the_flight_items_fence_rally_and_area_we_drew(tmp_path, autopilot, suffix):
    mission = scout_mission(autopilot)
    out = tmp_path / f"flight{suffix}"
    write_mission(out, mission, options=WriteOptions(area=AREA))
    layers = _layers(out)
    root = dict(layers["scoutgcs Plan KML"])
    line = root["Flight Path"]
    flown = [it for it in mission.items if it.located]
    if autopilot == "ardupilot":
        flown = flown[1:]  # the home placeholder is drawn as the home
    home = mission.home_alt_amsl_m
    # home on the ground, straight up to the take-off height, then every located item (AMSL)
    expected = [(mission.home_lon_deg, mission.home_lat_deg, home)]
    for it in flown:
        point = (it.lon_deg, it.lat_deg, it.z + home)
        if it.command == MavCmd.NAV_TAKEOFF:
            expected.append((mission.home_lon_deg, mission.home_lat_deg, it.z + home))
        if point != expected[-1]:  # the take-off above home is one point
            expected.append(point)
    _close(list(line.coords), expected)
    items = layers["Items"]
    assert [n for n, _ in items] == ["Home", *(_label(it) for it in flown)]
    _close([(g.x, g.y) for _, g in items[1:]], [(it.lon_deg, it.lat_deg) for it in flown])
    shapes = fence_shapes(mission.fence)
    polygons = [g for _, g in layers["Geofence"]]
    assert len(polygons) == len(shapes.polygons) + len(shapes.circles)
    for drawn, polygon in zip(polygons, shapes.polygons, strict=False):
        _close(list(drawn.exterior.coords)[:-1], [(lon, lat) for lat, lon in polygon.vertices_deg])
    rally = [g for _, g in layers["Rally points"]]
    _close(
        [(g.x, g.y, g.z) for g in rally],
        [(i.lon_deg, i.lat_deg, i.z + home) for i in mission.rally],
    )
    area = root["Survey area"]
    assert len(area.interiors) == 1 and area.area > 0


def _close(
    got: list[tuple[float, ...]], expected: list[tuple[float, ...]], atol: float = 1e-7
) -> None:
    """Equal to ``atol`` (1e-7 deg is 1 cm; metres to 0.1 um), point for point."""
    assert len(got) == len(expected)
    np.testing.assert_allclose(np.array(got), np.array(expected), rtol=0, atol=atol)


def _label(item) -> str:
    return str(item.seq) + ("" if item.command == MavCmd.NAV_WAYPOINT else f" {item.command.name}")


def test_a_kmz_is_the_kml_zipped_as_doc_kml(tmp_path):
    mission = scout_mission("px4")
    kml, kmz = tmp_path / "a.kml", tmp_path / "a.kmz"
    write_mission(kml, mission)
    write_mission(kmz, mission)
    with zipfile.ZipFile(kmz) as archive:
        assert archive.namelist() == ["doc.kml"]
        assert archive.read("doc.kml") == kml.read_bytes()


def test_relative_altitudes_without_a_home_are_drawn_above_the_ground(tmp_path):
    from dataclasses import replace

    mission = replace(
        scout_mission("px4"),
        home_lat_deg=float("nan"),
        home_lon_deg=float("nan"),
        home_alt_amsl_m=float("nan"),
        autopilot=Autopilot.PX4,
    )
    out = tmp_path / "nohome.kml"
    write_mission(out, mission)
    text = out.read_text(encoding="utf-8")
    assert "<altitudeMode>relativeToGround</altitudeMode>" in text
    assert "<name>Home</name>" not in text


def test_a_kml_drawing_is_not_read_as_a_mission(tmp_path):
    out = tmp_path / "drawn.kmz"
    write_mission(out, scout_mission("px4"))
    with pytest.raises(MissionFormatError, match=r"drawn\.kmz: a KML/KMZ file is a drawing"):
        read_mission(out)


@settings(max_examples=25, deadline=None)
@given(
    center=st.tuples(st.floats(-60, 60), st.floats(-179, 179)),
    radii=st.lists(st.floats(50.0, 2_000.0), min_size=3, max_size=12),
    hole=st.booleans(),
)
def test_a_drawn_survey_area_reads_back_vertex_for_vertex(tmp_path_factory, center, radii, hole):
    """Property: the area we draw (a star-shaped ring, maybe with a hole) is the polygon GDAL
    reads, to 1e-9 deg, so an area can go out to Google Earth and come back as --area."""
    from scoutgcs.geodata.vector import read_vector

    lat0, lon0 = center
    n = len(radii)
    ring = tuple(
        (
            lat0 + r / 111_000.0 * np.sin(2 * np.pi * k / n),
            lon0 + r / 111_000.0 * np.cos(2 * np.pi * k / n),
        )
        for k, r in enumerate(radii)
    )
    inner = min(radii) / 4 / 111_000.0
    holes = (((lat0, lon0 + inner), (lat0 + inner, lon0), (lat0, lon0 - inner)),) if hole else ()
    area = TransectArea(outline_deg=ring, holes_deg=holes)
    out = tmp_path_factory.mktemp("kml") / "area.kml"
    write_mission(out, scout_mission("px4"), options=WriteOptions(area=area))
    found = read_vector(out)
    (polygon,) = [f.geometry for f in found.features if f.name == "Survey area"]
    _close(list(polygon.exterior.coords), [(lon, lat) for lat, lon in (*ring, ring[0])], 1e-9)
    assert len(polygon.interiors) == len(holes)


def test_export_draws_any_mission_file_as_kmz(tmp_path):
    from scoutgcs.cli import main

    plan = tmp_path / "m.plan"
    write_mission(plan, scout_mission("ardupilot"))
    out = tmp_path / "m.kmz"
    assert main(["export", str(plan), "-o", str(out)]) == 0
    assert "Flight Path" in dict(_layers(out)["scoutgcs Plan KML"])
