"""Robustness bench: the fuzz corpus through the real CLI, one subprocess per malformed input.

Every case of :mod:`hostile_inputs.corpus` (malformed maps, path JSON, scenario TOML, .plan,
.waypoints, .geojson and command-line values) runs as ``scoutgcs ...`` in its own empty directory.
A case passes when it ends with an exit code of the CLI contract (0, 2, 3, 4), no traceback, at
most one line on stderr when it fails, within ``--timeout`` seconds and ``--max-rss-mb`` of peak
memory (the child's own ``ru_maxrss`` from ``wait4``), and without leaving temporary files. The
hostile-vehicle scenarios of ``bench/hostile_vehicles.py`` are summarised beside it when that
module is present. The table goes into bench/RESULTS.md between the robustness markers.

    python bench/robustness.py            # the whole corpus (several minutes of CPU)
    python bench/robustness.py --quick    # every fifth case
"""

from __future__ import annotations

import argparse
import importlib
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from collections import Counter
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "bench")]

from sections import write_section  # noqa: E402

from hostile_inputs.case import Case, make_base_files  # noqa: E402
from hostile_inputs.corpus import build_corpus  # noqa: E402
from scoutgcs.cli import main  # noqa: E402

CONTRACT_CODES = frozenset({0, 2, 3, 4})
"""Exit codes a file or argument can earn (5, a link failure, needs a vehicle)."""
TIMEOUT_S = 10.0
MAX_RSS_MB = 1024.0
ADDRESS_SPACE_CAP_BYTES = 4 * 2**30
"""RLIMIT_AS of each child: a safety net far above the measured limit, so a runaway allocation
fails inside the child instead of taking the machine's memory."""
QUICK_STRIDE = 5


@dataclass(frozen=True)
class Outcome:
    case: str
    reader: str
    code: int
    seconds: float
    rss_mb: float
    traceback: bool
    stderr_lines: int
    timed_out: bool
    litter: tuple[str, ...]
    first_line: str
    limit_s: float
    limit_mb: float = MAX_RSS_MB
    unsaid: bool = False
    """The case names text its stderr must hold (what a reader dropped), and it is missing."""

    @property
    def ok(self) -> bool:
        return (
            self.code in CONTRACT_CODES
            and not self.traceback
            and not self.timed_out
            and (self.code == 0 or self.stderr_lines == 1)
            and self.seconds <= self.limit_s
            and self.rss_mb <= self.limit_mb
            and not self.litter
            and not self.unsaid
        )


def _child_limit(limit_mb: float) -> Callable[[], None]:
    """RLIMIT_AS for a child: the safety net, or twice a larger stated limit."""
    cap = max(ADDRESS_SPACE_CAP_BYTES, int(2 * limit_mb * 2**20))

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (cap, cap))

    return limit


def run_case(case: Case, workdir: Path, timeout_s: float) -> Outcome:
    """Run one case as a real CLI subprocess and judge it."""
    case.materialise(workdir)
    before = set(os.listdir(workdir))
    limit_mb = case.memory_limit_mb or MAX_RSS_MB
    env = {**os.environ, "PYTHONPATH": str(ROOT), "COLUMNS": "100"}
    with (workdir.parent / f"{workdir.name}.err").open("w+b") as err:
        start = time.perf_counter()
        child = subprocess.Popen(
            [sys.executable, "-c", "from scoutgcs.cli import run; run()", *case.argv],
            cwd=workdir,
            env=env,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=err,
            preexec_fn=_child_limit(limit_mb),
        )
        timed_out = threading.Event()

        def kill() -> None:
            timed_out.set()
            child.kill()

        limit_s = case.time_limit_s or timeout_s
        timer = threading.Timer(limit_s, kill)
        timer.start()
        _pid, status, usage = os.wait4(child.pid, 0)
        timer.cancel()
        seconds = time.perf_counter() - start
        child.returncode = os.waitstatus_to_exitcode(status)
        err.seek(0)
        stderr = err.read().decode("utf-8", "replace")
    lines = [line for line in stderr.splitlines() if line.strip()]
    after = set(os.listdir(workdir))
    litter = tuple(sorted(n for n in after - before if ".tmp" in n))
    return Outcome(
        case=case.name,
        reader=case.reader,
        code=child.returncode,
        seconds=seconds,
        rss_mb=usage.ru_maxrss / 1024.0,
        traceback="Traceback (most recent call last)" in stderr,
        stderr_lines=len(lines),
        timed_out=timed_out.is_set(),
        litter=litter,
        first_line=(lines[0] if lines else "")[:160],
        limit_s=limit_s,
        limit_mb=limit_mb,
        unsaid=not all(text in stderr for text in case.expect_stderr),
    )


def run_corpus(cases: Sequence[Case], jobs: int, timeout_s: float) -> list[Outcome]:
    with tempfile.TemporaryDirectory(prefix="scoutgcs-fuzz-") as tmp:
        root = Path(tmp)

        def one(indexed: tuple[int, Case]) -> Outcome:
            index, case = indexed
            return run_case(case, root / f"case{index:04d}", timeout_s)

        with ThreadPoolExecutor(max_workers=jobs) as pool:
            return list(pool.map(one, enumerate(cases)))


