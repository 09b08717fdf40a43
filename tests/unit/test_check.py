"""The preflight check's parts: the flown line in each altitude frame, the flight time, the
collision test against an exact geometric one, and the check's independence from the planner."""

from __future__ import annotations

import ast
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from scoutgcs.check.clearance import collision_findings
from scoutgcs.check.endurance import sample_times_s, timeline
from scoutgcs.check.flown import fly, route
from scoutgcs.check.grid_surface import GridSurface
from scoutgcs.check.limits import CheckLimits
from scoutgcs.check.surface import NoSurface
from scoutgcs.config import CHECK_RADIUS_TOL_M, CHECK_RTL_ALT_ARDUPILOT_M
from scoutgcs.flight_time import FlightTimeModel
from scoutgcs.maps.base import ObstacleMap
from scoutgcs.mission.items import MavFrame
from scoutgcs.trajectory import GridSpec
from tests.check_missions import ORIGIN, hand_mission

PACKAGE = Path(__file__).resolve().parents[2] / "scoutgcs"


def _flat(home_amsl_m: float = ORIGIN.alt_amsl_m) -> NoSurface:
    return NoSurface(home_amsl_m)


def test_each_frame_reads_its_own_altitude() -> None:
    # 30 m in each frame: above home (488 m), AMSL, and above the terrain (level at home here).
    for frame, expected_amsl in (
        (MavFrame.GLOBAL_RELATIVE_ALT_INT, 518.0),
        (MavFrame.GLOBAL_INT, 30.0),
        (MavFrame.GLOBAL_TERRAIN_ALT, 518.0),
    ):
        mission = hand_mission([(100, 0, 30.0)], frame=frame, end=None)
        line = fly(route(mission), _flat(), 1.0, 5.0)  # type: ignore[arg-type]
        assert line.alt_amsl_m[-1] == pytest.approx(expected_amsl, abs=1e-6), frame


def test_relative_altitudes_count_from_the_ground_when_the_file_home_is_wrong() -> None:
    # Home stated 30 m above the level ground: the vehicle arms on the ground, so 30 m relative
    # is flown 30 m above the ground, not 60.
    mission = hand_mission([(100, 0, 30.0)], home_amsl_m=ORIGIN.alt_amsl_m + 30.0, end=None)
    tower_map = ObstacleMap(GridSpec((300, 300), 1.0, (-150.0, -150.0)), np.zeros((300, 300)))
    line = fly(route(mission), GridSurface(tower_map, ORIGIN), 1.0, 5.0)  # type: ignore[arg-type]
    assert line.home_amsl_m == pytest.approx(ORIGIN.alt_amsl_m)
    assert np.nanmax(line.agl_m[line.cruise]) == pytest.approx(30.0, abs=1e-6)


def test_return_to_launch_climbs_to_the_least_return_altitude_and_lands_at_home() -> None:
    mission = hand_mission([(100, 0, 5.0)], takeoff_z=5.0, end="rtl")
    line = fly(route(mission), _flat(), 1.0, 5.0)  # type: ignore[arg-type]
    top = ORIGIN.alt_amsl_m + CHECK_RTL_ALT_ARDUPILOT_M
    # The path: take-off top, the waypoint, the RTL climb there, home at that height.
    assert line.path_m[-2, 2] == pytest.approx(top)
    assert np.hypot(*line.path_m[-1, :2]) == pytest.approx(0.0, abs=0.05)
    assert line.path_m[-1, 2] == pytest.approx(top)
    assert line.landing_descent_m == pytest.approx(CHECK_RTL_ALT_ARDUPILOT_M)


def test_the_sortie_time_is_the_flight_time_models_and_sample_times_rise() -> None:
    mission = hand_mission([(100, 0, 30), (100, 100, 40), (0, 100, 30)])
    line = fly(route(mission), _flat(), 1.0, 5.0)  # type: ignore[arg-type]
    model = FlightTimeModel()
    tl = timeline(line, model)
    direct = model.sortie(
        line.path_m,
        takeoff_climb_m=line.takeoff_climb_m,
        landing_descent_m=line.landing_descent_m,
    )
    assert tl.sortie.total_s == pytest.approx(direct.total_s)
    times = sample_times_s(line, tl)[line.cruise]
    assert np.all(np.diff(times) >= -1e-9)
    # The last straight sample is reached when the legs, turns and take-off are done.
    assert times[-1] == pytest.approx(direct.total_s - direct.landing_s, abs=1e-6)


# --- collision against an exact segment-versus-inflated-box test ------------------------------


