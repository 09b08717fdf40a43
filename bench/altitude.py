"""Altitude QP benchmark: OSQP (the pipeline's solver) vs scipy SLSQP vs the exact O(n) envelope.

Run ``python bench/altitude.py`` (about a minute; ``--quick`` skips SLSQP). Profiles are seeded
city-like floors (ground 5 m, random blocks 10-60 m) at 1 m spacing with the paper's climb limit
(1 m per sqrt(2) m). The table goes into bench/RESULTS.md between the altitude markers; the rest
of that file is kept.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from scoutgcs.config import PAPER_CLIMB_STEP_M, PAPER_SCOUT_HEIGHT_M, PAPER_STEP_CELLS
from scoutgcs.planning.altitude import (
    altitude_envelope_solution,
    altitude_objective,
    solve_altitude_qp,
)

RESULTS = Path(__file__).with_name("RESULTS.md")
CEILING_M = 120.0
GROUND_FLOOR_M = 5.0
BLOCK_FLOOR_RANGE_M = (10.0, 60.0)
BLOCKS_PER_KM = 5
REPEATS = 5
SLSQP_REPEATS = 1
SEED = 7

Instance = dict[str, object]


def make_instance(n: int, rng: np.random.Generator) -> Instance:
    d = np.arange(n, dtype=np.float64)
    floors = np.full(n, GROUND_FLOOR_M)
    for _ in range(max(1, n * BLOCKS_PER_KM // 1000)):
        i = int(rng.integers(10, max(11, n - 30)))
        floors[i : i + int(rng.integers(3, 20))] = rng.uniform(*BLOCK_FLOOR_RANGE_M)
    return {
        "distance_m": d,
        "floor_m": floors,
        "ceiling_m": CEILING_M,
        "start_z_m": PAPER_SCOUT_HEIGHT_M,
        "target_z_m": PAPER_SCOUT_HEIGHT_M,
        "height_m": PAPER_SCOUT_HEIGHT_M,
        "max_slope": PAPER_CLIMB_STEP_M / PAPER_STEP_CELLS,
    }


def solve_slsqp(p: Instance) -> np.ndarray:
    from scipy.optimize import minimize

    d = np.asarray(p["distance_m"])
    f = np.asarray(p["floor_m"])
    h = float(p["height_m"])  # type: ignore[arg-type]
    s = float(p["max_slope"])  # type: ignore[arg-type]
    n = len(d)
    diff = np.diff(np.eye(n), axis=0)
    room = s * np.diff(d)
    cons = [
        {"type": "ineq", "fun": lambda z: room - diff @ z, "jac": lambda z: -diff},
        {"type": "ineq", "fun": lambda z: room + diff @ z, "jac": lambda z: diff},
    ]
    bounds = [(fi, CEILING_M) for fi in f]
    bounds[0] = (float(p["start_z_m"]),) * 2  # type: ignore[arg-type]
    bounds[-1] = (float(p["target_z_m"]),) * 2  # type: ignore[arg-type]
    res = minimize(
        lambda z: float(np.sum((z - h) ** 2)),
        np.clip(np.full(n, h), [b[0] for b in bounds], [b[1] for b in bounds]),
        jac=lambda z: 2.0 * (z - h),
        method="SLSQP",
        bounds=bounds,
        constraints=cons,
        options={"maxiter": 500, "ftol": 1e-10},
    )
    return np.asarray(res.x)


def timed(fn: Callable[[Instance], np.ndarray], p: Instance, repeats: int) -> tuple[float, float]:
    times = []
    z = np.zeros(0)
    for _ in range(repeats):
        t0 = time.perf_counter()
        z = fn(p)
        times.append(time.perf_counter() - t0)
    return statistics.median(times), altitude_objective(z, float(p["height_m"]))  # type: ignore[arg-type]


def run(quick: bool) -> list[str]:
    rng = np.random.default_rng(SEED)
    rows = [
        "| n | solver | median time (s) | objective (m²) | rel. gap to exact |",
        "|---:|---|---:|---:|---:|",
    ]
    cases: list[tuple[int, str, Callable[[Instance], np.ndarray], int]] = [
        (1_000, "OSQP + polish", lambda p: solve_altitude_qp(**p), REPEATS),  # type: ignore[arg-type]
        (1_000, "exact envelope", lambda p: altitude_envelope_solution(**p), REPEATS),  # type: ignore[arg-type]
        (10_000, "OSQP + polish", lambda p: solve_altitude_qp(**p), REPEATS),  # type: ignore[arg-type]
        (10_000, "exact envelope", lambda p: altitude_envelope_solution(**p), REPEATS),  # type: ignore[arg-type]
    ]
    if not quick:
        cases.insert(2, (1_000, "scipy SLSQP", solve_slsqp, SLSQP_REPEATS))
    instances = {n: make_instance(n, rng) for n in {c[0] for c in cases}}
    for n, name, fn, repeats in cases:
        p = instances[n]
        exact = altitude_objective(altitude_envelope_solution(**p), float(p["height_m"]))  # type: ignore[arg-type]
        t, obj = timed(fn, p, repeats)
        gap = abs(obj - exact) / max(exact, 1e-12)
        rows.append(f"| {n:,} | {name} | {t:.4f} | {obj:.6g} | {gap:.1e} |")
        print(rows[-1], file=sys.stderr)
    return rows


NOTE = (
    "Altitude QP (`python bench/altitude.py`): seeded city-like floors at 1 m spacing, climb limit "
    "1 m per 1.414 m. The exact envelope is the closed-form optimum (the test oracle); times are "
    "medians on a shared 2-core machine."
)


def write_results(rows: list[str]) -> None:
    from sections import write_section  # bench/ is on sys.path when a bench runs as a script

    write_section("altitude", "Altitude QP", "\n".join(["### Altitude QP", "", NOTE, "", *rows]))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="skip the slow SLSQP baseline")
    args = parser.parse_args()
    write_results(run(args.quick))


if __name__ == "__main__":
    main()
