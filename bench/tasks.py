"""Scouting tasks against baselines: survey lanes, site ordering (run: python bench/tasks.py).

Survey: our planner against QGroundControl's survey rule, re-implemented here (parallel
transects at the lane spacing and angle, clipped to the polygon, a turnaround beyond each end,
joined end to end, no obstacles), on the same polygons and camera. Counted for both: lanes, total
length, coverage of the flyable area, legs that collide (inflated footprint at the scouting
height), and the length bound of the targets: (flyable area / spacing) x 1.15 + transit.

Sites: our order (exact Held-Karp up to 10 sites, 2-opt + Or-opt beyond) against OR-tools'
routing solver (guided local search, long time limit) on the same flown-distance table; the
time of ours includes the distance fields (one Dijkstra per site on the 1 km city).

Results go into bench/RESULTS.md between the tasks markers; other sections are kept.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import re
import statistics
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from shapely.geometry import LineString, Polygon, box

from scoutgcs.app.pipeline import blocked_footprint
from scoutgcs.config import PlannerSettings, VehicleLimits
from scoutgcs.maps import load_map
from scoutgcs.maps.base import ObstacleMap
from scoutgcs.planning.geometry import segments_free
from scoutgcs.tasks.coverage import coverage_report, swaths
from scoutgcs.tasks.lanes import Lane, axes
from scoutgcs.tasks.survey import SurveyRequest, fly_survey, lay_survey

RESULTS = Path(__file__).with_name("RESULTS.md")
QGC_TURNAROUND_M = 10.0
"""QGroundControl's default turnaround distance beyond the polygon at each transect end."""
LENGTH_BOUND_FACTOR = 1.15
SURVEY_REPEATS = 5


@dataclass(frozen=True)
class SurveyCase:
    name: str
    map_source: str
    area: Polygon
    start_m: tuple[float, float]
    angle_deg: float | None


def qgc_survey(
    area: Polygon, spacing_m: float, angle_deg: float, start_m: tuple[float, float]
) -> tuple[list[Lane], np.ndarray]:
    """QGroundControl's rule: transects across the whole polygon, turnarounds outside, no map."""
    along, across = axes(angle_deg)
    coords = np.asarray(area.exterior.coords)
    u, v = coords @ along, coords @ across
    width = float(v.max() - v.min())
    n = max(1, math.ceil(width / spacing_m))
    first = float(v.min()) + (width - (n - 1) * spacing_m) / 2
    lanes: list[Lane] = []
    for row in range(n):
        off = first + row * spacing_m
        line = LineString(
            [off * across + (u.min() - 1) * along, off * across + (u.max() + 1) * along]
        )
        seg = area.intersection(line)
        if seg.is_empty or seg.length == 0:
            continue
        # A concave polygon cuts a transect in pieces; QGC flies it from end to end.
        pts = np.asarray([c for g in getattr(seg, "geoms", [seg]) for c in g.coords])
        s = pts @ along
        a, b = pts[np.argmin(s)], pts[np.argmax(s)]
        lanes.append(Lane((float(a[0]), float(a[1])), (float(b[0]), float(b[1])), row, 0))
    path = [np.asarray(start_m)]
    for k, lane in enumerate(lanes):
        a, b = np.asarray(lane.a_m), np.asarray(lane.b_m)
        if k % 2:
            a, b = b, a
        d = (b - a) / max(np.linalg.norm(b - a), 1e-9)
        path += [a - QGC_TURNAROUND_M * d, a, b, b + QGC_TURNAROUND_M * d]
    path.append(np.asarray(start_m))
    return lanes, np.asarray(path)


def _collisions(m: ObstacleMap, blocked: np.ndarray, path: np.ndarray) -> int:
    """Legs that cross the inflated footprint (what the vehicle would fly into at this height)."""
    a, b = path[:-1], path[1:]
    inside = m.grid.contains(a) & m.grid.contains(b)
    free = segments_free(blocked, m.grid, a, b)
    return int(np.sum(inside & ~free))


def _length(path: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(path[:, :2], axis=0), axis=1).sum())


