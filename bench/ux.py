"""What the seed method's reduction buys: mission waypoints, stepwise (as published) vs reduced.

Run ``python bench/ux.py`` (a few seconds; ``--quick`` plans fewer maps). Each reached seed plan is
planned twice in the same run, with the published stepwise walk (``reduce=False``, the baseline)
and with the reduction; the table compares waypoint counts, path lengths and planning times
(medians and worst cases). It goes into bench/RESULTS.md between the ux markers; the rest of that
file is kept.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

from scoutgcs.app.pipeline import blocked_footprint
from scoutgcs.config import PlannerSettings, VehicleLimits
from scoutgcs.maps import load_map
from scoutgcs.planning.geometry import clearance_field_m
from scoutgcs.planning.path2d.base import PlanningProblem, PlanResult, PlanStatus
from scoutgcs.planning.path2d.seed import SeedPlanner

RESULTS = Path(__file__).with_name("RESULTS.md")
REPEATS = 3
CASES = [
    ("builtin:city-block", (5.0, 5.0), (210.0, 205.0)),
    ("builtin:random?size=120&seed=1&fill=0.04", (2.5, 2.5), (117.5, 117.5)),
    ("builtin:random?size=120&seed=2&fill=0.04", (2.5, 117.5), (117.5, 2.5)),
    ("builtin:random?size=200&seed=3&fill=0.03", (2.5, 2.5), (197.5, 197.5)),
    ("builtin:random?size=200&seed=4&fill=0.03", (2.5, 100.0), (197.5, 100.0)),
]
QUICK_CASES = 2


def _problem(
    source: str, start: tuple[float, float], target: tuple[float, float]
) -> PlanningProblem:
    m = load_map(source)
    vehicle, settings = VehicleLimits(), PlannerSettings(method="seed")
    raw, blocked = blocked_footprint(m, vehicle, settings)
    clearance_m = clearance_field_m(raw, m.resolution_m)
    return PlanningProblem(m.grid, blocked, clearance_m, start, target)


def _timed(planner: SeedPlanner, problem: PlanningProblem) -> tuple[float, PlanResult]:
    times = []
    results = []
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        results.append(planner.plan(problem))
        times.append(time.perf_counter() - t0)
    return statistics.median(times), results[-1]


def run(quick: bool) -> str:
    rows = [
        "| map | stepwise waypoints | reduced waypoints | ratio | length ratio (reduced / "
        "stepwise) | plan time stepwise s | reduced s | time ratio |",
        "|---|---|---|---|---|---|---|---|",
    ]
    ratios, times = [], []
    for source, start, target in CASES[:QUICK_CASES] if quick else CASES:
        problem = _problem(source, start, target)
        t_step, stepwise = _timed(SeedPlanner(reduce=False), problem)
        t_red, reduced = _timed(SeedPlanner(), problem)
        if stepwise.status is not PlanStatus.REACHED or stepwise.path is None:
            rows.append(f"| `{source}` | {stepwise.status.value} | - | - | - | - | - | - |")
            continue
        a, b = stepwise.path, reduced.path
        assert b is not None
        ratio = len(b) / len(a)
        ratios.append(ratio)
        times.append(t_red / t_step)
        rows.append(
            f"| `{source}` | {len(a)} | {len(b)} | {ratio:.3f} | {b.length_m / a.length_m:.4f} | "
            f"{t_step:.3f} | {t_red:.3f} | {t_red / t_step:.2f} |"
        )
    if ratios:
        rows += [
            "",
            f"Reached plans: {len(ratios)}. Waypoints kept: median "
            f"{statistics.median(ratios):.3f}, worst {max(ratios):.3f} of the stepwise walk; "
            f"planning time with the reduction: median {statistics.median(times):.2f} x, "
            f"worst {max(times):.2f} x the stepwise planner's (median of {REPEATS} runs each). "
            "Radius 1 m, band projection, 35 m.",
        ]
    return "\n".join(rows)


def write_results(table: str) -> None:
    from sections import write_section  # bench/ is on sys.path when a bench runs as a script

    write_section("ux", "Seed method: mission waypoints after reduction", table)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="two maps only")
    args = parser.parse_args(argv)
    table = run(args.quick)
    print(table)
    write_results(table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
