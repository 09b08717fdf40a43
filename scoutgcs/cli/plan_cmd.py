"""``scoutgcs plan``: a scenario TOML or flags -> a verified path, written by output suffix.

Flags override the scenario. A human summary goes to stderr; ``--json`` prints a machine-readable
summary on stdout (also for a failed plan, before the one-line error).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from scoutgcs.cli import task_flags
from scoutgcs.cli.json_errors import with_summary
from scoutgcs.cli.plan_settings import map_origin, mission_settings_from_flags, parse_flag_point
from scoutgcs.config import (
    COSTS,
    MESH_MARGIN_M,
    MIN_AGL_HEIGHT_FRACTION,
    MissionSettings,
    PlannerSettings,
    VehicleLimits,
)
from scoutgcs.errors import EXIT_USAGE, ConfigError, ScoutError

if TYPE_CHECKING:
    from scoutgcs.app.pipeline import PlanOutcome

_V, _P, _M = VehicleLimits(), PlannerSettings(), MissionSettings()
"""The defaults the help text states (flags left out keep the scenario's or these values)."""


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
    p.add_argument(
        "--extent",
        metavar="X0,Y0,X1,Y1|M",
        help=f"for a mesh map: its extent in metres, or a margin of ground around the mesh "
        f"(default {MESH_MARGIN_M:g} m)",
    )
    p.add_argument("--start", metavar="X,Y[,Z]", help="start in local metres")
    p.add_argument("--target", metavar="X,Y[,Z]", help="target in local metres")
    p.add_argument("--via", nargs="+", action="extend", metavar="X,Y", help="intermediate points")
    p.add_argument(
        "--height",
        type=float,
        metavar="M",
        help=f"scouting height (default {_P.scout_height_m:g} m)",
    )
    p.add_argument(
        "--method", choices=("default", "seed"), help=f"2D planner (default {_P.method})"
    )
    p.add_argument(
        "--projection", choices=("band", "all"), help=f"footprint rule (default {_P.projection})"
    )
    p.add_argument(
        "--radius",
        type=float,
        metavar="M",
        help=f"vehicle radius + safety margin (default {_V.radius_m:g} m)",
    )
    p.add_argument(
        "--vertical-clearance",
        type=float,
        metavar="M",
        help=f"height kept over obstacles (default {_V.vertical_clearance_m:g} m)",
    )
    p.add_argument(
        "--max-alt",
        type=float,
        metavar="M",
        help=f"ceiling above ground (default {_V.max_alt_m:g} m)",
    )
    p.add_argument(
        "--max-climb",
        type=float,
        metavar="M",
        help=f"largest altitude change in metres per --step of horizontal travel (default "
        f"{_V.max_climb_m:g} m per {_V.step_m:.3g} m, a slope of {_V.max_climb_slope:.3g} m per m "
        f"= {math.degrees(math.atan(_V.max_climb_slope)):.0f} deg, i.e. "
        f"{_V.max_climb_slope * _M.speed_m_s:.1f} m/s of climb at the default "
        f"{_M.speed_m_s:g} m/s)",
    )
    p.add_argument(
        "--step",
        type=float,
        metavar="M",
        help=f"horizontal distance of --max-climb (default {_V.step_m:.3g} m)",
    )
    p.add_argument(
        "--min-agl",
        type=float,
        metavar="M",
        help=f"hard floor of height above the ground along every leg, not only at the waypoints "
        f"(default {MIN_AGL_HEIGHT_FRACTION:.3g} x --height); a plan that cannot keep it is "
        "refused",
    )
    p.add_argument(
        "--clearance-weight",
        type=float,
        metavar="W",
        help="prefer clearance (>= 0; default 0: shortest)",
    )
    t = p.add_argument_group("flight-time objective (the default; --cost length: the band plan)")
    t.add_argument(
        "--cost",
        choices=COSTS,
        help="time: the quickest flight, climbing over (or passing under) obstacles when that "
        "beats the band plan's detour; length: the band plan, shortest at the scouting height "
        f"(default {_P.cost})",
    )
    t.add_argument(
        "--climb-rate",
        type=float,
        metavar="M/S",
        help=f"climb rate (default {_P.climb_rate_m_s:g} m/s, as WPNAV_SPEED_UP)",
    )
    t.add_argument(
        "--descent-rate",
        type=float,
        metavar="M/S",
        help=f"descent rate (default {_P.descent_rate_m_s:g} m/s, as WPNAV_SPEED_DN)",
    )
    t.add_argument(
        "--height-penalty",
        type=float,
        metavar="S/(M*S)",
        help="cost in seconds per metre-second away from the scouting height "
        f"(default {_P.off_height_penalty_s_per_m_s:g}); horizontal speed = --speed",
    )
    p.add_argument(
        "--origin",
        metavar="LAT,LON,ALT",
        help="geodetic position of local (0, 0, 0): latitude and longitude in degrees, "
        "altitude in metres AMSL (above mean sea level)",
    )
    _register_terrain(p)
    p.add_argument(
        "-o",
        "--output",
        action="append",
        default=[],
        metavar="OUT",
        help="output file by suffix: .json (path), .plan .waypoints .geojson (mission), "
        ".kml .kmz (Google Earth), .png",
    )
    p.add_argument("--png", metavar="PIC.png", help="also draw the plan (same as -o PIC.png)")
    m = p.add_argument_group("mission (for .plan .waypoints .geojson; needs --origin)")
    task_flags.add_loader_flag(m)
    m.add_argument(
        "--autopilot",
        choices=("ardupilot", "px4"),
        help="home rule and item limits (default ardupilot)",
    )
    m.add_argument(
        "--speed",
        type=float,
        metavar="M_S",
        help=f"ground speed after take-off (default {_M.speed_m_s:g} m/s)",
    )
    m.add_argument(
        "--trigger-distance",
        type=float,
        metavar="M",
        help="camera trigger spacing in metres (default: from --camera-fov and --overlap at the "
        "flight height)",
    )
    m.add_argument(
        "--overlap",
        type=float,
        metavar="F",
        help=f"forward image overlap, a fraction in [0, 1) (default {_M.overlap:g})",
    )
    m.add_argument(
        "--camera-fov",
        type=float,
        metavar="DEG",
        help=f"camera horizontal FOV (default {_M.camera_hfov_deg:g} deg)",
    )
    m.add_argument("--no-camera", action="store_true", help="no camera triggering")
    m.add_argument(
        "--acceptance-radius",
        type=float,
        metavar="M",
        help=f"waypoint radius (default {_M.acceptance_radius_m:g} m)",
    )
    m.add_argument(
        "--end", choices=("land", "rtl"), help="land at the target or return (default land)"
    )
    m.add_argument(
        "--alt-frame",
        choices=("relative", "amsl", "terrain"),
        help="altitude frame (default relative to home; terrain: above the ground beneath)",
    )
    m.add_argument(
        "--fence",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="geofence: map boundary and obstacles above the ceiling (default on)",
    )
    m.add_argument(
        "--fence-margin",
        type=float,
        metavar="M",
        help=f"geofence margin (default {_M.fence_margin_m:g} m)",
    )
    m.add_argument(
        "--rally", action="append", default=[], metavar="X,Y[,Z]", help="rally point (local m)"
    )
    p.add_argument("--json", action="store_true", help="print a JSON summary on stdout")
    from scoutgcs.cli.sites_plan import add_site_flags

    add_site_flags(p)
    from scoutgcs.cli.task_flags import add_timeout_flag

    add_timeout_flag(p)
    p.set_defaults(func=_plan)


def _register_terrain(p: argparse.ArgumentParser) -> None:
    """Flags for real terrain: georeferenced points, a ground model, the area, roofs."""
    t = p.add_argument_group("terrain (GeoTIFF maps; heights are above the ground beneath)")
    t.add_argument("--ground", metavar="DTM.tif", help="bare-earth DTM for a DSM --map")
    t.add_argument(
        "--coords",
        choices=("local", "wgs84"),
        help="--start/--target/--via as local X,Y metres (default) or LAT,LON degrees",
    )
    t.add_argument(
        "--area",
        metavar="P;P;...",
        help="corners of the area to read from a large raster (default: around the endpoints)",
    )
    t.add_argument(
        "--start-on-roof", action="store_true", help="allow a start on a roof (take off there)"
    )
    t.add_argument(
        "--target-on-roof", action="store_true", help="allow a target on a roof (land there)"
    )


def _terrain_options(args: argparse.Namespace, sc: Any) -> Any:
    from scoutgcs.app.pipeline import TerrainOptions

    coords = args.coords or (sc.coords if sc is not None else "local")
    area = tuple(
        parse_flag_point(c, "--area", (2,), coords) for c in (args.area or "").split(";") if c
    )
    return TerrainOptions(
        coords=coords,
        ground=args.ground or (sc.ground if sc is not None else None),
        area=tuple((a[0], a[1]) for a in area),
        start_on_roof=args.start_on_roof,
        target_on_roof=args.target_on_roof,
    )


def _in(
    low: float, high: float, *, low_open: bool = False, high_open: bool = False
) -> Callable[[float], bool]:
    """A range test for a flag's value: finite, and between the bounds (open or closed)."""

    def ok(v: float) -> bool:
        above = v > low if low_open else v >= low
        below = v < high if high_open else v <= high
        return math.isfinite(v) and above and below

    return ok


_POSITIVE = _in(0.0, math.inf, low_open=True)
_NON_NEGATIVE = _in(0.0, math.inf)
FLAG_RANGES: dict[str, tuple[Callable[[float], bool], str]] = {
    "height": (_POSITIVE, "metres > 0"),
    "resolution": (_POSITIVE, "metres > 0"),
    "radius": (_NON_NEGATIVE, "metres >= 0"),
    "vertical_clearance": (_NON_NEGATIVE, "metres >= 0"),
    "max_alt": (_POSITIVE, "metres > 0"),
    "max_climb": (_POSITIVE, "metres > 0"),
    "step": (_POSITIVE, "metres > 0"),
    "min_agl": (_NON_NEGATIVE, "metres >= 0"),
    "clearance_weight": (_NON_NEGATIVE, "a weight >= 0"),
    "speed": (_POSITIVE, "m/s > 0"),
    "trigger_distance": (_POSITIVE, "metres > 0"),
    "overlap": (_in(0.0, 1.0, high_open=True), "a fraction in [0, 1)"),
    "camera_fov": (_in(0.0, 180.0, low_open=True, high_open=True), "degrees in (0, 180)"),
    "acceptance_radius": (_NON_NEGATIVE, "metres >= 0"),
    "fence_margin": (_NON_NEGATIVE, "metres >= 0"),
}
"""Each numeric flag's valid range, checked up front so that errors name the flag the user typed."""


def _check_flag_values(args: argparse.Namespace) -> None:
    for dest, (ok, expected) in FLAG_RANGES.items():
        value = getattr(args, dest, None)
        if value is not None and not ok(value):
            flag = "--" + dest.replace("_", "-")
            raise ConfigError(f"{flag} {value:g}: expected {expected}")


def _plan(args: argparse.Namespace) -> int:
    from scoutgcs.app.georoute import parse_origin_flag, user_frame_for
    from scoutgcs.app.outputs import write_outputs
    from scoutgcs.app.pictures import in_map_metres, plan_picture
    from scoutgcs.app.pipeline import CLEARANCE_KEYS, clearance_summary, plan_outcome
    from scoutgcs.app.render import render_plan
    from scoutgcs.app.route_job import route_flight_plan
    from scoutgcs.app.scenario import load_scenario
    from scoutgcs.cli.job_report import plan_json, sortie_time_text
    from scoutgcs.jsontext import dumps_json
    from scoutgcs.wording import counted, duration_text

    _check_flag_values(args)
    if args.visit:
        from scoutgcs.cli.sites_plan import plan_sites

        return plan_sites(args)
    if args.vehicles != 1 or args.launch:
        raise ConfigError(
            "--vehicles and --launch share a job over a fleet: give them with --visit or to "
            "survey; a route from --start to --target flies one vehicle"
        )
    mission_settings = MissionSettings()
    sc = None
    if args.scenario:
        sc = load_scenario(args.scenario)
        map_source: str | None = sc.map_source
        resolution = sc.map_resolution_m
        start: tuple[float | None, ...] | None = sc.start
        target: tuple[float | None, ...] | None = sc.target
        via: list[tuple[float, ...]] = list(sc.via)
        vehicle, planner, origin = sc.vehicle, sc.planner, sc.origin
        mission_settings = sc.mission
    else:
        map_source, resolution, start, target, via = None, None, None, None, []
        vehicle, planner, origin = VehicleLimits(), PlannerSettings(), None
    if args.map:
        map_source = args.map
    if args.resolution is not None:
        resolution = args.resolution
    terrain = _terrain_options(args, sc)
    if args.extent is not None and map_source is not None:
        from scoutgcs.cli.map_cmd import with_extent

        map_source = with_extent(map_source, args.extent)
    if args.start:
        start = parse_flag_point(args.start, "--start", coords=terrain.coords)
    if args.target:
        target = parse_flag_point(args.target, "--target", coords=terrain.coords)
    if args.via:
        via = [parse_flag_point(v, "--via", (2,), terrain.coords) for v in args.via]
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
                "min_agl_m": args.min_agl,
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
                "cost": args.cost,
                "climb_rate_m_s": args.climb_rate,
                "descent_rate_m_s": args.descent_rate,
                "off_height_penalty_s_per_m_s": args.height_penalty,
            }.items()
            if v is not None
        },
    )
    if args.origin:
        origin = parse_origin_flag(args.origin)
    mission_settings = mission_settings_from_flags(args, mission_settings)
    if planner.speed_m_s is None:  # the time objective flies at the mission's speed
        planner = dataclasses.replace(planner, speed_m_s=mission_settings.speed_m_s)
    outputs = [*args.output, *([args.png] if args.png else [])]

    try:
        outcome = plan_outcome(
            map_source,
            start,
            target,
            vehicle=vehicle,
            settings=planner,
            via=via,
            map_resolution_m=resolution,
            terrain=terrain,
        )
    except ScoutError as exc:  # a map or setting no stage can use: --json still names the map
        with_summary(exc, {"map": map_source})
        raise
    summary: dict[str, Any] = {
        "status": outcome.status,
        "map": map_source,
        "metrics": dict(outcome.metrics),
    }
    if outcome.planned is not None:  # null: nothing beside the path / no roof flown over
        summary["metrics"].update({k: outcome.metrics.get(k) for k in CLEARANCE_KEYS})
    if outcome.error is not None:  # --json gets the summary in the error object
        summary["outputs"] = _draw_failure(outcome, outputs)
        raise with_summary(outcome.error, summary)
    for note in outcome.map.notes:  # after a failure the error is the one line
        print(f"scoutgcs: warning: {note}", file=sys.stderr)
    planned = outcome.planned
    assert planned is not None
    origin = map_origin(planned.map, origin, bool(args.origin))
    frame = user_frame_for(map_source, terrain.coords, origin)
    plan = route_flight_plan(planned, origin, mission_settings, frame)
    try:
        _check_endurance(args, plan.sorties[0])
    except ScoutError as exc:
        with_summary(exc, {**summary, "status": "infeasible"})
        raise
    written: list[str] = []
    try:
        result = write_outputs(
            outputs,
            plan,
            picture=lambda p: render_plan(
                in_map_metres(
                    plan_picture(planned, mission_settings=mission_settings), frame.map_offset_m
                ),
                p,
            ),
            write_options=task_flags.write_options(args),
        )
        written = [str(p) for p in result.written]
        for warning in result.warnings:
            print(f"scoutgcs: warning: {warning}", file=sys.stderr)
    except ScoutError as exc:
        with_summary(exc, {**summary, "status": "output_failed"})
        raise
    m = planned.metrics
    waypoints = counted(int(m["waypoint_count"]), "waypoint")
    print(
        f"planned {float(m['length_m']):.1f} m with {waypoints} ({m['method']}, "
        f"{m['projection']}): {clearance_summary(m)}; max climb "
        f"{float(m['max_climb_slope']):.3f} m per m, altitude rmse "
        f"{float(m['altitude_rmse_m']):.2f} m, in {duration_text(float(m['plan_time_s']))}"
        + (
            f", {float(m['min_height_above_ground_m']):.1f}.."
            f"{float(m['max_height_above_ground_m']):.1f} m above the ground"
            if m.get("terrain")
            else ""
        )
        + (f"; wrote {', '.join(written)}" if written else ""),
        file=sys.stderr,
    )
    sortie = plan.sorties[0]
    print(
        f"flight time {sortie_time_text(sortie)}"
        + (f"; {m['decision']}" if "decision" in m else ""),
        file=sys.stderr,
    )
    if args.json:
        summary["outputs"] = written
        summary.update(plan_json(plan))
        summary["metrics"]["flight_time_s"] = sortie.time.total_s  # the one flight-time model
        summary["waypoints"] = plan.frame.positions(sortie.points_m)
        summary["origin"] = None if origin is None else dataclasses.asdict(origin)
        print(dumps_json(summary))
    return 0


