"""GeoTIFF DSM/DTM loading: any CRS onto a local ENU grid, windowed, with nodata as unknown."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pymap3d
import pytest

from scoutgcs.errors import MapError
from scoutgcs.geodata import GeoRequest, load_georeferenced
from scoutgcs.geodata.georef import EnuFrame, crs2lonlat, parse_crs
from scoutgcs.maps import load_map
from tests.geotiffs import SW_CORNER_LONLAT, SW_CORNER_UTM, UTM32N, WGS84, ridge_terrain, write_tif


@pytest.fixture(scope="module")
def ridge_files(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    d = tmp_path_factory.mktemp("ridge")
    t = ridge_terrain()
    return write_tif(d / "dsm.tif", t.dsm_m), write_tif(d / "dtm.tif", t.dtm_m)


def _pixel_lonlat(col: int, row: int, rows: int, pixel: float) -> tuple[float, float]:
    """WGS84 position of a UTM pixel centre (row 0 = north), straight from pyproj."""
    x = SW_CORNER_UTM[0] + (col + 0.5) * pixel
    y = SW_CORNER_UTM[1] + (rows - row - 0.5) * pixel
    lon, lat = crs2lonlat(parse_crs(UTM32N, "test"), np.array([x]), np.array([y]))
    return float(lon[0]), float(lat[0])


def test_dsm_minus_dtm_gives_the_building_height_and_the_dtm_the_ground(
    ridge_files: tuple[Path, Path],
) -> None:
    dsm, dtm = ridge_files
    m = load_georeferenced(dsm, GeoRequest(ground=dtm))
    t = ridge_terrain()
    assert m.geo is not None and m.geo.crs == "EPSG:32632"
    known = ~m.unknown if m.unknown is not None else np.ones(m.shape, bool)
    assert m.heightmap_m[known].max() == pytest.approx(12.0, abs=0.5)
    # Ground relative to home (the SW corner): the ridge's relief, 0 at home.
    assert m.ground[known].min() == pytest.approx(0.0, abs=0.5)
    assert m.ground[known].max() + m.geo.alt_amsl_m == pytest.approx(t.dtm_m.max(), abs=0.5)
    assert m.geo.alt_amsl_m == pytest.approx(t.dtm_m[-1, 0], abs=0.5)


def test_a_dem_alone_is_pure_terrain_with_nothing_standing_on_it(
    ridge_files: tuple[Path, Path],
) -> None:
    _, dtm = ridge_files
    m = load_map(dtm)
    # The local grid is the box inscribed in the (slightly turned) raster: no nodata slivers.
    assert m.unknown is None or not m.unknown.any()
    known = ~m.unknown if m.unknown is not None else np.ones(m.shape, bool)
    assert np.all(m.heightmap_m[known] == 0.0)
    assert m.ground[known].max() - m.ground[known].min() == pytest.approx(150.0, abs=2.0)


@pytest.mark.parametrize("crs", [UTM32N, WGS84])
def test_local_cells_sit_where_pymap3d_puts_their_pixels(tmp_path: Path, crs: str) -> None:
    """Cross-check of the whole chain (CRS -> WGS84 -> ENU at home) against pymap3d: < 0.5 m."""
    rows = cols = 100
    heights = np.full((rows, cols), 500.0)
    hot = (37, 61)  # (row, col) of one marked pixel
    heights[hot] = 530.0
    if crs == UTM32N:
        pixel, west, south = 2.0, *SW_CORNER_UTM
        lon, lat = _pixel_lonlat(hot[1], hot[0], rows, pixel)
    else:
        pixel, (west, south) = 2e-5, SW_CORNER_LONLAT
        lon = west + (hot[1] + 0.5) * pixel
        lat = south + (rows - hot[0] - 0.5) * pixel
    path = write_tif(tmp_path / "dem.tif", heights, crs=crs, pixel=pixel, west=west, south=south)
    dtm = write_tif(
        tmp_path / "flat.tif",
        np.full((rows, cols), 500.0),
        crs=crs,
        pixel=pixel,
        west=west,
        south=south,
    )
    home = (west + 0.3 * cols * pixel, south + 0.4 * rows * pixel)
    home_lon, home_lat = crs2lonlat(parse_crs(crs, "t"), np.array([home[0]]), np.array([home[1]]))
    m = load_georeferenced(
        path,
        GeoRequest(
            ground=dtm, home_lonlat=(float(home_lon[0]), float(home_lat[0])), resolution_m=0.5
        ),
    )
    hm = m.heightmap_m
    centres = m.grid.cell2metres(np.argwhere(np.isfinite(hm) & (hm > 10.0)))
    found = centres.mean(axis=0)
    assert m.geo is not None
    e, n, _ = pymap3d.geodetic2enu(lat, lon, 500.0, m.geo.lat_deg, m.geo.lon_deg, 500.0)
    assert np.hypot(found[0] - e, found[1] - n) < 0.5


def test_enu_frame_agrees_with_pymap3d_both_ways() -> None:
    frame = EnuFrame(47.38, 8.55, 420.0)
    lon = np.array([8.55, 8.56, 8.541])
    lat = np.array([47.38, 47.371, 47.39])
    enu = frame.lonlat2enu(lon, lat, 450.0)
    e, n, u = pymap3d.geodetic2enu(lat, lon, 450.0, 47.38, 8.55, 420.0)
    assert np.allclose(enu, np.stack([e, n, u], axis=-1), atol=1e-3)
    back_lon, back_lat, back_alt = frame.enu2lonlat(enu)
    assert np.allclose(back_lon, lon, atol=1e-9) and np.allclose(back_lat, lat, atol=1e-9)
    assert np.allclose(back_alt, 450.0, atol=1e-3)


def test_nodata_holes_are_unknown_obstacles(tmp_path: Path) -> None:
    t = ridge_terrain()
    dsm = t.dsm_m.copy()
    dsm[20:30, 40:50] = -9999.0
    m = load_map(write_tif(tmp_path / "holes.tif", dsm))
    whole = load_map(write_tif(tmp_path / "whole.tif", t.dsm_m))
    assert m.unknown is not None and whole.unknown is not None
    # The 10 x 10 pixel hole (give or take its rim) on top of the sliver beyond the rotated raster.
    assert 80 <= int(m.unknown.sum() - whole.unknown.sum()) <= 160
    assert np.all(np.isinf(m.heightmap_m[m.unknown]))
    assert np.all(np.isfinite(m.ground))


def test_the_window_covers_only_the_endpoints_and_their_margin(
    ridge_files: tuple[Path, Path],
) -> None:
    dsm, dtm = ridge_files
    whole = load_map(dsm)
    a = _pixel_lonlat(20, 180, 200, 2.0)
    b = _pixel_lonlat(40, 170, 200, 2.0)
    req = GeoRequest(
        ground=dtm, home_lonlat=a, points=(("start", *a), ("target", *b)), margin_m=20.0
    )
    part = load_georeferenced(dsm, req)
    x0, y0, x1, y1 = part.bounds_m
    assert (x1 - x0) < 90 and (y1 - y0) < 70
    assert part.heightmap_m.size < whole.heightmap_m.size / 10


def test_a_geotiff_without_crs_is_refused_in_one_line(tmp_path: Path) -> None:
    path = write_tif(tmp_path / "nocrs.tif", ridge_terrain().dsm_m, crs=None)
    with pytest.raises(MapError, match="no coordinate reference system") as info:
        load_map(path)
    assert "\n" not in str(info.value) and "nocrs.tif" in str(info.value)


def test_a_dtm_that_does_not_overlap_the_dsm_is_refused(
    ridge_files: tuple[Path, Path], tmp_path: Path
) -> None:
    dsm, _ = ridge_files
    far = write_tif(tmp_path / "far.tif", ridge_terrain().dtm_m, west=600_000.0)
    with pytest.raises(MapError, match="does not overlap"):
        load_georeferenced(dsm, GeoRequest(ground=far))


def test_an_endpoint_outside_the_raster_is_refused_naming_it(
    ridge_files: tuple[Path, Path],
) -> None:
    dsm, _ = ridge_files
    req = GeoRequest(points=(("target", 8.7, 47.38),))
    with pytest.raises(MapError, match=r"target \(47\.380000, 8\.700000\) is outside the raster"):
        load_georeferenced(dsm, req)


def test_an_area_over_the_cell_budget_is_refused_before_reading(
    ridge_files: tuple[Path, Path],
) -> None:
    dsm, _ = ridge_files
    with pytest.raises(MapError, match="cells"):
        load_georeferenced(dsm, GeoRequest(resolution_m=0.05))


PUBLIC_DEM = Path(__file__).resolve().parents[1] / "data" / "terrain" / "case_sensitive.ASC"


def test_a_public_ascii_grid_in_albers_lands_where_pyproj_puts_it() -> None:
    """GDAL's own test grid (NAD83 / Yukon Albers, 50 m cells; provenance in tests/data/README.md):
    its highest cell, found on our local ENU grid, sits where pyproj and pymap3d put that pixel."""
    import rasterio

    m = load_map(PUBLIC_DEM, resolution_m=0.5)
    assert m.geo is not None and m.geo.crs == "EPSG:3578"
    with rasterio.open(PUBLIC_DEM) as ds:
        values = ds.read(1)
        row, col = np.unravel_index(int(np.argmax(values)), values.shape)
        x, y = ds.xy(row, col)  # the pixel centre in the grid's CRS
        peak = float(values[row, col])
    lon, lat = crs2lonlat(parse_crs("EPSG:3578", "t"), np.array([x]), np.array([y]))
    e, n, _ = pymap3d.geodetic2enu(
        float(lat[0]),
        float(lon[0]),
        m.geo.alt_amsl_m,
        m.geo.lat_deg,
        m.geo.lon_deg,
        m.geo.alt_amsl_m,
    )
    # Bilinear ground peaks exactly at the pixel centre: the highest cell is within 0.35 m of it.
    ground = np.where(m.unknown, -np.inf, m.ground) if m.unknown is not None else m.ground
    best = np.unravel_index(int(np.argmax(ground)), ground.shape)
    found = m.grid.cell2metres(np.array(best))
    assert float(ground[best]) + m.geo.alt_amsl_m == pytest.approx(peak, abs=20.0)
    assert 60.0 < m.geo.lat_deg < 61.0 and -140.0 < m.geo.lon_deg < -139.0
    assert np.hypot(found[0] - e, found[1] - n) < 0.5


def test_a_steep_slope_raises_no_phantom_obstacles(ridge_files: tuple[Path, Path]) -> None:
    """DSM and DTM agree off the building, so only the building (20 x 20 pixels of 2 m, a
    40 m square) may count as an obstacle, also where the ground climbs 1 m per metre."""
    dsm, dtm = ridge_files
    m = load_georeferenced(dsm, GeoRequest(ground=dtm))
    known = np.isfinite(m.heightmap_m)
    area_m2 = np.count_nonzero(known & (m.heightmap_m > 0)) * m.resolution_m**2
    assert 40.0 * 40.0 * 0.9 <= area_m2 <= 44.0 * 44.0


def test_a_dtm_in_another_crs_and_resolution_is_resampled_onto_the_map_grid(
    ridge_files: tuple[Path, Path], tmp_path: Path
) -> None:
    """The DSM is UTM at 2 m; the DTM is the same ridge sampled on a WGS84 grid of ~3.5 m."""
    from pyproj import Transformer

    dsm, dtm_utm = ridge_files
    t = ridge_terrain()
    span_m = 200 * 2.0

    def ridge_at(x_m: np.ndarray) -> np.ndarray:  # the formula ridge_terrain uses
        return 400.0 + 150.0 / (1.0 + np.exp(-(x_m - 0.6 * span_m) / (0.08 * span_m)))

    a = load_georeferenced(dsm, GeoRequest(ground=dtm_utm))
    assert a.geo is not None
    lon0, lat0, lon1, lat1 = a.geo.bounds_lonlat
    pixel = 4.5e-5  # about 3.4 m east, 5 m north
    west, south = lon0 - 5 * pixel, lat0 - 5 * pixel
    cols = int((lon1 - lon0) / pixel) + 10
    rows = int((lat1 - lat0) / pixel) + 10
    lon = west + (np.arange(cols) + 0.5) * pixel
    lat = south + (rows - np.arange(rows) - 0.5) * pixel
    lon_g, lat_g = np.meshgrid(lon, lat)
    x_utm, _ = Transformer.from_crs(WGS84, UTM32N, always_xy=True).transform(lon_g, lat_g)
    heights = ridge_at(np.asarray(x_utm) - SW_CORNER_UTM[0])
    dtm_geo = write_tif(
        tmp_path / "dtm_wgs84.tif", heights, crs=WGS84, pixel=pixel, west=west, south=south
    )
    b = load_georeferenced(dsm, GeoRequest(ground=dtm_geo))
    assert a.geo is not None and b.geo is not None
    both = ~a.unknown & ~b.unknown if a.unknown is not None and b.unknown is not None else None
    assert both is not None and both.mean() > 0.9
    ground_a = a.ground + a.geo.alt_amsl_m
    ground_b = b.ground + b.geo.alt_amsl_m
    # Bilinear ground from two grids of one smooth ridge: within half a metre where it is gentle.
    assert float(np.median(np.abs(ground_a - ground_b)[both])) < 0.2
    # The building stands out of either ground by its 12 m, and nothing else does (the DTM is
    # read at each DSM pixel's centre, so the steep slope raises no phantom obstacles).
    assert float(np.max(b.heightmap_m[both])) == pytest.approx(12.0, abs=1.5)
    area_m2 = np.count_nonzero(both & (b.heightmap_m > 0)) * b.resolution_m**2
    assert 40.0 * 40.0 * 0.9 <= area_m2 <= 44.0 * 44.0
    assert t.dsm_m.max() > t.dtm_m.max() - 1.0
