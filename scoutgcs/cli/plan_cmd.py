"""``scoutgcs plan``: a scenario TOML or flags -> a verified path, written by output suffix.

Flags override the scenario. A human summary goes to stderr; ``--json`` prints a machine-readable
summary on stdout (also for a failed plan, before the one-line error).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
from typing import Any

from scoutgcs.errors import EXIT_USAGE, ConfigError, ScoutError


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "plan",
        help="plan a verified 3D scouting path over an obstacle map",
        description="Plan from SCENARIO.toml, or from --map/--start/--target; flags override the "
        "scenario. Z of start/target defaults to --height.",
    )
    p.add_argument("scenario", nargs="?", metavar="SCENARIO.toml", help="scenario file")
    p.add_argument("--map", metavar="MAP", help="map file or builtin:NAME[?key=value&...]")
    p.add_argument(
        "--resolution", type=float, metavar="M", help="cell size for sources without one"
    )
    p.add_argument("--start", metavar="X,Y[,Z]", help="start in local metres")
    p.add_argument("--target", metavar="X,Y[,Z]", help="target in local metres")
    p.add_argument("--via", nargs="+", action="extend", metavar="X,Y", help="intermediate points")
    p.add_argument("--height", type=float, metavar="M", help="scouting height (default 35)")
    p.add_argument("--method", choices=("default", "seed"), help="2D planner")
    p.add_argument("--projection", choices=("band", "all"), help="footprint rule (default band)")
    p.add_argument("--radius", type=float, metavar="M", help="vehicle radius + safety margin")
    p.add_argument("--vertical-clearance", type=float, metavar="M", help="height over obstacles")
    p.add_argument("--max-alt", type=float, metavar="M", help="ceiling above ground")
    p.add_argument("--max-climb", type=float, metavar="M", help="altitude change per --step")
    p.add_argument("--step", type=float, metavar="M", help="horizontal distance of --max-climb")
    p.add_argument("--clearance-weight", type=float, metavar="W", help="prefer clearance (>= 0)")
    p.add_argument("--origin", metavar="LAT,LON,ALT", help="geodetic position of local (0, 0, 0)")
    p.add_argument(
        "-o", "--output", action="append", default=[], metavar="OUT", help="output file (.json)"
    )
    p.add_argument("--json", action="store_true", help="print a JSON summary on stdout")
    p.set_defaults(func=_plan)


def _point(text: str, flag: str, dims: tuple[int, ...] = (2, 3)) -> tuple[float, ...]:
    parts = [s.strip() for s in text.split(",")]
    shape = " or ".join({2: "X,Y", 3: "X,Y,Z"}[d] for d in dims)
    try:
        values = tuple(float(s) for s in parts)
    except ValueError:
        raise ConfigError(f"{flag} {text!r}: expected {shape} in metres") from None
    if len(values) not in dims or not all(math.isfinite(v) for v in values):
        raise ConfigError(f"{flag} {text!r}: expected {shape} in metres (finite numbers)")
    return values


def _plan(args: argparse.Namespace) -> int:
    from scoutgcs.config import PlannerSettings, VehicleLimits
    from scoutgcs.geo import GeoOrigin
    from scoutgcs.pipeline import plan_outcome, write_plan_outputs
    from scoutgcs.scenario import load_scenario

    tables: dict[str, dict[str, Any]] = {}
    if args.scenario:
        sc = load_scenario(args.scenario)
        map_source: str | None = sc.map_source
        resolution = sc.map_resolution_m
        start: tuple[float | None, ...] | None = sc.start
        target: tuple[float | None, ...] | None = sc.target
        via: list[tuple[float, ...]] = list(sc.via)
        vehicle, planner, origin, tables = sc.vehicle, sc.planner, sc.origin, sc.tables
    else:
        map_source, resolution, start, target, via = None, None, None, None, []
        vehicle, planner, origin = VehicleLimits(), PlannerSettings(), None
    if args.map:
        map_source = args.map
    if args.resolution is not None:
        resolution = args.resolution
    if args.start:
        start = _point(args.start, "--start")
    if args.target:
        target = _point(args.target, "--target")
    if args.via:
        via = [_point(v, "--via", (2,)) for v in args.via]
    if map_source is None or start is None or target is None:
        print(
            "scoutgcs plan: give SCENARIO.toml, or --map, --start and --target",
            file=sys.stderr,
        )
        return EXIT_USAGE
    vehicle = dataclasses.replace(
        vehicle,
        **{
            k: v
            for k, v in {
                "radius_m": args.radius,
                "vertical_clearance_m": args.vertical_clearance,
                "max_alt_m": args.max_alt,
                "max_climb_m": args.max_climb,
                "step_m": args.step,
            }.items()
            if v is not None
        },
    )
    planner = dataclasses.replace(
        planner,
        **{
            k: v
            for k, v in {
                "scout_height_m": args.height,
                "method": args.method,
                "projection": args.projection,
                "clearance_weight": args.clearance_weight,
            }.items()
            if v is not None
        },
    )
    if args.origin:
        origin = GeoOrigin.parse(args.origin)

    outcome = plan_outcome(
        map_source,
        start,
        target,
        vehicle=vehicle,
        settings=planner,
        via=via,
        map_resolution_m=resolution,
    )
    summary: dict[str, Any] = {
        "status": outcome.status,
        "map": map_source,
        "metrics": _jsonable(outcome.metrics),
    }
    if outcome.error is not None:
        summary["error"] = str(outcome.error)
        if args.json:
            print(json.dumps(summary))
        raise outcome.error
    planned = outcome.planned
    assert planned is not None
    written: list[str] = []
    try:
        written = [
            str(p) for p in write_plan_outputs(args.output, planned, origin=origin, tables=tables)
        ]
    except ScoutError as exc:
        summary.update(status="output_failed", error=str(exc))
        if args.json:
            print(json.dumps(summary))
        raise
    m = planned.metrics
    print(
        f"planned {float(m['length_m']):.1f} m with {m['waypoint_count']} waypoints "
        f"({m['method']}, {m['projection']}): min clearance {float(m['min_clearance_m']):.2f} m, "
        f"max climb {float(m['max_climb_slope']):.3f} m/m, altitude rmse "
        f"{float(m['altitude_rmse_m']):.2f} m, {float(m['plan_time_s']):.2f} s"
        + (f"; wrote {', '.join(written)}" if written else ""),
        file=sys.stderr,
    )
    if args.json:
        summary["outputs"] = written
        summary["waypoints"] = planned.path3d.points_m.tolist()
        summary["origin"] = None if origin is None else dataclasses.asdict(origin)
        print(json.dumps(summary))
    return 0


def _jsonable(metrics: dict[str, Any]) -> dict[str, Any]:
    """JSON has no infinity: non-finite numbers become null."""
    return {
        k: (None if isinstance(v, float) and not math.isfinite(v) else v)
        for k, v in metrics.items()
    }
