"""Hostile-vehicle bench: every scenario of :mod:`sitl_fakes.hostile` against ``scoutgcs``.

Each scenario starts a misbehaving vehicle on 127.0.0.1 and runs the real command line in-process
(``upload``, ``download`` or ``clear`` with ``--json`` and the scenario's ``--timeout``). A row
records the outcome, exit code, the one-line diagnosis, the wall time, whether a traceback
appeared, and whether it was a false success (exit 0 against a dishonest vehicle, or a vehicle
that does not hold what was sent). Targets: 0 false successes, 0 tracebacks, every run <= 10 s.

``run_scenarios()`` returns the rows (other benches import it); ``main()`` writes the table into
bench/RESULTS.md between the hostile markers and keeps the rest of the file.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import os
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
os.environ.setdefault("MAVLINK20", "1")

MAX_SECONDS = 10.0


def _argv(scenario: Any, url: str, workdir: Path) -> list[str]:
    from scoutgcs.mission.formats import write_mission
    from sitl_fakes.hostile import sample_mission

    common = [
        "--connect",
        url,
        "--json",
        "--timeout",
        f"{scenario.timeout_s:g}",
        *scenario.cli_args,
    ]
    if scenario.command == "upload":
        plan = workdir / "sent.plan"
        write_mission(plan, sample_mission(scenario))
        return ["upload", str(plan), "--mission-type", scenario.upload_types, *common]
    if scenario.command == "fleet":  # the one vehicle, spelled twice
        plan = workdir / "sent.plan"
        write_mission(plan, sample_mission(scenario))
        again = url.replace("127.0.0.1", "localhost")
        rest = ["--json", "--timeout", f"{scenario.timeout_s:g}", *scenario.cli_args]
        return ["upload", str(plan), str(plan), "--connect", url, "--connect", again, *rest]
    if scenario.command == "download":
        return ["download", "-o", str(workdir / "got.plan"), *common]
    return ["clear", *common]


def run_scenario(scenario: Any) -> dict[str, Any]:
    """Run one scenario; the row described in the module docstring."""
    from scoutgcs.cli import main
    from scoutgcs.link.readback import compare_readback
    from scoutgcs.mission.items import MissionType
    from sitl_fakes.hostile import HostileVehicle, sample_mission

    err = io.StringIO()
    traceback_seen = False
    with tempfile.TemporaryDirectory() as tmp, HostileVehicle(scenario) as vehicle:
        argv = _argv(scenario, vehicle.connect_url, Path(tmp))
        started_s = time.monotonic()
        try:
            with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
                code = main(argv)
        except BaseException as exc:  # a crash is what this bench exists to catch
            code = -1
            traceback_seen = True
            err.write(f"{type(exc).__name__}: {exc}\n")
        seconds = time.monotonic() - started_s
        holds_sent = True
        if code == 0 and scenario.command in ("upload", "fleet"):
            sent = sample_mission(scenario)
            holds_sent = compare_readback(sent.items, vehicle.stored(), sent.autopilot).verified
            if vehicle.twin is not None:  # both halves of the id must hold it
                twin = vehicle.twin.stored[MissionType.MISSION]
                holds_sent = (
                    holds_sent and compare_readback(sent.items, twin, sent.autopilot).verified
                )
            if scenario.upload_types == "all" or scenario.command == "clear":
                holds_sent = holds_sent and not vehicle.stored(MissionType.RALLY)
        if code == 0 and scenario.command == "clear":
            holds_sent = not any(
                vehicle.stored(kind) for kind in (MissionType.FENCE, MissionType.RALLY)
            )
    # The scratch folder is this run's, not the result's: name files without it.
    lines = [line.replace(f"{tmp}/", "") for line in err.getvalue().splitlines() if line.strip()]
    traceback_seen = traceback_seen or any(line.startswith("Traceback") for line in lines)
    false_success = code == 0 and (not scenario.honest or not holds_sent)
    if code == 0:
        outcome = "verified" if scenario.honest and holds_sent else "FALSE SUCCESS"
    else:
        outcome = "diagnosed" if not scenario.honest else "FALSE FAILURE"
    return {
        "name": scenario.name,
        "what": scenario.what,
        "honest": scenario.honest,
        "outcome": outcome,
        "exit_code": code,
        "diagnosis": lines[-1] if lines else "",
        "seconds": round(seconds, 2),
        "traceback": traceback_seen,
        "false_success": false_success,
    }


def run_scenarios(names: list[str] | None = None) -> list[dict[str, Any]]:
    """Every scenario of the catalogue (or those named), one row each, in catalogue order."""
    from sitl_fakes.hostile import catalogue

    chosen = [s for s in catalogue() if names is None or s.name in names]
    return [run_scenario(s) for s in chosen]


def render(rows: list[dict[str, Any]], wall_s: float) -> str:
    false_successes = sum(r["false_success"] for r in rows)
    tracebacks = sum(r["traceback"] for r in rows)
    slow = [r["name"] for r in rows if r["seconds"] > MAX_SECONDS]
    false_failures = [r["name"] for r in rows if r["outcome"] == "FALSE FAILURE"]
    lines = [
        f"_{len(rows)} scenarios ({sum(r['honest'] for r in rows)} honest), "
        f"{wall_s:.0f} s in all, one at a time on a shared 2-core machine_",
        "",
        f"False successes: **{false_successes}**; tracebacks: **{tracebacks}**; runs over "
        f"{MAX_SECONDS:g} s: **{len(slow)}**{' (' + ', '.join(slow) + ')' if slow else ''}; "
        f"honest vehicles refused: **{len(false_failures)}**"
        f"{' (' + ', '.join(false_failures) + ')' if false_failures else ''}; "
        f"slowest run {max(r['seconds'] for r in rows):.1f} s.",
        "",
        "| scenario | vehicle | outcome | exit | s | diagnosis |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        diagnosis = r["diagnosis"].replace("|", "/")
        if len(diagnosis) > 160:
            diagnosis = diagnosis[:157] + "..."
        lines.append(
            f"| {r['name']} | {r['what']} | {r['outcome']} | {r['exit_code']} | "
            f"{r['seconds']:.2f} | {diagnosis} |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="*", help="run only these scenarios")
    parser.add_argument("--no-write", action="store_true", help="print only")
    args = parser.parse_args(argv)
    started_s = time.monotonic()
    rows = run_scenarios(args.names or None)
    table = render(rows, time.monotonic() - started_s)
    print(table)
    if not args.no_write and not args.names:
        from bench.sections import write_section

        write_section("hostile", "Hostile vehicles", table)
    bad = any(r["false_success"] or r["traceback"] for r in rows)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
