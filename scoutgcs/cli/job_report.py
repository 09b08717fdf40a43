"""What every job tells the user about its flight plan: each sortie's take-off point, length and
time by part, in the frame the user typed their points in; the same facts for ``--json``."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from scoutgcs.app.flightplan import FlightPlan, Sortie


def _home(plan: FlightPlan, sortie: Sortie) -> dict[str, Any]:
    pos = plan.frame.positions(np.array([sortie.home.position_m]))[0]
    geo = sortie.home.geo
    return {
        "position": pos[:2],
        "lat_deg": None if geo is None else geo.lat_deg,
        "lon_deg": None if geo is None else geo.lon_deg,
        "alt_amsl_m": None if geo is None else geo.alt_amsl_m,
    }


def sorties_json(plan: FlightPlan) -> list[dict[str, Any]]:
    """One object per sortie: vehicle, sortie, home, length, time by part, waypoints."""
    out = []
    for s in plan.sorties:
        out.append(
            {
                "vehicle": s.vehicle + 1,
                "sortie": s.number + 1,
                "home": _home(plan, s),
                "scout_height_m": plan.vehicles[s.vehicle].scout_height_m,
                "length_m": s.length_m,
                "flight_time_s": s.time.total_s,
                "time": s.time.as_dict(),
                "waypoints": plan.frame.positions(s.points_m),
                **({"sites": [i + 1 for i in s.sites]} if plan.job == "sites" else {}),
                "metrics": dict(s.metrics),
            }
        )
    return out


def plan_json(plan: FlightPlan) -> dict[str, Any]:
    """The plan-wide facts: the frame positions are given in, the launch spacing, the sorties."""
    return {
        "positions": plan.frame.description,
        "launch_spacing_m": plan.launch_spacing_m,
        "flights": sorties_json(plan),
    }


def sortie_time_text(sortie: Sortie) -> str:
    t = sortie.time
    return (
        f"{t.total_s:.0f} s (take-off {t.takeoff_s:.0f}, legs {t.legs_s:.0f}, turns "
        f"{t.turns_s:.0f}, holds {t.holds_s:.0f}, landing {t.landing_s:.0f})"
    )


def sortie_lines(plan: FlightPlan) -> list[str]:
    """One line per sortie: where it takes off, how far and how long it flies."""
    lines = []
    for s in plan.sorties:
        x, y = s.home.xy_m
        lines.append(
            f"  {plan.label(s)}: from {plan.frame.show(x, y)}, {s.length_m:.0f} m, "
            f"{sortie_time_text(s)}"
        )
    return lines


def launch_note(plan: FlightPlan) -> str:
    """Say how the fleet's take-off points were chosen (empty for one vehicle)."""
    if len(plan.vehicles) < 2:
        return ""
    if plan.launch_spacing_m is not None:
        return (
            f"; each vehicle takes off and lands on its own point, spread "
            f"{plan.launch_spacing_m:g} m apart around --start"
        )
    return "; each vehicle takes off and lands on its own --launch point"


def write_and_report(
    args: Any,
    job: Any,
    draw: Callable[[Path], object],
    line: Callable[[Any, list[str]], str],
    summary: Callable[[Any, list[str]], dict[str, Any]],
) -> int:
    """Write a job's outputs (every sortie, the picture ``draw`` makes, the page), then its
    warnings and summary line on stderr and, with ``--json``, its summary on stdout."""
    import sys

    from scoutgcs.app.outputs import write_outputs
    from scoutgcs.cli import task_flags
    from scoutgcs.jsontext import dumps_json

    result = write_outputs(
        task_flags.outputs(args),
        job.plan,
        picture=draw,
        write_options=task_flags.write_options(args),
    )
    written = [str(p) for p in result.written]
    for w in result.warnings:
        print(f"scoutgcs: warning: {w}", file=sys.stderr)
    print(line(job, written), file=sys.stderr)
    if args.json:
        print(dumps_json(summary(job, written)))
    return 0
