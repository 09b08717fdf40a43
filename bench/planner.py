"""2D planner benchmark: default vs seed, 8-connected A*, scikit-image MCP and OMPL RRT*/BIT*.

Run ``python bench/planner.py`` (about 5-10 minutes) or ``--quick`` (small maps only). The table
goes into bench/RESULTS.md between the planner markers; other sections of that file are kept.
Planner timings exclude map loading, footprint and inflation (the planner's input is the inflated
grid); the pipeline table times everything ``plan_outcome`` does after the map is loaded.
"""

from __future__ import annotations

import argparse
import itertools
import math
import os
import statistics
import sys
import time
import tracemalloc
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from scoutgcs.config import EXACT_MAX_CANDIDATES
from scoutgcs.planning.geometry import (
    clearance_at_m,
    clearance_field_m,
    footprint,
    inflate,
    segments_free,
)
from scoutgcs.planning.path2d.astar8 import AStar8Planner
from scoutgcs.planning.path2d.base import PlanningProblem, PlanResult, PlanStatus
from scoutgcs.planning.path2d.default import DefaultPlanner
from scoutgcs.planning.path2d.visgraph import shortest_path
from scoutgcs.trajectory import GridSpec, Path2D

RESULTS = Path(__file__).with_name("RESULTS.md")
MAPS_DIR = Path(__file__).resolve().parents[1] / "tests/data/maps"
START_MARK = "<!-- bench:planner:start -->"
END_MARK = "<!-- bench:planner:end -->"
RADIUS_M = 2.0
"""Inflation for the city, trap, maze and enclosure maps (vehicle radius plus margin)."""
OMPL_BUDGET_S = 1.0
REPEATS = 3
REFERENCE_MAX_CANDIDATES = EXACT_MAX_CANDIDATES
"""The exact solver's corner budget for the optimum column: its memory guard, so the optimum is
exact on every map here (the 1000^2 field of scattered cells has about 300,000 corners in reach of
the baselines' paths)."""
CLEARANCE_SAMPLES_PER_M = 4


@dataclass
class Case:
    name: str
    problem: PlanningProblem
    footprint: np.ndarray
    skip: frozenset[str] = frozenset()
    note: str = ""


def _problem(
    raw: np.ndarray,
    res_m: float,
    radius_m: float,
    start: tuple[float, float],
    target: tuple[float, float],
) -> tuple[PlanningProblem, np.ndarray]:
    grid = GridSpec(raw.shape, res_m)
    blocked = inflate(raw, res_m, radius_m) if radius_m > 0 else raw.copy()
    return PlanningProblem(grid, blocked, clearance_field_m(raw, res_m), start, target), raw


def _nearest_free(
    blocked: np.ndarray, res_m: float, want_m: tuple[float, float]
) -> tuple[float, float]:
    """Centre of the free cell of the largest 4-connected component nearest to ``want_m``."""
    from scipy import ndimage

    labels, _ = ndimage.label(~blocked)
    sizes = np.bincount(labels.ravel())
    sizes[0] = 0
    cells = np.argwhere(labels == int(np.argmax(sizes)))
    centres = (cells + 0.5) * res_m
    best = centres[np.argmin(np.linalg.norm(centres - np.asarray(want_m), axis=1))]
    return (float(best[0]), float(best[1]))


def city_case(size_m: int, skip: frozenset[str], note: str, seed: int = 0) -> Case:
    from scoutgcs.maps import load_map

    m = load_map(f"builtin:city-block?size={size_m}&seed={seed}")
    raw = footprint(m, "band")
    grid_blocked = inflate(raw, m.resolution_m, RADIUS_M)
    s = _nearest_free(grid_blocked, m.resolution_m, (0.02 * size_m, 0.02 * size_m))
    t = _nearest_free(grid_blocked, m.resolution_m, (0.98 * size_m, 0.97 * size_m))
    problem, fp = _problem(raw, m.resolution_m, RADIUS_M, s, t)
    label = f"city {size_m} m" + (f" seed {seed}" if seed else "")
    return Case(label, problem, fp, skip, note)


def random_case(
    side: int, seed: int, skip: frozenset[str] = frozenset(), note: str = "no inflation"
) -> Case:
    raw = np.random.default_rng(seed).random((side, side)) < 0.25
    s = _nearest_free(raw, 1.0, (0.0, 0.0))
    t = _nearest_free(raw, 1.0, (side, side))
    problem, fp = _problem(raw, 1.0, 0.0, s, t)
    return Case(f"random {side}^2 seed {seed} (25 % cells)", problem, fp, skip, note)


