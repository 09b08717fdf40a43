"""Grid geometry: every guarantee the planners rely on is checked against brute force."""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from scoutgcs.config import INFLATE_DILATION_MAX_CELLS
from scoutgcs.errors import ConfigError
from scoutgcs.maps.base import ObstacleMap
from scoutgcs.planning.geometry import (
    clearance_at_m,
    clearance_field_m,
    footprint,
    inflate,
    inflate_with_clearance,
    line_of_sight,
    segment_cells,
    segments_free,
)
from scoutgcs.trajectory import GridSpec
from tests.strategies import blocked_masks, quarter_points

RESOLUTIONS_M = st.sampled_from([0.5, 1.0, 2.0])
RADII_M = st.sampled_from([0.0, 0.3, 0.5, 1.0, 1.5, 2.0, 2.9, 4.0])


def _square_gap_m(ix: int, iy: int, jx: int, jy: int, res: float) -> float:
    """Distance between the closed squares of two cells, from their corner coordinates."""
    gap_x = max(0.0, max(ix, jx) * res - (min(ix, jx) + 1) * res)
    gap_y = max(0.0, max(iy, jy) * res - (min(iy, jy) + 1) * res)
    return math.hypot(gap_x, gap_y)


def _brute_clearance_m(blocked: np.ndarray, res: float) -> np.ndarray:
    out = np.full(blocked.shape, np.inf)
    cells = np.argwhere(blocked)
    for ix in range(blocked.shape[0]):
        for iy in range(blocked.shape[1]):
            for jx, jy in cells:
                out[ix, iy] = min(out[ix, iy], _square_gap_m(ix, iy, int(jx), int(jy), res))
    return out


def _segment_param_in_square(
    a: tuple[Fraction, Fraction], b: tuple[Fraction, Fraction], lo: tuple[int, int]
) -> Fraction | None:
    """Smallest t in [0, 1] with a + t(b - a) in the closed unit square at ``lo`` (or None)."""
    t_lo, t_hi = Fraction(0), Fraction(1)
    for axis in (0, 1):
        d = b[axis] - a[axis]
        s0, s1 = Fraction(lo[axis]), Fraction(lo[axis] + 1)
        if d == 0:
            if not s0 <= a[axis] <= s1:
                return None
            continue
        t0, t1 = (s0 - a[axis]) / d, (s1 - a[axis]) / d
        t_lo, t_hi = max(t_lo, min(t0, t1)), min(t_hi, max(t0, t1))
    return t_lo if t_lo <= t_hi else None


def _in_cell_units(grid: GridSpec, p: tuple[float, float]) -> tuple[Fraction, Fraction]:
    res = Fraction(grid.resolution_m)
    return (
        (Fraction(p[0]) - Fraction(grid.origin_m[0])) / res,
        (Fraction(p[1]) - Fraction(grid.origin_m[1])) / res,
    )


def _brute_touched(grid: GridSpec, a: tuple[float, float], b: tuple[float, float]) -> dict:
    ua, ub = _in_cell_units(grid, a), _in_cell_units(grid, b)
    touched = {}
    for ix in range(grid.shape[0]):
        for iy in range(grid.shape[1]):
            t = _segment_param_in_square(ua, ub, (ix, iy))
            if t is not None:
                touched[(ix, iy)] = t
    return touched


GRIDS = st.builds(
    GridSpec,
    shape=st.tuples(st.integers(1, 8), st.integers(1, 8)),
    resolution_m=RESOLUTIONS_M,
    origin_m=st.sampled_from([(0.0, 0.0), (-1.5, 2.0), (3.0, -0.5)]),
)


@given(blocked=blocked_masks(max_side=9), res=RESOLUTIONS_M, radius=RADII_M)
def test_inflate_frees_only_cells_at_least_radius_from_every_blocked_square(
    blocked: np.ndarray, res: float, radius: float
) -> None:
    grown = inflate(blocked, res, radius)
    brute = _brute_clearance_m(blocked, res)
    assert np.all(grown[blocked])
    # The promise: free cells keep the full radius from every point of every blocked square.
    assert np.all(brute[~grown] >= radius - 1e-9)
    # And no needless growth: every newly blocked cell really is closer than the radius.
    newly = grown & ~blocked
    assert np.all(brute[newly] < radius + 1e-9)


