"""``scoutgcs export IN -o OUT [-o OUT ...]``: convert missions (.plan, .waypoints, .geojson).

Every output is rendered before any is written, and each is written atomically, so a bad input
or an unrepresentable mission leaves existing output files untouched.
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "export",
        help="convert a mission between .plan, .waypoints and .geojson",
        description="Convert a mission file; the format of each file follows its suffix.",
    )
    parser.add_argument("input", metavar="IN", help="a .plan, .waypoints or .geojson mission")
    parser.add_argument(
        "-o",
        "--output",
        metavar="OUT",
        action="append",
        required=True,
        help="output file (repeatable); .plan, .waypoints or .geojson",
    )
    parser.add_argument(
        "--autopilot",
        choices=("ardupilot", "px4"),
        default=None,
        help="autopilot of a .waypoints input, which does not say (default ardupilot)",
    )
    parser.add_argument(
        "--strict",
        action="store_true",
        help="fail instead of leaving the fence/rally out of formats that cannot hold them",
    )
    parser.add_argument("--json", action="store_true", help="print a JSON summary on stdout")
    parser.set_defaults(func=_export)


def _export(args: argparse.Namespace) -> int:
    from scoutgcs.errors import MissionFormatError
    from scoutgcs.formats import dropped_lists, format_for, read_mission, write_text_atomic
    from scoutgcs.mission import autopilot_from_name

    autopilot = autopilot_from_name(args.autopilot) if args.autopilot else None
    mission = read_mission(args.input, autopilot=autopilot)
    rendered: list[tuple[str, str]] = []
    for out in args.output:
        fmt = format_for(out)
        try:
            rendered.append((out, fmt.dumps(mission, strict=args.strict)))
        except MissionFormatError as exc:
            raise MissionFormatError(f"{out}: {exc}") from None
    for out, text in rendered:
        write_text_atomic(out, text)
        left_out = dropped_lists(out, mission)
        if left_out:
            print(
                f"scoutgcs: warning: {out} cannot hold the {' and '.join(left_out)} list; "
                "written without it (use .plan or .geojson to keep it)",
                file=sys.stderr,
            )
    summary = {
        "input": args.input,
        "outputs": list(args.output),
        "autopilot": mission.autopilot.name.lower(),
        "mission_items": len(mission.items),
        "fence_items": len(mission.fence),
        "rally_items": len(mission.rally),
    }
    if args.json:
        print(json.dumps(summary))
    else:
        print(
            f"{args.input}: {len(mission.items)} mission, {len(mission.fence)} fence, "
            f"{len(mission.rally)} rally items -> {', '.join(args.output)}",
            file=sys.stderr,
        )
    return 0
