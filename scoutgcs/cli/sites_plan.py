"""``scoutgcs plan --visit ...``: many sites in the best order, within the endurance, per vehicle.

Reached from ``plan`` when ``--visit`` is given; shares its vehicle, mission and output flags.
"""

from __future__ import annotations

import argparse
import json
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
    from scoutgcs.app.pipeline import blocked_footprint
    from scoutgcs.app.sites_job import SiteAction, plan_sites_job, site_task_flights, sites_picture
    from scoutgcs.app.task_inputs import parse_point, parse_sites
    from scoutgcs.app.task_outputs import write_task_outputs
    from scoutgcs.app.task_shares import Endurance
    from scoutgcs.cli.plan_settings import mission_settings_from_flags
    from scoutgcs.config import MissionSettings
    from scoutgcs.maps import load_map
    from scoutgcs.mission.geo import GeoOrigin

    if not args.map or not args.start:
        print("scoutgcs plan --visit: give --map and --start", file=sys.stderr)
        return EXIT_USAGE
    coords = getattr(args, "coords", None) or "local"
    from scoutgcs.cli.plan_settings import map_origin

    m = load_map(args.map, resolution_m=args.resolution)
    # A georeferenced map places itself (and WGS84 input); --origin places any other map.
    origin = map_origin(m, GeoOrigin.parse(args.origin) if args.origin else None, bool(args.origin))
    vehicle, planner = task_flags.vehicle_and_planner(args)
    mission = mission_settings_from_flags(args, MissionSettings())
    endurance = Endurance(
        task_flags.positive(args.max_distance, "--max-distance"),
        task_flags.positive(args.max_flight_time, "--max-flight-time"),
        mission.speed_m_s,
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
        vehicle=vehicle,
        settings=planner,
        vehicles=args.vehicles,
        endurance=endurance,
    )
    mission = task_flags.sortie_mission_settings(
        mission, args.end, [job.sorties_of(v) for v in range(job.vehicles)]
    )
    raw, _ = blocked_footprint(m, vehicle, planner)
    written, warnings = write_task_outputs(
        [*args.output, *([args.png] if args.png else [])],
        site_task_flights(job),
        obstacle_map=m,
        vehicle=vehicle,
        settings=planner,
        origin=origin,
        mission_settings=mission,
        picture=lambda: sites_picture(job, m, raw, "Sites"),
    )
    for w in warnings:
        print(f"scoutgcs: warning: {w}", file=sys.stderr)
    total_m = sum(f.route.length_m for _, _, f in job.flights)
    split = ""
    if len(job.flights) > 1:
        parts = [f"vehicle {v + 1}: {job.sorties_of(v)}" for v in range(job.vehicles)]
        split = f"; {len(job.flights)} missions (sorties per {', '.join(parts)}; RTL between)"
    print(
        f"sites: {len(sites)} in {'the best' if args.order == 'best' else 'the given'} order "
        f"({'exact' if job.exact else '2-opt + Or-opt' if args.order == 'best' else 'as listed'}):"
        f" {' '.join(str(i + 1) for i in job.order)}; {total_m:.0f} m flown "
        f"(order on distance fields {job.ordered_length_m:.0f} m, as listed "
        f"{job.given_length_m:.0f} m){split}; {job.plan_time_s:.2f} s"
        + (f"; wrote {', '.join(str(p) for p in written)}" if written else ""),
        file=sys.stderr,
    )
    if args.json:
        print(json.dumps(_summary(job, endurance, [str(p) for p in written])))
    return 0


def _summary(job: Any, endurance: Any, written: list[str]) -> dict[str, Any]:
    return {
        "status": "ok",
        "order": [i + 1 for i in job.order],
        "exact": job.exact,
        "ordered_length_m": job.ordered_length_m,
        "given_length_m": job.given_length_m,
        "order_time_s": job.order_time_s,
        "plan_time_s": job.plan_time_s,
        "flights": [
            {
                "vehicle": v + 1,
                "sortie": s + 1,
                "sites": [i + 1 for i in f.sites],
                "length_m": f.route.length_m,
                "flight_time_s": endurance.flight_time_s(
                    f.route.length_m, job.action.loiter_s * len(f.sites)
                ),
                "scout_height_m": f.metrics["scout_height_m"],
                "waypoints": f.route.path3d.points_m.tolist(),
            }
            for v, s, f in job.flights
        ],
        "outputs": written,
    }
