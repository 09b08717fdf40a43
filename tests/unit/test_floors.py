"""The hard floor above the ground (``--min-agl``) along every flown leg, and terrain-frame legs
that keep the climb limit: judged by samplers written here, not the planner's own sample ones."""

from __future__ import annotations

import itertools
import math
import re
from collections.abc import Callable

import numpy as np
import pymap3d
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.interpolate import RegularGridInterpolator

from scoutgcs.app.pipeline import plan_path
from scoutgcs.app.route_job import mission_for_plan
from scoutgcs.config import MIN_AGL_HEIGHT_FRACTION, MissionSettings, PlannerSettings, VehicleLimits
from scoutgcs.errors import AltitudeInfeasibleError
from scoutgcs.maps.base import ObstacleMap
from scoutgcs.mission.geo import GeoOrigin
from scoutgcs.mission.items import MavCmd, MavFrame
from scoutgcs.planning.altitude import plan_altitude
from scoutgcs.planning.verify import verify_path
from scoutgcs.terrain_follow import TerrainFollowing, check_terrain_legs, keep_terrain_limits
from scoutgcs.trajectory import GridSpec, Path2D, Path3D
from tests.strategies import ground_models

TOL_M = 1e-6
SAMPLES_PER_M = 20
"""The test's own sampling of the flown legs: much finer than the planner's quarter cells."""
WHERE = re.compile(r"\(-?\d+\.\d, -?\d+\.\d\)")


def _heights_above_ground(points_m: np.ndarray, ground_m: np.ndarray) -> np.ndarray:
    """Height of the straight legs (altitude linear) above the 1 m cells' ground beneath."""
    nx, ny = ground_m.shape
    out = []
    for a, b in itertools.pairwise(points_m):
        run_m = math.hypot(b[0] - a[0], b[1] - a[1])
        t = np.linspace(0.0, 1.0, max(2, math.ceil(run_m * SAMPLES_PER_M) + 1))[:, None]
        p = a + t * (b - a)
        ix = np.clip(np.floor(p[:, 0]).astype(int), 0, nx - 1)
        iy = np.clip(np.floor(p[:, 1]).astype(int), 0, ny - 1)
        out.append(p[:, 2] - ground_m[ix, iy])
    return np.concatenate(out)


def _leg_slopes(points_m: np.ndarray) -> np.ndarray:
    run = np.hypot(*np.diff(points_m[:, :2], axis=0).T)
    rise = np.abs(np.diff(points_m[:, 2]))
    return np.asarray(rise[run > 0] / run[run > 0])


def _terrain_map(ground_m: np.ndarray) -> ObstacleMap:
    return ObstacleMap(GridSpec(ground_m.shape, 1.0), np.zeros(ground_m.shape), ground_m=ground_m)  # type: ignore[arg-type]


@settings(max_examples=40, deadline=None)
@given(
    ground=ground_models(),
    height_m=st.floats(15.0, 50.0),
    slope=st.floats(0.4, 2.0),
    floor_share=st.one_of(st.none(), st.floats(0.2, 0.95)),
    bend=st.booleans(),
)
def test_flown_legs_keep_the_floor_and_the_climb_limit_over_ramps_cliffs_and_steps(
    ground: np.ndarray, height_m: float, slope: float, floor_share: float | None, bend: bool
) -> None:
    nx = ground.shape[0]
    grid = GridSpec(ground.shape, 1.0)
    vehicle = VehicleLimits(
        max_climb_m=slope,
        step_m=1.0,
        min_agl_m=None if floor_share is None else floor_share * height_m,
    )
    floor_m = vehicle.min_agl_floor_m(height_m)
    corners = [[2.5, 4.0], *([[nx / 2, 6.5]] if bend else []), [nx - 2.5, 4.0]]
    try:
        profile = plan_altitude(
            Path2D(np.array(corners)),
            np.zeros(ground.shape),
            grid,
            float(ground[2, 4]) + height_m,
            float(ground[-3, 4]) + height_m,
            vehicle=vehicle,
            settings=PlannerSettings(scout_height_m=height_m),
            ground_m=ground,
        )
    except AltitudeInfeasibleError as refused:  # one line naming the place and the height there
        message = str(refused)
        assert "\n" not in message and WHERE.search(message), message
        assert "above the ground" in message, message
        return
    pts = profile.path3d.points_m
    agl = _heights_above_ground(pts, ground)
    assert agl.min() >= floor_m - TOL_M, (agl.min(), floor_m)
    assert _leg_slopes(pts).max(initial=0.0) <= vehicle.max_climb_slope + TOL_M
    report = verify_path(profile.path3d, _terrain_map(ground), vehicle, min_agl_m=floor_m)
    assert report.ok, report.failure
    assert report.min_height_above_ground_m >= floor_m - TOL_M


