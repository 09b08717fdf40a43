"""``scoutgcs check MISSION...``: the preflight check of mission files against a map.

Exit 0 when every hard check passes (warnings allowed), 4 when one fails, 3 for input that cannot
be read. Findings go to stderr one per line; ``--json`` prints the summary on stdout.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

from scoutgcs.config import CLIMB_RATE_M_S, DESCENT_RATE_M_S, MISSION_SPEED_M_S, VehicleLimits
from scoutgcs.errors import EXIT_INFEASIBLE, EXIT_OK, ConfigError

_V = VehicleLimits()


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "check",
        help="preflight check of mission files against a map (exit 4 on a hard finding)",
        description="Fly mission files (.plan .waypoints .geojson, MAVProxy text) over a map as "
        "the autopilot would, and check collision, height above ground, climb angles, home, "
        "terrain following, flight time, geofence and rally points; several files are also "
        "checked as a fleet.",
    )
    p.add_argument("missions", nargs="+", metavar="MISSION", help="mission files to check")
    p.add_argument(
        "--map",
        metavar="MAP",
        help="map file (DSM GeoTIFF, footprints, LAS, .npz, mesh) or builtin:NAME",
    )
    p.add_argument("--ground", metavar="DTM.tif", help="bare-earth DTM (GeoTIFF)")
    p.add_argument(
        "--origin",
        metavar="LAT,LON,ALT",
        help="geodetic position of a local map's (0, 0, 0), as for plan",
    )
    p.add_argument(
        "--resolution", type=float, metavar="M", help="cell size for sources without one"
    )
    v = p.add_argument_group("vehicle and airspace")
    v.add_argument(
        "--radius",
        type=float,
        metavar="M",
        help=f"vehicle radius + margin (default {_V.radius_m:g} m)",
    )
    v.add_argument(
        "--min-agl",
        type=float,
        metavar="M",
        help=f"least height above the ground (default {_V.min_alt_m:g} m)",
    )
    v.add_argument(
        "--max-alt",
        type=float,
        metavar="M",
        help=f"ceiling above the ground (default {_V.max_alt_m:g} m)",
    )
    v.add_argument(
        "--max-climb",
        type=float,
        metavar="M",
        help=f"altitude change per --step (default {_V.max_climb_m:g} m)",
    )
    v.add_argument(
        "--step",
        type=float,
        metavar="M",
        help=f"horizontal distance of --max-climb (default {_V.step_m:g} m)",
    )
    v.add_argument(
        "--climb-angle",
        type=float,
        metavar="DEG",
        help="climb limit as an angle (instead of --max-climb/--step)",
    )
    v.add_argument(
        "--descent-angle",
        type=float,
        metavar="DEG",
        help="descent limit (default: the climb limit)",
    )
    v.add_argument("--max-flight-time", type=float, metavar="S", help="longest sortie in seconds")
    v.add_argument(
        "--speed",
        type=float,
        metavar="M_S",
        help=f"cruise speed until a DO_CHANGE_SPEED (default {MISSION_SPEED_M_S:g} m/s)",
    )
    v.add_argument(
        "--climb-rate",
        type=float,
        metavar="M/S",
        help=f"vertical speed up (default {CLIMB_RATE_M_S:g} m/s, as WPNAV_SPEED_UP)",
    )
    v.add_argument(
        "--descent-rate",
        type=float,
        metavar="M/S",
        help=f"vertical speed down (default {DESCENT_RATE_M_S:g} m/s, as WPNAV_SPEED_DN)",
    )
    p.add_argument("--json", action="store_true", help="print a JSON summary on stdout")
    p.set_defaults(func=_check)


def _positive(args: argparse.Namespace, name: str, allow_zero: bool = False) -> float | None:
    value = getattr(args, name)
    if value is None:
        return None
    ok = math.isfinite(value) and (value >= 0 if allow_zero else value > 0)
    if not ok:
        flag = "--" + name.replace("_", "-")
        raise ConfigError(
            f"{flag} {value:g}: expected a finite number {'>=' if allow_zero else '>'} 0"
        )
    return float(value)


def limits_from_args(args: argparse.Namespace) -> Any:
    from scoutgcs.check import CheckLimits
    from scoutgcs.check.limits import slope_angle_deg
    from scoutgcs.flight_time import FlightTimeModel

    for name in (
        "max_alt",
        "max_climb",
        "step",
        "max_flight_time",
        "speed",
        "climb_rate",
        "descent_rate",
    ):
        _positive(args, name)
    _positive(args, "radius", allow_zero=True)
    if args.min_agl is not None and not math.isfinite(args.min_agl):
        raise ConfigError(f"--min-agl {args.min_agl:g}: expected a finite number of metres")
    for name in ("climb_angle", "descent_angle"):
        value = getattr(args, name)
        if value is not None and not (math.isfinite(value) and 0 < value <= 90):
            flag = "--" + name.replace("_", "-")
            raise ConfigError(f"{flag} {value:g}: expected degrees in (0, 90]")
    climb_deg = (
        args.climb_angle
        if args.climb_angle is not None
        else slope_angle_deg(
            args.max_climb if args.max_climb is not None else _V.max_climb_m,
            args.step if args.step is not None else _V.step_m,
        )
    )
    model = FlightTimeModel(
        cruise_speed_m_s=args.speed or MISSION_SPEED_M_S,
        climb_rate_m_s=args.climb_rate or CLIMB_RATE_M_S,
        descent_rate_m_s=args.descent_rate or DESCENT_RATE_M_S,
    )
    return CheckLimits(
        radius_m=_V.radius_m if args.radius is None else args.radius,
        min_agl_m=_V.min_alt_m if args.min_agl is None else args.min_agl,
        max_alt_m=_V.max_alt_m if args.max_alt is None else args.max_alt,
        max_climb_deg=climb_deg,
        max_descent_deg=climb_deg if args.descent_angle is None else args.descent_angle,
        max_flight_time_s=args.max_flight_time,
        flight_time=model,
    )


def _check(args: argparse.Namespace) -> int:
    from scoutgcs.check import MapSpec, check_missions
    from scoutgcs.check.report import human_lines, report_json
    from scoutgcs.mission.geo import parse_origin

    limits = limits_from_args(args)
    spec = MapSpec(
        source=args.map,
        ground=Path(args.ground) if args.ground else None,
        origin=parse_origin(args.origin) if args.origin else None,
        resolution_m=_positive(args, "resolution"),
    )
    report = check_missions(args.missions, spec, limits)
    for line in human_lines(report):
        print(line, file=sys.stderr)
    if args.json:
        print(json.dumps(report_json(report), allow_nan=False))
    return EXIT_INFEASIBLE if report.failed else EXIT_OK