@given(blocked=blocked_masks(max_side=10), res=RESOLUTIONS_M, r1=RADII_M, r2=RADII_M)
def test_inflation_is_monotone_in_radius(
    blocked: np.ndarray, res: float, r1: float, r2: float
) -> None:
    small, large = sorted((r1, r2))
    assert np.all(inflate(blocked, res, large)[inflate(blocked, res, small)])


@given(blocked=blocked_masks(max_side=9), res=RESOLUTIONS_M)
def test_clearance_field_is_the_square_to_square_distance(blocked: np.ndarray, res: float) -> None:
    np.testing.assert_allclose(clearance_field_m(blocked, res), _brute_clearance_m(blocked, res))


@given(
    blocked=blocked_masks(max_side=12),
    res=st.sampled_from([0.25, 0.3, 0.5, 1.0, 2.0]),
    radius=st.sampled_from([0.1, 0.5, 1.0, math.sqrt(2.0), 2.0, 2.5, math.sqrt(5.0), 3.0, 4.4]),
)
def test_row_dilation_inflation_equals_the_distance_transform_threshold(
    blocked: np.ndarray, res: float, radius: float
) -> None:
    # The fast path must agree bit for bit with the field it replaces, boundary radii included.
    expected = clearance_field_m(blocked, res) < radius if blocked.any() else blocked
    np.testing.assert_array_equal(inflate(blocked, res, radius), expected)


def test_inflation_beyond_the_dilation_limit_keeps_the_radius_from_every_square() -> None:
    blocked = np.zeros((40, 30), dtype=bool)
    blocked[5, 7] = blocked[30, 20] = blocked[31, 20] = True
    radius_m = (INFLATE_DILATION_MAX_CELLS + 1.5) * 0.5
    grown = inflate(blocked, 0.5, radius_m)
    brute = _brute_clearance_m(blocked, 0.5)
    np.testing.assert_array_equal(grown, brute < radius_m)


@given(
    blocked=blocked_masks(max_side=10),
    res=RESOLUTIONS_M,
    cap=st.sampled_from([0.0, 0.5, 1.0, 2.0, math.sqrt(5.0), 3.0, 7.5, 40.0]),
)
def test_capped_clearance_field_is_the_exact_field_clipped_at_the_cap(
    blocked: np.ndarray, res: float, cap: float
) -> None:
    exact = _brute_clearance_m(blocked, res)
    np.testing.assert_allclose(clearance_field_m(blocked, res, max_m=cap), np.minimum(exact, cap))


@given(blocked=blocked_masks(max_side=10), res=RESOLUTIONS_M, radius=RADII_M)
def test_inflate_with_clearance_gives_inflate_and_a_field_capped_at_the_radius(
    blocked: np.ndarray, res: float, radius: float
) -> None:
    grown, field = inflate_with_clearance(blocked, res, radius, clearance_max_m=radius)
    np.testing.assert_array_equal(grown, inflate(blocked, res, radius))
    np.testing.assert_array_equal(field, clearance_field_m(blocked, res, max_m=radius))
    _, full = inflate_with_clearance(blocked, res, radius)
    np.testing.assert_allclose(full, _brute_clearance_m(blocked, res))


def test_clearance_field_rejects_a_negative_cap() -> None:
    with pytest.raises(ValueError, match="max_m"):
        clearance_field_m(np.ones((2, 2), dtype=bool), 1.0, max_m=-1.0)


def test_inflate_with_zero_radius_changes_nothing() -> None:
    blocked = np.zeros((5, 5), dtype=bool)
    blocked[2, 2] = True
    np.testing.assert_array_equal(inflate(blocked, 1.0, 0.0), blocked)


def test_inflate_keeps_a_cell_exactly_radius_away_free() -> None:
    blocked = np.zeros((7, 1), dtype=bool)
    blocked[0, 0] = True
    # Cell 2's square starts 1 m from cell 0's square: exactly the radius, so it stays free.
    np.testing.assert_array_equal(inflate(blocked, 1.0, 1.0)[:, 0], [1, 1, 0, 0, 0, 0, 0])
    np.testing.assert_array_equal(inflate(blocked, 1.0, 1.01)[:, 0], [1, 1, 1, 0, 0, 0, 0])


