"""The autopilot's camera-trigger rule: a picture at lane entry, every trigger distance, at exit."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from scoutgcs.tasks.camera import Camera
from scoutgcs.tasks.coverage import footprints_mask, overlap_report
from scoutgcs.tasks.photos import (
    Photos,
    SurfaceModel,
    distance_trigger_photos,
    hover_photos,
    work_runs,
)
from scoutgcs.trajectory import GridSpec

GRID = GridSpec((400, 400), 1.0)
FLAT = SurfaceModel(GRID, np.zeros(GRID.shape), np.zeros(GRID.shape))


def test_work_runs_are_the_maximal_runs_of_work_legs() -> None:
    assert work_runs([False, True, True, False, True]) == [(1, 3), (4, 5)]
    assert work_runs([False, False]) == []


@settings(max_examples=60, deadline=None)
@given(
    st.floats(5.0, 300.0),
    st.floats(0.5, 40.0),
    st.floats(0.0, 2 * math.pi),
    st.integers(0, 3),
)
def test_a_lane_is_photographed_at_entry_every_trigger_distance_and_at_exit(
    length_m: float, trigger_m: float, heading_rad: float, breaks: int
) -> None:
    start = np.array([200.0, 200.0, 35.0])
    direction = np.array([math.cos(heading_rad), math.sin(heading_rad), 0.0])
    # A straight lane, possibly split by altitude breakpoints (collinear vertices).
    t = np.linspace(0.0, 1.0, breaks + 2)
    lane = start + (t * length_m)[:, None] * direction
    path = np.vstack([start - 20 * direction, lane, lane[-1] + 20 * direction])
    work = [False, *([True] * (len(lane) - 1)), False]
    photos = distance_trigger_photos(path, work, [trigger_m], FLAT)
    along = (photos.xyz_m - start) @ direction
    assert along[0] == pytest.approx(0.0, abs=1e-9)
    assert along[-1] == pytest.approx(length_m, abs=1e-6)
    inner = along[1:-1]
    assert np.allclose(inner, trigger_m * np.arange(1, len(inner) + 1), atol=1e-6)
    # Every trigger distance that fits is photographed (one landing on the exit may go either way
    # by rounding: the exit picture is taken there in any case).
    fits = length_m / trigger_m
    assert math.floor(fits - 1e-6) <= len(inner) <= math.floor(fits + 1e-6)
    assert np.allclose(photos.height_above_m, 35.0)
    assert np.allclose(photos.along @ direction[:2], 1.0)


def test_each_lane_uses_its_own_trigger_distance_and_transits_take_no_pictures() -> None:
    path = np.array([[0, 0, 35], [10, 0, 35], [50, 0, 35], [50, 20, 35], [10, 20, 35], [0, 0, 35]])
    work = [False, True, False, True, False]
    photos = distance_trigger_photos(path.astype(float), work, [10.0, 20.0], FLAT)
    xs = [tuple(np.round(p[:2], 6)) for p in photos.xyz_m]
    # At 50 the distance trigger and the stop item both fire (ArduPilot takes both pictures).
    first = [(10, 0), (20, 0), (30, 0), (40, 0), (50, 0), (50, 0)]
    assert xs == [*first, (50, 20), (30, 20), (10, 20), (10, 20)]
    assert photos.run.tolist() == [0] * 6 + [1] * 4
    with pytest.raises(ValueError, match="2 lanes"):
        distance_trigger_photos(path.astype(float), work, [10.0], FLAT)


def test_a_picture_over_a_roof_is_nearer_its_surface_and_sees_less_of_it() -> None:
    top = np.zeros(GRID.shape)
    top[100:200, :] = 20.0
    surface = SurfaceModel(GRID, np.zeros(GRID.shape), top)
    path = np.array([[50.0, 50.0, 35.0], [150.0, 50.0, 35.0], [250.0, 50.0, 35.0]])
    photos = hover_photos(path, [0, 1, 2], surface)
    assert photos.height_above_m.tolist() == [35.0, 15.0, 35.0]
    assert photos.surface_top_m.tolist() == [0.0, 20.0, 0.0]
    cam = Camera(90.0, 90.0)
    seen = footprints_mask(GRID, photos, cam, surface)
    # 15 m above the roof at 90 degrees: 30 m of roof seen across; the ground pictures see 70 m.
    assert seen[:, 50].sum() == 70 + 30 + 70
    assert seen[150, :].sum() == 30


def test_overlap_is_worst_per_surface_and_negative_when_pictures_leave_gaps() -> None:
    xyz = np.array([[0, 0, 35], [10, 0, 35], [20, 0, 35], [30, 0, 35]], dtype=float)
    photos = Photos(
        xyz,
        np.tile([1.0, 0.0], (4, 1)),
        np.zeros(4, dtype=np.int64),
        np.array([35.0, 35.0, 10.0, 10.0]),
        np.array([0.0, 0.0, 25.0, 25.0]),
    )
    cam = Camera(90.0, 90.0)  # footprint = 2 x height each way
    report = overlap_report(
        photos, cam, np.full(4, 35.0), asked_side=0.5, asked_front=0.7, kept_at="ground"
    )
    assert report.ground is not None and report.roofs is not None
    assert report.ground.side == pytest.approx(0.5)
    assert report.ground.front == pytest.approx(1 - 10 / 70)
    assert report.roofs.side == pytest.approx(1 - 35 / 20)
    assert report.roofs.front == pytest.approx(1 - 10 / 20)
    assert report.roofs.highest_top_m == 25.0


@settings(max_examples=40, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.floats(0.0, 60.0), st.floats(0.0, 60.0), st.floats(8.0, 40.0), st.floats(0, 6.3)
        ),
        min_size=1,
        max_size=6,
    ),
    st.integers(0, 3),
)
def test_the_footprint_mask_is_every_cell_some_picture_sees_from_above_its_surface(
    shots: list[tuple[float, float, float, float]], roof_seed: int
) -> None:
    grid = GridSpec((60, 60), 1.0)
    top = np.zeros(grid.shape)
    top[10 * roof_seed : 10 * roof_seed + 15, 20:35] = 6.0
    surface = SurfaceModel(grid, np.zeros(grid.shape), top)
    xyz = np.array([(x, y, z) for x, y, z, _ in shots])
    along = np.array([(math.cos(a), math.sin(a)) for *_, a in shots])
    photos = surface.photos(xyz, along, [0] * len(shots))
    cam = Camera(70.0, 55.0)
    mask = footprints_mask(grid, photos, cam, surface)
    ta, tc = math.tan(math.radians(27.5)), math.tan(math.radians(35.0))
    # Reference: every cell centre of the map against every picture, no windows.
    cx, cy = np.meshgrid(np.arange(60) + 0.5, np.arange(60) + 0.5, indexing="ij")
    surely, maybe = np.zeros(grid.shape, dtype=bool), np.zeros(grid.shape, dtype=bool)
    eps_m = 1e-9  # cells exactly on a footprint edge may go either way by rounding
    for p, t in zip(xyz, along, strict=True):
        h = p[2] - top
        u = np.abs((cx - p[0]) * t[0] + (cy - p[1]) * t[1])
        v = np.abs(-(cx - p[0]) * t[1] + (cy - p[1]) * t[0])
        surely |= (u <= h * ta - eps_m) & (v <= h * tc - eps_m)
        maybe |= (u <= h * ta + eps_m) & (v <= h * tc + eps_m)
    assert np.all(mask[surely]) and not np.any(mask[~maybe])
