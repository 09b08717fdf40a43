"""3D decision benchmark: the time objective vs today's band plan vs OMPL in R^3, on built scenes.

Scenes (1 m cells, 35 m scouting height, 5 m vertical clearance, 2 m radius, 120 m ceiling):
a long 45 m wall across the way, bridges whose decks (15-40 m and 15-90 m) leave 15 m under
them, and a tower field. Every plan is checked by ``verify_path`` against the map; flight time
and cost follow ``scoutgcs.planning.decide3d.flight_cost`` (5 m/s, 2.5 m/s up, 1.5 m/s down,
0.01 s per m s away from the scouting height). ``python bench/scenes3d.py`` prints the table;
``python bench/planner.py`` (or ``--only-3d``) puts it into RESULTS.md.
"""

from __future__ import annotations

import math
import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from scoutgcs.config import PlannerSettings, VehicleLimits
from scoutgcs.maps.base import ObstacleMap
from scoutgcs.planning.decide3d import TimeModel, flight_cost
from scoutgcs.planning.verify import verify_path
from scoutgcs.trajectory import GridSpec, Path3D

VEHICLE = VehicleLimits(radius_m=2.0)
SCOUT_HEIGHT_M = 35.0
OMPL_BUDGETS_S = (1.0, 5.0)
REPEATS = 3


@dataclass
class Scene:
    name: str
    map: ObstacleMap
    start_m: tuple[float, float]
    target_m: tuple[float, float]


def wall_scene() -> Scene:
    heights = np.zeros((300, 600))
    heights[150:152, 20:580] = 45.0
    return Scene(
        "wall 45 m, 560 m long",
        ObstacleMap(GridSpec(heights.shape, 1.0), heights),
        (30.5, 300.5),
        (270.5, 300.5),
    )


def bridge_scene(deck_top_m: int = 40) -> Scene:
    """A deck from 15 m to ``deck_top_m`` across the way (x 145-155 m, y 30-370 m) on two piers."""
    nz = 100
    occ = np.zeros((300, 400, nz), dtype=np.float32)
    occ[145:155, 30:370, 15:deck_top_m] = 1.0
    occ[145:155, 30:40, :15] = occ[145:155, 360:370, :15] = 1.0
    top = np.where(occ.any(axis=2), nz - np.argmax(occ[:, :, ::-1], axis=2), 0).astype(float)
    m = ObstacleMap(GridSpec(occ.shape[:2], 1.0), top, occupancy=occ, z_resolution_m=1.0)
    return Scene(f"bridge, deck 15-{deck_top_m} m", m, (30.5, 200.5), (270.5, 200.5))


def tower_scene(seed: int = 5) -> Scene:
    rng = np.random.default_rng(seed)
    heights = np.zeros((400, 400))
    for _ in range(45):
        x, y = rng.integers(40, 352, size=2)
        heights[x : x + 10, y : y + 10] = rng.uniform(40.0, 100.0)
    return Scene(
        f"tower field (45 towers 40-100 m, seed {seed})",
        ObstacleMap(GridSpec(heights.shape, 1.0), heights),
        (15.5, 15.5),
        (385.5, 385.5),
    )


def _settings(cost: str) -> PlannerSettings:
    return PlannerSettings(cost=cost, scout_height_m=SCOUT_HEIGHT_M)


def _pipeline(scene: Scene, cost: str) -> tuple[np.ndarray | None, str, float]:
    from scoutgcs.app.pipeline import plan_outcome

    times = []
    outcome = None
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        outcome = plan_outcome(
            scene.map, scene.start_m, scene.target_m, vehicle=VEHICLE, settings=_settings(cost)
        )
        times.append(time.perf_counter() - t0)
    assert outcome is not None
    if outcome.planned is None:
        return None, outcome.status, statistics.median(times)
    note = str(outcome.metrics.get("decision", ""))
    return outcome.planned.path3d.points_m, note, statistics.median(times)


def _forbidden(m: ObstacleMap) -> np.ndarray:
    """[ix, iy, iz] voxels (1 m layers) the vehicle's centre may not occupy: solid grown by the
    radius horizontally and the vertical clearance up and down."""
    nz = math.floor(VEHICLE.max_alt_m) + 1
    if m.occupancy is not None and m.occupancy.ndim == 3:
        solid = np.zeros((*m.shape, nz), dtype=bool)
        solid[:, :, : m.occupancy.shape[2]] = m.occupancy >= 0.65
    else:
        z = np.arange(nz)[None, None, :] + 0.5
        solid = m.heightmap_m[:, :, None] > z
    r = math.ceil(VEHICLE.radius_m / m.resolution_m)
    yy, xx = np.mgrid[-r : r + 1, -r : r + 1]
    disk = (xx**2 + yy**2) <= (VEHICLE.radius_m / m.resolution_m + 0.5) ** 2
    v = math.ceil(VEHICLE.vertical_clearance_m)
    # Separable: the disk in each layer, then the clearance up and down.
    grown = ndimage.binary_dilation(solid, structure=disk[:, :, None])
    grown = ndimage.maximum_filter1d(grown, size=2 * v + 1, axis=2)
    grown[:, :, : int(VEHICLE.vertical_clearance_m)] = True  # ground clearance
    return np.asarray(grown)


