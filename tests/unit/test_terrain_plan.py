"""Plans over real terrain: heights above the ground beneath, along the whole flown path.

A valley rises to a ridge; the plan holds the scouting height above the ground (within the climb
limit), never under the ground floor or over the ceiling above ground, and the flat-ground plan of
old would cut into the hill (the final check says so).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pymap3d
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from scoutgcs.app.pipeline import TerrainOptions, plan_path
from scoutgcs.config import PlannerSettings, VehicleLimits
from scoutgcs.errors import ConfigError, InvalidEndpointError, MapError
from scoutgcs.maps.base import ObstacleMap
from scoutgcs.maps.grid import heightmap_map
from scoutgcs.planning.altitude import plan_altitude
from scoutgcs.planning.verify import sample_legs, verify_path
from scoutgcs.trajectory import GridSpec, Path2D
from tests.geotiffs import SW_CORNER_UTM, ridge_terrain, write_tif

HEIGHT_M = 35.0


@pytest.fixture(scope="module")
def gentle_ridge(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """1.2 km of valley and ridge: the steepest slope (0.39) is within the climb limit."""
    d = tmp_path_factory.mktemp("gentle")
    t = ridge_terrain(size_px=300, pixel_m=4.0)
    dsm = write_tif(d / "dsm.tif", t.dsm_m, pixel=4.0)
    dtm = write_tif(d / "dtm.tif", t.dtm_m, pixel=4.0)
    return dsm, dtm


def _agl_along(path_m: np.ndarray, m: ObstacleMap) -> np.ndarray:
    samples, _ = sample_legs(path_m, m.resolution_m / 4)
    return np.asarray(samples[:, 2] - m.ground_at_m(samples[:, :2]))


def test_the_plan_holds_the_height_above_the_ground_from_valley_to_ridge(
    gentle_ridge: tuple[Path, Path],
) -> None:
    dsm, dtm = gentle_ridge
    planned = plan_path(
        dsm,
        (30.0, 150.0),
        (1150.0, 1000.0),
        settings=PlannerSettings(scout_height_m=HEIGHT_M),
        terrain=TerrainOptions(ground=dtm),
    )
    m = planned.map
    assert m.has_terrain and m.geo is not None
    agl = _agl_along(planned.path3d.points_m, m)
    relief = float(np.ptp(m.ground_at_m(planned.path3d.xy_m)))
    assert relief > 100.0  # the route really climbs the ridge
    assert np.all(agl <= VehicleLimits().max_alt_m + 1e-6)
    assert np.all(agl >= VehicleLimits().vertical_clearance_m - 1e-6)
    # Away from the take-off climb and the landing descent, the height above ground holds.
    cruise = agl[len(agl) // 10 : -len(agl) // 10]
    assert np.all(np.abs(cruise - HEIGHT_M) <= 3.0)


def test_the_flat_ground_plan_cuts_into_the_hill_and_fails_the_terrain_check(
    gentle_ridge: tuple[Path, Path],
) -> None:
    dsm, dtm = gentle_ridge
    terrain_plan = plan_path(
        dsm, (30.0, 150.0), (1150.0, 1000.0), terrain=TerrainOptions(ground=dtm)
    )
    m = terrain_plan.map
    flat = ObstacleMap(m.grid, m.heightmap_m, unknown=m.unknown, source="flat copy")
    flat_plan = plan_path(flat, terrain_plan.start_m[:2], (1150.0, 1000.0))
    report = verify_path(flat_plan.path3d, m, VehicleLimits())
    assert not report.ok
    assert report.failure is not None and "ground clearance" in report.failure.what
    assert float(_agl_along(flat_plan.path3d.points_m, m).min()) < -50.0


def test_the_ceiling_above_ground_holds_on_every_leg(gentle_ridge: tuple[Path, Path]) -> None:
    dsm, dtm = gentle_ridge
    vehicle = VehicleLimits(max_alt_m=40.0)
    planned = plan_path(
        dsm,
        (30.0, 150.0),
        (1150.0, 1000.0),
        vehicle=vehicle,
        settings=PlannerSettings(scout_height_m=38.0),
        terrain=TerrainOptions(ground=dtm),
    )
    agl = _agl_along(planned.path3d.points_m, planned.map)
    assert agl.max() <= 40.0 + 1e-6


@settings(max_examples=25, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    height_m=st.floats(10.0, 50.0),
    ceiling_extra_m=st.floats(15.0, 70.0),
)
def test_floors_and_ceilings_over_random_terrain_hold_along_the_flown_legs(
    seed: int, height_m: float, ceiling_extra_m: float
) -> None:
    ceiling_m = height_m + ceiling_extra_m
    rng = np.random.default_rng(seed)
    n = 60
    coarse = rng.uniform(0.0, 10.0, size=(4, 4))  # slopes up to about 0.7
    from scipy.ndimage import zoom

    ground = zoom(coarse, n / 4, order=1)[:n, :n]
    tops = np.where(rng.random((n, n)) < 0.03, rng.uniform(3.0, 15.0, (n, n)), 0.0)
    tops[:6, :6] = tops[-6:, -6:] = 0.0  # take-off and landing on open ground
    grid = GridSpec((n, n), 1.0)
    m = ObstacleMap(grid, tops, ground_m=ground)
    pts = np.array([[2.5, 2.5], *rng.uniform(5.0, 55.0, size=(3, 2)), [57.5, 57.5]])
    # A steep climb limit keeps every case feasible: the floors and ceilings are the point.
    vehicle = VehicleLimits(max_alt_m=ceiling_m, max_climb_m=20.0, step_m=1.0)
    start_z = float(ground[:6, :6].max()) + height_m
    target_z = float(ground[-6:, -6:].max()) + height_m
    profile = plan_altitude(
        Path2D(pts),
        tops,
        grid,
        start_z,
        target_z,
        vehicle=vehicle,
        settings=PlannerSettings(scout_height_m=height_m),
        ground_m=ground,
    )
    report = verify_path(profile.path3d, m, vehicle)
    # The 2D path ignores obstacles here (no footprint), so only the vertical checks are the point.
    assert report.failure is None or "ground" not in report.failure.what, report.failure
    assert report.failure is None or "ceiling" not in report.failure.what, report.failure
    samples, _ = sample_legs(profile.path3d.points_m, 0.25)
    cells = grid.metres2cell(samples[:, :2])
    under = ground[cells[:, 0], cells[:, 1]]
    top = tops[cells[:, 0], cells[:, 1]]
    tol = 1e-6
    assert np.all(samples[:, 2] - under <= ceiling_m + tol)
    assert np.all(samples[:, 2] - under >= vehicle.vertical_clearance_m - tol)
    assert np.all(samples[:, 2] - under >= vehicle.min_agl_floor_m(height_m) - tol)
    assert report.min_height_above_ground_m >= vehicle.min_agl_floor_m(height_m) - tol
    assert np.all(samples[:, 2] >= under + top + vehicle.vertical_clearance_m - tol)


def test_a_start_on_a_roof_of_a_local_height_map_is_refused_naming_its_height() -> None:
    tops = np.zeros((40, 40))
    tops[5:15, 5:15] = 9.0
    m = heightmap_map(tops, 1.0)
    with pytest.raises(
        InvalidEndpointError, match=r"on a roof 9\.0 m above the ground.*--start-on-roof"
    ):
        plan_path(m, (10.0, 10.0), (35.0, 35.0))
    planned = plan_path(m, (10.0, 10.0), (35.0, 35.0), terrain=TerrainOptions(start_on_roof=True))
    assert planned.path3d.points_m[0, 2] >= 9.0 + VehicleLimits().vertical_clearance_m


def test_a_target_on_a_dsm_roof_is_refused_unless_asked(tmp_path: Path) -> None:
    t = ridge_terrain()  # 12 m building: rows 90..110, cols 50..70 of 200 (2 m pixels)
    dsm = write_tif(tmp_path / "dsm.tif", t.dsm_m)
    dtm = write_tif(tmp_path / "dtm.tif", t.dtm_m)
    roof = (60 * 2.0 + 1.0, 100 * 2.0 + 1.0)  # inside the building, from the SW corner
    with pytest.raises(InvalidEndpointError, match=r"target .* roof 1[12]\.\d m"):
        plan_path(dsm, (20.0, 20.0), roof, terrain=TerrainOptions(ground=dtm))
    planned = plan_path(
        dsm, (20.0, 20.0), roof, terrain=TerrainOptions(ground=dtm, target_on_roof=True)
    )
    assert planned.report.ok


def test_wgs84_endpoints_put_home_at_the_start_and_the_target_where_pymap3d_says(
    gentle_ridge: tuple[Path, Path],
) -> None:
    dsm, dtm = gentle_ridge
    start = (47.3775, 8.5390)
    target = (47.3850, 8.5500)
    planned = plan_path(dsm, start, target, terrain=TerrainOptions(coords="wgs84", ground=dtm))
    geo = planned.map.geo
    assert geo is not None
    assert (geo.lat_deg, geo.lon_deg) == pytest.approx(start)
    assert planned.start_m[:2] == pytest.approx((0.0, 0.0), abs=1e-6)
    # The start is on the ground: home altitude is the DTM there, the start height is h above it.
    assert planned.start_m[2] == pytest.approx(HEIGHT_M, abs=0.5)
    e, n, _ = pymap3d.geodetic2enu(*target, geo.alt_amsl_m, *start, geo.alt_amsl_m)
    assert np.hypot(planned.target_m[0] - e, planned.target_m[1] - n) < 0.5


def test_local_endpoints_on_a_geotiff_count_from_its_south_west_corner(
    gentle_ridge: tuple[Path, Path],
) -> None:
    from scoutgcs.geodata.georef import crs2lonlat, parse_crs

    dsm, dtm = gentle_ridge
    planned = plan_path(dsm, (100.0, 200.0), (900.0, 700.0), terrain=TerrainOptions(ground=dtm))
    geo = planned.map.geo
    assert geo is not None
    lon, lat = crs2lonlat(
        parse_crs("EPSG:32632", "t"), np.array([SW_CORNER_UTM[0]]), np.array([SW_CORNER_UTM[1]])
    )
    e, n, _ = pymap3d.geodetic2enu(geo.lat_deg, geo.lon_deg, 0.0, float(lat[0]), float(lon[0]), 0.0)
    assert (e, n) == pytest.approx((100.0, 200.0), abs=0.5)


def test_wgs84_endpoints_need_a_georeferenced_map() -> None:
    with pytest.raises(ConfigError, match="georeferenced"):
        plan_path(
            "builtin:city-block",
            (47.0, 8.0),
            (47.001, 8.001),
            terrain=TerrainOptions(coords="wgs84"),
        )


def test_a_start_outside_the_raster_is_one_line_map_error(gentle_ridge: tuple[Path, Path]) -> None:
    dsm, _ = gentle_ridge
    with pytest.raises(MapError, match=r"start .* is outside the raster"):
        plan_path(dsm, (47.0, 8.0), (47.3850, 8.5500), terrain=TerrainOptions(coords="wgs84"))


def test_an_area_bounds_the_window_read_and_the_metrics_state_heights_above_ground(
    gentle_ridge: tuple[Path, Path],
) -> None:
    dsm, dtm = gentle_ridge
    area = ((0.0, 100.0), (1200.0, 100.0), (1200.0, 1100.0), (0.0, 1100.0))
    planned = plan_path(
        dsm, (30.0, 150.0), (1150.0, 1000.0), terrain=TerrainOptions(ground=dtm, area=area)
    )
    x0, y0, x1, y1 = planned.map.bounds_m
    # Local frame at the start (30, 150): the area, 1200 m x 1000 m, clipped to the raster's
    # inscribed box (it is turned by the grid convergence), give or take a cell.
    assert 1180.0 <= x1 - x0 <= 1210.0 and 985.0 <= y1 - y0 <= 1010.0
    assert y0 == pytest.approx(-50.0, abs=5.0)
    m = planned.metrics
    assert m["terrain"] is True
    assert 30.0 <= float(m["min_height_above_ground_m"]) <= float(m["max_height_above_ground_m"])
    assert float(m["max_height_above_ground_m"]) <= 120.0
