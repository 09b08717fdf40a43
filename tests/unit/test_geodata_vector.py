"""geodata.vector: areas, sites, routes and footprints from KML, KMZ and shapefiles.

The KML is Google's public KML_Samples.kml (provenance in tests/data/README.md): placemarks,
paths, buildings and the Pentagon, a polygon with a hole. Shapefiles are written here by GDAL in
a projected CRS, so reading them back also checks the reprojection.
"""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np
import pytest

from scoutgcs.errors import InputError
from scoutgcs.geodata.vector import read_vector
from scoutgcs.mission.geo import GeoOrigin, geodetic2enu

SAMPLES = Path(__file__).resolve().parents[1] / "data" / "vector" / "KML_Samples.kml"
PENTAGON_ORIGIN = GeoOrigin(38.8710, -77.0560, 0.0)
UTM_18N = "EPSG:32618"


def test_the_public_kml_sample_reads_every_placemark_across_its_folders():
    found = read_vector(SAMPLES)
    names = [f.name for f in found.features]
    assert {"Simple placemark", "Tessellated", "Building 40", "The Pentagon"} <= set(names)
    assert len(found.points()) == 4 and len(found.lines()) == 6
    pentagon = next(f.geometry for f in found.features if f.name == "The Pentagon")
    assert pentagon.geom_type == "Polygon" and len(pentagon.interiors) == 1
    assert pentagon.exterior.coords[0] == pytest.approx((-77.05788457660967, 38.87253259892824))
    assert found.skipped == 1  # the placeless "Descriptive HTML" placemark, and said so
    assert "without a geometry" in found.summary()


def test_a_kmz_reads_like_the_kml_inside_it(tmp_path):
    kmz = tmp_path / "samples.kmz"
    with zipfile.ZipFile(kmz, "w") as archive:
        archive.write(SAMPLES, "doc.kml")
    plain, zipped = read_vector(SAMPLES), read_vector(kmz)
    assert [f.name for f in zipped.features] == [f.name for f in plain.features]
    assert all(
        a.geometry.equals(b.geometry) for a, b in zip(plain.features, zipped.features, strict=True)
    )


def _shapefile(folder: Path, crs: str | None) -> tuple[Path, list[tuple[float, float]]]:
    """A one-polygon shapefile (with a hole) in ``crs``; returns it and its WGS84 outline."""
    import pyogrio
    import shapely
    from pyproj import Transformer

    ring_deg = [(-77.058, 38.8725), (-77.0535, 38.8726), (-77.0534, 38.8695), (-77.058, 38.8694)]
    hole_deg = [(-77.0565, 38.8715), (-77.0550, 38.8715), (-77.0557, 38.8705)]
    to = Transformer.from_crs("EPSG:4326", crs or UTM_18N, always_xy=True)

    def project(ring: list[tuple[float, float]]) -> list[tuple[float, float]]:
        return [to.transform(x, y) for x, y in ring]

    polygon = shapely.Polygon(project(ring_deg), [project(hole_deg)])
    path = folder / "area.shp"
    pyogrio.raw.write(
        str(path),
        geometry=np.array([shapely.to_wkb(polygon)], dtype=object),
        field_data=[np.array([12.5])],
        fields=["height"],
        geometry_type="Polygon",
        crs=crs,
        driver="ESRI Shapefile",
    )
    return path, ring_deg


def test_a_projected_shapefile_is_reprojected_to_wgs84(tmp_path):
    path, ring_deg = _shapefile(tmp_path, UTM_18N)
    found = read_vector(path)
    (polygon,) = found.polygons()
    got = np.array(polygon.exterior.coords)[:-1]
    # GDAL may start or turn the ring its own way: compare as a set of vertices, to 1e-8 deg
    for lon, lat in ring_deg:
        assert np.min(np.hypot(got[:, 0] - lon, got[:, 1] - lat)) < 1e-8
    assert len(polygon.interiors) == 1
    assert found.features[0].properties["height"] == 12.5


def test_a_zipped_shapefile_reads_like_the_shapefile(tmp_path):
    path, _ = _shapefile(tmp_path, UTM_18N)
    archive_path = tmp_path / "area.zip"
    with zipfile.ZipFile(archive_path, "w") as archive:
        for part in tmp_path.glob("area.*"):
            if part.suffix != ".zip":
                archive.write(part, part.name)
    assert read_vector(archive_path).polygons()[0].equals(read_vector(path).polygons()[0])


def test_a_shapefile_without_its_prj_is_refused_not_guessed(tmp_path):
    path, _ = _shapefile(tmp_path, UTM_18N)
    path.with_suffix(".prj").unlink()
    with pytest.raises(InputError, match=r"area\.shp: the file does not say its coordinate"):
        read_vector(path)


