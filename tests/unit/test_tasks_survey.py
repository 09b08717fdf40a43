"""Survey planning: camera geometry, lanes around tall obstacles, cells, coverage, the flight."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Point, Polygon, box

from scoutgcs.config import PlannerSettings, VehicleLimits
from scoutgcs.errors import ConfigError, InputError
from scoutgcs.maps.base import ObstacleMap
from scoutgcs.planning.geometry import segments_free
from scoutgcs.tasks.camera import Camera, lane_spacing_m, trigger_distance_m
from scoutgcs.tasks.coverage import coverage_report, swaths
from scoutgcs.tasks.lanes import axes, fewest_turns_layout, lane_region, lay_lanes
from scoutgcs.tasks.survey import SurveyRequest, fly_survey, lay_survey
from scoutgcs.trajectory import GridSpec


def _map(side: int, towers: list[tuple[int, int, int, int]], height_m: float = 80.0) -> ObstacleMap:
    hm = np.zeros((side, side))
    for x0, y0, x1, y1 in towers:
        hm[x0:x1, y0:y1] = height_m
    return ObstacleMap(GridSpec((side, side), 1.0), hm)


def test_footprint_spacing_and_trigger_follow_the_field_of_view() -> None:
    cam = Camera(90.0, 60.0)
    across, along = cam.footprint_m(10.0)
    assert across == pytest.approx(20.0)
    assert along == pytest.approx(20.0 * math.tan(math.radians(30.0)))
    assert lane_spacing_m(cam, 10.0, 0.75) == pytest.approx(5.0)
    assert trigger_distance_m(cam, 10.0, 0.5) == pytest.approx(along / 2)


def test_named_camera_fov_comes_from_sensor_and_focal_length() -> None:
    cam = Camera.named("phantom4pro")
    assert cam.hfov_deg == pytest.approx(math.degrees(2 * math.atan(13.2 / 17.6)))
    with pytest.raises(ConfigError, match="not one of"):
        Camera.named("no-such-camera")


@pytest.mark.parametrize("overlap", [1.0, -0.1, math.nan])
def test_overlap_outside_zero_to_one_is_refused_by_name(overlap: float) -> None:
    with pytest.raises(ConfigError, match="side overlap"):
        lane_spacing_m(Camera(), 35.0, overlap)


def test_area_outside_the_map_is_refused_naming_both() -> None:
    with pytest.raises(InputError, match="does not overlap the map"):
        lane_region(box(500, 500, 600, 600), GridSpec((100, 100), 1.0), 3.0)


def test_lanes_on_an_empty_map_are_straight_rows_at_the_spacing() -> None:
    m = _map(100, [])
    region = lane_region(box(10, 10, 90, 90), m.grid, 3.0)
    layout = lay_lanes(region, np.zeros(m.grid.shape, bool), m.grid, 8.0, 0.0)
    ys = sorted(lane.a_m[1] for lane in layout.lanes)
    assert len(layout.lanes) == 10 and len(layout.cells) == 1
    assert np.allclose(np.diff(ys), 8.0)
    assert all(
        lane.a_m[0] == pytest.approx(10) and lane.b_m[0] == pytest.approx(90)
        for lane in layout.lanes
    )


def test_a_tower_splits_the_lanes_into_cells_around_it() -> None:
    m = _map(100, [(40, 40, 60, 60)])
    blocked = m.heightmap_m > 0
    region = lane_region(box(0, 0, 100, 100), m.grid, 3.0)
    layout = lay_lanes(region, blocked, m.grid, 10.0, 0.0)
    # Below, left, right and above the tower: four cells (the boustrophedon split and merge).
    assert len(layout.cells) == 4
    a = np.array([lane.a_m for lane in layout.lanes])
    b = np.array([lane.b_m for lane in layout.lanes])
    assert segments_free(blocked, m.grid, a, b).all()


@st.composite
def _maps_and_areas(draw: st.DrawFn) -> tuple[ObstacleMap, Polygon, float, float]:
    side = 60
    towers = []
    for _ in range(draw(st.integers(0, 4))):
        x, y = draw(st.integers(0, side - 5)), draw(st.integers(0, side - 5))
        w, h = draw(st.integers(2, 15)), draw(st.integers(2, 15))
        towers.append((x, y, x + w, y + h))
    pts = draw(
        st.lists(
            st.tuples(st.floats(0, side), st.floats(0, side)), min_size=3, max_size=6, unique=True
        )
    )
    area = Polygon(pts).convex_hull
    if not isinstance(area, Polygon) or area.area < 50:
        area = box(5, 5, 55, 55)
    return _map(side, towers), area, draw(st.floats(3.0, 12.0)), draw(st.floats(0, 180))


@settings(max_examples=40, deadline=None)
@given(_maps_and_areas())
def test_every_lane_is_free_inside_the_area_and_cells_chain_overlapping_rows(
    case: tuple[ObstacleMap, Polygon, float, float],
) -> None:
    m, area, spacing_m, angle_deg = case
    blocked = m.heightmap_m > 0
    try:
        region = lane_region(area, m.grid, 1.0)
    except InputError:
        return
    layout = lay_lanes(region, blocked, m.grid, spacing_m, angle_deg)
    along, across = axes(layout.angle_deg)
    if layout.lanes:
        a = np.array([lane.a_m for lane in layout.lanes])
        b = np.array([lane.b_m for lane in layout.lanes])
        assert segments_free(blocked, m.grid, a, b).all()
    grown = region.buffer(1e-6)
    offsets = {}
    for lane in layout.lanes:
        assert grown.contains(Point(lane.a_m)) and grown.contains(Point(lane.b_m))
        assert np.dot(lane.a_m, along) <= np.dot(lane.b_m, along) + 1e-9
        offsets.setdefault(lane.row, set()).add(round(float(np.dot(lane.a_m, across)), 6))
    rows = sorted(offsets)
    assert all(len(v) == 1 for v in offsets.values())
    for r0, r1 in itertools.pairwise(rows):
        gap = next(iter(offsets[r1])) - next(iter(offsets[r0]))
        assert gap == pytest.approx((r1 - r0) * spacing_m, abs=1e-5)
    for cell in layout.cells:
        lanes = [layout.lanes[i] for i in cell]
        assert [lane.row for lane in lanes] == list(range(lanes[0].row, lanes[0].row + len(lanes)))
        for p, q in itertools.pairwise(lanes):
            assert np.dot(p.a_m, along) <= np.dot(q.b_m, along) + 1e-9
            assert np.dot(q.a_m, along) <= np.dot(p.b_m, along) + 1e-9


def test_auto_angle_lays_lanes_along_a_long_thin_area() -> None:
    m = _map(200, [])
    region = lane_region(box(10, 90, 190, 110), m.grid, 3.0)
    layout = fewest_turns_layout(region, np.zeros(m.grid.shape, bool), m.grid, 8.0, 12)
    assert layout.angle_deg == pytest.approx(0.0) and len(layout.lanes) == 3


def test_coverage_counts_tall_obstacles_as_not_flyable_and_the_rest_as_seen() -> None:
    m = _map(100, [(40, 40, 60, 60)])
    raw = m.heightmap_m > 0
    region = lane_region(box(0, 0, 100, 100), m.grid, 3.0)
    layout = lay_lanes(region, raw, m.grid, 10.0, 0.0)
    report = coverage_report(
        box(0, 0, 100, 100), m.grid, raw, swaths(layout.lanes, 0.0, (20.0, 15.0)), 3.0
    )
    assert report.area_m2 == pytest.approx(10_000)
    assert report.flyable_m2 == pytest.approx(10_000 - 400)
    assert report.uncovered_m2["obstacles too tall to overfly"] == pytest.approx(400)
    assert report.fraction >= 0.99


def test_coverage_names_what_lanes_too_far_apart_leave_out() -> None:
    m = _map(100, [])
    raw = np.zeros(m.grid.shape, bool)
    region = lane_region(box(0, 0, 100, 100), m.grid, 3.0)
    layout = lay_lanes(region, raw, m.grid, 30.0, 0.0)
    report = coverage_report(
        box(0, 0, 100, 100), m.grid, raw, swaths(layout.lanes, 0.0, (10.0, 10.0)), 3.0
    )
    assert report.fraction == pytest.approx(report.covered_m2 / 10_000) and report.fraction < 0.5
    assert sum(report.uncovered_m2.values()) == pytest.approx(10_000 - report.covered_m2)


def test_survey_flight_is_verified_and_flies_every_lane_with_camera_legs_on_lanes() -> None:
    m = _map(120, [(50, 50, 70, 70)])
    request = SurveyRequest(box(10, 10, 110, 110), (5.0, 5.0), Camera(70.0, 55.0), 0.7, 0.6, 0.0)
    vehicle, planner = VehicleLimits(), PlannerSettings()
    survey = lay_survey(m, request, vehicle=vehicle, settings=planner)
    flight = fly_survey(m, survey, range(len(survey.order)), vehicle=vehicle, settings=planner)
    route = flight.route
    assert route.report.ok
    pts = route.path3d.points_m
    assert pts[0, :2].tolist() == [5.0, 5.0] and pts[-1, :2].tolist() == [5.0, 5.0]
    assert route.work_length_m == pytest.approx(survey.layout.length_m, rel=1e-9)
    work = np.asarray(route.work_leg)
    # Camera legs are exactly the lanes: each starts at some lane's entry.
    entries = {tuple(np.round(survey.lane_ends(k)[0], 6)) for k in range(len(survey.order))}
    starts = [
        tuple(np.round(pts[j, :2], 6)) for j in np.flatnonzero(work & ~np.r_[False, work[:-1]])
    ]
    assert set(starts) <= entries and len(starts) == len(survey.order)
    assert survey.coverage().fraction >= 0.99


def test_hover_capture_stops_along_lanes_at_the_trigger_distance() -> None:
    m = _map(80, [])
    request = SurveyRequest(box(10, 10, 70, 40), (5.0, 5.0), lane_angle_deg=0.0, capture="hover")
    vehicle, planner = VehicleLimits(), PlannerSettings()
    survey = lay_survey(m, request, vehicle=vehicle, settings=planner)
    flight = fly_survey(m, survey, range(len(survey.order)), vehicle=vehicle, settings=planner)
    pts = np.asarray(flight.capture_points_m)
    per_lane = math.ceil(60.0 / survey.trigger_distance_m - 1e-9) + 1
    assert len(pts) == per_lane * len(survey.order)
    gaps = np.linalg.norm(np.diff(pts[:per_lane], axis=0), axis=1)
    assert np.all(gaps <= survey.trigger_distance_m + 1e-9)


def test_a_bad_capture_mode_is_refused() -> None:
    with pytest.raises(ConfigError, match="capture"):
        SurveyRequest(box(0, 0, 10, 10), (0.0, 0.0), capture="video")


def test_lanes_at_180_degrees_are_the_lanes_at_0() -> None:
    m = _map(60, [(20, 20, 30, 30)])
    blocked = m.heightmap_m > 0
    region = lane_region(box(5, 5, 55, 55), m.grid, 1.0)
    zero = lay_lanes(region, blocked, m.grid, 6.0, 0.0)
    half_turn = lay_lanes(region, blocked, m.grid, 6.0, 180.0)
    assert half_turn.angle_deg == 0.0
    assert np.allclose(
        [(*lane.a_m, *lane.b_m) for lane in half_turn.lanes],
        [(*lane.a_m, *lane.b_m) for lane in zero.lanes],
    )


def test_survey_over_rising_ground_holds_the_height_above_the_ground() -> None:
    side = 120
    ramp = np.repeat(np.linspace(0.0, 20.0, side)[:, None], side, axis=1)  # rises to the east
    m = ObstacleMap(GridSpec((side, side), 1.0), np.zeros((side, side)), ground_m=ramp)
    assert m.has_terrain
    request = SurveyRequest(box(10, 10, 110, 110), (5.0, 5.0), lane_angle_deg=90.0)
    vehicle, planner = VehicleLimits(), PlannerSettings()
    survey = lay_survey(m, request, vehicle=vehicle, settings=planner)
    flight = fly_survey(m, survey, range(len(survey.order)), vehicle=vehicle, settings=planner)
    pts = flight.route.path3d.points_m
    above_m = pts[:, 2] - m.ground_at_m(pts[:, :2])
    assert flight.route.report.ok
    assert above_m[0] == pytest.approx(35.0) and above_m[-1] == pytest.approx(35.0)
    # North-south lanes lie on level ground: flown at the scouting height above it.
    work = np.asarray(flight.route.work_leg)
    lane_starts = np.flatnonzero(work)
    assert np.allclose(above_m[lane_starts], 35.0, atol=1.0)


def test_ground_enclosed_by_towers_is_left_out_and_named_instead_of_failing_the_flight() -> None:
    from scoutgcs.tasks.coverage import ENCLOSED

    m = _map(120, [(40, 40, 90, 90)])
    hm = np.array(m.heightmap_m)
    hm[50:80, 50:80] = 0.0  # a 30 m courtyard inside a ring of towers
    m = ObstacleMap(m.grid, hm)
    request = SurveyRequest(box(10, 10, 110, 110), (5.0, 5.0))
    vehicle, planner = VehicleLimits(), PlannerSettings()
    survey = lay_survey(m, request, vehicle=vehicle, settings=planner)
    yard = box(50, 50, 80, 80)
    assert not any(yard.intersects(Point(lane.a_m)) for lane in survey.layout.lanes)
    flight = fly_survey(m, survey, range(len(survey.order)), vehicle=vehicle, settings=planner)
    report = survey.coverage_of([flight])
    assert report.uncovered_m2[ENCLOSED] == pytest.approx(yard.area, rel=0.05)
    assert report.flyable_m2 == pytest.approx(100 * 100 - 50 * 50 + 30 * 30 - yard.area, rel=0.01)
    assert report.fraction >= 0.99


def test_lanes_skip_holes_and_cover_every_polygon_of_the_area() -> None:
    from shapely.geometry import MultiPolygon

    m = _map(200, [])
    holed = Polygon(
        [(10, 10), (90, 10), (90, 190), (10, 190)], [[(30, 60), (70, 60), (70, 140), (30, 140)]]
    )
    area = MultiPolygon([holed, box(120, 10, 190, 190)])
    region = lane_region(area, m.grid, 3.0)
    layout = lay_lanes(region, np.zeros(m.grid.shape, bool), m.grid, 8.0, 90.0)
    hole = box(30, 60, 70, 140).buffer(-1e-6)
    assert not any(LineString([ln.a_m, ln.b_m]).intersects(hole) for ln in layout.lanes)
    xs = [ln.a_m[0] for ln in layout.lanes]
    assert min(xs) < 20 and max(xs) > 180 and any(125 < x < 185 for x in xs)


def test_surface_rows_close_up_over_a_roof_to_keep_the_side_overlap_there() -> None:
    from scoutgcs.tasks.lanes import surface_row_offsets

    grid = GridSpec((100, 100), 1.0)
    top = np.zeros(grid.shape)
    top[:, 40:60] = 20.0  # a roof across the whole map, 20 m rows north-south
    cam = Camera(90.0, 90.0)

    def spacing(t: float) -> float:
        return lane_spacing_m(cam, 35.0 - t, 0.5)

    rows = surface_row_offsets(box(0, 0, 100, 100), top, grid, 0.0, spacing)
    gaps = np.diff(rows)
    # Ground: 70 m footprint, 35 m apart; over the roof 15 m above it: 30 m, 15 m apart.
    assert gaps.max() == pytest.approx(35.0) and gaps.min() == pytest.approx(15.0)
    for a, b in itertools.pairwise(rows):
        strip = top[:, max(0, int(a) - 1) : min(100, int(b) + 2)]
        assert b - a <= spacing(float(strip.max())) + 1e-9
    assert rows[0] > 0 and rows[-1] < 100 and rows[-1] + gaps[-1] / 2 >= 100


def test_survey_picture_shows_what_the_pictures_see_not_the_lane_swaths(tmp_path) -> None:
    from shapely import contains_xy

    from scoutgcs.app.job_options import JobOptions
    from scoutgcs.app.render_tasks import render_task
    from scoutgcs.app.survey_job import plan_survey_job, survey_picture

    hm = np.zeros((120, 120))
    hm[30:90, 30:90] = 25.0  # a roof 10 m below the scouting height, nearer the camera
    m = ObstacleMap(GridSpec((120, 120), 1.0), hm)
    request = SurveyRequest(box(10, 10, 110, 110), (5.0, 5.0), Camera(70.0, 55.0), 0.7, 0.6, 0.0)
    job = plan_survey_job(m, request, JobOptions(VehicleLimits(), PlannerSettings()))
    pic = survey_picture(job)
    assert pic.seen is not None
    missed = (hm > 0) & ~pic.seen
    # The picture leaves out exactly the roof the report names as missed ...
    (roof_missed_m2,) = [v for k, v in job.coverage.uncovered_m2.items() if "roofs" in k]
    assert missed.sum() * m.grid.resolution_m**2 == pytest.approx(roof_missed_m2)
    assert roof_missed_m2 > 0
    # ... which the lane swaths (the ground each lane sees) would have drawn as seen.
    lay = job.survey.layout
    ix, iy = np.nonzero(missed)
    strips = swaths(lay.lanes, lay.angle_deg, job.survey.footprint_m)
    assert contains_xy(strips, ix + 0.5, iy + 0.5).all()
    out = tmp_path / "survey.png"
    render_task(pic, out)
    assert out.stat().st_size > 0
