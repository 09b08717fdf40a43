"""Speed held: the city routes and the city survey, on a baseline tree and on this one, in one run.

Earlier issues set end-to-end targets (1 km city route ≤ 0.3 s, 4 km city route ≤ 1.5 s, survey of
the 1 km city ≤ 2 s). Each tree is measured in its own fresh processes, the two trees taking turns,
so both see the same machine in the same minutes; the baseline is checked out into a temporary git
worktree (default: the commit this round started from). Run: ``python bench/speed_held.py
[--baseline REV]``; it writes the "speed-held" section of bench/RESULTS.md.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

from sections import write_section

ROOT = Path(__file__).resolve().parents[1]
ROUTE_REPEATS = 5
"""Timed plans per city size and tree, after one warm-up plan."""
SURVEY_REPEATS = 3
"""Timed ``scoutgcs survey`` processes per tree (each a fresh process), after one warm-up."""
ROUNDS = 2
"""Turns each tree takes; the medians pool every turn."""
TARGETS = {"1 km city route": 0.3, "4 km city route": 1.5, "survey, 1 km city": 2.0}


def measure_routes() -> dict[str, list[float]]:
    """In this process (the tree on PYTHONPATH): end-to-end route times on the 1 and 4 km city."""
    sys.path.insert(0, str(Path.cwd() / "bench"))
    from planner import RADIUS_M, _nearest_free

    from scoutgcs.app.pipeline import blocked_footprint, plan_outcome
    from scoutgcs.config import PlannerSettings, VehicleLimits
    from scoutgcs.maps import load_map

    vehicle, settings = VehicleLimits(radius_m=RADIUS_M), PlannerSettings()
    out: dict[str, list[float]] = {}
    for size_m in (1000, 4000):
        m = load_map(f"builtin:city-block?size={size_m}")
        _, blocked = blocked_footprint(m, vehicle, settings)
        ground = blocked | (m.heightmap_m > 0)
        s = _nearest_free(ground, m.resolution_m, (0.02 * size_m, 0.02 * size_m))
        t = _nearest_free(ground, m.resolution_m, (0.98 * size_m, 0.97 * size_m))
        times = []
        for _ in range(ROUTE_REPEATS + 1):
            times.append(
                float(plan_outcome(m, s, t, vehicle=vehicle, settings=settings).metrics[
                    "pipeline_time_s"
                ])
            )  # fmt: skip
        out[f"{size_m // 1000} km city route"] = times[1:]
    return out


def _survey_s(tree: Path, outdir: Path) -> float:
    cmd = [
        sys.executable, "-m", "scoutgcs", "survey", "--map", "builtin:city-block?size=1000",
        "--area", "0,0;1000,0;1000,1000;0,1000", "--start", "5,5",
        "--origin", "47.397742,8.545594,488", "-o", str(outdir / "s.plan"), "--json",
    ]  # fmt: skip
    proc = subprocess.run(cmd, cwd=tree, env=_env(tree), capture_output=True, text=True)
    if proc.returncode != 0:
        raise SystemExit(f"survey on {tree.name} failed: {proc.stderr.strip()[-300:]}")
    doc = json.loads(proc.stdout)
    return float(doc["plan_time_s"])


def _env(tree: Path) -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(tree)
    return env


def _routes(tree: Path) -> dict[str, list[float]]:
    code = "import json, speed_held; print(json.dumps(speed_held.measure_routes()))"
    proc = subprocess.run(
        [sys.executable, "-c", f"import sys; sys.path.insert(0, {str(ROOT / 'bench')!r}); {code}"],
        cwd=tree,
        env=_env(tree),
        capture_output=True,
        text=True,
    )
    if proc.returncode != 0:
        raise SystemExit(f"routes on {tree.name} failed: {proc.stderr.strip()[-300:]}")
    result: dict[str, list[float]] = json.loads(proc.stdout.strip().splitlines()[-1])
    return result


def measure(trees: dict[str, Path]) -> dict[str, dict[str, list[float]]]:
    """Every case on every tree, the trees taking turns ``ROUNDS`` times."""
    got: dict[str, dict[str, list[float]]] = {name: {} for name in trees}
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(ROUNDS):
            for name, tree in trees.items():
                print(f"{name}: routes ...", file=sys.stderr, flush=True)
                for case, times in _routes(tree).items():
                    got[name].setdefault(case, []).extend(times)
                print(f"{name}: survey ...", file=sys.stderr, flush=True)
                _survey_s(tree, Path(tmp))  # warm-up: numba's cache, imports
                for _ in range(SURVEY_REPEATS):
                    got[name].setdefault("survey, 1 km city", []).append(_survey_s(tree, Path(tmp)))
    return got


def table(got: dict[str, dict[str, list[float]]], baseline: str, load: tuple[float, ...]) -> str:
    base, head = got["baseline"], got["this tree"]
    rows = [
        f"The tree at {baseline} (baseline) and this tree, measured in turns in one run "
        f"({ROUNDS} turns each; routes: median of {ROUTE_REPEATS} plans a turn after a warm-up, "
        f"`plan_outcome` on the built-in city with the default time objective; survey: "
        f"`scoutgcs survey` of the 1 km city's 1 km², median of {SURVEY_REPEATS} fresh "
        "processes a turn after a warm-up, its reported plan time). Load average "
        f"{load[0]:.1f} / {load[1]:.1f} / {load[2]:.1f} at the end, on 2 cores.",
        "",
        "| case | baseline median s (worst) | this tree median s (worst) | ratio | target | met |",
        "|---|---|---|---|---|---|",
    ]
    for case, target in TARGETS.items():
        b, h = base[case], head[case]
        bm, hm = statistics.median(b), statistics.median(h)
        rows.append(
            f"| {case} | {bm:.3f} ({max(b):.3f}) | {hm:.3f} ({max(h):.3f}) | {hm / bm:.2f} "
            f"| ≤ {target:g} s | {'yes' if hm <= target else 'no'} |"
        )
    return "\n".join(rows)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--baseline", default="c2ae547", help="git revision to compare against")
    args = parser.parse_args(argv)
    started = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        base_tree = Path(tmp) / "baseline"
        subprocess.run(
            ["git", "worktree", "add", "-q", "--detach", str(base_tree), args.baseline],
            cwd=ROOT,
            check=True,
        )
        try:
            got = measure({"baseline": base_tree, "this tree": ROOT})
        finally:
            subprocess.run(
                ["git", "worktree", "remove", "--force", str(base_tree)], cwd=ROOT, check=False
            )
    text = table(got, args.baseline, os.getloadavg())
    print(text)
    write_section("speed-held", "Speed held through this round's changes", text)
    print(f"({time.perf_counter() - started:.0f} s)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
