"""``scoutgcs export IN -o OUT [-o OUT ...]``: convert missions, fences and rally points.

Formats by suffix: .plan, .geojson, .waypoints / .txt (QGC WPL), .fence.txt / .rally.txt (WPL
files of one list, as MAVProxy saves them); a .txt input is read by its content.

IN may also be a path ``.json`` from ``scoutgcs plan``; it becomes a mission at its own origin (or
``--origin``), with the geofence drawn from the map it names.

Every output is rendered before any is written, and each is written atomically, so a bad input
or an unrepresentable mission leaves existing output files untouched.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from scoutgcs.cli import task_flags
from scoutgcs.jsontext import dumps_json


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "export",
        help="convert a mission, fence or rally file between formats",
        description="Convert a mission, fence or rally file; each output's format follows its "
        "suffix, and a .txt input is read by its content.",
    )
    parser.add_argument(
        "input",
        metavar="IN",
        help="a .plan, .waypoints, .txt (WPL, MAVProxy fence or rally text) or .geojson file, or "
        "a path .json",
    )
    parser.add_argument(
        "--origin", metavar="LAT,LON,ALT", help="for a path .json: geodetic position of (0, 0, 0)"
    )
    parser.add_argument(
        "-o",
        "--output",
        metavar="OUT",
        action="append",
        required=True,
        help="output file (repeatable): .plan, .geojson, .waypoints/.txt (WPL), .fence.txt or "
        ".rally.txt (one list, as MAVProxy saves it), .kml/.kmz (a drawing for Google Earth)",
    )
    parser.add_argument(
        "--autopilot",
        choices=("ardupilot", "px4"),
        default=None,
        help="autopilot the outputs are for: a mission made for the other one is retargeted (home "
        "placeholder, DO_JUMP targets, NaN yaw) and each change is named; also how to read a "
        "WPL input, which does not say (default: keep the input's own)",
    )
    task_flags.add_loader_flag(parser)
    parser.add_argument(
        "--strict",
        action="store_true",
        help="fail instead of leaving the fence/rally out of formats that cannot hold them",
    )
    parser.add_argument("--json", action="store_true", help="print a JSON summary on stdout")
    parser.set_defaults(func=_export)


def _export(args: argparse.Namespace) -> int:
    from scoutgcs.cli.notes import say_retargeted, warn_notes
    from scoutgcs.errors import ConfigError
    from scoutgcs.mission.formats import (
        dropped_lists,
        format_for,
        loader_notes,
        read_mission,
        render_mission,
        write_rendered,
    )
    from scoutgcs.mission.formats import notes as reader_notes
    from scoutgcs.mission.items import autopilot_from_name
    from scoutgcs.mission.retarget import retarget

    autopilot = autopilot_from_name(args.autopilot) if args.autopilot else None
    if Path(args.input).suffix.lower() == ".json":
        from scoutgcs.app.missions import mission_for_path_file
        from scoutgcs.config import MissionSettings
        from scoutgcs.mission.geo import GeoOrigin

        for out in args.output:
            format_for(out)  # a bad output suffix is refused before the path file is read
        origin = GeoOrigin.parse(args.origin) if args.origin else None
        settings = MissionSettings(autopilot=args.autopilot or MissionSettings().autopilot)
        mission, notes = mission_for_path_file(args.input, origin, settings)
        for note in notes:
            print(f"scoutgcs: warning: geofence: {note}", file=sys.stderr)
    else:
        if args.origin:
            raise ConfigError(f"--origin applies to a path .json input, not {args.input}")
        mission = read_mission(args.input, autopilot=autopilot)
        warn_notes(args.input, reader_notes(mission))
        if autopilot is not None:
            before = mission.autopilot
            mission, changed = retarget(mission, autopilot)
            if before != autopilot:
                say_retargeted(args.input, before.name, autopilot.name, changed)
            else:
                warn_notes(args.input, changed)
    rendered: list[tuple[str, str | bytes]] = []
    options = task_flags.write_options(args)
    for out in args.output:
        _check_writable(out)
        rendered.append((out, render_mission(out, mission, strict=args.strict, options=options)))
    for out, content in rendered:
        write_rendered(out, content)
        for note in loader_notes(out, mission, options):
            print(f"scoutgcs: note: {note}", file=sys.stderr)
        left_out = dropped_lists(out, mission)
        if left_out:
            print(
                f"scoutgcs: warning: {out} cannot hold the {' and '.join(left_out)} list; "
                "written without it (use .plan or .geojson to keep every list)",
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
        print(dumps_json(summary))
    else:
        print(
            f"{args.input}: {len(mission.items)} mission, {len(mission.fence)} fence, "
            f"{len(mission.rally)} rally items -> {', '.join(args.output)}",
            file=sys.stderr,
        )
    return 0


def _check_writable(out: str) -> None:
    """Refuse an output that cannot be written before any file is, so no set is half-written."""
    from scoutgcs.errors import InputError

    path = Path(out)
    if not path.parent.is_dir():
        raise InputError(f"output {out}: directory {path.parent} does not exist")
    if path.is_dir():
        raise InputError(f"output {out}: is a directory; expected a file name")