def movingai_case() -> Case:
    """The Moving AI Lab's public benchmark grid random-32-32-20 (a map nobody here generated),
    corner to corner on the cell grid as published, no inflation."""
    from scoutgcs.maps import load_map

    m = load_map(MAPS_DIR / "movingai_random-32-32-20.map")
    raw = np.isinf(m.heightmap_m)
    s = _nearest_free(raw, 1.0, (0.0, 0.0))
    t = _nearest_free(raw, 1.0, (32.0, 32.0))
    problem, fp = _problem(raw, 1.0, 0.0, s, t)
    return Case("Moving AI random-32-32-20 (public)", problem, fp, frozenset(), "no inflation")


def u_trap_case() -> Case:
    raw = np.zeros((200, 200), dtype=bool)
    raw[120, 40:160] = True
    raw[40:121, 40] = raw[40:121, 159] = True
    problem, fp = _problem(raw, 1.0, RADIUS_M, (80.5, 100.5), (180.5, 100.5))
    return Case("U-trap 200^2", problem, fp)


def maze_case(cells: int = 30, seed: int = 0) -> Case:
    """A perfect maze (depth-first carving), corridors 6 m wide, walls 1 m."""
    rng = np.random.default_rng(seed)
    pitch = 7
    side = cells * pitch + 1
    raw = np.ones((side, side), dtype=bool)
    seen = np.zeros((cells, cells), dtype=bool)
    stack = [(0, 0)]
    seen[0, 0] = True

    def open_cell(i: int, j: int) -> None:
        raw[i * pitch + 1 : (i + 1) * pitch, j * pitch + 1 : (j + 1) * pitch] = False

    open_cell(0, 0)
    while stack:
        i, j = stack[-1]
        nbrs = [
            (i + di, j + dj)
            for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1))
            if 0 <= i + di < cells and 0 <= j + dj < cells and not seen[i + di, j + dj]
        ]
        if not nbrs:
            stack.pop()
            continue
        ni, nj = nbrs[int(rng.integers(len(nbrs)))]
        seen[ni, nj] = True
        open_cell(ni, nj)
        x0, x1 = sorted((i * pitch + 1, ni * pitch + 1))
        y0, y1 = sorted((j * pitch + 1, nj * pitch + 1))
        raw[x0 : x1 + pitch - 1, y0 : y1 + pitch - 1] = False
        stack.append((ni, nj))
    far = side - pitch / 2.0
    problem, fp = _problem(raw, 1.0, 1.0, (pitch / 2.0, pitch / 2.0), (far, far))
    return Case(f"maze {cells}x{cells} ({side}^2) seed {seed}", problem, fp)


def enclosed_case() -> Case:
    raw = np.zeros((300, 300), dtype=bool)
    raw[200:260, 200] = raw[200:260, 259] = raw[200, 200:260] = raw[259, 200:260] = True
    problem, fp = _problem(raw, 1.0, RADIUS_M, (10.5, 10.5), (230.5, 230.5))
    return Case("enclosed target 300^2", problem, fp)


# --- baselines that are not Planner2D classes ---------------------------------------------------


def mcp_plan(problem: PlanningProblem) -> PlanResult:
    """scikit-image MCP_Geometric, 8-connected, cost 1 per free cell; path = traced cell centres."""
    from skimage.graph import MCP_Geometric

    grid = problem.grid
    costs = np.where(problem.blocked, np.inf, 1.0)
    ends = grid.metres2cell(np.array([problem.start_m, problem.target_m]))
    mcp = MCP_Geometric(costs, fully_connected=True)
    cum, _ = mcp.find_costs([tuple(ends[0])], [tuple(ends[1])])
    if not np.isfinite(cum[tuple(ends[1])]):
        return PlanResult(PlanStatus.UNREACHABLE, None, "MCP: no finite-cost path")
    cells = np.asarray(mcp.traceback(tuple(ends[1])), dtype=np.int64)
    pts = np.vstack([[problem.start_m], grid.cell2metres(cells), [problem.target_m]])
    return PlanResult(PlanStatus.REACHED, Path2D(pts))