def _cliff(rise_m: float = 40.0, at_m: float = 100.0) -> np.ndarray:
    size = (200, 40)
    x = np.arange(size[0]) + 0.5
    return np.tile(np.where(x >= at_m, rise_m, 0.0)[:, None], (1, size[1]))


def test_a_cliff_edge_is_crossed_min_agl_above_the_ground_where_the_clearance_dipped() -> None:
    m = _terrain_map(_cliff())
    h = PlannerSettings(scout_height_m=30.0)
    old = plan_path(m, (5.0, 20.0), (195.0, 20.0), vehicle=VehicleLimits(min_agl_m=0.0), settings=h)
    # The vertical clearance was the only floor: the route grazed the cliff edge.
    assert _heights_above_ground(old.path3d.points_m, m.ground).min() < 20.0 - 5.0
    planned = plan_path(m, (5.0, 20.0), (195.0, 20.0), settings=h)
    floor_m = MIN_AGL_HEIGHT_FRACTION * 30.0
    assert _heights_above_ground(planned.path3d.points_m, m.ground).min() >= floor_m - TOL_M
    assert planned.report.min_agl_floor_m == pytest.approx(floor_m)
    assert planned.report.min_height_above_ground_m >= floor_m - TOL_M
    # It climbs early: already above the cliff top plus the floor before the edge.
    pts = planned.path3d.points_m
    at_edge = float(np.interp(99.0, pts[:, 0], pts[:, 2]))
    assert at_edge >= 40.0 + floor_m - TOL_M


def test_the_top_of_a_slope_steeper_than_the_climb_limit_keeps_the_floor() -> None:
    x = np.arange(300) + 0.5
    ground = np.tile(np.clip(x - 120.0, 0.0, 60.0)[:, None], (1, 30))  # 1 m/m for 60 m
    m = _terrain_map(ground)
    slow = VehicleLimits(max_climb_m=0.5)  # 0.354 m/m
    clearance_only = VehicleLimits(max_climb_m=0.5, min_agl_m=0.0)
    old = plan_path(m, (5.0, 15.0), (295.0, 15.0), vehicle=clearance_only)
    assert _heights_above_ground(old.path3d.points_m, ground).min() < 20.0  # 15 m at the top
    planned = plan_path(m, (5.0, 15.0), (295.0, 15.0), vehicle=slow)
    floor_m = slow.min_agl_floor_m(PlannerSettings().scout_height_m)
    assert _heights_above_ground(planned.path3d.points_m, ground).min() >= floor_m - TOL_M
    assert _leg_slopes(planned.path3d.points_m).max() <= slow.max_climb_slope + TOL_M


def test_a_floor_the_climb_limit_cannot_reach_is_refused_naming_the_place_and_height() -> None:
    m = _terrain_map(_cliff(rise_m=45.0, at_m=30.0))
    with pytest.raises(AltitudeInfeasibleError) as refused:
        plan_path(m, (5.0, 20.0), (195.0, 20.0), vehicle=VehicleLimits(max_climb_m=0.3))
    message = str(refused.value)
    assert WHERE.search(message) and "m above the ground there" in message, message


def test_a_path_below_the_floor_fails_the_final_check_naming_its_height() -> None:
    m = _terrain_map(_cliff())
    path = Path3D(np.array([[5.0, 20.0, 30.0], [195.0, 20.0, 70.0]]))
    report = verify_path(path, m, VehicleLimits(max_climb_m=1.0, step_m=1.0), min_agl_m=20.0)
    assert not report.ok and report.failure is not None
    assert "above the ground, below --min-agl 20 m" in report.failure.what
    x = report.failure.point_m[0]
    assert 100.0 <= x < 110.0  # just past the cliff edge, where the straight line is lowest
    assert report.min_agl_floor_m == 20.0


# --- the terrain frame: what the autopilot flies between two items -----------------------------

ORIGIN = GeoOrigin(47.0, 8.0, 400.0)


