"""Flags the task commands share: vehicle limits, mission settings, endurance and fleet size.

Defaults come from config, so help texts state them; flags left out keep the defaults.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
from typing import TYPE_CHECKING, Any

from scoutgcs.config import (
    FLEET_LAUNCH_SPACING_M,
    MIN_AGL_HEIGHT_FRACTION,
    MissionSettings,
    PlannerSettings,
    VehicleLimits,
)
from scoutgcs.errors import ConfigError

if TYPE_CHECKING:
    from scoutgcs.app.job_options import JobOptions

_V, _P, _M = VehicleLimits(), PlannerSettings(), MissionSettings()

_VEHICLE_FLAGS = {
    "radius": ("radius_m", f"vehicle radius + safety margin (default {_V.radius_m:g} m)"),
    "vertical_clearance": (
        "vertical_clearance_m",
        f"height kept over obstacles (default {_V.vertical_clearance_m:g} m)",
    ),
    "max_alt": ("max_alt_m", f"ceiling above ground (default {_V.max_alt_m:g} m)"),
    "max_climb": ("max_climb_m", f"altitude change per --step (default {_V.max_climb_m:g} m)"),
    "step": ("step_m", f"horizontal distance of --max-climb (default {_V.step_m:g} m)"),
    "min_agl": (
        "min_agl_m",
        f"hard floor above the ground along every leg (default "
        f"{MIN_AGL_HEIGHT_FRACTION:.3g} x --height)",
    ),
}


def add_vehicle_flags(p: Any) -> None:
    p.add_argument(
        "--height",
        type=float,
        metavar="M",
        help=f"scouting height (default {_P.scout_height_m:g} m)",
    )
    p.add_argument(
        "--method", choices=("default", "seed"), help=f"2D planner (default {_P.method})"
    )
    for name, (_, text) in _VEHICLE_FLAGS.items():
        p.add_argument(f"--{name.replace('_', '-')}", type=float, metavar="M", help=text)


def add_endurance_flags(g: Any) -> None:
    """Sortie limits and fleet size, shared by ``survey`` and ``plan --visit``."""
    g.add_argument(
        "--max-flight-time",
        type=float,
        metavar="S",
        help="longest sortie in seconds, take-off to landing (climbs, turns and holds included, "
        "at --speed and the default climb and descent rates); more becomes sorties",
    )
    g.add_argument(
        "--max-distance", type=float, metavar="M", help="longest sortie in metres of flight"
    )
    g.add_argument(
        "--vehicles", type=int, metavar="N", default=1, help="share over N vehicles (default 1)"
    )
    g.add_argument(
        "--launch",
        action="append",
        default=[],
        metavar="X,Y",
        help="a vehicle's own take-off and landing point, once per vehicle (default: spread "
        f"{FLEET_LAUNCH_SPACING_M:g} m apart around --start)",
    )


def add_mission_flags(p: Any) -> None:
    m = p.add_argument_group("mission (for .plan .waypoints .geojson; needs --origin)")
    m.add_argument(
        "--origin",
        metavar="LAT,LON,ALT",
        help="geodetic position of local (0, 0, 0), altitude in metres AMSL",
    )
    m.add_argument("--autopilot", choices=("ardupilot", "px4"), help="default ardupilot")
    m.add_argument(
        "--speed", type=float, metavar="M_S", help=f"ground speed (default {_M.speed_m_s:g} m/s)"
    )
    m.add_argument(
        "--end", choices=("land", "rtl"), help="land at the end or return (default land)"
    )
    m.add_argument("--alt-frame", choices=("relative", "amsl"), help="default relative to home")
    add_loader_flag(m)
    m.add_argument(
        "--fence",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="geofence: map boundary and obstacles above the ceiling (default on)",
    )
    add_endurance_flags(p.add_argument_group("endurance and fleet"))
    p.add_argument(
        "-o",
        "--output",
        action="append",
        default=[],
        metavar="OUT",
        help="output file by suffix: .json (path), .plan .waypoints .geojson (mission), "
        ".kml .kmz (Google Earth), .png",
    )
    p.add_argument("--png", metavar="PIC.png", help="also draw the task (same as -o PIC.png)")
    p.add_argument("--json", action="store_true", help="print a JSON summary on stdout")


def add_loader_flag(group: Any) -> None:
    """``--for``: the tool a PX4 ``.waypoints`` file is for, where their rules differ."""
    group.add_argument(
        "--for",
        dest="for_loader",
        choices=("qgc", "mavproxy", "mp"),
        help="PX4 .waypoints for QGroundControl or Mission Planner (planned home on line 0), or "
        "for MAVProxy, pymavlink and MAVSDK (items from line 0; the default)",
    )


def write_options(args: argparse.Namespace, **extra: Any) -> Any:
    """The :class:`~scoutgcs.mission.formats.options.WriteOptions` the flags ask for."""
    from scoutgcs.mission.formats.options import WriteOptions

    return WriteOptions(loader=getattr(args, "for_loader", None), **extra)


def vehicle_and_planner(args: argparse.Namespace) -> tuple[VehicleLimits, PlannerSettings]:
    changes = {
        field: getattr(args, name)
        for name, (field, _) in _VEHICLE_FLAGS.items()
        if getattr(args, name) is not None
    }
    vehicle = dataclasses.replace(_V, **changes)
    planner = dataclasses.replace(
        _P,
        **{
            k: v
            for k, v in {"scout_height_m": args.height, "method": args.method}.items()
            if v is not None
        },
    )
    from scoutgcs.app.scenario import validate_settings

    validate_settings(vehicle, planner, "options")
    return vehicle, planner


def mission_settings(args: argparse.Namespace, **extra: Any) -> MissionSettings:
    changes = {
        k: v
        for k, v in {
            "autopilot": args.autopilot,
            "speed_m_s": args.speed,
            "end": args.end,
            "alt_frame": args.alt_frame,
            "fence": args.fence,
        }.items()
        if v is not None
    }
    return dataclasses.replace(_M, **changes, **extra)


def positive(value: float | None, flag: str) -> float | None:
    """``value`` if unset or a finite number > 0; otherwise a ConfigError naming the flag."""
    if value is not None and not (math.isfinite(value) and value > 0):
        raise ConfigError(f"{flag} {value}: expected a finite number > 0")
    return value


def outputs(args: argparse.Namespace) -> list[str]:
    return [*args.output, *([args.png] if args.png else [])]


def mission_item_limit(args: argparse.Namespace, mission: MissionSettings) -> int | None:
    """The mission list limit the outputs must fit (None when no mission file is asked for)."""
    from pathlib import Path

    from scoutgcs.app.outputs import MISSION_SUFFIXES
    from scoutgcs.mission.items import ITEM_LIMITS, Autopilot, MissionType

    if not any(Path(o).suffix.lower() in MISSION_SUFFIXES for o in outputs(args)):
        return None
    return ITEM_LIMITS[Autopilot[mission.autopilot.upper()]][MissionType.MISSION]


def add_timeout_flag(p: Any) -> None:
    """``--timeout S``: a wall-clock bound on planning, checked between stages and in the
    planner's loops; past it the command ends with exit 4 and one line."""
    p.add_argument(
        "--timeout",
        type=float,
        metavar="S",
        help="give up planning after S seconds of wall-clock time (default: no limit)",
    )
    p.set_defaults(planning_deadline=True)