def ompl_plan(problem: PlanningProblem, planner_name: str) -> PlanResult:
    """OMPL RRT* or BIT*, fixed budget; valid = inflated cell free; motion checks every 1/4 cell."""
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    ou.setLogLevel(ou.LOG_NONE)
    grid = problem.grid
    x0, y0, x1, y1 = grid.bounds_m
    space = ob.RealVectorStateSpace(2)
    bounds = ob.RealVectorBounds(2)
    bounds.setLow(0, x0)
    bounds.setLow(1, y0)
    bounds.setHigh(0, x1 - 1e-9)
    bounds.setHigh(1, y1 - 1e-9)
    space.setBounds(bounds)
    setup = og.SimpleSetup(space)
    free = (~problem.blocked).tolist()
    res, ox, oy = grid.resolution_m, grid.origin_m[0], grid.origin_m[1]
    nx, ny = grid.shape

    def valid(state: object) -> bool:
        ix = int((state[0] - ox) / res)  # type: ignore[index]
        iy = int((state[1] - oy) / res)  # type: ignore[index]
        return 0 <= ix < nx and 0 <= iy < ny and free[ix][iy]

    setup.setStateValidityChecker(valid)
    start = space.allocState()
    goal = space.allocState()
    start[0], start[1] = problem.start_m
    goal[0], goal[1] = problem.target_m
    setup.setStartAndGoalStates(start, goal)
    si = setup.getSpaceInformation()
    si.setStateValidityCheckingResolution(0.25 * res / max(x1 - x0, y1 - y0))
    planner = og.BITstar(si) if planner_name == "bitstar" else og.RRTstar(si)
    setup.setPlanner(planner)
    setup.setOptimizationObjective(ob.PathLengthOptimizationObjective(si))
    setup.solve(OMPL_BUDGET_S)
    if not setup.haveExactSolutionPath():
        return PlanResult(PlanStatus.STUCK, None, f"OMPL {planner_name}: no exact solution")
    path = setup.getSolutionPath()
    pts = np.array(
        [[path.getState(i)[0], path.getState(i)[1]] for i in range(path.getStateCount())]
    )
    return PlanResult(PlanStatus.REACHED, Path2D(pts))


def planners() -> dict[str, Callable[[PlanningProblem], PlanResult] | None]:
    found: dict[str, Callable[[PlanningProblem], PlanResult] | None] = {
        "default": DefaultPlanner().plan,
    }
    try:
        from scoutgcs.planning.path2d.seed import SeedPlanner

        found["seed"] = SeedPlanner().plan
    except ImportError:
        found["seed"] = None
    found["astar8"] = AStar8Planner().plan
    found["mcp8"] = mcp_plan
    found["rrtstar"] = lambda p: ompl_plan(p, "rrtstar")
    found["bitstar"] = lambda p: ompl_plan(p, "bitstar")
    return found


SLOW = {"seed", "astar8", "rrtstar", "bitstar"}
"""Run once (OMPL runs are budget-bound; the pure-Python ones take seconds on 1M cells)."""


def min_clearance_m(problem: PlanningProblem, pts: np.ndarray) -> float:
    if len(pts) < 2:
        return float(clearance_at_m(problem.clearance_m, problem.grid, pts).min())
    samples = [pts[:1]]
    for a, b in itertools.pairwise(pts):
        n = max(2, int(np.linalg.norm(b - a) * CLEARANCE_SAMPLES_PER_M) + 1)
        samples.append(a + np.linspace(0.0, 1.0, n)[:, None] * (b - a))
    return float(clearance_at_m(problem.clearance_m, problem.grid, np.vstack(samples)).min())


def _optimum_m(case: Case, paths: dict[str, np.ndarray]) -> tuple[float, str]:
    """The exact shortest length (``exact``), else the shortest collision-free length found
    by any planner in this run (``best known``), with which of the two it is.

    The exact solver's bound comes from the baselines' collision-free paths when there are any,
    not from the default planner's, so the optimum is computed apart from the plan it judges
    (any bound at or above the optimum gives the same exact length).
    """
    problem = case.problem
    free = {
        name: float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())
        for name, pts in paths.items()
        if segments_free(problem.blocked, problem.grid, pts[:-1], pts[1:]).all()
    }
    if not free:
        return math.nan, "n/a"
    best_m = min(free.values())
    baselines = [length for name, length in free.items() if name != "default"]
    if "reference" not in case.skip:
        found = shortest_path(
            problem.blocked,
            problem.grid,
            problem.start_m,
            problem.target_m,
            min(baselines) if baselines else best_m,
            max_candidates=REFERENCE_MAX_CANDIDATES,
            max_work=math.inf,  # the reference spends what it takes
        )
        if found is not None and found.proven:
            return found.length_m, "exact"
    return best_m, "best known"


