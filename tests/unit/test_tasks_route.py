"""Joining stops: transits planned in a tight window are as short as on the whole map."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from scoutgcs.app.pipeline import make_planner, planning_problem
from scoutgcs.config import PlannerSettings, VehicleLimits
from scoutgcs.maps.base import ObstacleMap
from scoutgcs.planning.geometry import segments_free
from scoutgcs.tasks.route import _transit, ellipse_box, join_stops
from scoutgcs.trajectory import GridSpec, polyline_length_m

VEHICLE = VehicleLimits()
SETTINGS = PlannerSettings()


@given(
    st.tuples(st.floats(-50, 50), st.floats(-50, 50)),
    st.tuples(st.floats(-50, 50), st.floats(-50, 50)),
    st.floats(1.0, 3.0),
)
def test_ellipse_box_holds_the_ellipse_and_touches_it(
    a: tuple[float, float], b: tuple[float, float], stretch: float
) -> None:
    ab = math.dist(a, b)
    length = max(ab * stretch, 1e-3)
    lo, hi = ellipse_box(np.array(a), np.array(b), length)
    # Points on the ellipse: centre + semi-axes along and across the focal line.
    centre = (np.array(a) + np.array(b)) / 2
    u = (np.array(b) - np.array(a)) / ab if ab > 0 else np.array([1.0, 0.0])
    v = np.array([-u[1], u[0]])
    major, minor = length / 2, math.sqrt(max((length / 2) ** 2 - (ab / 2) ** 2, 0.0))
    t = np.linspace(0, 2 * math.pi, 721)
    ring = centre + np.outer(major * np.cos(t), u) + np.outer(minor * np.sin(t), v)
    assert np.all(ring >= lo - 1e-9) and np.all(ring <= hi + 1e-9)
    # ... and no looser than the sampled ring by more than the sampling gap.
    gap = 2 * math.pi / 720 * major
    assert np.all(ring.min(axis=0) <= lo + gap + 1e-6)
    assert np.all(ring.max(axis=0) >= hi - gap - 1e-6)


def _city(rng: np.random.Generator, side: int) -> ObstacleMap:
    hm = np.zeros((side, side))
    for _ in range(rng.integers(3, 12)):
        x0, y0 = rng.integers(0, side - 4, size=2)
        w, h = rng.integers(2, side // 3, size=2)
        hm[x0 : x0 + w, y0 : y0 + h] = 80.0
    if rng.random() < 0.5:  # a long wall with one gap far from the ends: a detour outside any box
        x = int(rng.integers(side // 3, 2 * side // 3))
        hm[x : x + 2, :] = 80.0
        gap = int(rng.integers(2, side - 6))
        hm[x : x + 2, gap : gap + 4] = 0.0
    return ObstacleMap(GridSpec((side, side), 1.0), hm)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_a_transit_is_as_short_as_the_exact_planner_makes_it_on_the_whole_map(seed: int) -> None:
    rng = np.random.default_rng(seed)
    m = _city(rng, int(rng.integers(60, 160)))
    whole = planning_problem(m, (0.0, 0.0), (0.0, 0.0), VEHICLE, SETTINGS)
    free = np.argwhere(~whole.blocked)
    a, b = m.grid.cell2metres(free[rng.choice(len(free), 2, replace=False)])
    planner = make_planner("default")
    reference = planner.plan(planning_problem(m, tuple(a), tuple(b), VEHICLE, SETTINGS))
    if not reference.status:
        with pytest.raises(Exception, match="no transit"):
            _transit(planner, whole, a, b, "a", "b")
        return
    assert reference.path is not None
    leg = _transit(planner, whole, a, b, "a", "b")
    path = np.vstack([a, leg])
    assert np.all(segments_free(whole.blocked, m.grid, path[:-1], path[1:]))
    if reference.stats.get("exact") == 1.0:
        assert polyline_length_m(path) == pytest.approx(reference.path.length_m, abs=1e-6)


def test_a_longer_way_inside_the_tight_window_is_not_taken_for_the_shortest() -> None:
    """A serpentine through a block joins the ends inside the tight window (171 m), but going
    round the block, outside that window, is shorter (143 m): the ellipse of the first answer does
    not fit, so the transit is planned again in a window that holds it."""
    hm = np.zeros((200, 200))
    hm[70:130, 60:140] = 80.0
    rows = [(82, 87), (92, 97), (102, 107), (112, 117)]
    for y0, y1 in rows:
        hm[75:125, y0:y1] = 0.0
    for k in range(3):  # joined at alternate ends
        x0 = 120 if k % 2 == 0 else 75
        hm[x0 : x0 + 5, rows[k][0] : rows[k + 1][1]] = 0.0
    hm[70:75, 82:87] = 0.0  # the way in, west, first row
    hm[125:130, 112:117] = 0.0  # the way out, east, last row
    m = ObstacleMap(GridSpec((200, 200), 1.0), hm)
    a, b = (66.0, 84.5), (134.0, 114.5)
    route = join_stops(m, [a, b], work=[False], vehicle=VEHICLE, settings=SETTINGS)
    reference = make_planner("default").plan(planning_problem(m, a, b, VEHICLE, SETTINGS))
    assert reference.path is not None and reference.stats["exact"] == 1.0
    assert route.path2d.length_m == pytest.approx(reference.path.length_m, abs=1e-6)
    assert route.path2d.length_m < 150.0  # round the block, not through the serpentine


def test_a_detour_far_outside_the_tight_window_is_found_and_as_short() -> None:
    hm = np.zeros((200, 200))
    hm[100:102, :190] = 80.0  # a wall across the map, open only at its far end
    m = ObstacleMap(GridSpec((200, 200), 1.0), hm)
    route = join_stops(
        m, [(90.0, 20.0), (112.0, 20.0)], work=[False], vehicle=VEHICLE, settings=SETTINGS
    )
    assert route.transit_count == 1
    assert route.report.ok
    whole = planning_problem(m, (90.0, 20.0), (112.0, 20.0), VEHICLE, SETTINGS)
    reference = make_planner("default").plan(whole)
    assert reference.path is not None
    assert route.path2d.length_m == pytest.approx(reference.path.length_m, abs=1e-6)
    assert route.path2d.length_m > 2 * 165  # up to the gap at y >= 190 and back down
