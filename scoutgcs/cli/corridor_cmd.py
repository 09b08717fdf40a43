"""``scoutgcs corridor``: photograph a strip along a line (a road, a river), verified in 3D.

A human summary goes to stderr; ``--json`` prints a machine-readable summary on stdout.
"""

from __future__ import annotations

import argparse
from typing import Any

from scoutgcs.cli import task_flags
from scoutgcs.config import SURVEY_FRONT_OVERLAP, SURVEY_SIDE_OVERLAP
from scoutgcs.errors import ConfigError


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "corridor",
        help="scan a corridor: lanes along a line, around tall obstacles, one verified flight",
        description="Lay lanes along --path (or the shortest road route of --roads from --from "
        "to --to) across --width at the side overlap's spacing, fly them back and forth from "
        "--start, camera on along lanes only; report the coverage.",
    )
    task_flags.add_map_flags(p)
    p.add_argument(
        "--path",
        metavar="LINE",
        help='centre line "x,y;x,y;..." (local m; LAT,LON with --coords wgs84) or a GeoJSON, KML, '
        "KMZ or shapefile with one line",
    )
    p.add_argument(
        "--roads", metavar="FILE", help="road network (.osm or .geojson) for --from/--to"
    )
    p.add_argument("--from", dest="from_", metavar="X,Y", help="road route start (with --roads)")
    p.add_argument("--to", metavar="X,Y", help="road route end (with --roads)")
    p.add_argument("--width", type=float, required=True, metavar="M", help="corridor width")
    p.add_argument("--start", required=True, metavar="X,Y", help="take-off and landing point")
    cam = p.add_argument_group("camera (nadir)")
    cam.add_argument("--camera", metavar="NAME", help="a named camera (rx100, phantom4pro, ...)")
    cam.add_argument("--hfov", type=float, metavar="DEG", help="across-track FOV")
    cam.add_argument("--vfov", type=float, metavar="DEG", help="along-track FOV")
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
    task_flags.add_vehicle_flags(p)
    task_flags.add_mission_flags(p)
    p.set_defaults(func=_corridor)


def _centre(args: argparse.Namespace, origin: Any) -> list[tuple[float, float]]:
    from scoutgcs.app.task_inputs import parse_line, parse_point

    if args.roads is not None:
        if args.path is not None:
            raise ConfigError("--path and --roads: give one or the other")
        if args.from_ is None or args.to is None:
            raise ConfigError("--roads needs --from X,Y and --to X,Y")
        from scoutgcs.app.task_inputs import road_ways_m
        from scoutgcs.tasks.roads import road_graph, road_route

        graph = road_graph(road_ways_m(args.roads, origin))
        return road_route(
            graph,
            parse_point(args.from_, "--from", args.coords, origin),
            parse_point(args.to, "--to", args.coords, origin),
        )
    if args.path is None:
        raise ConfigError("give the centre line as --path LINE, or --roads FILE --from --to")
    return parse_line(args.path, "--path", args.coords, origin)


def _corridor(args: argparse.Namespace) -> int:
    from scoutgcs.app.corridor_job import corridor_picture, plan_corridor_job
    from scoutgcs.app.georoute import load_job_map, origin_for_map
    from scoutgcs.app.render_tasks import render_task
    from scoutgcs.app.sorties import Endurance
    from scoutgcs.app.task_inputs import parse_point
    from scoutgcs.cli.job_report import write_and_report
    from scoutgcs.cli.survey_cmd import _camera
    from scoutgcs.tasks.corridor import CorridorRequest

    m = load_job_map(args.map, ground=args.ground, resolution_m=args.resolution)
    origin = origin_for_map(m, args.origin)
    vehicle, planner = task_flags.vehicle_and_planner(args)
    mission = task_flags.mission_settings(args)
    endurance = Endurance(
        task_flags.positive(args.max_distance, "--max-distance"),
        task_flags.positive(args.max_flight_time, "--max-flight-time"),
    )
    request = CorridorRequest(
        centre_m=tuple(_centre(args, origin)),
        width_m=args.width,
        start_m=parse_point(args.start, "--start", args.coords, origin),
        camera=_camera(args),
        front_overlap=args.front_overlap,
        side_overlap=args.side_overlap,
    )
    job = plan_corridor_job(
        m, request, task_flags.job_options(args, origin, vehicle, planner, mission, endurance)
    )
    return write_and_report(
        args,
        job,
        lambda p: render_task(corridor_picture(job, "Corridor"), p),
        summary_line,
        summary,
    )


def summary(job: Any, written: list[str]) -> dict[str, Any]:
    from scoutgcs.cli.job_report import plan_json

    lay = job.layout
    return {
        "status": "ok",
        "centre_m": [list(p) for p in lay.request.centre_m],
        "row_count": lay.row_count,
        "piece_count": len(lay.pieces),
        "lane_spacing_m": lay.spacing_m,
        "lane_length_m": lay.lane_length_m,
        "trigger_distance_m": lay.trigger_distance_m,
        "coverage": job.coverage.as_dict(),
        "plan_time_s": job.plan_time_s,
        **plan_json(job.plan),
        "outputs": written,
    }


def summary_line(job: Any, written: list[str]) -> str:
    from scoutgcs.cli.job_report import launch_note, sortie_lines

    lay, cov, plan = job.layout, job.coverage, job.plan
    total_m = sum(f.length_m for f in plan.sorties)
    missed = "; ".join(f"{k} {v:.0f} m²" for k, v in cov.uncovered_m2.items())
    return "\n".join(
        [
            f"corridor: {lay.row_count} rows in {len(lay.pieces)} pieces, {lay.spacing_m:.1f} m "
            f"apart, pictures every {lay.trigger_distance_m:.1f} m; {total_m / 1000:.2f} km in "
            f"all; coverage {100 * cov.fraction:.2f} % of {cov.flyable_m2 / 1e6:.3f} km² flyable"
            + (f" (not covered: {missed})" if missed else "")
            + launch_note(plan)
            + f"; {job.plan_time_s:.2f} s"
            + (f"; wrote {', '.join(written)}" if written else ""),
            *sortie_lines(plan),
        ]
    )
