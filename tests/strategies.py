"""Shared Hypothesis strategies; each area keeps its own section."""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

# --- maps and grids (scoutgcs.planning.geometry, scoutgcs.maps) ---


def street_blocks(side: int, seed: int) -> np.ndarray:
    """A square city of 8-10 cell blocks on 5-cell streets, one block in ten left out: long sight
    lines down the streets (the hard case of the exact planner's large-map search)."""
    rng = np.random.default_rng(seed)
    block, street = 10, 5
    blocked = np.zeros((side, side), dtype=bool)
    for x0 in range(street, side - block, block + street):
        for y0 in range(street, side - block, block + street):
            if rng.random() < 0.1:
                continue
            w = block - int(rng.integers(0, 3))
            h = block - int(rng.integers(0, 3))
            blocked[x0 : x0 + w, y0 : y0 + h] = True
    return blocked


@st.composite
def blocked_masks(draw: st.DrawFn, max_side: int = 12) -> np.ndarray:
    """A small [ix, iy] boolean mask, from empty to mostly blocked."""
    nx = draw(st.integers(1, max_side))
    ny = draw(st.integers(1, max_side))
    return draw(hnp.arrays(np.bool_, (nx, ny), elements=st.booleans()))


def quarter_coords(lo: float, hi: float) -> st.SearchStrategy[float]:
    """Coordinates on a quarter-cell lattice: exact in floating point, and often on corners."""
    return st.integers(int(lo * 4), int(hi * 4)).map(lambda q: q / 4.0)


@st.composite
def quarter_points(draw: st.DrawFn, lo: float, hi: float) -> tuple[float, float]:
    return (draw(quarter_coords(lo, hi)), draw(quarter_coords(lo, hi)))


@st.composite
def height_columns(draw: st.DrawFn, max_side: int = 8, max_layers: int = 6) -> np.ndarray:
    """A small 3D occupancy grid [ix, iy, iz] of probabilities on the thresholds' both sides."""
    nx = draw(st.integers(1, max_side))
    ny = draw(st.integers(1, max_side))
    nz = draw(st.integers(1, max_layers))
    values = st.sampled_from([0.0, 0.1, 0.2, 0.4, 0.65, 0.9, 1.0])
    return draw(hnp.arrays(np.float64, (nx, ny, nz), elements=values))


# --- 2D planning problems (scoutgcs.planning) ---


@st.composite
def planning_problems(draw: st.DrawFn, max_side: int = 14) -> object:
    """A small PlanningProblem: random obstacles (0-45 % of cells), start and target in free cells.

    Endpoints sit on a quarter-cell lattice inside their cells, sometimes on a cell edge (where they
    may touch a blocked neighbour, which planners must report as invalid).
    """
    from scoutgcs.planning.geometry import clearance_field_m
    from scoutgcs.planning.path2d.base import PlanningProblem
    from scoutgcs.trajectory import GridSpec

    nx = draw(st.integers(2, max_side))
    ny = draw(st.integers(2, max_side))
    density = draw(st.sampled_from([0.0, 0.1, 0.2, 0.3, 0.45]))
    seed = draw(st.integers(0, 2**32 - 1))
    blocked = np.random.default_rng(seed).random((nx, ny)) < density
    free_cells = np.argwhere(~blocked)
    if len(free_cells) == 0:
        blocked[0, 0] = False
        free_cells = np.argwhere(~blocked)
    fraction = st.sampled_from([0.0, 0.25, 0.5, 0.75])
    ends = []
    for _ in range(2):
        cell = free_cells[draw(st.integers(0, len(free_cells) - 1))]
        ends.append((float(cell[0]) + draw(fraction), float(cell[1]) + draw(fraction)))
    grid = GridSpec((nx, ny), 1.0)
    return PlanningProblem(grid, blocked, clearance_field_m(blocked, 1.0), ends[0], ends[1])


# --- missions (scoutgcs.mission: geo, items, fence, formats) ---


def geo_origins() -> st.SearchStrategy[object]:
    """GeoOrigins away from the poles (|lat| <= 80 deg), where 10 km of ENU stays well defined."""
    from scoutgcs.mission.geo import GeoOrigin

    return st.builds(
        GeoOrigin,
        st.floats(-80, 80),
        st.floats(-180, 180),
        st.floats(-400, 5000),
    )