def _exact_distance_m(
    p0: np.ndarray,
    p1: np.ndarray,
    box: tuple[float, float, float, float],
    top_m: float,
    dz_m: float,
) -> float:
    """Least horizontal distance from the part of the segment p0 -> p1 at or below ``top_m +
    dz_m`` to the box (x0, y0, x1, y1): inf when no part is that low. On a fine parameter grid
    plus the analytic ends of the low part (the distance is convex along the segment)."""
    z0, z1 = p0[2], p1[2]
    level = top_m + dz_m
    if abs(z1 - z0) < 1e-12:
        lo, hi = (0.0, 1.0) if z0 <= level else (1.0, 0.0)
    else:
        t_cross = (level - z0) / (z1 - z0)
        lo, hi = (0.0, min(t_cross, 1.0)) if z1 > z0 else (max(t_cross, 0.0), 1.0)
    if lo > hi:
        return math.inf
    t = np.linspace(lo, hi, 20001)
    xy = p0[:2] + t[:, None] * (p1[:2] - p0[:2])
    x0, y0, x1, y1 = box
    gx = np.maximum(np.maximum(x0 - xy[:, 0], xy[:, 0] - x1), 0.0)
    gy = np.maximum(np.maximum(y0 - xy[:, 1], xy[:, 1] - y1), 0.0)
    return float(np.hypot(gx, gy).min())


@st.composite
def legs_and_boxes(
    draw: st.DrawFn,
) -> tuple[float, tuple[int, int, int, int], float, np.ndarray, np.ndarray, float]:
    """A box on a flat 40 x 40 map and a leg passing near it (often within a radius or two of
    its sides, at heights above and below its top)."""
    res = draw(st.sampled_from([0.25, 0.5, 1.0, 2.0]))
    ix0 = draw(st.integers(12, 22))
    iy0 = draw(st.integers(12, 22))
    box = (ix0, iy0, ix0 + draw(st.integers(1, 6)), iy0 + draw(st.integers(1, 6)))
    top = draw(st.floats(1.0, 30.0))
    radius = draw(st.floats(0.3, 3.0))
    reach = radius + 3.0
    xs = st.floats(box[0] * res - reach, box[2] * res + reach)
    ys = st.floats(box[1] * res - reach, box[3] * res + reach)
    zs = st.floats(max(top - 10.0, 1.0), top + 10.0)
    if draw(st.booleans()):
        p0 = np.array([draw(xs), draw(ys), draw(zs)])
        p1 = np.array([draw(xs), draw(ys), draw(zs)])
    else:  # along the box's east side, about a radius from it: the decisive near misses
        x = box[2] * res + draw(st.floats(max(radius - 0.6, 0.0), radius + 0.6))
        p0 = np.array([x, box[1] * res - reach, draw(zs)])
        p1 = np.array([x, box[3] * res + reach, draw(zs)])
    return res, box, top, p0, p1, radius


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(legs_and_boxes())
def test_a_legs_collision_agrees_with_the_exact_segment_versus_inflated_box(
    case: tuple[float, tuple[int, int, int, int], float, np.ndarray, np.ndarray, float],
) -> None:
    res, box_cells, top, p0, p1, radius = case
    n = 40
    heights = np.zeros((n, n))
    heights[box_cells[0] : box_cells[2], box_cells[1] : box_cells[3]] = top
    surface = GridSurface(ObstacleMap(GridSpec((n, n), res), heights), ORIGIN)
    mission = hand_mission(
        [(float(p1[0]), float(p1[1]), float(p1[2]))],
        home_m=(float(p0[0]), float(p0[1])),
        takeoff_z=float(p0[2]),
        end=None,
    )
    line = fly(route(mission), surface, radius, 5.0)  # type: ignore[arg-type]
    leg = line.move == 1  # the take-off is move 0, the leg to the waypoint move 1
    hit = bool(np.any(line.alt_amsl_m[leg] <= line.samples.surface_amsl_m[leg]))
    box_m = tuple(c * res for c in box_cells)
    length = float(np.hypot(*(p1[:2] - p0[:2])))
    spacing = line.spacing_m
    dz_step = abs(p1[2] - p0[2]) * min(spacing / max(length, 1e-9), 1.0) + 1e-6
    # The check samples the leg every `spacing` from one spacing past its start (the take-off
    # stands for the start), and positions go through 1e-7 deg: outside these margins the
    # answer is decided.
    first = p0 + min(spacing / max(length, 1e-9), 1.0) * (p1 - p0)
    closest = _exact_distance_m(first, p1, box_m, top, -dz_step)
    must_hit = closest < radius - CHECK_RADIUS_TOL_M - spacing / 2 - 0.02
    must_miss = _exact_distance_m(p0, p1, box_m, top, 0.01) > radius - CHECK_RADIUS_TOL_M + 0.03
    if must_hit:
        assert hit
        assert collision_findings(line, CheckLimits(radius_m=radius), "leg")
    if must_miss:
        assert not hit


def test_the_check_never_imports_the_planners_verification_or_altitude_code() -> None:
    forbidden = ("scoutgcs.planning", "scoutgcs.app", "scoutgcs.tasks")
    offending = []
    for path in sorted((PACKAGE / "check").rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module]
            offending += [f"{path.name}: {n}" for n in names if n.startswith(forbidden)]
    assert offending == []
