"""``scoutgcs survey``: photograph an area: lanes around tall obstacles, verified in 3D.

A human summary goes to stderr; ``--json`` prints a machine-readable summary on stdout.
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from scoutgcs.cli import task_flags
from scoutgcs.config import (
    CAMERA_HFOV_DEG,
    CAMERA_VFOV_DEG,
    SURVEY_FRONT_OVERLAP,
    SURVEY_SIDE_OVERLAP,
)
from scoutgcs.errors import ConfigError


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "survey",
        help="survey an area: camera lanes around tall obstacles, one verified flight",
        description="Lay lanes over --area at the spacing the side overlap needs, fly them cell by "
        "cell from --start and back, camera on along lanes only; report the coverage.",
    )
    p.add_argument("--map", required=True, metavar="MAP", help="map file or builtin:NAME")
    p.add_argument("--resolution", type=float, metavar="M", help="cell size for sources without")
    p.add_argument(
        "--area",
        required=True,
        metavar="AREA",
        help='polygon "x,y;x,y;..." (local m; LAT,LON with --coords wgs84) or a GeoJSON file',
    )
    p.add_argument("--coords", choices=("local", "wgs84"), default="local", help="default local")
    p.add_argument("--start", required=True, metavar="X,Y", help="take-off and landing point")
    cam = p.add_argument_group("camera (nadir)")
    cam.add_argument("--camera", metavar="NAME", help="a named camera (rx100, phantom4pro, ...)")
    cam.add_argument(
        "--hfov", type=float, metavar="DEG", help=f"across-track FOV (default {CAMERA_HFOV_DEG:g})"
    )
    cam.add_argument(
        "--vfov", type=float, metavar="DEG", help=f"along-track FOV (default {CAMERA_VFOV_DEG:g})"
    )
    cam.add_argument(
        "--front-overlap",
        type=float,
        default=SURVEY_FRONT_OVERLAP,
        metavar="F",
        help=f"overlap of consecutive pictures (default {SURVEY_FRONT_OVERLAP:g})",
    )
    cam.add_argument(
        "--side-overlap",
        type=float,
        default=SURVEY_SIDE_OVERLAP,
        metavar="F",
        help=f"overlap of neighbouring lanes (default {SURVEY_SIDE_OVERLAP:g})",
    )
    cam.add_argument(
        "--lane-angle",
        default="auto",
        metavar="DEG|auto",
        help="lane direction, deg counter-clockwise from east (default auto: fewest turns)",
    )
    cam.add_argument(
        "--capture",
        choices=("distance", "hover"),
        default="distance",
        help="trigger by distance along lanes, or stop for each picture (default distance)",
    )
    task_flags.add_vehicle_flags(p)
    task_flags.add_mission_flags(p)
    task_flags.add_timeout_flag(p)
    p.set_defaults(func=_survey)


def _camera(args: argparse.Namespace) -> Any:
    from scoutgcs.tasks.camera import Camera

    if args.camera and (args.hfov is not None or args.vfov is not None):
        raise ConfigError("--camera NAME and --hfov/--vfov: give one or the other")
    if args.camera:
        return Camera.named(args.camera)
    return Camera(
        CAMERA_HFOV_DEG if args.hfov is None else args.hfov,
        CAMERA_VFOV_DEG if args.vfov is None else args.vfov,
    )


def _angle(text: str) -> float | None:
    import math

    if text.strip().lower() == "auto":
        return None
    try:
        value = float(text)
    except ValueError:
        raise ConfigError(f"--lane-angle {text!r}: expected degrees or auto") from None
    if not math.isfinite(value):
        raise ConfigError(f"--lane-angle {text!r}: expected a finite number of degrees")
    return value


def _survey(args: argparse.Namespace) -> int:
    from scoutgcs.app.survey_job import plan_survey_job, survey_picture, task_flights
    from scoutgcs.app.task_inputs import parse_area, parse_point
    from scoutgcs.app.task_outputs import write_task_outputs
    from scoutgcs.app.task_shares import Endurance
    from scoutgcs.cli.plan_settings import map_origin
    from scoutgcs.maps import load_map
    from scoutgcs.mission.geo import GeoOrigin
    from scoutgcs.tasks.survey import SurveyRequest

    m = load_map(args.map, resolution_m=args.resolution)
    # A georeferenced map places itself (and WGS84 input); --origin places any other map.
    origin = map_origin(m, GeoOrigin.parse(args.origin) if args.origin else None, bool(args.origin))
    vehicle, planner = task_flags.vehicle_and_planner(args)
    mission = task_flags.mission_settings(args)
    endurance = Endurance(
        task_flags.positive(args.max_distance, "--max-distance"),
        task_flags.positive(args.max_flight_time, "--max-flight-time"),
        mission.speed_m_s,
    )
    request = SurveyRequest(
        area=parse_area(args.area, args.coords, origin),
        start_m=parse_point(args.start, "--start", args.coords, origin),
        camera=_camera(args),
        front_overlap=args.front_overlap,
        side_overlap=args.side_overlap,
        lane_angle_deg=_angle(args.lane_angle),
        capture=args.capture,
    )
    _check_size(m, request, planner)
    job = plan_survey_job(
        m,
        request,
        vehicle=vehicle,
        settings=planner,
        vehicles=args.vehicles,
        endurance=endurance,
        item_limit=task_flags.mission_item_limit(args, mission),
        autopilot=mission.autopilot,
    )
    mission = task_flags.sortie_mission_settings(
        mission, args.end, [job.sorties_of(v) for v in range(job.vehicles)]
    )
    flights = task_flights(job, mission)
    written, warnings = write_task_outputs(
        task_flags.outputs(args),
        flights,
        obstacle_map=m,
        vehicle=vehicle,
        settings=planner,
        origin=origin,
        mission_settings=mission,
        picture=lambda: survey_picture(job, m, "Survey"),
    )
    for w in warnings:
        print(f"scoutgcs: warning: {w}", file=sys.stderr)
    print(_summary_line(job, endurance, written), file=sys.stderr)
    if args.json:
        print(json.dumps(_summary(job, endurance, [str(p) for p in written])))
    return 0


def _check_size(m: Any, request: Any, planner: Any) -> None:
    """The job's size from the request alone, refused at once when over a budget (the mission
    items are counted on the laid lanes, before any is flown: ``plan_survey_job``)."""
    from scoutgcs.tasks.camera import lane_spacing_m, trigger_distance_m
    from scoutgcs.tasks.sizing import check_survey_size, survey_size

    height_m = planner.scout_height_m
    size = survey_size(
        request.area,
        m.grid,
        lane_spacing_m(request.camera, height_m, request.side_overlap),
        trigger_distance_m(request.camera, height_m, request.front_overlap),
    )
    check_survey_size(size, hover=request.capture == "hover")


def _summary(job: Any, endurance: Any, written: list[str]) -> dict[str, Any]:
    from scoutgcs.app.survey_job import hover_hold_s

    s = job.survey
    return {
        "status": "ok",
        "lane_count": len(s.order),
        "cell_count": len(s.layout.cells),
        "lane_angle_deg": s.layout.angle_deg,
        "lane_spacing_m": s.spacing_m,
        "trigger_distance_m": s.trigger_distance_m,
        "coverage": job.coverage.as_dict(),
        "plan_time_s": job.plan_time_s,
        "flights": [
            {
                "vehicle": v + 1,
                "sortie": k + 1,
                "scout_height_m": f.metrics["scout_height_m"],
                "length_m": f.route.length_m,
                "flight_time_s": endurance.flight_time_s(f.route.length_m, hover_hold_s(f)),
                "metrics": f.metrics,
            }
            for v, k, f in job.flights
        ],
        "outputs": written,
    }


def _summary_line(job: Any, endurance: Any, written: list[Any]) -> str:
    s, cov = job.survey, job.coverage
    total_m = sum(f.route.length_m for _, _, f in job.flights)
    missed = "; ".join(f"{k} {v:.0f} m²" for k, v in cov.uncovered_m2.items())
    split = ""
    if len(job.flights) > 1:
        parts = []
        for v in range(job.vehicles):
            n = job.sorties_of(v)
            parts.append(f"vehicle {v + 1}: {n} sortie{'s' if n > 1 else ''}")
        split = f"; {len(job.flights)} missions ({', '.join(parts)}, RTL between sorties)"
    return (
        f"survey: {len(s.order)} lanes in {len(s.layout.cells)} cells at "
        f"{s.layout.angle_deg:.1f} deg, {s.spacing_m:.1f} m apart, pictures every "
        f"{s.trigger_distance_m:.1f} m; {total_m / 1000:.2f} km in all; coverage "
        f"{100 * cov.fraction:.2f} % of {cov.flyable_m2 / 1e6:.3f} km² flyable"
        + (f" (not covered: {missed})" if missed else "")
        + split
        + f"; {job.plan_time_s:.2f} s"
        + (f"; wrote {', '.join(str(p) for p in written)}" if written else "")
    )
