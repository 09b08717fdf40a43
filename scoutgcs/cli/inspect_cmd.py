"""``scoutgcs inspect``: photograph a building's facade from orbits in layers, verified in 3D.

A human summary goes to stderr; ``--json`` prints a machine-readable summary on stdout.
"""

from __future__ import annotations

import argparse
from typing import Any

from scoutgcs.cli import task_flags
from scoutgcs.config import (
    INSPECT_BOTTOM_M,
    INSPECT_IMAGE_WIDTH_PX,
    INSPECT_ROOF_MARGIN_M,
    INSPECT_STANDOFF_M,
    SURVEY_FRONT_OVERLAP,
    SURVEY_SIDE_OVERLAP,
)


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "inspect",
        help="inspect a building: orbits around its facade in layers, camera on the wall",
        description="Fly orbits around the building under --building (or --footprint) from "
        "--bottom to the roof, at --standoff, the camera facing the facade; bend around "
        "neighbours too close; enter and leave from --start; report the facade covered per side.",
    )
    task_flags.add_map_flags(p)
    where = p.add_mutually_exclusive_group(required=True)
    where.add_argument("--building", metavar="X,Y", help="a point on the building's roof")
    where.add_argument(
        "--footprint",
        metavar="FILE|POLYGON",
        help='the building outline: "x,y;x,y;..." or a GeoJSON, KML, KMZ or shapefile polygon',
    )
    p.add_argument("--start", required=True, metavar="X,Y", help="take-off and landing point")
    g = p.add_argument_group("orbits and camera")
    g.add_argument(
        "--standoff",
        type=float,
        metavar="M",
        help=f"distance from the facade (default {INSPECT_STANDOFF_M:g} m, or from --gsd)",
    )
    g.add_argument("--gsd", type=float, metavar="CM", help="wanted cm per pixel on the facade")
    g.add_argument(
        "--image-width",
        type=int,
        default=INSPECT_IMAGE_WIDTH_PX,
        metavar="PX",
        help=f"picture width in pixels, for --gsd (default {INSPECT_IMAGE_WIDTH_PX})",
    )
    g.add_argument(
        "--bottom",
        type=float,
        default=INSPECT_BOTTOM_M,
        metavar="M",
        help=f"lowest orbit above the ground (default {INSPECT_BOTTOM_M:g} m)",
    )
    g.add_argument(
        "--roof-margin",
        type=float,
        default=INSPECT_ROOF_MARGIN_M,
        metavar="M",
        help=f"highest orbit above the roof (default {INSPECT_ROOF_MARGIN_M:g} m)",
    )
    g.add_argument("--roof", action="store_true", help="add a nadir pass over the roof")
    g.add_argument("--camera", metavar="NAME", help="a named camera (rx100, phantom4pro, ...)")
    g.add_argument("--hfov", type=float, metavar="DEG", help="horizontal FOV")
    g.add_argument("--vfov", type=float, metavar="DEG", help="vertical FOV")
    g.add_argument(
        "--front-overlap",
        type=float,
        default=SURVEY_FRONT_OVERLAP,
        metavar="F",
        help=f"overlap of pictures along an orbit (default {SURVEY_FRONT_OVERLAP:g})",
    )
    g.add_argument(
        "--side-overlap",
        type=float,
        default=SURVEY_SIDE_OVERLAP,
        metavar="F",
        help=f"overlap of neighbouring orbits (default {SURVEY_SIDE_OVERLAP:g})",
    )
    task_flags.add_vehicle_flags(p)
    task_flags.add_mission_flags(p)
    p.set_defaults(func=_inspect)


def _inspect(args: argparse.Namespace) -> int:
    from scoutgcs.app.georoute import load_job_map, origin_for_map
    from scoutgcs.app.inspect_job import inspect_picture, plan_inspect_job
    from scoutgcs.app.render_tasks import render_task
    from scoutgcs.app.sorties import Endurance
    from scoutgcs.app.task_inputs import parse_point, parse_polygon
    from scoutgcs.cli.job_report import write_and_report
    from scoutgcs.cli.survey_cmd import _camera
    from scoutgcs.tasks.inspect import InspectRequest

    m = load_job_map(args.map, ground=args.ground, resolution_m=args.resolution)
    origin = origin_for_map(m, args.origin)
    vehicle, planner = task_flags.vehicle_and_planner(args)
    mission = task_flags.mission_settings(args)
    endurance = Endurance(
        task_flags.positive(args.max_distance, "--max-distance"),
        task_flags.positive(args.max_flight_time, "--max-flight-time"),
    )
    request = InspectRequest(
        start_m=parse_point(args.start, "--start", args.coords, origin),
        building_m=None
        if args.building is None
        else parse_point(args.building, "--building", args.coords, origin),
        footprint=None
        if args.footprint is None
        else parse_polygon(args.footprint, "--footprint", args.coords, origin),
        camera=_camera(args),
        standoff_m=args.standoff,
        gsd_m=None if args.gsd is None else args.gsd / 100.0,
        image_width_px=args.image_width,
        bottom_m=args.bottom,
        roof_margin_m=args.roof_margin,
        front_overlap=args.front_overlap,
        side_overlap=args.side_overlap,
        roof=args.roof,
    )
    job = plan_inspect_job(
        m, request, task_flags.job_options(args, origin, vehicle, planner, mission, endurance)
    )
    return write_and_report(
        args,
        job,
        lambda p: render_task(inspect_picture(job, "Inspection"), p),
        summary_line,
        summary,
    )


def summary(job: Any, written: list[str]) -> dict[str, Any]:
    from scoutgcs.cli.job_report import plan_json

    lay = job.layers
    return {
        "status": "ok",
        "roof_m": job.building.roof_m,
        "standoff_m": lay.standoff_m,
        "orbit_heights_m": list(lay.heights_m),
        "orbits_bent": [r.bent for r in job.rings],
        "trigger_distance_m": lay.trigger_distance_m,
        "layer_spacing_m": lay.layer_spacing_m,
        "facade": job.coverage.as_dict(),
        "plan_time_s": job.plan_time_s,
        **plan_json(job.plan),
        "outputs": written,
    }


def summary_line(job: Any, written: list[str]) -> str:
    from scoutgcs.cli.job_report import launch_note, sortie_lines

    lay, cov, plan = job.layers, job.coverage, job.plan
    total_m = sum(f.length_m for f in plan.sorties)
    sides = ", ".join(f"side {s['side'] + 1} {100 * s['coverage']:.0f} %" for s in cov.sides)
    bent = sum(r.bent for r in job.rings)
    return "\n".join(
        [
            f"inspect: building {job.building.roof_m:.1f} m high, {len(lay.heights_m)} orbits "
            f"at {lay.standoff_m:.1f} m from the facade ({bent} bent around neighbours), "
            f"pictures every {lay.trigger_distance_m:.1f} m; {total_m / 1000:.2f} km in all; "
            f"facade {100 * cov.fraction:.1f} % at the requested overlap ({sides})"
            + launch_note(plan)
            + f"; {job.plan_time_s:.2f} s"
            + (f"; wrote {', '.join(written)}" if written else ""),
            *sortie_lines(plan),
        ]
    )
