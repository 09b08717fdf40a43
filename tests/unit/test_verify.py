"""The final check against the original map: 2D walls, heights, 3D voxels, climb, ceiling."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from scoutgcs.config import PlannerSettings, VehicleLimits
from scoutgcs.maps.base import ObstacleMap
from scoutgcs.planning.altitude import plan_altitude
from scoutgcs.planning.verify import sample_legs, verify_path
from scoutgcs.trajectory import GridSpec, Path2D, Path3D
from tests.strategies import blocked_masks

VEHICLE = VehicleLimits(radius_m=1.0, vertical_clearance_m=5.0, max_alt_m=120.0)


def _height_map(heights: np.ndarray) -> ObstacleMap:
    return ObstacleMap(GridSpec(heights.shape, 1.0), heights)  # type: ignore[arg-type]


def _path(*points: tuple[float, float, float]) -> Path3D:
    return Path3D(np.array(points, dtype=np.float64))


def test_path_high_over_a_low_block_passes_with_its_margins() -> None:
    heights = np.zeros((30, 10))
    heights[10:20, :] = 20.0
    report = verify_path(_path((1, 5, 35), (29, 5, 35)), _height_map(heights), VEHICLE)
    assert report.ok and report.failure is None
    assert report.min_height_above_obstacles_m == pytest.approx(15.0)
    assert report.min_clearance_m == np.inf  # nothing reaches within 5 m of 35 m
    assert report.max_climb_slope == 0.0 and report.max_alt_m == 35.0


def test_path_too_low_over_a_block_fails_at_the_block_edge() -> None:
    heights = np.zeros((30, 10))
    heights[10:20, :] = 20.0
    path = _path((1, 5, 24), (5, 5, 24), (29, 5, 24))
    report = verify_path(path, _height_map(heights), VEHICLE)
    assert not report.ok and report.failure is not None
    assert report.failure.leg == 1
    x, y, z = report.failure.point_m
    assert 9.0 - 1e-9 <= x < 9.5 and y == 5.0 and z == 24.0  # within 1 m of the block at x = 10
    assert "obstacle within 1 m horizontally and 5 m vertically" in report.failure.what
    assert "leg 1 at (" in str(report.failure)


def test_two_d_walls_block_at_any_altitude_but_not_beyond_the_radius() -> None:
    heights = np.zeros((20, 20))
    heights[10, :] = np.inf
    m = ObstacleMap(GridSpec((20, 20), 1.0), heights, has_heights=False)
    near = verify_path(_path((9.2, 1, 100), (9.2, 19, 100)), m, VEHICLE)
    assert not near.ok
    touching = verify_path(_path((9.0, 1, 100), (9.0, 19, 100)), m, VEHICLE)
    assert touching.ok  # exactly 1 m from the wall square: clearance kept, not violated
    assert touching.min_clearance_m == pytest.approx(1.0)


def test_three_d_occupancy_allows_flying_under_an_overhang() -> None:
    occ = np.zeros((30, 10, 40))
    occ[10:20, :, 20:30] = 1.0  # a bridge from 20 m to 30 m
    heights = np.zeros((30, 10))
    heights[10:20, :] = 30.0
    m = ObstacleMap(GridSpec((30, 10), 1.0), heights, occupancy=occ, z_resolution_m=1.0)
    assert verify_path(_path((1, 5, 12), (29, 5, 12)), m, VEHICLE).ok
    under = verify_path(_path((1, 5, 17), (29, 5, 17)), m, VEHICLE)
    assert not under.ok and under.failure is not None
    assert "vertically" in under.failure.what


def test_unknown_voxels_count_as_obstacles() -> None:
    occ = np.zeros((10, 10, 20))
    occ[5, 5, 8] = 0.5
    grid = GridSpec((10, 10), 1.0)
    m = ObstacleMap(grid, np.zeros((10, 10)), occupancy=occ, z_resolution_m=1.0)
    path = _path((1, 5.5, 10), (9, 5.5, 10))
    report = verify_path(path, m, VEHICLE)
    assert not report.ok and report.failure is not None
    assert "obstacle within" in report.failure.what
    free = ObstacleMap(grid, np.zeros((10, 10)), occupancy=np.zeros_like(occ), z_resolution_m=1.0)
    assert verify_path(path, free, VEHICLE).ok  # the same path is fine once the voxel is free


@pytest.mark.parametrize(
    ("points", "what", "leg", "climb_m"),
    [
        (((1, 5, 35), (3, 5, 40)), "climb slope 2.500 m/m above 0.707 m/m", 0, 1.0),
        (((1, 5, 35), (5, 5, 35), (9, 5, 125)), "above the ceiling", 1, 100.0),
        (((1, 5, 35), (9, 5, 3)), "below the ground clearance", 0, 100.0),
        (((1, 5, 35), (12, 5, 35)), "outside the map", 0, 1.0),
    ],
)
def test_limits_are_checked_and_the_first_failure_named(
    points: tuple[tuple[float, float, float], ...], what: str, leg: int, climb_m: float
) -> None:
    vehicle = VehicleLimits(max_climb_m=climb_m, step_m=np.sqrt(2.0))
    report = verify_path(_path(*points), _height_map(np.zeros((10, 10))), vehicle)
    assert not report.ok and report.failure is not None
    assert what in report.failure.what
    assert report.failure.leg == leg


@given(
    st.lists(
        st.tuples(st.floats(0, 20), st.floats(0, 20), st.floats(0, 50)), min_size=1, max_size=6
    ),
    st.floats(0.05, 2.0),
)
def test_leg_samples_keep_every_vertex_and_the_spacing(
    points: list[tuple[float, float, float]], spacing_m: float
) -> None:
    pts = np.array(points)
    samples, leg = sample_legs(pts, spacing_m)
    for v in pts:
        assert np.any(np.all(samples == v, axis=1))
    same_leg = leg[1:] == leg[:-1]
    gaps = np.linalg.norm(np.diff(samples[:, :2], axis=0), axis=1)[same_leg]
    assert np.all(gaps <= spacing_m + 1e-9)


@settings(max_examples=30)
@given(st.integers(0, 2**32 - 1))
def test_altitude_profile_over_random_low_blocks_always_verifies(seed: int) -> None:
    """The QP floors are conservative, so whatever they produce passes the independent check."""
    rng = np.random.default_rng(seed)
    heights = np.zeros((40, 12))
    for _ in range(6):
        x0, y0 = rng.integers(0, 38), rng.integers(0, 10)
        heights[x0 : x0 + rng.integers(1, 4), y0 : y0 + rng.integers(1, 4)] = rng.uniform(1, 60)
    m = _height_map(heights)
    path = Path2D(np.array([[0.5, rng.uniform(1, 11)], [20.3, rng.uniform(1, 11)], [39.5, 6.0]]))
    vehicle = VehicleLimits(radius_m=float(rng.uniform(0.2, 2.0)), max_alt_m=130.0, max_climb_m=3.0)
    profile = plan_altitude(
        path, heights, m.grid, 70.0, 70.0, vehicle=vehicle, settings=PlannerSettings()
    )
    report = verify_path(profile.path3d, m, vehicle)
    assert report.ok, report.failure


def test_a_zero_radius_checks_only_the_columns_the_path_flies_through() -> None:
    """``--radius 0`` is a point vehicle: only what is under the path is in reach."""
    heights = np.zeros((30, 10))
    heights[10:12, 0:3] = 50.0  # beside the path (y = 5)
    heights[20, 4:7] = 50.0  # under it
    m = _height_map(heights)
    point = VehicleLimits(radius_m=0.0, vertical_clearance_m=5.0, max_alt_m=120.0)
    low = Path3D(np.array([[0.5, 5.5, 30.0], [29.5, 5.5, 30.0]]))
    report = verify_path(low, m, point)
    assert not report.ok and report.failure is not None
    assert (
        19.99 <= report.failure.point_m[0] <= 21.01
    )  # the tower under the path, not the one beside
    high = Path3D(np.array([[0.5, 5.5, 60.0], [29.5, 5.5, 60.0]]))
    assert verify_path(high, m, point).ok


@settings(max_examples=25)
@given(st.integers(0, 2**32 - 1))
def test_min_clearance_matches_a_brute_force_search(seed: int) -> None:
    rng = np.random.default_rng(seed)
    heights = np.where(rng.random((25, 25)) < 0.05, rng.choice([10.0, 40.0, 90.0], (25, 25)), 0.0)
    m = _height_map(heights)
    # One altitude per path: with many distinct altitudes the metric groups them conservatively.
    z_m = np.full(4, rng.choice([20.0, 50.0]))
    pts = np.column_stack([rng.uniform(0, 25, 4), rng.uniform(0, 25, 4), z_m])
    report = verify_path(Path3D(pts), m, VehicleLimits(radius_m=0.1, max_climb_m=100.0))
    samples, _ = sample_legs(pts, 0.25)
    cells = np.argwhere(heights > 0)
    brute = np.inf
    for x, y, z in samples:
        tall = cells[heights[cells[:, 0], cells[:, 1]] > z - 5.0]
        if len(tall):
            gap = np.maximum(np.maximum(tall - [x, y], [x, y] - (tall + 1.0)), 0.0)
            brute = min(brute, float(np.hypot(gap[:, 0], gap[:, 1]).min()))
    assert report.min_clearance_m == pytest.approx(brute, abs=1e-9)


def test_min_clearance_is_never_overstated_on_a_climbing_path() -> None:
    heights = np.zeros((40, 10))
    heights[20, 8] = 40.0  # 3 m north of the path
    pts = np.array([[1.0, 5.0, 20.0], [39.0, 5.0, 60.0]])  # z - 5 passes 40 m at x = 26
    report = verify_path(Path3D(pts), _height_map(heights), VehicleLimits(max_climb_m=10.0))
    assert report.ok
    assert report.min_clearance_m <= 3.0 + 1e-9


def test_vertical_clearance_is_the_height_over_the_roofs_flown_over() -> None:
    heights = np.zeros((30, 10))
    heights[10:20, :] = 20.0
    heights[22:24, :] = 27.0
    report = verify_path(_path((1, 5, 35), (29, 5, 35)), _height_map(heights), VEHICLE)
    assert report.min_vertical_clearance_m == pytest.approx(8.0)  # 35 m over the 27 m roof
    assert report.min_clearance_m == np.inf  # and nothing beside the path reaches 30 m


def test_a_path_beside_a_tower_has_horizontal_clearance_and_no_roof_below() -> None:
    heights = np.zeros((30, 10))
    heights[10:20, 7:] = 80.0
    report = verify_path(_path((1, 3, 35), (29, 3, 35)), _height_map(heights), VEHICLE)
    assert report.ok
    assert report.min_clearance_m == pytest.approx(4.0)  # y = 3 to the tower's edge at y = 7
    assert report.min_vertical_clearance_m == np.inf


def test_two_d_walls_are_never_counted_as_roofs_flown_over() -> None:
    heights = np.zeros((20, 20))
    heights[10, :] = np.inf
    m = ObstacleMap(GridSpec((20, 20), 1.0), heights, has_heights=False)
    report = verify_path(_path((9.0, 1, 100), (9.0, 19, 100)), m, VEHICLE)
    assert report.min_vertical_clearance_m == np.inf


def _random_city(rng: np.random.Generator, shape: tuple[int, int], res: float) -> ObstacleMap:
    heights = np.zeros(shape)
    for _ in range(rng.integers(1, 12)):
        x0, y0 = rng.integers(0, shape[0]), rng.integers(0, shape[1])
        w, h = rng.integers(1, 6, size=2)
        heights[x0 : x0 + w, y0 : y0 + h] = rng.choice([8.0, 25.0, 40.0, 70.0])
    return ObstacleMap(GridSpec(shape, res, (-3.0, 2.0)), heights)  # type: ignore[arg-type]


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_pruned_min_clearance_equals_the_search_over_every_sample(seed: int) -> None:
    """The distance-transform bound only skips samples that cannot hold the minimum."""
    from scoutgcs.planning.verify import (
        _clearance_thresholds,
        _clearance_tops,
        _min_clearance_m,
        _min_clearance_windowed,
    )

    rng = np.random.default_rng(seed)
    res = float(rng.choice([0.5, 1.0, 2.0]))
    m = _random_city(rng, (int(rng.integers(8, 60)), int(rng.integers(8, 60))), res)
    x0, y0, x1, y1 = m.grid.bounds_m
    n = int(rng.integers(2, 8))
    # Some vertices off the map too: the metric is reported for every sample.
    xy = np.column_stack([rng.uniform(x0 - 3, x1 + 3, n), rng.uniform(y0 - 3, y1 + 3, n)])
    z = rng.choice([20.0, 35.0, 50.0], n) if rng.random() < 0.5 else rng.uniform(10, 80, n)
    samples, _ = sample_legs(np.column_stack([xy, z]), res / 4)
    vc = float(rng.choice([2.0, 5.0]))
    tops = _clearance_tops(m)
    fast = _min_clearance_m(m, samples, vc)
    if tops is None:
        assert fast == np.inf
        return
    every = _min_clearance_windowed(tops, m.grid, samples, _clearance_thresholds(samples, vc))
    assert fast == every


def _brute_near(
    m: ObstacleMap, samples: np.ndarray, radius_m: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Top near, height over roofs and conflicts by looking at every cell of the map."""
    grid = m.grid
    cells = np.argwhere(np.ones(grid.shape, dtype=bool))
    lo = cells * grid.resolution_m + np.asarray(grid.origin_m)
    tops = m.heightmap_m[cells[:, 0], cells[:, 1]]
    top_near, over_roof, conflict = [], [], []
    inside = grid.contains(samples[:, :2])
    for p, on_map in zip(samples, inside, strict=True):
        gap = np.maximum(np.maximum(lo - p[:2], p[:2] - (lo + grid.resolution_m)), 0.0)
        near = on_map & (np.hypot(gap[:, 0], gap[:, 1]) < radius_m - 1e-9)
        t = tops[near]
        top_near.append(max(0.0, float(t.max())) if len(t) else 0.0)
        roofs = t[(t > 0) & np.isfinite(t)]
        over_roof.append(float(p[2] - roofs.max()) if len(roofs) else np.inf)
        conflict.append(bool(np.any((t > 0) & (t > p[2] - VEHICLE.vertical_clearance_m + 1e-6))))
    return np.array(top_near), np.array(over_roof), np.array(conflict)


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_visited_neighbourhood_equals_a_look_at_every_cell(seed: int) -> None:
    """Only offsets that can reach within the radius are visited; nothing near is missed."""
    rng = np.random.default_rng(seed)
    res = float(rng.choice([0.5, 1.0, 2.0]))
    m = _random_city(rng, (int(rng.integers(8, 30)), int(rng.integers(8, 30))), res)
    radius_m = float(rng.choice([0.3, 1.0, 1.5, 2.0, 3.7]))
    x0, y0, x1, y1 = m.grid.bounds_m
    n = int(rng.integers(2, 5))
    # On the map and level (no other failure comes first), at a height that meets some roofs.
    xy = np.column_stack([rng.uniform(x0, x1, n), rng.uniform(y0, y1, n)])
    pts = np.column_stack([xy, np.full(n, rng.choice([12.0, 28.0, 45.0, 80.0]))])
    vehicle = VehicleLimits(radius_m=radius_m, vertical_clearance_m=5.0)
    report = verify_path(Path3D(pts), m, vehicle)
    samples, _ = sample_legs(pts, res / 4)
    top_near, over_roof, conflict = _brute_near(m, samples, radius_m)
    assert report.min_height_above_obstacles_m == float(np.min(samples[:, 2] - top_near))
    assert report.min_vertical_clearance_m == float(over_roof.min())
    if conflict.any():
        assert report.failure is not None and "obstacle within" in report.failure.what
        assert report.failure.point_m == tuple(float(v) for v in samples[np.argmax(conflict)])
    else:
        assert report.failure is None