def _terrain(ground_m: np.ndarray) -> Callable[[np.ndarray], np.ndarray]:
    """The terrain an autopilot follows: the ground read bilinearly between cell centres (1 m
    cells), flat beyond the outermost centres."""
    nx, ny = ground_m.shape
    read = RegularGridInterpolator((np.arange(nx) + 0.5, np.arange(ny) + 0.5), ground_m)

    def at(xy: np.ndarray) -> np.ndarray:
        clipped = np.column_stack(
            [np.clip(xy[:, 0], 0.5, nx - 0.5), np.clip(xy[:, 1], 0.5, ny - 0.5)]
        )
        return np.asarray(read(clipped))

    return at


def _terrain_flown(items_local: np.ndarray, ground_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Altitude flown between terrain-frame items (x, y, height above terrain): the terrain plus
    the height interpolated along the leg; returns the samples' (x, y, z) and their height above
    the cells' ground."""
    nx, ny = ground_m.shape
    terrain = _terrain(ground_m)
    flown, agl = [], []
    for a, b in itertools.pairwise(items_local):
        run_m = math.hypot(b[0] - a[0], b[1] - a[1])
        t = np.linspace(0.0, 1.0, max(2, math.ceil(run_m * SAMPLES_PER_M) + 1))
        xy = a[:2] + t[:, None] * (b[:2] - a[:2])
        z = terrain(xy) + (1 - t) * a[2] + t * b[2]
        ix = np.clip(np.floor(xy[:, 0]).astype(int), 0, nx - 1)
        iy = np.clip(np.floor(xy[:, 1]).astype(int), 0, ny - 1)
        flown.append(np.column_stack([xy, z]))
        agl.append(z - ground_m[ix, iy])
    return np.concatenate(flown), np.concatenate(agl)


ROUNDING_BUMP_M = 0.3
"""degE7 places an item up to 0.6 cm off where it was planned; on a cliff face rising 40 m per
metre that moves the terrain under it by up to 0.24 m (the flights here stray under 0.1 m)."""


def _climb_excess_m(flown: np.ndarray, slope: float) -> float:
    """Largest altitude gained or lost beyond ``slope`` x the distance between any two samples
    (a climb limit that tolerates rounding bumps but no sustained excess)."""
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(flown[:, :2], axis=0).T))])
    up = flown[:, 2] - slope * s
    down = flown[:, 2] + slope * s
    ahead_up = np.maximum.accumulate(up[::-1])[::-1]
    ahead_down = np.minimum.accumulate(down[::-1])[::-1]
    return float(max(np.max(ahead_up - up), np.max(down - ahead_down)))


def test_a_terrain_frame_cliff_gets_the_items_that_keep_the_climb_limit() -> None:
    ground = _cliff()
    m = _terrain_map(ground)
    h = PlannerSettings(scout_height_m=30.0)
    planned = plan_path(m, (5.0, 20.0), (195.0, 20.0), settings=h)
    mission, _ = mission_for_plan(planned, ORIGIN, MissionSettings(alt_frame="terrain"))
    nav = [
        it
        for it in mission.items
        if it.command in (MavCmd.NAV_TAKEOFF, MavCmd.NAV_WAYPOINT) and it.frame != MavFrame.GLOBAL
    ]
    assert all(it.frame == MavFrame.GLOBAL_TERRAIN_ALT for it in nav)
    assert len(nav) > len(planned.path3d)  # intermediate items were added
    e, n, _ = pymap3d.geodetic2enu(
        np.array([it.x for it in nav]) / 1e7,
        np.array([it.y for it in nav]) / 1e7,
        ORIGIN.alt_amsl_m,
        ORIGIN.lat_deg,
        ORIGIN.lon_deg,
        ORIGIN.alt_amsl_m,
    )
    items = np.column_stack([e, n, [it.z for it in nav]])
    flown, agl = _terrain_flown(items, ground)
    limit = planned.vehicle.max_climb_slope
    assert _climb_excess_m(flown, limit) <= ROUNDING_BUMP_M
    assert agl.min() >= 20.0 - ROUNDING_BUMP_M
    # Without the added items the same autopilot would climb the cliff face.
    bare = planned.path3d.points_m.copy()
    bare_items = np.column_stack([bare[:, :2], bare[:, 2] - m.ground_at_m(bare[:, :2])])
    assert _climb_excess_m(_terrain_flown(bare_items, ground)[0], limit) > 10.0