def _check_endurance(args: argparse.Namespace, sortie: Any) -> None:
    """A route over ``--max-flight-time`` or ``--max-distance`` cannot be cut into sorties: it
    is infeasible (exit 4), and says by how much."""
    from scoutgcs.app.sorties import Endurance
    from scoutgcs.cli.task_flags import positive
    from scoutgcs.errors import PlanningError

    endurance = Endurance(
        positive(args.max_distance, "--max-distance"),
        positive(args.max_flight_time, "--max-flight-time"),
    )
    if not endurance.fits(sortie):
        raise PlanningError(endurance.too_big("the route", sortie))


def _draw_failure(outcome: PlanOutcome, outputs: list[str]) -> list[str]:
    """A failed plan still gets its pictures (where the method stopped is what they are for);
    no other output is written for it."""
    from pathlib import Path

    from scoutgcs.app.outputs import PICTURE_SUFFIX
    from scoutgcs.app.pictures import failure_picture
    from scoutgcs.app.render import render_plan

    pngs = [o for o in outputs if Path(o).suffix.lower() == PICTURE_SUFFIX]
    picture = failure_picture(outcome) if pngs else None
    if picture is None:
        return []
    drawn = []
    for png in pngs:
        if not Path(png).parent.is_dir():
            print(f"scoutgcs: warning: output {png}: directory does not exist", file=sys.stderr)
            continue
        render_plan(picture, png)
        drawn.append(png)
        print(f"scoutgcs: drew the failed plan to where it stopped: {png}", file=sys.stderr)
    return drawn