def test_the_visited_offsets_are_the_ones_a_point_in_the_cell_can_reach() -> None:
    from scoutgcs.planning.verify import near_offsets

    assert len(near_offsets(1.0, 1.0, 100)) == 9  # a 1 m radius on 1 m cells: the 3 x 3 block
    assert len(near_offsets(1.01, 1.0, 100)) == 21  # just over: the 5 x 5 block minus corners
    assert near_offsets(1e6, 1.0, 3) == [(dx, dy) for dx in range(-3, 4) for dy in range(-3, 4)]


@settings(max_examples=60, deadline=None)
@given(
    blocked_masks(max_side=20),
    st.integers(1, 6),
    st.integers(0, 2**32 - 1),
    st.sampled_from([None, False, True]),
)
def test_chessboard_steps_equal_the_clipped_distance_transform(
    marked: np.ndarray, cap: int, seed: int, whole_map: bool | None
) -> None:
    """The ring search around the path's cells gives what scipy's transform of the whole map
    does, clipped at the cap (where nothing is marked, the cap)."""
    from scipy import ndimage

    from scoutgcs.planning.verify import chessboard_steps

    rng = np.random.default_rng(seed)
    cells = np.column_stack(
        [rng.integers(0, marked.shape[0], 30), rng.integers(0, marked.shape[1], 30)]
    )
    got = chessboard_steps(marked, cells, cap, whole_map)
    if marked.any():
        whole = ndimage.distance_transform_cdt(~marked, metric="chessboard")
        want = np.minimum(whole[cells[:, 0], cells[:, 1]], cap)
    else:
        want = np.full(len(cells), cap)
    assert np.array_equal(got, want)