def survey_rows(cases: list[SurveyCase]) -> list[str]:
    rows = [
        "| area | method | lanes | cells | length km | bound km | coverage % | collisions "
        "| plan s median (worst) | stages s (last run) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    vehicle, planner = VehicleLimits(), PlannerSettings()
    for case in cases:
        print(f"survey {case.name} ...", file=sys.stderr, flush=True)
        m = load_map(case.map_source)
        raw, blocked = blocked_footprint(m, vehicle, planner)
        request = SurveyRequest(case.area, case.start_m, lane_angle_deg=case.angle_deg)
        times, stage = [], (0.0, 0.0)
        for _ in range(SURVEY_REPEATS):
            t0 = time.perf_counter()
            survey = lay_survey(m, request, vehicle=vehicle, settings=planner)
            t1 = time.perf_counter()
            flight = fly_survey(
                m, survey, range(len(survey.order)), vehicle=vehicle, settings=planner
            )
            times.append(time.perf_counter() - t0)
            stage = (t1 - t0, time.perf_counter() - t1)
        cov = survey.coverage_of([flight])
        route = flight.route
        transit_m = route.length_m - route.work_length_m
        bound_km = (LENGTH_BOUND_FACTOR * cov.flyable_m2 / survey.spacing_m + transit_m) / 1000
        collisions = _collisions(m, blocked, route.path3d.xy_m)
        assert route.report.ok
        rows.append(
            f"| {case.name} | scoutgcs | {len(survey.order)} | {len(survey.layout.cells)} "
            f"| {route.path3d.horizontal_length_m / 1000:.2f} | {bound_km:.2f} "
            f"| {100 * cov.fraction:.2f} | {collisions} (3D check ok) "
            f"| {statistics.median(times):.2f} ({max(times):.2f}) "
            f"| {stage[0]:.2f} lanes, {stage[1]:.2f} flight ({route.stage_s['transits']:.2f} "
            f"transits, {route.stage_s['altitude']:.2f} altitude, "
            f"{route.stage_s['verify']:.2f} 3D check) |"
        )
        lanes, path = qgc_survey(case.area, survey.spacing_m, survey.layout.angle_deg, case.start_m)
        qcov = coverage_report(
            case.area,
            m.grid,
            raw,
            swaths(lanes, survey.layout.angle_deg, survey.footprint_m),
            survey.edge_margin_m,
        )
        rows.append(
            f"| {case.name} | QGC rule | {len(lanes)} | 1 | {_length(path) / 1000:.2f} | – "
            f"| {100 * qcov.fraction:.2f} | {_collisions(m, blocked, path)} legs | – | – |"
        )
    return rows


def survey_cases(quick: bool) -> list[SurveyCase]:
    hexagon = Polygon(
        [(500 + 380 * math.cos(t), 500 + 380 * math.sin(t)) for t in np.arange(6) * math.pi / 3]
    )
    small = [
        SurveyCase("220 m city, whole map", "builtin:city-block", box(0, 0, 220, 220), (5, 5), None)
    ]
    if quick:
        return small
    return [
        *small,
        SurveyCase(
            "1 km² over the 1 km city",
            "builtin:city-block?size=1000",
            box(0, 0, 1000, 1000),
            (5, 5),
            None,
        ),
        SurveyCase(
            "0.38 km² hexagon, lanes at 30 deg",
            "builtin:city-block?size=1000",
            hexagon,
            (5, 5),
            30.0,
        ),
    ]


def write_results(table: str) -> None:
    from sections import write_section  # bench/ is on sys.path when a bench runs as a script

    write_section("tasks", "Scouting tasks", table)


def ortools_order(table: np.ndarray, time_limit_s: float) -> list[int]:
    """OR-tools' best path start -> all sites -> end within ``time_limit_s`` (centimetre costs)."""
    from ortools.constraint_solver import pywrapcp, routing_enums_pb2

    n = len(table)
    manager = pywrapcp.RoutingIndexManager(n, 1, [0], [n - 1])
    routing = pywrapcp.RoutingModel(manager)
    cm = np.round(table * 100).astype(np.int64)

    def cost(i: int, j: int) -> int:
        return int(cm[manager.IndexToNode(i), manager.IndexToNode(j)])

    routing.SetArcCostEvaluatorOfAllVehicles(routing.RegisterTransitCallback(cost))
    params = pywrapcp.DefaultRoutingSearchParameters()
    params.first_solution_strategy = routing_enums_pb2.FirstSolutionStrategy.PATH_CHEAPEST_ARC
    params.local_search_metaheuristic = (
        routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH
    )
    params.time_limit.FromMilliseconds(int(time_limit_s * 1000))
    solution = routing.SolveWithParameters(params)
    order, index = [], routing.Start(0)
    while not routing.IsEnd(index):
        node = manager.IndexToNode(index)
        if node != 0:
            order.append(node)
        index = solution.Value(routing.NextVar(index))
    return order


def _free_sites(
    blocked: np.ndarray, m: ObstacleMap, k: int, seed: int
) -> list[tuple[float, float]]:
    from scipy import ndimage

    labels, _ = ndimage.label(~blocked)
    main = labels == np.bincount(labels.ravel())[1:].argmax() + 1
    cells = np.argwhere(main)
    rng = np.random.default_rng(seed)
    picked = cells[rng.choice(len(cells), size=k, replace=False)]
    return [tuple(map(float, m.grid.cell2metres(c))) for c in picked]  # type: ignore[misc]


def sites_rows(quick: bool) -> list[str]:
    from scoutgcs.tasks.sites import best_order, distance_table, exact_order, route_length_m

    rows = [
        "| map | sites | ours m | OR-tools m (limit) | ours / OR-tools | exact m "
        "| ours s (fields + order) | OR-tools s |",
        "|---|---|---|---|---|---|---|---|",
    ]
    source = "builtin:city-block" if quick else "builtin:city-block?size=1000"
    cases = [(8, 5.0), (20, 5.0)] if quick else [(8, 30.0), (50, 30.0)]
    m = load_map(source)
    vehicle, planner = VehicleLimits(), PlannerSettings()
    _, blocked = blocked_footprint(m, vehicle, planner)
    for k, limit_s in cases:
        print(f"sites k={k} ...", file=sys.stderr, flush=True)
        sites = _free_sites(blocked, m, k + 1, seed=k)
        start, sites = sites[0], sites[1:]
        t0 = time.perf_counter()
        table = distance_table(blocked, m.grid, start, sites, start).metres
        t1 = time.perf_counter()
        ours = best_order(table)
        t2 = time.perf_counter()
        t3 = time.perf_counter()
        theirs = ortools_order(table, limit_s)
        t4 = time.perf_counter()
        ours_m, theirs_m = route_length_m(table, ours), route_length_m(table, theirs)
        exact = f"{route_length_m(table, exact_order(table)):.0f}" if k <= 12 else "–"
        rows.append(
            f"| {source.split(':')[1]} | {k} | {ours_m:.0f} | {theirs_m:.0f} ({limit_s:g} s) "
            f"| {ours_m / theirs_m:.4f} | {exact} | {t1 - t0:.2f} + {t2 - t1:.2f} "
            f"| {t4 - t3:.1f} |"
        )
    return rows


FLEET_LOSS = 0.1
FLEET_REPEATS = 5


def _bench_mission_file(directory: Path, waypoints: int) -> str:
    from scoutgcs.config import MissionSettings
    from scoutgcs.mission.formats import write_mission
    from scoutgcs.mission.geo import GeoOrigin
    from scoutgcs.mission.items import expand_mission

    k = np.arange(waypoints)
    path = np.column_stack([10.0 + 5.0 * k, np.where(k % 2, 200.0, 10.0), np.full(waypoints, 35.0)])
    mission = expand_mission(path, GeoOrigin(47.3977, 8.5456, 488.0), MissionSettings(fence=False))
    out = directory / f"bench-{waypoints}.plan"
    write_mission(out, mission)
    return str(out)


@contextlib.contextmanager
def _fake_fleet_process(n: int, seed: int) -> Iterator[list[str]]:
    """``scoutgcs fake-autopilot --vehicles n`` in a child process; yields the URLs to dial."""
    import random
    import subprocess

    base = random.Random(seed).randrange(20000, 60000, 10)
    cmd = [
        sys.executable,
        "-c",
        "from scoutgcs.cli import run; run()",
        "fake-autopilot",
        "--listen",
        f"udpin:127.0.0.1:{base}",
        "--vehicles",
        str(n),
        "--loss",
        str(FLEET_LOSS),
        "--seed",
        str(seed),
    ]
    proc = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stderr is not None
        urls = []
        while len(urls) < n:
            line = proc.stderr.readline()
            if not line:
                raise RuntimeError(f"fake-autopilot ended early (exit {proc.poll()})")
            found = re.search(r"serving on udpin:([\d.]+):(\d+)", line)
            if found:
                urls.append(f"udpout:{found.group(1)}:{found.group(2)}")
        yield urls
    finally:
        proc.terminate()
        proc.wait(timeout=10)


def fleet_rows(quick: bool) -> list[str]:
    import tempfile

    from scoutgcs.fleet.upload import VehicleJob, upload_fleet
    from scoutgcs.mission.items import MissionType

    waypoints = 40 if quick else 120
    repeats = 2 if quick else FLEET_REPEATS
    rows = [
        "| vehicles | loss each way | items each | wall time s (median) | / one vehicle "
        "| all verified |",
        "|---|---|---|---|---|---|",
    ]
    with tempfile.TemporaryDirectory() as tmp:
        plan = _bench_mission_file(Path(tmp), waypoints)
        medians: dict[int, float] = {}
        for n in (1, 3):
            print(f"fleet {n} vehicles ...", file=sys.stderr, flush=True)
            times, ok, items = [], True, 0
            for r in range(repeats):
                # The vehicles run in their own process, as real ones would: our process then
                # holds only the ground station's side of every link.
                with _fake_fleet_process(n, seed=100 * r) as urls:
                    jobs = [VehicleJob(plan, url) for url in urls]
                    t0 = time.perf_counter()
                    results = upload_fleet(jobs, (MissionType.MISSION,), timeout_s=5.0)
                    times.append(time.perf_counter() - t0)
                    ok &= all(res.ok for res in results)
                    items = results[0].items
            medians[n] = statistics.median(times)
            rows.append(
                f"| {n} | {FLEET_LOSS:.0%} | {items} | {medians[n]:.2f} "
                f"| {medians[n] / medians[1]:.2f} | {'yes' if ok else 'NO'} |"
            )
    return rows


SECTIONS: dict[str, Callable[[bool], list[str]]] = {
    "survey": lambda quick: survey_rows(survey_cases(quick)),
    "sites": sites_rows,
    "fleet": fleet_rows,
}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="small cases only")
    parser.add_argument(
        "--only", choices=sorted(SECTIONS), help="run one section (printed, not written)"
    )
    args = parser.parse_args(argv)
    rows: list[str] = []
    for name, run in SECTIONS.items():
        if args.only and name != args.only:
            continue
        rows += [f"**{name}**", "", *run(args.quick), ""]
    rows.append(
        "Survey: default camera (70 x 55 deg), 35 m, side overlap 0.6, front 0.7; coverage = "
        "flyable cells seen by some picture (ours: the pictures ArduPilot's distance trigger takes "
        "on the flight, each seeing the ground and overflown roofs from its height above them; "
        "QGC rule: lane swaths at the scouting height, as if the ground were flat); collisions = "
        "legs crossing the inflated footprint at the scouting height; "
        "bound = 1.15 x flyable area / spacing + transit; "
        f"plan s = lanes and the verified flight, median and worst of {SURVEY_REPEATS} runs in one "
        "process (the flight's stages: transits planned, altitude QP, 3D check on the map). "
        "QGC-rule lanes run across the whole polygon and count one per transect; ours count "
        "lane pieces between tall obstacles. Fields2Cover: `pip install fields2cover` does not "
        "build here (its CMake build cannot find TinyXML2), so it is not compared. "
        "Fleet: `fake-autopilot --vehicles N` in its own process (one fake per vehicle on "
        "127.0.0.1, each dropping 10 % of the messages in each direction); upload and readback "
        "of one mission per vehicle, in parallel; median of the runs."
    )
    table = "\n".join(rows)
    if not args.only:  # a partial run would drop the other sections from the file
        write_results(table)
    print(table)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