def run_case(
    case: Case, available: dict[str, Callable[[PlanningProblem], PlanResult] | None]
) -> list[str]:
    problem = case.problem
    done: dict[str, tuple[PlanResult, list[float], float]] = {}
    rows: list[str] = []
    for name, plan in available.items():
        if plan is None:
            rows.append(f"| {case.name} | {name} | skipped: module not available |" + " |" * 8)
            continue
        if name in case.skip:
            rows.append(f"| {case.name} | {name} | skipped on this map ({case.note}) |" + " |" * 8)
            continue
        tracemalloc.start()
        t0 = time.perf_counter()
        result = plan(problem)
        first_s = time.perf_counter() - t0
        peak_mib = tracemalloc.get_traced_memory()[1] / 2**20
        tracemalloc.stop()
        times = [first_s]
        if name not in SLOW:
            times = []  # the traced run is slower; keep untraced ones
            for _ in range(REPEATS):
                t0 = time.perf_counter()
                plan(problem)
                times.append(time.perf_counter() - t0)
        done[name] = (result, times, peak_mib)
    paths = {
        name: r.path.points_m
        for name, (r, _, _) in done.items()
        if r.path is not None and r.status is PlanStatus.REACHED
    }
    optimum_m, kind = _optimum_m(case, paths)
    for name, (result, times, peak_mib) in done.items():
        timing = f"{statistics.median(times):.3f} | {max(times):.3f} | {peak_mib:.0f}"
        if name not in paths:
            status = result.status.value
            rows.append(f"| {case.name} | {name} | {status} |" + " |" * 5 + f" {timing} |")
            continue
        pts = paths[name]
        bad_inflated = int((~segments_free(problem.blocked, problem.grid, pts[:-1], pts[1:])).sum())
        bad_raw = int((~segments_free(case.footprint, problem.grid, pts[:-1], pts[1:])).sum())
        length = float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())
        ratio = f"{length / optimum_m:.4f}" if math.isfinite(optimum_m) else "n/a"
        exact = result.stats.get("exact")
        flag = "" if exact is None else (" (exact)" if exact == 1.0 else " (grid path kept)")
        rows.append(
            f"| {case.name} | {name} | yes{flag} | {bad_inflated} / {bad_raw} | {length:.1f} "
            f"| {ratio} | {min_clearance_m(problem, pts):.2f} | {len(pts)} | {timing} |"
        )
    note = f"{optimum_m:.2f} m ({kind})" if math.isfinite(optimum_m) else "n/a"
    rows.append(f"| {case.name} | optimum | shortest length {note} |" + " |" * 8)
    return rows


PIPELINE_SIZES_M = (250, 1000, 4000)
PIPELINE_REPEATS = 5
STAGES = (
    ("footprint_stage_s", "footprint + inflation"),
    ("planner_stage_s", "2D planner"),
    ("altitude_stage_s", "altitude QP"),
    ("verify_stage_s", "verify + metrics"),
)


def pipeline_rows(sizes_m: tuple[int, ...]) -> list[str]:
    """End-to-end default plans (the time objective) on the built-in city (load excluded), medians
    per stage, beside the band plan alone (``--cost length``) in the same runs."""
    from scoutgcs.app.pipeline import blocked_footprint, plan_outcome
    from scoutgcs.config import PlannerSettings, VehicleLimits
    from scoutgcs.maps import load_map

    vehicle = VehicleLimits(radius_m=RADIUS_M)
    settings = PlannerSettings()
    band = PlannerSettings(cost="length")
    rows = [
        "| map | cells | status | waypoints | length m | end-to-end s (median) | worst s "
        "| --cost length s (median) " + "".join(f"| {label} s " for _, label in STAGES) + "|",
        "|---|---|---|---|---|---|---|---" + "|---" * len(STAGES) + "|",
    ]
    total_s: dict[int, float] = {}
    planner_s: dict[int, float] = {}
    for size_m in sizes_m:
        m = load_map(f"builtin:city-block?size={size_m}")
        _, blocked = blocked_footprint(m, vehicle, settings)
        # On open ground: the pipeline refuses a take-off from a roof unless asked for one.
        ground = blocked | (m.heightmap_m > 0)
        s = _nearest_free(ground, m.resolution_m, (0.02 * size_m, 0.02 * size_m))
        t = _nearest_free(ground, m.resolution_m, (0.98 * size_m, 0.97 * size_m))
        runs, band_runs = [], []
        for _ in range(PIPELINE_REPEATS + 1):
            runs.append(plan_outcome(m, s, t, vehicle=vehicle, settings=settings).metrics)
            band_runs.append(plan_outcome(m, s, t, vehicle=vehicle, settings=band).metrics)
        runs, band_runs = runs[1:], band_runs[1:]  # the first pays for imports and cold caches
        last = runs[-1]
        med = {k: statistics.median(float(r[k]) for r in runs) for k, _ in STAGES}
        total_s[size_m] = statistics.median(float(r["pipeline_time_s"]) for r in runs)
        worst_s = max(float(r["pipeline_time_s"]) for r in runs)
        band_s = statistics.median(float(r["pipeline_time_s"]) for r in band_runs)
        planner_s[size_m] = med["planner_stage_s"]
        rows.append(
            f"| city {size_m} m | {m.grid.shape[0] * m.grid.shape[1]:,} | {last['status']} "
            f"| {last.get('waypoint_count', '')} | {float(last.get('length_m', math.nan)):.1f} "
            f"| {total_s[size_m]:.3f} | {worst_s:.3f} | {band_s:.3f} "
            + "".join(f"| {med[k]:.3f} " for k, _ in STAGES)
            + "|"
        )
    if 1000 in total_s and 4000 in total_s:
        rows += [
            "",
            f"4 km / 1 km: end to end {total_s[4000] / total_s[1000]:.1f} x, "
            f"2D planner alone {planner_s[4000] / planner_s[1000]:.1f} x (16 x the cells). "
            f"Radius {RADIUS_M} m, default settings (the time objective over the band "
            "projection, 35 m scouting height; the stage columns are its chosen candidate's); "
            f"median of {PIPELINE_REPEATS} runs after one warm-up.",
        ]
    return rows