@pytest.mark.parametrize(
    ("content", "expected"),
    [
        ("not xml at all", "cannot read it"),
        ('<kml xmlns="http://www.opengis.net/kml/2.2"><Document/></kml>', "no points, lines"),
    ],
)
def test_unreadable_and_empty_files_are_one_line(tmp_path, content, expected):
    bad = tmp_path / "bad.kml"
    bad.write_text(content, encoding="utf-8")
    with pytest.raises(InputError, match=expected) as info:
        read_vector(bad)
    assert "\n" not in str(info.value) and "bad.kml" in str(info.value)


def test_survey_area_sites_and_route_come_from_kml_in_local_metres():
    from scoutgcs.app.task_inputs import parse_area, vector_area_m, vector_route_m

    origin = PENTAGON_ORIGIN
    area = vector_area_m(SAMPLES, origin)
    assert area.geom_type == "MultiPolygon"  # the sample holds ten polygons
    with pytest.raises(InputError, match="separate polygons; survey one area at a time"):
        parse_area(str(SAMPLES), "local", origin)
    pentagon = next(f.geometry for f in read_vector(SAMPLES).features if f.name == "The Pentagon")
    lon, lat = pentagon.exterior.coords[0]
    expected = geodetic2enu(lat, lon, 0.0, origin)[:2]
    local = [g for g in getattr(area, "geoms", [area]) if len(g.interiors) == 1]
    assert len(local) == 1
    corners = np.array(local[0].exterior.coords)
    assert np.min(np.hypot(*(corners - expected).T)) < 1e-6
    with pytest.raises(InputError, match="expected one line, found 6"):
        vector_route_m(SAMPLES, origin)


def test_one_polygon_kml_is_a_survey_area_with_its_hole(tmp_path):
    from scoutgcs.app.task_inputs import parse_area, parse_sites

    text = SAMPLES.read_text(encoding="utf-8")
    start = text.rindex("<Placemark>", 0, text.index("<name>The Pentagon</name>"))
    end = text.index("</Placemark>", start) + len("</Placemark>")
    one = tmp_path / "pentagon.kml"
    one.write_text(
        '<?xml version="1.0" encoding="UTF-8"?>\n<kml xmlns="http://www.opengis.net/kml/2.2">'
        f"<Document>{text[start:end]}</Document></kml>\n",
        encoding="utf-8",
    )
    area = parse_area(str(one), "local", PENTAGON_ORIGIN)
    assert area.geom_type == "Polygon" and len(area.interiors) == 1
    assert 50_000 < area.area < 200_000  # the Pentagon's footprint less its courtyard, m²
    sites = parse_sites([str(SAMPLES)], "local", GeoOrigin(37.422, -122.084, 0.0))
    assert len(sites) == 4 and all(abs(x) < 500 and abs(y) < 500 for x, y in sites)


def test_kml_building_footprints_take_their_height_or_the_default(tmp_path):
    from scoutgcs.config import BUILDING_DEFAULT_HEIGHT_M
    from scoutgcs.geodata.footprints import read_buildings

    buildings = read_buildings(SAMPLES)
    assert len(buildings) == 10
    assert all(b.defaulted and b.height_m == BUILDING_DEFAULT_HEIGHT_M for b in buildings)
    path, _ = _shapefile(tmp_path, UTM_18N)
    (building,) = read_buildings(path)
    assert (building.height_m, building.defaulted) == (12.5, False)


BUILDINGS_KML = """<?xml version="1.0" encoding="UTF-8"?>
<kml xmlns="http://www.opengis.net/kml/2.2"><Document>
<Placemark><name>tower</name>
<ExtendedData><Data name="height"><value>25</value></Data></ExtendedData>
<Polygon><outerBoundaryIs><LinearRing><coordinates>
8.5460,47.3980 8.5463,47.3980 8.5463,47.3982 8.5460,47.3982 8.5460,47.3980
</coordinates></LinearRing></outerBoundaryIs></Polygon></Placemark>
<Placemark><name>shed</name>
<Polygon><outerBoundaryIs><LinearRing><coordinates>
8.5466,47.3980 8.5468,47.3980 8.5468,47.3981 8.5466,47.3981 8.5466,47.3980
</coordinates></LinearRing></outerBoundaryIs></Polygon></Placemark>
</Document></kml>
"""


def test_a_kml_of_buildings_is_a_map_of_their_heights(tmp_path):
    from scoutgcs.config import BUILDING_DEFAULT_HEIGHT_M
    from scoutgcs.maps import load_map

    path = tmp_path / "buildings.kml"
    path.write_text(BUILDINGS_KML, encoding="utf-8")
    m = load_map(str(path))
    heights = np.asarray(m.heightmap_m)
    tops = sorted({float(v) for v in np.unique(heights) if v > 0})
    assert tops == [BUILDING_DEFAULT_HEIGHT_M, 25.0]