def _ompl(
    scene: Scene, planner_name: str, budget_s: float, forbidden: np.ndarray
) -> np.ndarray | None:
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    ou.setLogLevel(ou.LOG_NONE)
    nx, ny, nz = forbidden.shape
    space = ob.RealVectorStateSpace(3)
    bounds = ob.RealVectorBounds(3)
    for axis, hi in enumerate((nx, ny, VEHICLE.max_alt_m)):
        bounds.setLow(axis, 0.0)
        bounds.setHigh(axis, hi - 1e-6)
    space.setBounds(bounds)
    setup = og.SimpleSetup(space)
    free = ~forbidden

    def valid(state: object) -> bool:
        ix, iy, iz = int(state[0]), int(state[1]), int(state[2])  # type: ignore[index]
        return bool(0 <= ix < nx and 0 <= iy < ny and 0 <= iz < nz and free[ix, iy, iz])

    setup.setStateValidityChecker(valid)
    start, goal = space.allocState(), space.allocState()
    start[0], start[1], start[2] = (*scene.start_m, SCOUT_HEIGHT_M)
    goal[0], goal[1], goal[2] = (*scene.target_m, SCOUT_HEIGHT_M)
    setup.setStartAndGoalStates(start, goal)
    si = setup.getSpaceInformation()
    si.setStateValidityCheckingResolution(0.25 / max(nx, ny, VEHICLE.max_alt_m))
    planner = og.BITstar(si) if planner_name == "BIT*" else og.RRTstar(si)
    setup.setPlanner(planner)
    setup.setOptimizationObjective(ob.PathLengthOptimizationObjective(si))
    setup.solve(budget_s)
    if not setup.haveExactSolutionPath():
        return None
    path = setup.getSolutionPath()
    return np.array([[path.getState(i)[k] for k in range(3)] for i in range(path.getStateCount())])


def _row(
    scene: Scene,
    name: str,
    pts: np.ndarray | None,
    note: str,
    wall_s: float,
    band_cost_s: float | None,
) -> str:
    if pts is None:
        return f"| {scene.name} | {name} | {note} | | | | | | {wall_s:.2f} |"
    model = TimeModel.from_settings(_settings("time"))
    cost = flight_cost(pts, model)
    report = verify_path(Path3D(pts), scene.map, VEHICLE)
    verdict = "yes" if report.ok else f"no: {report.failure}"[:60]
    vs_band = f"{cost.cost_s / band_cost_s:.3f}" if band_cost_s else ""
    length_m = float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())
    return (
        f"| {scene.name} | {name} | {verdict} | {cost.time_s:.1f} | {cost.cost_s:.1f} | {vs_band} "
        f"| {length_m:.1f} | {float(pts[:, 2].min()):.0f}-{float(pts[:, 2].max()):.0f} "
        f"| {wall_s:.2f} |" + (f" {note}" if note else "")
    )


def rows(ompl: bool = True) -> list[str]:
    out = [
        "| scene | plan | verified | flight time s | cost s | cost / band | length m | z range m "
        "| planning s (median) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    builders: list[Callable[[], Scene]] = [
        wall_scene,
        bridge_scene,
        lambda: bridge_scene(90),
        tower_scene,
    ]
    notes: list[str] = []
    for build in builders:
        scene = build()
        band_pts, band_note, band_s = _pipeline(scene, "length")
        band_cost = (
            None
            if band_pts is None
            else flight_cost(band_pts, TimeModel.from_settings(_settings("time"))).cost_s
        )
        out.append(_row(scene, "band plan (today)", band_pts, band_note, band_s, band_cost))
        pts, note, wall_s = _pipeline(scene, "time")
        out.append(_row(scene, "default 3D (--cost time)", pts, "", wall_s, band_cost))
        notes.append(f"{scene.name}: {note}")
        if not ompl:
            continue
        forbidden = _forbidden(scene.map)
        for planner_name in ("RRT*", "BIT*"):
            for budget_s in OMPL_BUDGETS_S:
                t0 = time.perf_counter()
                found = _ompl(scene, planner_name, budget_s, forbidden)
                label = f"OMPL {planner_name} R^3 {budget_s:g} s"
                out.append(
                    _row(
                        scene,
                        label,
                        found,
                        "" if found is not None else "no solution",
                        time.perf_counter() - t0,
                        band_cost,
                    )
                )
    return out + [""] + [f"- {n}" for n in notes]


if __name__ == "__main__":
    print("\n".join(rows()))