MOVINGAI_PAIRS_SEED = 7
MOVINGAI_FAMILIES: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("street", ("Berlin_1_256",)),
    ("Dragon Age", ("arena", "lak103d", "den520d")),
    ("Baldur's Gate", ("AR0607SR", "AR0308SR")),
    ("rooms", ("room-32-32-4", "room-64-64-8")),
    ("mazes", ("maze-32-32-2", "maze-32-32-4")),
    ("random", ("random-32-32-20", "random-64-64-10")),
    ("warehouse", ("warehouse-10-20-10-2-1",)),
)
"""The published Moving AI maps the project ships (tests/data/README.md), by family."""
MOVINGAI_QUERIES = 50
MOVINGAI_QUERIES_QUICK = 10
TARGET_MEDIAN_OVER_ASTAR = 3.0
TARGET_LENGTH_OVER_ORACLE = 1.0005


def _movingai_path(name: str) -> Path:
    shipped = MAPS_DIR / "movingai" / f"{name}.map"
    return shipped if shipped.exists() else MAPS_DIR / f"movingai_{name}.map"


def _movingai_raw(name: str = "random-32-32-20") -> np.ndarray:
    from scoutgcs.maps import load_map

    m = load_map(_movingai_path(name))
    return np.asarray(np.isinf(m.heightmap_m), dtype=np.bool_)


def _query_pairs(blocked: np.ndarray, count: int) -> list[tuple[tuple[float, float], ...]]:
    """Cell-centre pairs drawn from the largest 4-connected free component (fixed seed)."""
    from scipy import ndimage

    labels, _ = ndimage.label(~blocked)
    sizes = np.bincount(labels.ravel())
    sizes[0] = 0
    cells = np.argwhere(labels == int(np.argmax(sizes)))
    rng = np.random.default_rng(MOVINGAI_PAIRS_SEED)
    out = []
    for _ in range(count):
        a, b = cells[rng.integers(len(cells), size=2)]
        out.append(((a[0] + 0.5, a[1] + 0.5), (b[0] + 0.5, b[1] + 0.5)))
    return out


def street_grid_2048(seed: int = 3) -> np.ndarray:
    """A 2048^2 city of 10-cell blocks (8-10 cells each side, one in ten left out as a square)
    on 5-cell streets: about 66,000 corners with long sight lines down the streets, the size of
    a tiled Moving AI street map (the shipped Berlin_1_256 is 256^2)."""
    rng = np.random.default_rng(seed)
    side, block, street = 2048, 10, 5
    blocked = np.zeros((side, side), dtype=bool)
    for x0 in range(street, side - block, block + street):
        for y0 in range(street, side - block, block + street):
            if rng.random() < 0.1:
                continue
            w = block - int(rng.integers(0, 3))
            h = block - int(rng.integers(0, 3))
            blocked[x0 : x0 + w, y0 : y0 + h] = True
    return blocked


def _tcod_astar_s(blocked: np.ndarray, a: tuple[float, float], b: tuple[float, float]) -> float:
    """tcod's 8-connected A* (C), graph set-up included, as a query's time."""
    import tcod.path

    t0 = time.perf_counter()
    astar = tcod.path.AStar(np.where(blocked, 0, 1).astype(np.int8), diagonal=math.sqrt(2.0))
    astar.get_path(int(a[0]), int(a[1]), int(b[0]), int(b[1]))
    return time.perf_counter() - t0


@dataclass
class MapTimes:
    """One map's queries: the 2D stage against tcod's A* and the exact oracle, same pairs."""

    corners: int
    queries: int
    preprocess_s: float
    plan_s: list[float]
    astar_s: list[float]
    length_ratios: list[float]
    exact: int
    collisions: int
    unmatched: int = 0
    """Queries the oracle was asked about and gave no length for (counted, not dropped)."""

    @property
    def ratios(self) -> list[float]:
        return [p / a for p, a in zip(self.plan_s, self.astar_s, strict=True)]


