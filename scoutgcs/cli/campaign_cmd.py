"""``scoutgcs campaign``: survey a whole region with many vehicles, its blocks planned on Dask.

Progress and a human summary go to stderr; ``--json`` prints the summary on stdout.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from scoutgcs.cli import task_flags
from scoutgcs.config import (
    CAMERA_HFOV_DEG,
    CAMERA_VFOV_DEG,
    MAX_MAP_CELLS,
    SURVEY_FRONT_OVERLAP,
    SURVEY_SIDE_OVERLAP,
)
from scoutgcs.errors import ConfigError, InputError


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "campaign",
        help="survey a whole region: blocks of one sortie each, many vehicles, planned on Dask",
        description="Cut --area into blocks sized to one sortie, share them over --vehicles at "
        "the --launch sites (each vehicle its own altitude band), plan every block's survey as "
        "a Dask task (a local cluster, or --scheduler tcp://HOST:PORT), and write each "
        "vehicle's sorties in order. Finished blocks are cached in OUTDIR: a re-run resumes.",
    )
    p.add_argument(
        "--area",
        required=True,
        metavar="REGION",
        help="GeoJSON, KML, KMZ or shapefile polygon(s), WGS84",
    )
    p.add_argument(
        "--map",
        required=True,
        metavar="DSM",
        help="surface model: GeoTIFF, .vrt or a folder of tiles",
    )
    p.add_argument(
        "--ground", metavar="DTM", help="bare-earth model: GeoTIFF, .vrt or a folder of tiles"
    )
    p.add_argument(
        "--launch",
        action="append",
        default=[],
        required=True,
        metavar="LAT,LON",
        help="a launch site (repeat for more)",
    )
    p.add_argument(
        "--vehicles", type=int, required=True, metavar="N", help="vehicles in the campaign"
    )
    p.add_argument(
        "--max-flight-time",
        type=float,
        required=True,
        metavar="S",
        help="longest sortie, take-off to landing",
    )
    p.add_argument(
        "--scheduler",
        default="local",
        metavar="local|tcp://HOST:PORT",
        help="Dask scheduler (default: a local cluster on 127.0.0.1)",
    )
    p.add_argument(
        "--workers",
        type=int,
        metavar="N",
        help="workers of the local cluster (default: the CPU count, at most 8)",
    )
    cam = p.add_argument_group("camera (nadir), as for survey")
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
        help=f"default {SURVEY_FRONT_OVERLAP:g}",
    )
    cam.add_argument(
        "--side-overlap",
        type=float,
        default=SURVEY_SIDE_OVERLAP,
        metavar="F",
        help=f"default {SURVEY_SIDE_OVERLAP:g}",
    )
    cam.add_argument(
        "--lane-angle", default="auto", metavar="DEG|auto", help="lane direction (default auto)"
    )
    cam.add_argument(
        "--capture",
        choices=("distance", "hover"),
        default="distance",
        help="trigger by distance along lanes, or stop for each picture (default distance)",
    )
    task_flags.add_vehicle_flags(p)
    m = p.add_argument_group("mission")
    m.add_argument("--autopilot", choices=("ardupilot", "px4"), help="default ardupilot")
    m.add_argument("--speed", type=float, metavar="M_S", help="ground speed (m/s)")
    m.add_argument("--alt-frame", choices=("relative", "amsl"), help="default relative to home")
    p.add_argument(
        "-o",
        "--output",
        required=True,
        metavar="OUTDIR",
        help="folder for the campaign's files (and its cache)",
    )
    p.add_argument("--no-page", action="store_true", help="do not write the map page campaign.html")
    p.add_argument("--json", action="store_true", help="print a JSON summary on stdout")
    p.set_defaults(func=_campaign, end=None, fence=None)


def _lat_lon(text: str, k: int) -> tuple[float, float]:
    """``LAT,LON`` as (lon, lat)."""
    parts = [s.strip() for s in text.split(",")]
    try:
        lat, lon = (float(parts[0]), float(parts[1])) if len(parts) == 2 else (None, None)
    except ValueError:
        lat = lon = None
    if lat is None or lon is None or not (abs(lat) <= 90 and abs(lon) <= 180):
        raise ConfigError(f"--launch {k + 1} {text!r}: expected LAT,LON in degrees")
    return lon, lat


def request_from_args(args: argparse.Namespace) -> Any:
    """The :class:`~scoutgcs.campaign.job.CampaignRequest` the flags describe."""
    from scoutgcs.campaign.job import CampaignRequest
    from scoutgcs.campaign.rasters import raster_source
    from scoutgcs.campaign.region import read_region
    from scoutgcs.cli.survey_cmd import _angle, _camera

    task_flags.positive(args.max_flight_time, "--max-flight-time")
    if args.vehicles < 1:
        raise ConfigError(f"--vehicles {args.vehicles}: expected at least 1")
    if args.workers is not None and args.workers < 1:
        raise ConfigError(f"--workers {args.workers}: expected at least 1")
    vehicle, planner = task_flags.vehicle_and_planner(args)
    return CampaignRequest(
        region_lonlat=read_region(args.area),
        region_name=args.area,
        dsm=raster_source(args.map, "DSM", "dsm.vrt"),
        dtm=None if args.ground is None else raster_source(args.ground, "DTM", "dtm.vrt"),
        sites_lonlat=tuple(_lat_lon(t, k) for k, t in enumerate(args.launch)),
        vehicles=args.vehicles,
        max_flight_time_s=args.max_flight_time,
        vehicle=vehicle,
        planner=planner,
        mission=task_flags.mission_settings(args),
        camera=_camera(args),
        front_overlap=args.front_overlap,
        side_overlap=args.side_overlap,
        lane_angle_deg=_angle(args.lane_angle),
        capture=args.capture,
        max_cells=getattr(args, "max_cells", MAX_MAP_CELLS),
    )


def _campaign(args: argparse.Namespace) -> int:
    from scoutgcs.campaign.job import plan_campaign
    from scoutgcs.campaign.report import write_campaign
    from scoutgcs.jsontext import dumps_json

    outdir = Path(args.output)
    if outdir.exists() and not outdir.is_dir():
        raise InputError(f"-o {outdir}: is a file; expected a folder for the campaign")
    if not outdir.parent.is_dir():
        raise InputError(f"-o {outdir}: directory {outdir.parent} does not exist")
    request = request_from_args(args)
    outdir.mkdir(exist_ok=True)
    result = plan_campaign(
        request, outdir, scheduler=args.scheduler, workers=args.workers, progress=True
    )
    summary = write_campaign(result, outdir, page=not args.no_page)
    vehicles = len(result.assignment.vehicles)
    longest_s = summary["max_sortie_time_s"]
    for note in result.notes:
        print(f"scoutgcs: warning: {note}", file=sys.stderr)
    for c in summary["conflicts"]:
        print(
            f"scoutgcs: airspace conflict: {c['a']} and {c['b']} at {c['at_s']:.0f} s",
            file=sys.stderr,
        )
    for f in summary["blocks_failed"]:
        said = {"collision": "collides (check)", "check-failed": "fails the check"}
        print(
            f"scoutgcs: block {f['block']} {said.get(f['status'], 'failed')}: {f['reason']}",
            file=sys.stderr,
        )
    cov = summary["coverage"]
    print(
        f"campaign: {summary['blocks']} blocks of {result.side_m:.0f} m ({summary['blocks_ok']} "
        f"planned, {len(summary['blocks_failed'])} failed; {result.cached} from the cache, "
        f"{result.planned} planned now on {result.workers} workers), {summary['sorties']} sorties "
        f"over {vehicles} vehicles, longest {longest_s:.0f} s, "
        f"{summary['airspace_conflicts']} airspace conflicts, "
        f"{summary['collisions']} collisions found by the check; "
        f"coverage {'n/a' if cov is None else f'{100 * cov:.2f} %'} of "
        f"{summary['flyable_m2'] / 1e6:.3f} km² flyable; "
        f"campaign {summary['campaign_time_s'] / 3600:.2f} h; "
        f"{result.wall_s:.1f} s; wrote {outdir}",
        file=sys.stderr,
    )
    if args.json:
        print(dumps_json(summary))
    return 0 if not summary["blocks_failed"] and not summary["conflicts"] else 4
