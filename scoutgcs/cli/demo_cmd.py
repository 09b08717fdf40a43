"""``scoutgcs demo [--outdir DIR]``: the whole job end to end, no hardware (scoutgcs.app.demo).

Progress goes to stderr while it works; the summary is printed on stdout (``--json`` for a
machine-readable one).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from scoutgcs.jsontext import dumps_json

DEFAULT_OUTDIR = "scoutgcs-demo"


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "demo",
        help="plan, write, upload and fly a scouting mission end to end (no hardware)",
        description="Plan the city-block scouting flight by the seed and default methods, write "
        "the mission files and a picture, upload them to a simulated autopilot behind a lossy "
        "radio link, verify, start the mission and follow the flight.",
    )
    p.add_argument(
        "--outdir",
        default=DEFAULT_OUTDIR,
        metavar="DIR",
        help=f"folder the files are written to (default {DEFAULT_OUTDIR}/, created if missing)",
    )
    p.add_argument(
        "--loss",
        type=float,
        default=None,
        metavar="P",
        help="radio packet loss probability each way, in [0, 1) (default 0.1)",
    )
    p.add_argument(
        "--seed",
        type=int,
        default=1,
        metavar="N",
        help="seed of the simulated radio's losses (default 1)",
    )
    p.add_argument("--json", action="store_true", help="print a JSON summary on stdout")
    p.add_argument(
        "--task",
        choices=("flight", "survey", "sites", "inspect", "corridor"),
        default="flight",
        help="flight: start to target (default); survey, sites, inspect or corridor: a scouting "
        "task, two vehicles",
    )
    p.set_defaults(func=_demo)


def _demo(args: argparse.Namespace) -> int:
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        SpinnerColumn,
        TextColumn,
        TimeElapsedColumn,
    )

    from scoutgcs.app.demo import DEMO_RADIO_LOSS, run_demo
    from scoutgcs.errors import ConfigError

    loss = DEMO_RADIO_LOSS if args.loss is None else args.loss
    if not 0.0 <= loss < 1.0:
        raise ConfigError(f"--loss {loss:g}: expected a probability in [0, 1)")
    err = Console(stderr=True, highlight=False)
    if args.task != "flight":
        return _task_demo(args, loss, err)
    columns = (
        SpinnerColumn(),
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
    )
    with Progress(*columns, console=err, transient=True) as bars:
        stage_task = bars.add_task("starting", total=None)
        transfer_tasks: dict[str, Any] = {}

        def step(text: str) -> None:
            bars.update(stage_task, description=text)
            err.print(f"[dim]•[/dim] {text}")

        def progress(stage: str, done: int, total: int) -> None:
            if stage not in transfer_tasks:
                transfer_tasks[stage] = bars.add_task(stage, total=max(total, 1))
            bars.update(transfer_tasks[stage], completed=done, total=max(total, 1))

        report = run_demo(args.outdir, loss=loss, seed=args.seed, step=step, progress=progress)
    summary = _summary(report)
    if args.json:
        print(dumps_json(summary))
    else:
        _print_summary(Console(highlight=False), summary)
    return 0


def _summary(report: Any) -> dict[str, Any]:
    from scoutgcs.app.demo import seed_summary

    plans: dict[str, Any] = {}
    for method, outcome in report.outcomes.items():
        entry: dict[str, Any] = {"status": outcome.status}
        if outcome.planned is not None:
            m = outcome.planned.metrics
            entry.update(
                length_m=round(float(m["length_m"]), 1),
                waypoints=int(m["waypoint_count"]),
                min_horizontal_clearance_m=_rounded(m.get("min_horizontal_clearance_m")),
                min_vertical_clearance_m=_rounded(m.get("min_vertical_clearance_m")),
                plan_time_s=round(float(m["plan_time_s"]), 3),
            )
        entry["result"] = "reached" if outcome.planned is not None else outcome.status
        if outcome.planned is None:
            entry["detail"] = seed_summary(outcome)
        plans[method] = entry
    upload = report.upload.to_json() if report.upload is not None else None
    flight = report.flight
    return {
        "ok": bool(flight is not None and flight.finished),
        "outdir": str(report.outdir),
        "files": [str(Path(f).name) for f in report.files],
        "plans": plans,
        "upload": upload,
        "radio": report.radio,
        "flight": None
        if flight is None
        else {
            "finished": flight.finished,
            "items_reached": len(flight.reached),
            "last_item": flight.last_seq,
            "duration_s": round(flight.duration_s, 2),
            "max_rel_alt_m": round(flight.max_rel_alt_m, 1),
            "vehicle_state": report.vehicle_state,
        },
        "warnings": list(report.warnings),
        "duration_s": round(report.duration_s, 2),
    }


def _rounded(value_m: object) -> float | None:
    return round(float(value_m), 2) if isinstance(value_m, int | float) else None


def _metres(value_m: object) -> str:
    """A clearance cell: metres, or "-" where there was nothing to measure it to."""
    return f"{value_m} m" if isinstance(value_m, int | float) else "-"


def _print_summary(out: Any, s: dict[str, Any]) -> None:
    from rich.table import Table

    from scoutgcs.wording import counted, duration_text, list_count

    plans = Table(title="Plans over builtin:city-block (paper settings: h 35 m, prism footprint)")
    for col in ("method", "result", "length", "waypoints", "clear beside", "clear over", "time"):
        plans.add_column(col)
    for method, p in s["plans"].items():
        plans.add_row(
            method,
            p["result"],
            f"{p['length_m']} m" if "length_m" in p else "-",
            str(p.get("waypoints", "-")),
            _metres(p.get("min_horizontal_clearance_m")),
            _metres(p.get("min_vertical_clearance_m")),
            f"{p['plan_time_s']} s" if "plan_time_s" in p else "-",
        )
    out.print(plans)
    for method, p in s["plans"].items():
        if "detail" in p:
            out.print(f"[bold]{method}[/bold]: {p['detail']}")
    up = s["upload"]
    radio = s["radio"]
    home_at_seq0 = up["autopilot"] == "ardupilot"
    lists = ", ".join(
        f"{list_count(lst['mission_type'], lst['items'], home_at_seq0)} ({lst['retried']} resent)"
        for lst in up["lists"]
    )
    out.print(
        f"[bold]Upload[/bold] to the fake ArduPilot through a radio losing "
        f"{radio['loss_each_way']:.0%} each way ({radio['up_dropped']} up and "
        f"{radio['down_dropped']} down packets dropped): {lists}; verified by download in "
        f"{duration_text(up['duration_s'])}, round trip {duration_text(up['rtt_s'] or 0)}."
    )
    f = s["flight"]
    out.print(
        f"[bold]Flight[/bold]: {'finished' if f['finished'] else 'NOT finished'} — "
        f"{counted(f['items_reached'], 'item')} reached, last item {f['last_item']}, vehicle "
        f"{f['vehicle_state']}, peak {f['max_rel_alt_m']} m above home, "
        f"{f['duration_s']} s (simulated faster than real time)."
    )
    for warning in s["warnings"]:
        out.print(f"[yellow]note[/yellow]: {warning}")
    out.print(
        f"[bold]Files[/bold] in {s['outdir']}: {', '.join(s['files'])}  "
        f"(open city.plan in QGroundControl; city.png shows both paths). "
        f"Done in {s['duration_s']} s."
    )


def _task_demo(args: argparse.Namespace, loss: float, err: Any) -> int:
    from scoutgcs.app.demo_tasks import run_task_demo
    from scoutgcs.errors import EXIT_LINK

    report = run_task_demo(
        args.task,
        args.outdir,
        loss=loss,
        seed=args.seed,
        step=lambda text: err.print(f"[dim]•[/dim] {text}"),
    )
    if args.json:
        print(dumps_json(report.to_json()))
    else:
        print(report.summary_line)
        for v in report.vehicles:
            state = f"verified, {v['items']} items" if v["ok"] else f"FAILED: {v['error']}"
            print(f"vehicle {v['vehicle']}: {v['file']}: {state} in {v['duration_s']:.2f} s")
        for warning in report.warnings:
            print(f"note: {warning}")
        print(f"wrote {', '.join(str(p) for p in report.files)} in {report.duration_s:.1f} s")
    return 0 if all(v["ok"] for v in report.vehicles) else EXIT_LINK