@settings(max_examples=60, deadline=None)
@given(
    blocked_masks(max_side=20),
    st.floats(0.0, 4.0),
    st.integers(0, 2**32 - 1),
    st.sampled_from([None, False, True]),
)
def test_columns_in_reach_match_a_dilation_of_the_whole_map(
    columns: np.ndarray, radius_m: float, seed: int, whole_map: bool | None
) -> None:
    from scipy import ndimage

    from scoutgcs.planning.verify import _columns_in_reach, near_offsets

    rng = np.random.default_rng(seed)
    nx, ny = columns.shape
    # Some cells off the map, as samples beyond the far edge have.
    base = np.column_stack([rng.integers(-2, nx + 2, 40), rng.integers(-2, ny + 2, 40)])
    offsets = near_offsets(radius_m, 1.0, max(nx, ny))
    got = _columns_in_reach(np.where(columns, 7.0, 0.0), offsets, base, whole_map)
    on_map = (base[:, 0] >= 0) & (base[:, 0] < nx) & (base[:, 1] >= 0) & (base[:, 1] < ny)
    want = np.ones(len(base), dtype=bool)
    if offsets:
        reach = max(max(abs(dx), abs(dy)) for dx, dy in offsets)
        shape = np.zeros((2 * reach + 1, 2 * reach + 1), dtype=bool)
        for dx, dy in offsets:
            shape[reach + dx, reach + dy] = True
        marked = ndimage.binary_dilation(columns, structure=shape)
        want[on_map] = marked[base[on_map, 0], base[on_map, 1]]
    else:
        want = ~on_map
    assert np.array_equal(got, want)