def test_clearance_field_without_obstacles_is_infinite() -> None:
    assert np.all(np.isinf(clearance_field_m(np.zeros((3, 4), dtype=bool), 1.0)))


@given(grid=GRIDS, data=st.data())
def test_segment_cells_are_exactly_the_squares_the_segment_touches(
    grid: GridSpec, data: st.DataObject
) -> None:
    x0, y0, x1, y1 = grid.bounds_m
    lo, hi = min(x0, y0) - 1.0, max(x1, y1) + 1.0
    a = data.draw(quarter_points(lo, hi))
    b = data.draw(quarter_points(lo, hi))
    cells = segment_cells(grid, np.array(a), np.array(b))
    expected = _brute_touched(grid, a, b)
    assert {tuple(c) for c in cells.tolist()} == set(expected)
    assert len(cells) == len(expected)
    # In order: the parameter at which each cell is first touched never goes backwards.
    first_touch = [expected[tuple(c)] for c in cells.tolist()]
    assert first_touch == sorted(first_touch)


def test_segment_through_a_corner_touches_all_four_cells_around_it() -> None:
    grid = GridSpec((4, 4), 1.0)
    cells = segment_cells(grid, np.array([0.5, 0.5]), np.array([1.5, 1.5]))
    assert {tuple(c) for c in cells.tolist()} == {(0, 0), (0, 1), (1, 0), (1, 1)}
    assert tuple(cells[0]) == (0, 0) and tuple(cells[-1]) == (1, 1)


def test_segment_along_a_grid_line_touches_both_sides() -> None:
    grid = GridSpec((4, 4), 1.0)
    cells = segment_cells(grid, np.array([2.0, 0.5]), np.array([2.0, 1.5]))
    assert {tuple(c) for c in cells.tolist()} == {(1, 0), (2, 0), (1, 1), (2, 1)}


def test_squeezing_diagonally_between_two_blocked_cells_is_blocked() -> None:
    grid = GridSpec((2, 2), 1.0)
    blocked = np.array([[False, True], [True, False]])
    assert not line_of_sight(blocked, grid, np.array([0.5, 0.5]), np.array([1.5, 1.5]))


def test_a_segment_leaving_the_map_is_not_free() -> None:
    grid = GridSpec((4, 4), 1.0)
    blocked = np.zeros((4, 4), dtype=bool)
    assert line_of_sight(blocked, grid, np.array([0.0, 0.0]), np.array([4.0, 4.0]))
    assert not line_of_sight(blocked, grid, np.array([0.5, 0.5]), np.array([4.5, 1.0]))
    assert not line_of_sight(blocked, grid, np.array([np.nan, 0.5]), np.array([1.0, 1.0]))


@given(grid=GRIDS, data=st.data())
def test_segments_free_matches_brute_force_and_line_of_sight(
    grid: GridSpec, data: st.DataObject
) -> None:
    blocked = data.draw(
        st.lists(
            st.booleans(),
            min_size=grid.shape[0] * grid.shape[1],
            max_size=grid.shape[0] * grid.shape[1],
        )
    )
    mask = np.array(blocked, dtype=bool).reshape(grid.shape)
    x0, y0, x1, y1 = grid.bounds_m
    n = data.draw(st.integers(1, 6))
    pts_a = [data.draw(quarter_points(min(x0, y0) - 0.5, max(x1, y1) + 0.5)) for _ in range(n)]
    pts_b = [data.draw(quarter_points(min(x0, y0) - 0.5, max(x1, y1) + 0.5)) for _ in range(n)]
    got = segments_free(mask, grid, np.array(pts_a), np.array(pts_b))
    for i, (a, b) in enumerate(zip(pts_a, pts_b, strict=True)):
        inside = bool(grid.contains(np.array(a))) and bool(grid.contains(np.array(b)))
        touched = _brute_touched(grid, a, b)
        expected = inside and not any(mask[c] for c in touched)
        assert bool(got[i]) == expected
        assert line_of_sight(mask, grid, np.array(a), np.array(b)) == expected