def add_map_flags(p: Any, *, required: bool = True) -> None:
    """The map flags every job takes: the map, its ground model, its resolution, the coords."""
    p.add_argument("--map", required=required, metavar="MAP", help="map file or builtin:NAME")
    p.add_argument("--ground", metavar="DTM.tif", help="bare-earth DTM for a DSM --map")
    p.add_argument("--resolution", type=float, metavar="M", help="cell size for sources without")
    p.add_argument(
        "--coords",
        choices=("local", "wgs84"),
        default="local",
        help="points as local X,Y metres from the map's origin (default) or LAT,LON degrees",
    )


def launches(args: argparse.Namespace, coords: str, origin: Any) -> list[tuple[float, float]]:
    """The ``--launch`` points in local metres (LAT,LON with --coords wgs84)."""
    from scoutgcs.app.task_inputs import parse_point

    return [parse_point(text, "--launch", coords, origin) for text in args.launch]


def job_options(
    args: argparse.Namespace,
    origin: Any,
    vehicle: VehicleLimits,
    planner: PlannerSettings,
    mission: MissionSettings,
    endurance: Any,
) -> JobOptions:
    """The options every fleet job (sites, survey, inspect, corridor) takes from the common
    flags: the vehicle and its settings, the user's frame, the fleet and its launch points, the
    endurance, and whether the ending was chosen."""
    from scoutgcs.app.job_options import JobOptions
    from scoutgcs.app.userframe import UserFrame

    coords = getattr(args, "coords", None) or "local"
    return JobOptions(
        vehicle=vehicle,
        settings=planner,
        mission=mission,
        origin=origin,
        frame=UserFrame(coords, origin),
        vehicles=args.vehicles,
        launches_m=tuple(launches(args, coords, origin)),
        endurance=endurance,
        end_given=args.end is not None,
    )