def measure_map(blocked: np.ndarray, count: int, with_oracle: bool) -> MapTimes:
    """The corner index built once (preprocess), then ``count`` seeded pairs, each planned by the
    2D stage and by tcod's A*, and (``with_oracle``) solved by the unbudgeted bulk taut graph."""
    from scoutgcs.planning.path2d import corner_graph, visgraph

    grid = GridSpec(blocked.shape, 1.0)
    clearance = clearance_field_m(blocked, 1.0)
    visgraph._MAP_CACHE.clear()
    corner_graph._GRAPH_CACHE.clear()
    index = visgraph.map_corners(blocked, grid)
    # The per-map corner graph, where it fits its budget, is preprocessing too.
    _, graph_s = corner_graph.corner_graph(blocked, grid, eager=True)
    out = MapTimes(
        len(index.corners.vertex_cells), count, index.built_s + graph_s, [], [], [], 0, 0
    )
    planner = DefaultPlanner()
    for a, b in _query_pairs(blocked, count):
        problem = PlanningProblem(grid, blocked, clearance, a, b)
        out.astar_s.append(_tcod_astar_s(blocked, a, b))
        t0 = time.perf_counter()
        result = planner.plan(problem)
        out.plan_s.append(time.perf_counter() - t0)
        if result.path is None:
            continue
        pts = result.path.points_m
        out.collisions += int((~segments_free(blocked, grid, pts[:-1], pts[1:])).sum())
        out.exact += int(result.stats.get("exact", 0.0) == 1.0)
        if not with_oracle:  # the unbudgeted bulk graph takes minutes on the largest maps
            continue
        oracle = shortest_path(
            blocked,
            grid,
            a,
            b,
            result.path.length_m + 1e-6,
            max_work=math.inf,
            astar_max_candidates=0,
        )
        if oracle is not None and oracle.length_m > 0:
            out.length_ratios.append(result.path.length_m / oracle.length_m)
        else:
            out.unmatched += 1
    return out


def _times_cells(t: MapTimes) -> str:
    worst_len = f"{max(t.length_ratios):.6f}" if t.length_ratios else "n/a"
    if t.unmatched:
        worst_len += f" ({t.unmatched} without an oracle length)"
    return (
        f"{t.corners:,} | {t.queries} | {t.preprocess_s:.4f} | {statistics.median(t.plan_s):.4f} "
        f"| {statistics.median(t.ratios):.1f} | {max(t.ratios):.1f} "
        f"| {statistics.median(t.astar_s):.4f} | {t.exact} / {t.queries} | {worst_len} "
        f"| {t.collisions}"
    )


def _family_cells(maps: list[MapTimes]) -> str:
    """Median of the maps' median ratios, the worst query, the slowest preprocessing, the worst
    length; and whether the family meets the targets."""
    median_ratio = statistics.median(statistics.median(t.ratios) for t in maps)
    worst_ratio = max(max(t.ratios) for t in maps)
    lengths = [r for t in maps for r in t.length_ratios]
    worst_len = max(lengths) if lengths else math.nan
    unmatched = sum(t.unmatched for t in maps)
    collisions = sum(t.collisions for t in maps)
    queries = sum(t.queries for t in maps)
    met = (
        median_ratio <= TARGET_MEDIAN_OVER_ASTAR
        and worst_len <= TARGET_LENGTH_OVER_ORACLE
        and collisions == 0
        and unmatched == 0
    )
    return (
        f"{sum(t.corners for t in maps):,} | {queries} "
        f"| {max(t.preprocess_s for t in maps):.4f} (max) "
        f"| {statistics.median(statistics.median(t.plan_s) for t in maps):.4f} "
        f"| **{median_ratio:.1f}** | {worst_ratio:.1f} "
        f"| {statistics.median(statistics.median(t.astar_s) for t in maps):.4f} "
        f"| {sum(t.exact for t in maps)} / {queries} | {worst_len:.6f} | {collisions} "
        f"| {'yes' if met else 'no'}"
    )


