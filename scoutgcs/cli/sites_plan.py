"""``scoutgcs plan --visit ...``: many sites in the best order, within the endurance, per vehicle.

Reached from ``plan`` when ``--visit`` is given; shares its vehicle, mission and output flags.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from scoutgcs.cli import task_flags
from scoutgcs.errors import EXIT_USAGE


def add_site_flags(p: Any) -> None:
    g = p.add_argument_group("many sites (visit each once, then return or land at --target)")
    g.add_argument(
        "--visit",
        action="append",
        default=[],
        metavar="X,Y|FILE",
        help="a site to visit (local m), or a GeoJSON file of Points; repeat for more",
    )
    g.add_argument(
        "--order",
        choices=("best", "given"),
        default="given",
        help="best: least flight on flown distances; given: as listed (default)",
    )
    g.add_argument(
        "--at-site",
        default="",
        metavar="photo|loiter:S",
        help="at each site: a photo, a loiter of S seconds, or both (photo+loiter:S); "
        "default nothing",
    )
    task_flags.add_endurance_flags(g)


def plan_sites(args: argparse.Namespace) -> int:
    from scoutgcs.app.georoute import load_job_map, origin_for_map
    from scoutgcs.app.outputs import write_outputs
    from scoutgcs.app.render_tasks import render_task
    from scoutgcs.app.sites_job import SiteAction, plan_sites_job, sites_picture
    from scoutgcs.app.sorties import Endurance
    from scoutgcs.app.task_inputs import parse_point, parse_sites
    from scoutgcs.cli.job_report import launch_note, plan_json, sortie_lines
    from scoutgcs.cli.plan_settings import mission_settings_from_flags
    from scoutgcs.config import MissionSettings
    from scoutgcs.jsontext import dumps_json

    if not args.map or not args.start:
        print("scoutgcs plan --visit: give --map and --start", file=sys.stderr)
        return EXIT_USAGE
    coords = getattr(args, "coords", None) or "local"
    m = load_job_map(args.map, ground=args.ground, resolution_m=args.resolution)
    # A georeferenced map places itself (and WGS84 input); --origin places any other map.
    origin = origin_for_map(m, args.origin)
    vehicle, planner = task_flags.vehicle_and_planner(args)
    mission = mission_settings_from_flags(args, MissionSettings())
    endurance = Endurance(
        task_flags.positive(args.max_distance, "--max-distance"),
        task_flags.positive(args.max_flight_time, "--max-flight-time"),
    )
    start = parse_point(args.start, "--start", coords, origin)
    target = parse_point(args.target, "--target", coords, origin) if args.target else None
    sites = parse_sites(args.visit, coords, origin)
    action = SiteAction.parse(args.at_site) if args.at_site else SiteAction()
    from scoutgcs.tasks.sizing import check_sites_size

    check_sites_size(  # before any distance field: one per site
        len(sites),
        items_per_site=1 + int(action.photo),
        vehicles=args.vehicles,
        split=endurance.limited,
        item_limit=task_flags.mission_item_limit(args, mission),
        autopilot=mission.autopilot,
    )
    job = plan_sites_job(
        m,
        start,
        sites,
        end_m=target,
        best=args.order == "best",
        action=action,
        options=task_flags.job_options(args, origin, vehicle, planner, mission, endurance),
    )
    plan = job.plan
    result = write_outputs(
        [*args.output, *([args.png] if args.png else [])],
        plan,
        picture=lambda p: render_task(sites_picture(job, "Sites"), p),
        write_options=task_flags.write_options(args),
    )
    written = [str(p) for p in result.written]
    for w in result.warnings:
        print(f"scoutgcs: warning: {w}", file=sys.stderr)
    total_m = sum(f.length_m for f in plan.sorties)
    split = ""
    if plan.several:
        parts = [f"vehicle {v + 1}: {plan.sorties_of(v)}" for v in range(len(plan.vehicles))]
        rtl = "; RTL between" if len(plan.sorties) > len(plan.vehicles) else ""
        split = f"; {len(plan.sorties)} missions (sorties per {', '.join(parts)}{rtl})"
    print(
        f"sites: {len(sites)} in {'the best' if args.order == 'best' else 'the given'} order "
        f"({'exact' if job.exact else '2-opt + Or-opt' if args.order == 'best' else 'as listed'}):"
        f" {' '.join(str(i + 1) for i in job.order)}; {total_m:.0f} m flown "
        f"(order on distance fields {job.ordered_length_m:.0f} m, as listed "
        f"{job.given_length_m:.0f} m){split}{launch_note(plan)}; {job.plan_time_s:.2f} s"
        + (f"; wrote {', '.join(written)}" if written else ""),
        file=sys.stderr,
    )
    for line in sortie_lines(plan):
        print(line, file=sys.stderr)
    if args.json:
        summary = {
            "status": "ok",
            "order": [i + 1 for i in job.order],
            "exact": job.exact,
            "ordered_length_m": job.ordered_length_m,
            "given_length_m": job.given_length_m,
            "order_time_s": job.order_time_s,
            "plan_time_s": job.plan_time_s,
            **plan_json(plan),
            "outputs": written,
        }
        print(dumps_json(summary))
    return 0
