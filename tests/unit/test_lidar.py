"""LiDAR point clouds: DTM from ground points, DSM from first returns, space under overhangs."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pymap3d
import pytest

from scoutgcs.cli import main
from scoutgcs.config import VehicleLimits
from scoutgcs.errors import EXIT_BAD_INPUT, MapError
from scoutgcs.maps import load_map
from scoutgcs.planning.verify import verify_path
from scoutgcs.trajectory import Path3D
from tests.geotiffs import SW_CORNER_UTM

WEST, SOUTH = SW_CORNER_UTM
SIZE_M = 120.0
BUILDING = (30.0, 30.0, 50.0, 50.0, 15.0)  # x0, y0, x1, y1 (m from the SW corner), height
BRIDGE = (70.0, 20.0, 80.0, 100.0, 12.0, 13.0)  # deck from 12 m to 13 m above the ground


def _ground_z(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    return 400.0 + 0.1 * x + 0.05 * y


def write_cloud(
    path: Path,
    *,
    ground_class: int = 2,
    crs: bool = True,
    extra: tuple[tuple[float, float, float, int], ...] = (),
) -> Path:
    """A 120 m square: sloping ground, a building seen only from above (roof returns), a bridge
    deck with ground returns beneath it, and a 10 m hole with no returns at all."""
    import laspy
    import pyproj

    rng = np.random.default_rng(5)
    pts: list[tuple[np.ndarray, np.ndarray, np.ndarray, int, int]] = []
    x, y = rng.uniform(0, SIZE_M, (2, 150_000))  # about 10 returns per square metre
    hole = (x > 100) & (x < 110) & (y > 100) & (y < 110)
    bx0, by0, bx1, by1, bh = BUILDING
    roof = (x > bx0) & (x < bx1) & (y > by0) & (y < by1)
    keep = ~hole & ~roof
    pts.append((x[keep], y[keep], _ground_z(x[keep], y[keep]), ground_class, 1))
    pts.append(
        (
            x[roof],
            y[roof],
            _ground_z(x[roof], y[roof]) * 0 + _ground_z(np.array([bx0]), np.array([by0]))[0] + bh,
            6,
            1,
        )
    )
    dx0, dy0, dx1, dy1, d_lo, d_hi = BRIDGE
    u, v = rng.uniform(0, 1, (2, 4000))
    bxs, bys = dx0 + (dx1 - dx0) * u, dy0 + (dy1 - dy0) * v
    deck = _ground_z(bxs, bys) + rng.uniform(d_lo, d_hi, len(u))
    pts.append((bxs, bys, deck, 17, 1))  # class 17: bridge deck
    for ex, ey, ez, ec in extra:  # (x, y in m from the SW corner, z AMSL, class)
        pts.append((np.array([ex]), np.array([ey]), np.array([ez]), ec, 1))
    xs = np.concatenate([p[0] for p in pts]) + WEST
    ys = np.concatenate([p[1] for p in pts]) + SOUTH
    zs = np.concatenate([p[2] for p in pts])
    cls = np.concatenate([np.full(len(p[0]), p[3], np.uint8) for p in pts])
    header = laspy.LasHeader(point_format=3, version="1.4")
    header.scales = np.array([0.01, 0.01, 0.01])
    header.offsets = np.array([WEST, SOUTH, 0.0])
    if crs:
        header.add_crs(pyproj.CRS.from_epsg(32632))
    las = laspy.LasData(header)
    las.x, las.y, las.z = xs, ys, zs
    las.classification = cls
    las.return_number = np.ones(len(xs), np.uint8)
    las.number_of_returns = np.ones(len(xs), np.uint8)
    las.write(path)
    return path


@pytest.fixture(scope="module")
def cloud(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_cloud(tmp_path_factory.mktemp("lidar") / "town.laz")


def _cell_at(m: object, x_utm: float, y_utm: float) -> tuple[int, int]:
    from scoutgcs.geodata.georef import crs2lonlat, parse_crs

    geo = m.geo  # type: ignore[attr-defined]
    lon, lat = crs2lonlat(parse_crs("EPSG:32632", "t"), np.array([x_utm]), np.array([y_utm]))
    e, n, _ = pymap3d.geodetic2enu(
        float(lat[0]), float(lon[0]), geo.alt_amsl_m, geo.lat_deg, geo.lon_deg, geo.alt_amsl_m
    )
    ix, iy = m.grid.metres2cell(np.array([e, n]))  # type: ignore[attr-defined]
    return int(ix), int(iy)


def test_ground_points_give_the_dtm_and_the_roof_the_building_height(cloud: Path) -> None:
    m = load_map(cloud)
    assert m.geo is not None and m.geo.crs == "EPSG:32632"
    ix, iy = _cell_at(m, WEST + 40.0, SOUTH + 40.0)  # mid-roof
    # No return reaches the ground under a roof: it is taken from the nearest ground return at
    # the building's edge, so on this slope the height is 15 m give or take the edge's 1.5 m.
    assert m.heightmap_m[ix, iy] == pytest.approx(14.0, abs=1.5)
    gx, gy = _cell_at(m, WEST + 10.0, SOUTH + 90.0)  # open ground
    assert m.heightmap_m[gx, gy] == 0.0
    expected = float(_ground_z(np.array([10.0]), np.array([90.0]))[0]) - m.geo.alt_amsl_m
    assert m.ground[gx, gy] == pytest.approx(expected, abs=0.3)


def test_space_under_the_bridge_is_free_and_under_the_roof_is_solid(cloud: Path) -> None:
    m = load_map(cloud)
    assert m.occupancy is not None and m.occupancy.ndim == 3 and m.z_resolution_m == 1.0
    bx, by = _cell_at(m, WEST + 75.0, SOUTH + 60.0)
    column = m.occupancy[bx, by]
    assert np.all(column[:10] == 0.0) and column[12] == 1.0  # free to 10 m, the deck at 12-13 m
    rx, ry = _cell_at(m, WEST + 40.0, SOUTH + 40.0)
    assert np.all(m.occupancy[rx, ry, :13] == 1.0)  # the roof column is solid to the ground
    # A leg under the deck passes the 3D check; the same leg through the building does not.
    vehicle = VehicleLimits(radius_m=1.0, vertical_clearance_m=2.0)
    centre = m.grid.cell2metres(np.array([bx, by]))
    g = float(m.ground[bx, by])
    under = Path3D(
        np.array([[centre[0], centre[1] - 15, g + 5.0], [centre[0], centre[1] + 15, g + 5.0]])
    )
    assert verify_path(under, m, vehicle).failure is None
    roofc = m.grid.cell2metres(np.array([rx, ry]))
    through = Path3D(
        np.array([[roofc[0] - 15, roofc[1], g + 5.0], [roofc[0] + 15, roofc[1], g + 5.0]])
    )
    report = verify_path(through, m, vehicle)
    assert report.failure is not None and "obstacle" in report.failure.what


def test_cells_without_returns_are_unknown(cloud: Path) -> None:
    m = load_map(cloud)
    hx, hy = _cell_at(m, WEST + 105.0, SOUTH + 105.0)
    assert m.unknown is not None and bool(np.all(m.unknown[hx, hy]))
    assert np.isinf(m.heightmap_m[hx, hy])


def test_a_las_without_ground_class_is_one_line_exit_3(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = write_cloud(tmp_path / "unclassified.las", ground_class=1)
    assert main(["map", "info", str(path)]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip()
    assert "no ground points (ASPRS class 2)" in err and len(err.splitlines()) == 1
    with pytest.raises(MapError, match="no coordinate reference system"):
        load_map(write_cloud(tmp_path / "nocrs.las", crs=False))


def test_a_plan_over_the_point_cloud_holds_its_height_above_the_ground(cloud: Path) -> None:
    from scoutgcs.app.pipeline import plan_path
    from scoutgcs.planning.verify import sample_legs

    planned = plan_path(cloud, (5.0, 5.0), (115.0, 60.0))
    assert planned.report.ok and planned.map.has_terrain
    samples, _ = sample_legs(planned.path3d.points_m, 0.25)
    agl = samples[:, 2] - planned.map.ground_at_m(samples[:, :2])
    assert agl.min() >= VehicleLimits().vertical_clearance_m - 1e-6


def test_a_ground_model_beside_a_point_cloud_is_refused(cloud: Path, tmp_path: Path) -> None:
    from scoutgcs.geodata import GeoRequest, load_georeferenced

    with pytest.raises(MapError, match="brings its own ground"):
        load_georeferenced(cloud, GeoRequest(ground=tmp_path / "dtm.tif"))


def test_noise_classes_and_returns_far_above_the_ground_are_dropped_and_counted(
    tmp_path: Path,
) -> None:
    ground = float(_ground_z(np.array([60.0]), np.array([60.0]))[0])
    extra = (
        (60.0, 60.0, ground + 2000.0, 18),  # high noise
        (20.0, 80.0, ground - 500.0, 7),  # low noise
        (90.0, 40.0, ground + 2000.0, 1),  # unclassified, 2 km up: an outlier
    )
    m = load_map(write_cloud(tmp_path / "noisy.las", extra=extra))
    assert m.occupancy is not None
    assert m.occupancy.shape[2] * m.z_resolution_m <= 20.0  # the bridge and the roof, not 2 km
    (note,) = [n for n in m.notes if "points:" in n]
    assert "2 noise (ASPRS class 7/18) dropped" in note
    assert "1 more than 1000 m above the ground dropped" in note
    assert np.nanmax(np.where(np.isinf(m.heightmap_m), np.nan, m.heightmap_m)) < 20.0


def test_the_layers_of_a_3d_grid_count_against_the_map_budget(cloud: Path) -> None:
    from scoutgcs.maps.budget import map_cell_budget

    flat = load_map(cloud)
    assert flat.occupancy is not None
    nx, ny, layers = flat.occupancy.shape
    with map_cell_budget(nx * ny * (layers - 1)), pytest.raises(MapError, match="the 3D grid"):
        load_map(cloud)


def _sparse_cloud(path: Path, per_m2: float, roof: bool) -> Path:
    """A 60 m square of returns at ``per_m2`` (a 2 m cell then misses some by chance), with a
    20 m roof in the middle when ``roof``."""
    import laspy
    import pyproj

    rng = np.random.default_rng(11)
    n = int(per_m2 * 60 * 60)
    x, y = rng.uniform(0, 60, (2, n))
    on_roof = roof & (x > 20) & (x < 40) & (y > 20) & (y < 40)
    z = np.where(on_roof, 420.0, 400.0)
    header = laspy.LasHeader(point_format=3, version="1.4")
    header.scales = np.array([0.01, 0.01, 0.01])
    header.offsets = np.array([WEST, SOUTH, 0.0])
    header.add_crs(pyproj.CRS.from_epsg(32632))
    las = laspy.LasData(header)
    las.x, las.y, las.z = x + WEST, y + SOUTH, z
    las.classification = np.where(on_roof, 6, 2).astype(np.uint8)
    las.return_number = np.ones(n, np.uint8)
    las.number_of_returns = np.ones(n, np.uint8)
    las.write(path)
    return path


def test_cells_that_miss_a_return_by_chance_are_filled_from_their_tallest_neighbour(
    tmp_path: Path,
) -> None:
    import laspy

    path = _sparse_cloud(tmp_path / "sparse.las", per_m2=0.6, roof=True)
    m = load_map(path, resolution_m=2.0)
    # Which cells caught a return, counted here from the points themselves.
    las = laspy.read(path)
    xs, ys = np.asarray(las.x) - WEST, np.asarray(las.y) - SOUTH
    caught = np.zeros((30, 30), dtype=bool)
    caught[np.clip((xs // 2).astype(int), 0, 29), np.clip((ys // 2).astype(int), 0, 29)] = True
    missed = int((~caught).sum())
    assert missed > 30  # the cloud really is sparse
    # Left unknown: only cells most of whose neighbours missed too (pairs of gaps, map edges).
    unknown = np.isinf(m.heightmap_m)
    assert unknown.sum() <= missed // 4
    # A gap on the roof stands as tall as the roof: never lower than what is beside it.
    rx, ry = _cell_at(m, WEST + 30.0, SOUTH + 30.0)
    assert m.heightmap_m[rx, ry] == pytest.approx(20.0, abs=0.5)
    assert any("filled from their tallest neighbour" in n for n in m.notes)


def test_a_real_hole_stays_unknown_while_sampling_gaps_are_filled(cloud: Path) -> None:
    m = load_map(cloud)
    hx, hy = _cell_at(m, WEST + 105.0, SOUTH + 105.0)
    assert m.unknown is not None and bool(np.all(m.unknown[hx, hy]))
    (note,) = [n for n in m.notes if "left unknown" in n]
    assert "cells without a return" in note