def enu_points(max_m: float = 10_000.0) -> st.SearchStrategy[tuple[float, float, float]]:
    """One local ENU point within ``max_m`` on each horizontal axis, z between -100 and 2000 m."""
    horizontal = st.floats(-max_m, max_m)
    return st.tuples(horizontal, horizontal, st.floats(-100, 2000))


_LAT_E7 = st.integers(-900_000_000, 900_000_000)
_LON_E7 = st.integers(-1_800_000_000, 1_800_000_000)
_FLOAT32_MAX = 3.4028234663852886e38
_PARAM = st.floats(-_FLOAT32_MAX, _FLOAT32_MAX) | st.just(float("nan"))
"""Any double the wire's float32 can carry (a wider one is refused by MissionItem.validate)."""
_ALT = st.floats(-1000, 10_000)
_POSITION_FRAMES = (0, 3, 5, 6, 10, 11)


@st.composite
def mission_items(draw: st.DrawFn, seq: int, nan_params: bool = True) -> object:
    """A wire-valid MISSION-list item at ``seq`` (current on seq 0), never a DO_JUMP."""
    from scoutgcs.mission.items import MavCmd, MissionItem

    param = _PARAM if nan_params else st.floats(-_FLOAT32_MAX, _FLOAT32_MAX, allow_nan=False)
    command = draw(
        st.sampled_from([c for c in MavCmd if c < 5000 and c != MavCmd.DO_JUMP])
        | st.integers(0, 4999).filter(lambda c: c != MavCmd.DO_JUMP)
    )
    positional = draw(st.booleans())
    if positional:
        frame = draw(st.sampled_from(_POSITION_FRAMES))
        x, y, z = draw(_LAT_E7), draw(_LON_E7), draw(_ALT)
    else:
        frame = 2
        x = draw(st.integers(-(2**31), 2**31 - 1))
        y = draw(st.integers(-(2**31), 2**31 - 1))
        z = draw(param)
    return MissionItem(
        seq=seq,
        frame=frame,
        command=int(command),
        current=1 if seq == 0 else 0,
        autocontinue=draw(st.sampled_from((0, 1))),
        param1=draw(param),
        param2=draw(param),
        param3=draw(param),
        param4=draw(param),
        x=x,
        y=y,
        z=z,
    )


@st.composite
def fence_lists(draw: st.DrawFn, max_polygons: int = 3) -> tuple[object, ...]:
    """Fence items as :func:`scoutgcs.mission.fence.fence_items` builds them (canonical order)."""
    from scoutgcs.mission.fence import FenceCircle, FencePolygon, FenceShapes, fence_items
    from scoutgcs.mission.items import e72deg

    def latlon() -> st.SearchStrategy[tuple[float, float]]:
        return st.tuples(_LAT_E7.map(e72deg), _LON_E7.map(e72deg))

    polygons = draw(
        st.lists(
            st.builds(
                FencePolygon, st.booleans(), st.lists(latlon(), min_size=3, max_size=6).map(tuple)
            ),
            max_size=max_polygons,
        )
    )
    circles = draw(
        st.lists(st.builds(FenceCircle, st.booleans(), latlon(), st.floats(0.1, 1e5)), max_size=2)
    )
    breach = draw(st.none() | st.tuples(_LAT_E7.map(e72deg), _LON_E7.map(e72deg), _ALT))
    return fence_items(FenceShapes(tuple(polygons), tuple(circles), breach))


@st.composite
def rally_lists(draw: st.DrawFn) -> tuple[object, ...]:
    """Rally items as the readers build them: 5100, relative frame, autocontinue 0 (as QGC and
    MAVSDK send them), mission_type 2."""
    from scoutgcs.mission.items import MavCmd, MavFrame, MissionItem, MissionType

    count = draw(st.integers(0, 4))
    return tuple(
        MissionItem(
            seq=i,
            frame=MavFrame.GLOBAL_RELATIVE_ALT,
            command=MavCmd.NAV_RALLY_POINT,
            current=1 if i == 0 else 0,
            autocontinue=0,
            x=draw(_LAT_E7),
            y=draw(_LON_E7),
            z=draw(_ALT),
            mission_type=MissionType.RALLY,
        )
        for i in range(count)
    )


