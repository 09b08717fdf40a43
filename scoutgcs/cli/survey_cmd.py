"""``scoutgcs survey``: photograph an area: lanes around tall obstacles, verified in 3D.

A human summary goes to stderr; ``--json`` prints a machine-readable summary on stdout.
"""

from __future__ import annotations

import argparse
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
    task_flags.add_map_flags(p)
    p.add_argument(
        "--area",
        required=True,
        metavar="AREA",
        help='polygon "x,y;x,y;..." (local m; LAT,LON with --coords wgs84) or a GeoJSON, KML, '
        "KMZ or shapefile (.shp, .zip)",
    )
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
        "--overlap-at",
        choices=("ground", "surface"),
        default="ground",
        help="keep the overlaps on the ground, or on the highest overflown roof of each lane "
        "(closer lanes, shorter trigger distance where roofs rise; default ground)",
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
    p.add_argument(
        "--qgc-survey",
        action="store_true",
        help="write the survey in a .plan as a QGroundControl survey item flying our lanes "
        "(editing it in QGC regenerates QGC's own lanes, which know no obstacles)",
    )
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
    from scoutgcs.app.georoute import load_job_map, origin_for_map
    from scoutgcs.app.outputs import write_outputs
    from scoutgcs.app.render_tasks import render_task
    from scoutgcs.app.sorties import Endurance
    from scoutgcs.app.survey_job import plan_survey_job, survey_picture
    from scoutgcs.app.task_inputs import parse_point, read_area
    from scoutgcs.jsontext import dumps_json
    from scoutgcs.tasks.survey import SurveyRequest

    m = load_job_map(args.map, ground=args.ground, resolution_m=args.resolution)
    # A georeferenced map places itself (and WGS84 input); --origin places any other map.
    origin = origin_for_map(m, args.origin)
    vehicle, planner = task_flags.vehicle_and_planner(args)
    mission = task_flags.mission_settings(args)
    endurance = Endurance(
        task_flags.positive(args.max_distance, "--max-distance"),
        task_flags.positive(args.max_flight_time, "--max-flight-time"),
    )
    area, note = read_area(args.area, args.coords, origin)
    if note:
        print(f"scoutgcs: {note}", file=sys.stderr)
    request = SurveyRequest(
        area=area,
        start_m=parse_point(args.start, "--start", args.coords, origin),
        camera=_camera(args),
        front_overlap=args.front_overlap,
        side_overlap=args.side_overlap,
        lane_angle_deg=_angle(args.lane_angle),
        capture=args.capture,
        overlap_at=args.overlap_at,
    )
    _check_size(m, request, planner)
    job = plan_survey_job(
        m,
        request,
        task_flags.job_options(args, origin, vehicle, planner, mission, endurance),
        item_limit=task_flags.mission_item_limit(args, mission),
    )
    result = write_outputs(
        task_flags.outputs(args),
        job.plan,
        picture=lambda p: render_task(survey_picture(job, "Survey"), p),
        write_options=_write_options(args, job, request, origin, planner),
    )
    written = [str(p) for p in result.written]
    for w in result.warnings:
        print(f"scoutgcs: warning: {w}", file=sys.stderr)
    line = _summary_line(job, written)
    if args.qgc_survey and any(str(p).lower().endswith(".plan") for p in written):
        line += (
            "; the .plan holds a QGC survey item (one per polygon) flying these lanes: editing "
            "it in QGroundControl regenerates QGC's own lanes, which know no obstacles"
        )
    print(line, file=sys.stderr)
    if args.json:
        print(dumps_json(_summary(job, written)))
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


def _write_options(
    args: argparse.Namespace, job: Any, request: Any, origin: Any, planner: Any
) -> Any:
    """The loader (``--for``), and the survey area for KML and ``--qgc-survey``."""
    if origin is None:
        return task_flags.write_options(args)
    from scoutgcs.mission.formats.options import transect_area_from_local

    s = job.survey
    area = transect_area_from_local(
        request.area,
        origin,
        lane_angle_deg=s.layout.angle_deg,
        spacing_m=s.spacing_m,
        trigger_distance_m=s.trigger_distance_m,
        distance_to_surface_m=planner.scout_height_m,
        source=f"area {args.area}",
    )
    return task_flags.write_options(args, area=area, qgc_complex=bool(args.qgc_survey))


def _summary(job: Any, written: list[str]) -> dict[str, Any]:
    from scoutgcs.cli.job_report import plan_json

    s = job.survey
    return {
        "status": "ok",
        "area": _area_counts(s.request.area),
        "lane_count": len(s.order),
        "cell_count": len(s.layout.cells),
        "lane_angle_deg": s.layout.angle_deg,
        "lane_spacing_m": s.spacing_m,
        "trigger_distance_m": s.trigger_distance_m,
        "overlap_at": s.request.overlap_at,
        "closest_lane_spacing_m": s.closest_spacing_m,
        "shortest_trigger_distance_m": s.shortest_trigger_m,
        "coverage": job.coverage.as_dict(),
        "plan_time_s": job.plan_time_s,
        **plan_json(job.plan),
        "outputs": written,
    }


def _summary_line(job: Any, written: list[str]) -> str:
    from scoutgcs.cli.job_report import launch_note, sortie_lines

    s, cov, plan = job.survey, job.coverage, job.plan
    total_m = sum(f.length_m for f in plan.sorties)
    missed = "; ".join(f"{k} {v:.0f} m²" for k, v in cov.uncovered_m2.items())
    overlap = ""
    if cov.overlap is not None:
        seen = [
            (n, o) for n, o in (("ground", cov.overlap.ground), ("roofs", cov.overlap.roofs)) if o
        ]
        overlap = "; overlap side/front " + ", ".join(
            f"{100 * o.side:.0f}/{100 * o.front:.0f} % on {n}" for n, o in seen
        )
    split = ""
    if plan.several:
        parts = []
        for v in range(len(plan.vehicles)):
            n = plan.sorties_of(v)
            parts.append(f"vehicle {v + 1}: {n} sortie{'s' if n > 1 else ''}")
        rtl = ", RTL between sorties" if len(plan.sorties) > len(plan.vehicles) else ""
        split = f"; {len(plan.sorties)} missions ({', '.join(parts)}{rtl})"
    return "\n".join(
        [
            f"survey: {len(s.order)} lanes in {len(s.layout.cells)} cells at "
            f"{s.layout.angle_deg:.1f} deg, {_range(s.closest_spacing_m, s.spacing_m)} m apart, "
            f"pictures every {_range(s.shortest_trigger_m, s.trigger_distance_m)} m; "
            f"{total_m / 1000:.2f} km in all; coverage "
            f"{100 * cov.fraction:.2f} % of {cov.flyable_m2 / 1e6:.3f} km² flyable"
            + (f" (not covered: {missed})" if missed else "")
            + overlap
            + split
            + launch_note(plan)
            + f"; {job.plan_time_s:.2f} s"
            + (f"; wrote {', '.join(written)}" if written else ""),
            *sortie_lines(plan),
        ]
    )


def _range(low: float, high: float) -> str:
    """``high`` in metres, or ``low-high`` where lanes over roofs close up."""
    return f"{high:.1f}" if low >= high - 0.05 else f"{low:.1f}-{high:.1f}"


def _area_counts(area: Any) -> dict[str, int]:
    parts = list(getattr(area, "geoms", [area]))
    return {"polygons": len(parts), "holes": sum(len(p.interiors) for p in parts)}