def test_a_terrain_frame_leg_that_cannot_keep_the_floor_is_refused_naming_where() -> None:
    ground = _cliff()
    follow = TerrainFollowing(ground, GridSpec(ground.shape, 1.0), 0.7, 20.0)
    # A straight leg that runs 12 m above the cliff top: no item on it can lift it.
    path = np.array([[5.0, 20.0, 30.0], [150.0, 20.0, 52.0]])
    with pytest.raises(AltitudeInfeasibleError) as refused:
        keep_terrain_limits(path, follow)
    message = str(refused.value)
    assert "--alt-frame terrain" in message and WHERE.search(message), message
    assert "m above the ground" in message and "\n" not in message


@settings(max_examples=25, deadline=None)
@given(ground=ground_models(), height_m=st.floats(15.0, 50.0), slope=st.floats(0.5, 2.0))
def test_terrain_frame_legs_over_ramps_cliffs_and_steps_keep_the_climb_limit_and_floor(
    ground: np.ndarray, height_m: float, slope: float
) -> None:
    nx = ground.shape[0]
    grid = GridSpec(ground.shape, 1.0)
    vehicle = VehicleLimits(max_climb_m=slope, step_m=1.0)
    try:
        profile = plan_altitude(
            Path2D(np.array([[2.5, 4.0], [nx / 2, 6.5], [nx - 2.5, 3.0]])),
            np.zeros(ground.shape),
            grid,
            float(ground[2, 4]) + height_m,
            float(ground[-3, 3]) + height_m,
            vehicle=vehicle,
            settings=PlannerSettings(scout_height_m=height_m),
            ground_m=ground,
        )
    except AltitudeInfeasibleError:
        return  # the straight-leg plan is already refused (the property above covers that)
    floor_m = vehicle.min_agl_floor_m(height_m)
    follow = TerrainFollowing(ground, grid, vehicle.max_climb_slope, floor_m)
    planned = profile.path3d.points_m
    try:
        items = keep_terrain_limits(planned, follow)
    except AltitudeInfeasibleError as refused:
        assert WHERE.search(str(refused)) and "m above the ground" in str(refused)
        return
    assert check_terrain_legs(items, follow) is None
    # Every planned waypoint is an item, in order, and every added item lies on a planned leg.
    kept = [int(np.flatnonzero(np.all(items == p, axis=1))[0]) for p in planned]
    assert kept == sorted(kept) and kept[0] == 0 and kept[-1] == len(items) - 1
    heights = items[:, 2] - _terrain(ground)(items[:, :2])
    flown, agl = _terrain_flown(np.column_stack([items[:, :2], heights]), ground)
    assert _climb_excess_m(flown, vehicle.max_climb_slope) <= 1e-6
    assert agl.min() >= floor_m - 1e-6


def test_the_straight_planned_legs_up_a_cliff_fail_the_terrain_frame_check_at_its_face() -> None:
    ground = _cliff()
    follow = TerrainFollowing(ground, GridSpec(ground.shape, 1.0), 0.7, 20.0)
    finding = check_terrain_legs(np.array([[5.0, 20.0, 30.0], [150.0, 20.0, 75.0]]), follow)
    assert finding is not None and finding.leg == 0
    assert 99.0 <= finding.point_m[0] <= 101.0 and "climb limit" in finding.what
    assert "deg" in str(finding) and "above the ground" in str(finding)


SCENARIO = """
[map]
source = "builtin:random?size=30&seed=2"
[start]
x = 1
y = 2.5
[target]
x = 20.0
y = 21.0
[vehicle]
min_agl_m = {min_agl}
"""


def test_a_scenario_sets_the_floor_and_one_at_or_over_the_ceiling_is_refused() -> None:
    from scoutgcs.app.scenario import loads_scenario
    from scoutgcs.errors import ConfigError

    assert loads_scenario(SCENARIO.format(min_agl=12.5)).vehicle.min_agl_m == 12.5
    with pytest.raises(ConfigError, match=r"min_agl_m = -1, expected >= 0"):
        loads_scenario(SCENARIO.format(min_agl=-1))
    with pytest.raises(ConfigError, match=r"min_agl_m = 130 \(--min-agl\), expected below"):
        loads_scenario(SCENARIO.format(min_agl=130))