@st.composite
def missions(
    draw: st.DrawFn,
    autopilot: object | None = None,
    with_fence: bool = True,
    max_items: int = 8,
    nan_params: bool = True,
) -> object:
    """Missions in the canonical form every writer can hold (ArduPilot: item 0 is the home).

    ``autopilot`` None draws ArduPilot or PX4.
    """
    import math

    from scoutgcs.mission.items import Autopilot, MavCmd, MavFrame, Mission, MissionItem, e72deg

    ap = (
        draw(st.sampled_from((Autopilot.ARDUPILOT, Autopilot.PX4)))
        if autopilot is None
        else autopilot
    )
    count = draw(st.integers(0, max_items))
    items: list[object] = []
    if ap == Autopilot.ARDUPILOT and count:
        items.append(
            MissionItem(
                seq=0,
                frame=MavFrame.GLOBAL,
                command=MavCmd.NAV_WAYPOINT,
                current=1,
                x=draw(_LAT_E7),
                y=draw(_LON_E7),
                z=draw(_ALT),
            )
        )
    while len(items) < count:
        items.append(draw(mission_items(len(items), nan_params=nan_params)))
    if ap == Autopilot.ARDUPILOT:
        home = (
            (e72deg(items[0].x), e72deg(items[0].y), items[0].z)  # type: ignore[attr-defined]
            if items
            else (math.nan, math.nan, math.nan)
        )
    else:
        home = draw(
            st.just((math.nan, math.nan, math.nan))
            | st.tuples(st.floats(-90, 90), st.floats(-180, 180), _ALT)
        )
    return Mission(
        items=tuple(items),  # type: ignore[arg-type]
        fence=draw(fence_lists()) if with_fence else (),  # type: ignore[arg-type]
        rally=draw(rally_lists()) if with_fence else (),  # type: ignore[arg-type]
        home_lat_deg=home[0],
        home_lon_deg=home[1],
        home_alt_amsl_m=home[2],
        autopilot=ap,  # type: ignore[arg-type]
    )


def scout_mission(autopilot: str = "ardupilot", with_fence: bool = True) -> object:
    """The fixed example mission behind the golden files in tests/data/missions/."""
    from scoutgcs.config import MissionSettings
    from scoutgcs.mission.fence import geofence_from_heightmap, rally_items
    from scoutgcs.mission.geo import GeoOrigin
    from scoutgcs.mission.items import expand_mission
    from scoutgcs.trajectory import GridSpec

    origin = GeoOrigin(47.397742, 8.545594, 488.0)
    path = np.array(
        [[10.0, 10.0, 35.0], [60.0, 70.0, 41.25], [140.0, 30.0, 38.0], [180.0, 90.0, 35.0]]
    )
    settings = MissionSettings(autopilot=autopilot)
    heights = np.zeros((100, 50))
    heights[40:50, 5:12] = np.inf
    grid = GridSpec((100, 50), 2.0)
    fence = geofence_from_heightmap(heights, grid, origin, settings, 120.0, path).items
    rally = rally_items([(20.0, 80.0), (150.0, 10.0, 45.0)], origin, settings.rally_alt_m)
    if not with_fence:
        fence, rally = (), ()
    return expand_mission(path, origin, settings, fence=fence, rally=rally)


# --- ground models: ramps, cliffs and steps (scoutgcs.planning.altitude, terrain frame) ---


@st.composite
def ground_models(draw: st.DrawFn, length_cells: int = 90, width_cells: int = 8) -> np.ndarray:
    """A ground [ix, iy] (local z, 1 m cells) rising along x: a ramp, a cliff or a staircase.

    Each starts and ends flat for 10 cells (a take-off and a landing on level ground) and may
    fall again (the descent side of a ridge).
    """
    kind = draw(st.sampled_from(["ramp", "cliff", "steps"]))
    x = np.arange(length_cells, dtype=np.float64) + 0.5
    rise_m = draw(st.floats(5.0, 45.0))
    lo = draw(st.integers(15, 35))
    hi = draw(st.integers(lo + 1, length_cells - 30))
    if kind == "ramp":
        profile = np.clip((x - lo) / (hi - lo), 0.0, 1.0) * rise_m
    elif kind == "cliff":
        profile = np.where(x >= lo, rise_m, 0.0)
    else:
        count = draw(st.integers(2, 5))
        edges = np.linspace(lo, hi, count)
        profile = np.searchsorted(edges, x, side="right") * (rise_m / count)
    if draw(st.booleans()):  # a ridge: down again before the landing
        fall_at = draw(st.integers(hi + 1, length_cells - 12))
        profile = np.where(x >= fall_at, 0.0, profile)
    return np.tile(profile[:, None], (1, width_cells))