def family_rows(quick: bool = False) -> list[str]:
    """Per published map and per family (a summary row after the family's maps)."""
    count = MOVINGAI_QUERIES_QUICK if quick else MOVINGAI_QUERIES
    rows = [
        "| family | map | cells | corners | queries | preprocess s | 2D stage median s "
        "| / A* median | / A* worst | A* median s | exact | length / oracle (worst) | collisions "
        "| target met |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for family, names in MOVINGAI_FAMILIES:
        measured = []
        for name in names:
            print(f"{family}: {name} ...", file=sys.stderr, flush=True)
            blocked = _movingai_raw(name)
            times = measure_map(blocked, count, with_oracle=True)
            measured.append(times)
            nx, ny = blocked.shape
            rows.append(f"| {family} | {name} | {nx} x {ny} | {_times_cells(times)} | |")
        rows.append(
            f"| **{family}** | median of {len(names)} map(s) | | {_family_cells(measured)} |"
        )
    return rows


def scaling_rows(quick: bool = False) -> list[str]:
    """random-32-32-20 as published, upscaled (cells grow, corners stay) and tiled (corners
    grow), and two large street grids."""
    raw = _movingai_raw()
    maps: list[tuple[str, np.ndarray, int, bool]] = [
        ("random-32-32-20 (Moving AI, as published)", raw, 40, True),
        ("  upscaled x4 (128^2, cells grow)", np.kron(raw, np.ones((4, 4), dtype=bool)), 10, True),
        ("  tiled 8 x 8 (256^2, corners grow)", np.tile(raw, (8, 8)), 10, True),
    ]
    if not quick:
        maps += [
            ("  upscaled x16 (512^2)", np.kron(raw, np.ones((16, 16), dtype=bool)), 5, True),
            ("  tiled 16 x 16 (512^2)", np.tile(raw, (16, 16)), 5, True),
            ("  tiled 32 x 32 (1024^2)", np.tile(raw, (32, 32)), 3, False),
        ]
        maps.append(("street grid 2048^2 (synthetic, see note)", street_grid_2048(), 5, False))
        city = city_case(1000, frozenset(), "").problem.blocked
        maps.append(("city 1 km tiled 2 x 2 (2000^2 streets)", np.tile(city, (2, 2)), 3, False))
    rows = [
        "| map | corners | queries | preprocess s | 2D stage median s | / A* median | / A* worst "
        "| A* median s | exact | length / oracle (worst) | collisions |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, blocked, count, with_oracle in maps:
        print(f"{name.strip()} ...", file=sys.stderr, flush=True)
        rows.append(f"| {name} | {_times_cells(measure_map(blocked, count, with_oracle))} |")
    return rows


def movingai_rows(quick: bool = False) -> list[str]:
    """The published maps by family, then the scaling: the 2D stage's query time over tcod's A*
    on the same pairs, the per-map preprocessing, and the length over the exact oracle (the bulk
    taut graph, a construction independent of the compiled A*)."""
    raw = _movingai_raw()
    # numba's code is loaded (or compiled) by a first query; its cost is in compile_rows.
    warm = PlanningProblem(
        GridSpec(raw.shape, 1.0), raw, clearance_field_m(raw, 1.0), *_query_pairs(raw, 1)[0]
    )
    DefaultPlanner().plan(warm)
    return [
        *family_rows(quick),
        "",
        "Scaling (cells grow when upscaled, corners grow when tiled):",
        "",
        *scaling_rows(quick),
    ]


COLD_SNIPPET = """
import time, numpy as np
t0 = time.perf_counter()
from scoutgcs.planning.path2d.default import DefaultPlanner
from scoutgcs.planning.path2d.base import PlanningProblem
from scoutgcs.planning.geometry import clearance_field_m
from scoutgcs.trajectory import GridSpec
b = np.zeros((40, 40), dtype=bool); b[20, 5:35] = True
p = PlanningProblem(GridSpec(b.shape, 1.0), b, clearance_field_m(b, 1.0), (5.5, 20.5), (35.5, 22.5))
t1 = time.perf_counter(); DefaultPlanner().plan(p); t2 = time.perf_counter()
DefaultPlanner().plan(p); t3 = time.perf_counter()
print(f"{t1 - t0:.2f} {t2 - t1:.2f} {t3 - t2:.4f}")
"""


def compile_rows() -> list[str]:
    """numba's compile cost: a first query in a fresh process with an empty cache, then with
    the cache numba wrote (``cache=True``), then a second query in the same process."""
    import os
    import subprocess
    import tempfile

    out = ["| numba cache | import s | first query s | second query s |", "|---|---|---|---|"]
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        for label in ("empty (cold)", "written by the run above (warm)"):
            done = subprocess.run(
                [sys.executable, "-c", COLD_SNIPPET],
                env=env,
                capture_output=True,
                text=True,
                check=True,
            )
            imp, first, second = done.stdout.split()
            out.append(f"| {label} | {imp} | {first} | {second} |")
    return out


def write_results(table: str) -> None:
    from sections import write_section  # bench/ is on sys.path when a bench runs as a script

    write_section("planner", "2D planners", table)


SUB_START = "<!-- planner:3d:start -->"
SUB_END = "<!-- planner:3d:end -->"


def three_d_block() -> str:
    """The 3D decision table (bench/scenes3d.py), between its own markers inside this section."""
    sys.path.insert(0, str(Path(__file__).parent))
    import scenes3d

    print("3D scenes ...", file=sys.stderr, flush=True)
    lines = ["", "3D decisions (--cost time) on scenes built for them:", "", *scenes3d.rows()]
    return "\n".join([SUB_START, *lines, SUB_END])


def current_block() -> str:
    """This section's text as it stands in RESULTS.md (empty if none)."""
    text = RESULTS.read_text() if RESULTS.exists() else ""
    if START_MARK not in text or END_MARK not in text:
        return ""
    return text.split(START_MARK, 1)[1].split(END_MARK, 1)[0].strip("\n")


def replace_3d(block: str, three_d: str) -> str:
    if SUB_START in block and SUB_END in block:
        head, rest = block.split(SUB_START, 1)
        return head + three_d + rest.split(SUB_END, 1)[1]
    return block + "\n\n" + three_d


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="small maps only")
    parser.add_argument(
        "--only-3d", action="store_true", help="rerun the 3D table only, keeping the 2D tables"
    )
    parser.add_argument(
        "--movingai",
        action="store_true",
        help="only the Moving AI table against tcod's A* and the exact oracle, and numba's "
        "compile cost",
    )
    args = parser.parse_args(argv)
    if args.movingai:
        from sections import write_section

        load = os.getloadavg()
        lines = [*movingai_rows(args.quick), "", *compile_rows()]
        if not args.quick:
            print("pipeline ...", file=sys.stderr, flush=True)
            lines += ["", "End-to-end (bench/planner.py's pipeline rows):", ""]
            lines += pipeline_rows((1000, 4000))
        lines += [
            "",
            "Published maps: tests/data/maps/movingai/ and movingai_random-32-32-20.map "
            "(provenance in tests/data/README.md); a family's row gives the median of its maps' "
            "median ratios, the worst query of all, the slowest preprocessing and the worst "
            f"length. Target: median <= {TARGET_MEDIAN_OVER_ASTAR:g} x A* per family, length "
            f"<= {TARGET_LENGTH_OVER_ORACLE} x the oracle, no collisions. "
            f"{MOVINGAI_QUERIES} queries per published map ({MOVINGAI_QUERIES_QUICK} with "
            "--quick). No Moving AI .scen files ship, so the pairs are drawn: "
            "same process, same pairs (cell centres from the largest free component, seed "
            f"{MOVINGAI_PAIRS_SEED}), 1 m cells, no inflation. 2D stage = DefaultPlanner.plan "
            "with the map's corner index built (preprocess s, once per map) and numba's code "
            "loaded. A* = tcod.path.AStar (C, 8-connected, diagonal sqrt 2), building its graph "
            "from the grid in every query. Oracle = the bulk taut graph without a work budget "
            "(tautgraph; it shares no search code with the compiled A*). Load average during "
            f"the run: {load[0]:.1f} / {load[1]:.1f} / {load[2]:.1f} on 2 cores shared with "
            "other work.",
        ]
        table = "\n".join(lines)
        write_section("planner-movingai", "2D planner on Moving AI maps against tcod's A*", table)
        print(table)
        return 0
    if args.only_3d:
        table = replace_3d(current_block(), three_d_block())
        write_results(table)
        print(table)
        return 0
    slow_skip = frozenset({"seed", "astar8", "rrtstar", "bitstar", "mcp8", "reference"})
    builders: list[Callable[[], Case]] = [
        lambda: random_case(100, seed=1),
        # Seeds the planner was never tuned on.
        lambda: random_case(100, seed=41),
        lambda: random_case(100, seed=57),
        movingai_case,
        u_trap_case,
        enclosed_case,
    ]
    if not args.quick:
        builders += [
            maze_case,
            lambda: maze_case(seed=23),
            lambda: random_case(
                1000,
                seed=2,
                skip=frozenset({"seed", "rrtstar", "bitstar"}),
                note="250k scattered obstacle cells: too slow for these",
            ),
            lambda: city_case(1000, frozenset(), ""),
            lambda: city_case(1000, frozenset({"seed"}), "", seed=9),
            lambda: city_case(4000, slow_skip - {"reference"}, "16M cells: baselines too slow"),
        ]
    available = planners()
    rows = [
        "| map | planner | success | collisions (inflated / footprint legs) | length m "
        "| / optimum | min clearance m | waypoints | time s (median) | worst s | peak MiB |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for build in builders:
        case = build()
        print(f"{case.name} ...", file=sys.stderr, flush=True)
        rows += run_case(case, available)
    print("pipeline ...", file=sys.stderr, flush=True)
    sizes = PIPELINE_SIZES_M if not args.quick else PIPELINE_SIZES_M[:1]
    pipeline = ["", "End-to-end pipeline (default settings, map load excluded):", ""]
    pipeline += pipeline_rows(sizes)
    notes = [
        "",
        f"Inflation {RADIUS_M} m (maze 1 m, random maps none); city footprint = band projection "
        "(35 m band, 5 m vertical clearance). OMPL: "
        f"{OMPL_BUDGET_S} s budget, path-length objective, motion checks every 1/4 cell; its C++ "
        "memory is not seen by tracemalloc. Optimum: the exact shortest length "
        "(scoutgcs.planning.path2d.visgraph: A* over few corners, the bulk taut graph of "
        "tautgraph over many; bounded by the shortest collision-free baseline path of the run, "
        "not the default plan; checked in the tests against a brute-force visibility graph, "
        f"a GEOS visibility graph and an analytic optimum), or the best known where more than "
        f"{REFERENCE_MAX_CANDIDATES:,} corners are in reach. "
        "Ratios below 1 belong to paths that cut corners (collisions > 0). "
        "Collisions count legs that fail segments_free on the inflated grid / the raw footprint.",
    ]
    table = "\n".join(rows + notes + pipeline)
    if not args.quick:
        table = replace_3d(table, three_d_block())
    write_results(table)
    print(table)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