def test_segments_free_handles_many_long_segments_in_batches() -> None:
    grid = GridSpec((300, 300), 1.0)
    blocked = np.zeros(grid.shape, dtype=bool)
    blocked[150, :] = True
    rng = np.random.default_rng(7)
    a = rng.uniform(0, 149, size=(12000, 2))
    b = rng.uniform(0, 300, size=(12000, 2))
    got = segments_free(blocked, grid, a, b)
    # The wall at x in [150, 151] is crossed exactly when the far end reaches x >= 150.
    np.testing.assert_array_equal(got, b[:, 0] < 150.0)


def test_segments_free_of_no_segments_is_empty() -> None:
    grid = GridSpec((3, 3), 1.0)
    out = segments_free(np.zeros((3, 3), bool), grid, np.zeros((0, 2)), np.zeros((0, 2)))
    assert out.shape == (0,)


def test_segments_free_rejects_a_mask_of_the_wrong_shape() -> None:
    with pytest.raises(ValueError, match="does not match grid"):
        segments_free(
            np.zeros((2, 3), bool), GridSpec((3, 3), 1.0), np.zeros((1, 2)), np.ones((1, 2))
        )


def _map(heights: np.ndarray, has_heights: bool = True) -> ObstacleMap:
    return ObstacleMap(
        grid=GridSpec(heights.shape, 1.0), heightmap_m=heights, has_heights=has_heights
    )


def test_band_projection_overflies_low_obstacles_and_blocks_tall_ones() -> None:
    m = _map(np.array([[0.0, 10.0, 29.0, 31.0, 80.0]]))
    band = footprint(m, "band", band_top_m=35.0, vertical_clearance_m=5.0)
    np.testing.assert_array_equal(band[0], [False, False, False, True, True])
    np.testing.assert_array_equal(footprint(m, "all")[0], [False, True, True, True, True])


def test_band_projection_of_a_2d_map_blocks_every_occupied_cell() -> None:
    m = _map(np.array([[0.0, np.inf, np.inf]]), has_heights=False)
    np.testing.assert_array_equal(footprint(m, "band", band_top_m=500.0)[0], [False, True, True])


def test_unknown_cells_block_unless_declared_free() -> None:
    from scoutgcs.maps.grid import occupancy_map

    occ3 = np.zeros((3, 1, 4))
    occ3[0, 0, 1] = 1.0  # solid to 2 m
    occ3[0, 0, 3] = 0.5  # unknown at the top: 4 m if it counts
    occ3[1, 0, 2] = 0.4  # only unknown
    m3 = occupancy_map(occ3, 1.0)
    np.testing.assert_array_equal(footprint(m3, "all")[:, 0], [True, True, False])
    np.testing.assert_array_equal(
        footprint(m3, "all", unknown_is_free=True)[:, 0], [True, False, False]
    )
    # Column 0 is 4 m tall with its unknown top (4 + 3 > 6.5), 2 m without it (2 + 3 < 6.5).
    np.testing.assert_array_equal(
        footprint(m3, "band", band_top_m=6.5, vertical_clearance_m=3.0)[:, 0], [True, False, False]
    )
    np.testing.assert_array_equal(
        footprint(m3, "band", 6.5, 3.0, unknown_is_free=True)[:, 0], [False, False, False]
    )
    m2 = occupancy_map(np.array([[0.9, 0.5, 0.0]]), 1.0)
    np.testing.assert_array_equal(footprint(m2, unknown_is_free=True)[0], [True, False, False])


def test_unknown_projection_is_a_config_error() -> None:
    with pytest.raises(ConfigError, match="projection 'prism'"):
        footprint(_map(np.zeros((2, 2))), "prism")


def test_clearance_lookup_reads_the_cell_under_each_point_and_zero_outside() -> None:
    grid = GridSpec((4, 1), 2.0, origin_m=(10.0, 0.0))
    blocked = np.array([[True], [False], [False], [False]])
    field = clearance_field_m(blocked, grid.resolution_m)
    pts = np.array([[[15.0, 1.0], [17.9, 1.9]], [[9.0, 1.0], [18.0, 2.0]]])
    got = clearance_at_m(field, grid, pts)
    assert got.shape == (2, 2)
    np.testing.assert_allclose(got, [[2.0, 4.0], [0.0, 4.0]])