def hostile_vehicle_rows() -> list[dict[str, Any]] | None:
    """The hostile-vehicle scenarios' rows, or None when ``bench/hostile_vehicles.py`` is absent."""
    try:
        module = importlib.import_module("hostile_vehicles")
    except ModuleNotFoundError as exc:
        if exc.name != "hostile_vehicles":
            raise
        return None
    rows: list[dict[str, Any]] = module.run_scenarios()
    return rows


def _p(values: list[float], q: float) -> float:
    if not values:
        return 0.0
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, round(q * (len(ordered) - 1)))]


def summarise(outcomes: list[Outcome], vehicles: list[dict[str, Any]] | None, quick: bool) -> str:
    lines = [
        f"Fuzz corpus{' (--quick: every fifth case)' if quick else ''}: {len(outcomes)} malformed "
        f"inputs, each the real CLI in a subprocess. Pass = exit code 0/2/3/4, no traceback, one "
        f"stderr line on failure, <= {TIMEOUT_S:g} s, <= {MAX_RSS_MB:g} MB peak RSS, no temp files "
        "left, and where a case names what its reader must say (what it read, repaired and "
        'dropped), that said ("unsaid" counts the cases where it was not).',
        "",
        "| reader | cases | pass | tracebacks | multi-line | over time | over memory | unsaid "
        "| exit codes | p50 s | max s | max MB |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    by_reader: dict[str, list[Outcome]] = {}
    for outcome in outcomes:
        by_reader.setdefault(outcome.reader, []).append(outcome)
    for reader, group in [*sorted(by_reader.items()), ("all", outcomes)]:
        codes = Counter(o.code for o in group)
        seconds = [o.seconds for o in group]
        lines.append(
            f"| {reader} | {len(group)} | {sum(o.ok for o in group)} "
            f"| {sum(o.traceback for o in group)} "
            f"| {sum(o.code != 0 and o.stderr_lines > 1 for o in group)} "
            f"| {sum(o.timed_out or o.seconds > o.limit_s for o in group)} "
            f"| {sum(o.rss_mb > o.limit_mb for o in group)} "
            f"| {sum(o.unsaid for o in group)} "
            f"| {', '.join(f'{k}: {v}' for k, v in sorted(codes.items()))} "
            f"| {statistics.median(seconds):.2f} | {max(seconds):.2f} "
            f"| {max(o.rss_mb for o in group):.0f} |"
        )
    large = [o for o in outcomes if o.limit_s > TIMEOUT_S or o.limit_mb > MAX_RSS_MB]
    for o in large:
        lines.append(
            f"\nLegitimately large (stated limits {o.limit_s:g} s, {o.limit_mb:g} MB): `{o.case}` "
            f"took {o.seconds:.1f} s, {o.rss_mb:.0f} MB, exit {o.code}."
        )
    failed = [o for o in outcomes if not o.ok]
    if failed:
        lines += ["", f"Failing cases ({len(failed)}; first 15):", ""]
        for o in failed[:15]:
            lines.append(
                f"- `{o.case[:60]}`: exit {o.code}, {o.seconds:.1f} s, {o.rss_mb:.0f} MB, "
                f"{o.stderr_lines} lines: {o.first_line[:100]}"
            )
    lines.append("")
    if vehicles is None:
        lines.append("Hostile-vehicle scenarios: not present (bench/hostile_vehicles.py).")
    else:
        false_success = sum(bool(r.get("false_success")) for r in vehicles)
        tracebacks = sum(bool(r.get("traceback")) for r in vehicles)
        worst = max((float(r.get("seconds", 0.0)) for r in vehicles), default=0.0)
        lines += [
            "| hostile vehicles (bench/hostile_vehicles.py) | scenarios | false successes "
            "| tracebacks | max s |",
            "|---|---|---|---|---|",
            f"| all | {len(vehicles)} | {false_success} | {tracebacks} | {worst:.1f} |",
        ]
    return "\n".join(lines)


def main_bench(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="every fifth case only")
    parser.add_argument("--jobs", type=int, default=2, help="cases run at once (default 2)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--timeout", type=float, default=TIMEOUT_S)
    parser.add_argument("--only", default="", help="run only cases whose name contains this")
    parser.add_argument("--no-write", action="store_true", help="print, do not touch RESULTS.md")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="scoutgcs-fuzz-base-") as tmp:
        base = make_base_files(Path(tmp), main)
    cases = build_corpus(base, seed=args.seed)
    if args.only:
        cases = [c for c in cases if args.only in c.name]
    if args.quick:
        cases = cases[::QUICK_STRIDE]
    print(f"running {len(cases)} cases with {args.jobs} jobs", file=sys.stderr)
    outcomes = run_corpus(cases, args.jobs, args.timeout)
    vehicles = hostile_vehicle_rows() if not args.only else None
    table = summarise(outcomes, vehicles, args.quick)
    print(table)
    for o in outcomes:
        if not o.ok:
            print(f"FAIL {o.case[:80]}: {o.code} {o.seconds:.1f}s {o.rss_mb:.0f}MB "
                  f"{o.stderr_lines}l {o.first_line}", file=sys.stderr)  # fmt: skip
    if not args.no_write and not args.only:
        write_section("robustness", "Robustness (fuzz corpus)", table)
    return 0


if __name__ == "__main__":
    sys.exit(main_bench())
