"""GeoTIFFs as they come: south-up, polar stereographic, across the antimeridian, several bands,
a DSM on another vertical datum than its DTM, a DTM that covers part of the map."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pymap3d
import pytest
from numpy.typing import NDArray
from scipy import ndimage

from scoutgcs.cli import main
from scoutgcs.errors import EXIT_BAD_INPUT, MapError
from scoutgcs.geodata import GeoRequest, load_georeferenced
from scoutgcs.geodata.geotiff import raster_band
from scoutgcs.maps.base import ObstacleMap
from tests.geotiffs import SW_CORNER_UTM, UTM32N, write_tif


def _write(
    path: Path,
    bands: NDArray[np.float64],
    crs: str,
    transform: object,
) -> Path:
    """Bands ``(count, rows, cols)`` as a float32 GeoTIFF with any affine ``transform``."""
    import rasterio

    count, rows, cols = bands.shape
    with rasterio.open(
        path, "w", driver="GTiff", height=rows, width=cols, count=count, dtype="float32",
        crs=crs, transform=transform, nodata=-9999.0,
    ) as ds:  # fmt: skip
        ds.write(bands.astype(np.float32))
    return path


def _request(lon_lat: list[tuple[float, float]], ground: Path | None = None) -> GeoRequest:
    points = tuple((f"p{i}", lon, lat) for i, (lon, lat) in enumerate(lon_lat))
    return GeoRequest(
        home_lonlat=lon_lat[0], points=points, resolution_m=1.0, margin_m=40.0, ground=ground
    )


def _bump(size: int = 100) -> NDArray[np.float64]:
    """Ground at 300 m, rising to the east, with a 25 m block in the north-west quarter."""
    dem = np.tile(300.0 + 0.2 * np.arange(size, dtype=np.float64), (size, 1))
    dem[10:30, 10:30] += 25.0
    return dem


def test_a_south_up_raster_reads_as_the_same_raster_north_up(tmp_path: Path) -> None:
    from affine import Affine

    west, south = SW_CORNER_UTM
    dem = _bump()
    north_up = write_tif(tmp_path / "n.tif", dem, pixel=1.0)
    south_up = _write(
        tmp_path / "s.tif", dem[::-1][None], UTM32N, Affine(1.0, 0, west, 0, 1.0, south)
    )
    lon, lat = _utm_to_lonlat(UTM32N, *SW_CORNER_UTM)
    corner = pymap3d.enu2geodetic(20.0, 80.0, 0.0, lat, lon, 0.0)
    req = _request([(corner[1] + 0.0002, corner[0] - 0.0002), (corner[1] + 0.0005, corner[0])])
    a = load_georeferenced(north_up, req)
    b = load_georeferenced(south_up, req)
    assert a.grid == b.grid
    np.testing.assert_allclose(b.ground, a.ground, atol=1e-6)
    assert np.ptp(a.ground) > 20.0  # the block is in the window


def _utm_to_lonlat(crs: str, x: float, y: float) -> tuple[float, float]:
    from pyproj import Transformer

    lon, lat = Transformer.from_crs(crs, "EPSG:4326", always_xy=True).transform(x, y)
    return float(lon), float(lat)


def _height_at(m: ObstacleMap, lon: float, lat: float) -> float:
    assert m.geo is not None
    e, n, _ = pymap3d.geodetic2enu(lat, lon, 0.0, m.geo.lat_deg, m.geo.lon_deg, 0.0)
    ix, iy = m.grid.metres2cell(np.array([e, n]))
    return float(m.heightmap_m[ix, iy])


def test_a_polar_stereographic_raster_far_from_its_meridian_is_read_in_place(
    tmp_path: Path,
) -> None:
    from affine import Affine
    from pyproj import Transformer

    crs = "EPSG:3413"  # NSIDC polar stereographic north (ArcticDEM), true north is rotated here
    x0, y0 = Transformer.from_crs("EPSG:4326", crs, always_xy=True).transform(40.0, 80.0)
    dtm = np.full((120, 120), 50.0)
    dsm = dtm.copy()
    dsm[50:60, 50:60] += 20.0
    transform = Affine(2.0, 0, x0 - 120.0, 0, -2.0, y0 + 120.0)
    dtm_path = _write(tmp_path / "dtm.tif", dtm[None], crs, transform)
    dsm_path = _write(tmp_path / "dsm.tif", dsm[None], crs, transform)
    block = _utm_to_lonlat(crs, x0 - 120.0 + 110.0, y0 + 120.0 - 110.0)  # pixel (55, 55) centre
    open_ground = _utm_to_lonlat(crs, x0 - 120.0 + 30.0, y0 + 120.0 - 200.0)
    m = load_georeferenced(dsm_path, _request([open_ground, block], ground=dtm_path))
    assert _height_at(m, *block) == pytest.approx(20.0)
    assert _height_at(m, *open_ground) == 0.0
    assert int(ndimage.label(m.heightmap_m == 20.0)[1]) == 1


def test_a_geographic_raster_across_the_antimeridian_keeps_its_east_half(tmp_path: Path) -> None:
    from affine import Affine

    pixel = 1e-5
    transform = Affine(pixel, 0, 179.999, 0, -pixel, -16.499)
    dtm = np.full((100, 200), 10.0)
    dsm = dtm.copy()
    dsm[40:60, 40:60] += 15.0  # west of 180
    dsm[40:60, 140:160] += 30.0  # east of 180, where longitudes are negative
    dtm_path = _write(tmp_path / "dtm.tif", dtm[None], "EPSG:4326", transform)
    dsm_path = _write(tmp_path / "dsm.tif", dsm[None], "EPSG:4326", transform)
    west_block = (179.999 + 50 * pixel, -16.499 - 50 * pixel)
    east_block = (179.999 + 150 * pixel - 360.0, -16.499 - 50 * pixel)
    m = load_georeferenced(dsm_path, _request([west_block, east_block], ground=dtm_path))
    assert _height_at(m, *west_block) == pytest.approx(15.0)
    assert _height_at(m, *east_block) == pytest.approx(30.0)


def test_a_dsm_below_its_dtm_is_refused_as_a_datum_mismatch(tmp_path: Path) -> None:
    dem = _bump()
    dtm = write_tif(tmp_path / "dtm.tif", dem, pixel=1.0)
    dsm = write_tif(tmp_path / "dsm.tif", dem - 100.0, pixel=1.0)
    lon, lat = _utm_to_lonlat(UTM32N, *SW_CORNER_UTM)
    req = _request([(lon + 0.0003, lat + 0.0003), (lon + 0.0006, lat + 0.0006)], ground=dtm)
    with pytest.raises(MapError, match=r"100\.0 m below the ground model .*datum"):
        load_georeferenced(dsm, req)


def test_a_dtm_that_covers_part_of_the_map_names_what_it_covers(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    dem = np.full((200, 200), 400.0)
    dsm = write_tif(tmp_path / "dsm.tif", dem + np.pad(np.full((20, 20), 12.0), 90), pixel=1.0)
    dtm = write_tif(tmp_path / "dtm.tif", dem[:, :100], pixel=1.0)  # the western half only
    lon, lat = _utm_to_lonlat(UTM32N, *SW_CORNER_UTM)
    inside = pymap3d.enu2geodetic(50.0, 100.0, 0.0, lat, lon, 0.0)
    outside = pymap3d.enu2geodetic(150.0, 100.0, 0.0, lat, lon, 0.0)
    code = main(
        ["plan", "--map", str(dsm), "--ground", str(dtm), "--coords", "wgs84",
         "--start", f"{inside[0]},{inside[1]}", "--target", f"{outside[0]},{outside[1]}"]
    )  # fmt: skip
    err = capsys.readouterr().err.strip()
    assert code == EXIT_BAD_INPUT and len(err.splitlines()) == 1
    assert "target" in err and "outside the ground model, which covers lat" in err
    near = pymap3d.enu2geodetic(60.0, 100.0, 0.0, lat, lon, 0.0)
    req = _request([(inside[1], inside[0]), (near[1], near[0])], ground=dtm)
    m = load_georeferenced(dsm, req)
    assert not m.unknown.any()  # type: ignore[union-attr]
    assert any("covers only lat" in n and "cut to it" in n for n in m.notes)


def test_a_multi_band_raster_needs_a_band_and_reads_the_one_chosen(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from affine import Affine

    west, south = SW_CORNER_UTM
    bands = np.stack([np.full((50, 50), 100.0), _bump(50), np.full((50, 50), 7.0)])
    path = _write(tmp_path / "rgbish.tif", bands, UTM32N, Affine(1.0, 0, west, 0, -1.0, south + 50))
    with pytest.raises(MapError, match=r"3 bands; .*--band N \(1\.\.3\)"):
        load_georeferenced(path, GeoRequest())
    with raster_band(2):
        m = load_georeferenced(path, GeoRequest())
    assert np.ptp(m.ground) > 20.0
    assert any("from band 2" in n for n in m.notes)
    assert main(["map", "info", str(path), "--band", "3", "--json"]) == 0
    assert main(["map", "info", str(path), "--band", "4"]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert "--band 4: the GeoTIFF map has 3 bands" in err
