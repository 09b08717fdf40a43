"""``scoutgcs upload | download | clear``: the vehicle link from the command line.

Progress goes to stderr (a rich bar), the ``--json`` summary to stdout; a bad URL, a port in use
or a silent vehicle ends with exit 5 and one line, within ``--timeout``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from scoutgcs.link.connection import Connection

_TYPES = {"mission": 0, "fence": 1, "rally": 2, "all": 255}


def _common(parser: argparse.ArgumentParser, *, types_default: str) -> None:
    parser.add_argument(
        "--connect",
        metavar="URL",
        required=True,
        help="udpout:HOST:PORT, udpin:HOST:PORT, tcp:HOST:PORT, /dev/ttyUSB0:57600, udpin://...",
    )
    parser.add_argument(
        "--mission-type",
        choices=tuple(_TYPES),
        default=types_default,
        help=f"which list(s) (default {types_default})",
    )
    parser.add_argument("--sysid", type=int, default=None, help="the vehicle's system id")
    parser.add_argument("--compid", type=int, default=None, help="the vehicle's component id")
    parser.add_argument(
        "--signing-key", metavar="HEX", default=None, help="MAVLink 2 signing key (64 hex digits)"
    )
    parser.add_argument(
        "--timeout",
        type=float,
        default=5.0,
        metavar="S",
        help="seconds to wait for the vehicle's heartbeat (default 5)",
    )
    parser.add_argument("--json", action="store_true", help="print a JSON summary on stdout")


def register(subparsers: Any) -> None:
    up = subparsers.add_parser(
        "upload",
        help="upload a mission file to the vehicle, then verify it by download",
        description="Upload FILE's lists; success means the vehicle ACCEPTED and reads back equal.",
    )
    up.add_argument("file", metavar="FILE", help="a .plan, .waypoints or .geojson mission")
    up.add_argument("--no-verify", action="store_true", help="skip the readback check")
    _common(up, types_default="mission")
    up.set_defaults(func=_upload)

    down = subparsers.add_parser(
        "download",
        help="download the vehicle's mission to a file",
        description="Download the vehicle's list(s) and write them to FILE (format by suffix).",
    )
    down.add_argument("-o", "--output", metavar="FILE", required=True, help="where to write")
    _common(down, types_default="mission")
    down.set_defaults(func=_download)

    clr = subparsers.add_parser(
        "clear",
        help="clear the vehicle's mission (or fence, rally, all)",
        description="Send MISSION_CLEAR_ALL and wait for the vehicle's ACK.",
    )
    _common(clr, types_default="mission")
    clr.set_defaults(func=_clear)


def _connect(args: argparse.Namespace) -> Connection:
    from scoutgcs.errors import ConfigError
    from scoutgcs.link.connection import connect

    if not args.timeout > 0:
        raise ConfigError(f"--timeout {args.timeout}: expected > 0 s")
    return connect(
        args.connect,
        sysid=args.sysid,
        compid=args.compid,
        signing_key=args.signing_key,
        timeout_s=args.timeout,
    )


@contextmanager
def _progress_bar(enabled: bool) -> Iterator[Callable[[str, int, int], None] | None]:
    """A rich progress bar on stderr, one task per stage; nothing when stderr is not a terminal."""
    if not enabled:
        yield None
        return
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn

    tasks: dict[str, Any] = {}
    with Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        console=Console(stderr=True),
        transient=True,
    ) as bar:

        def update(stage: str, done: int, total: int) -> None:
            if stage not in tasks:
                tasks[stage] = bar.add_task(stage, total=total)
            bar.update(tasks[stage], completed=done, total=total)

        yield update


def _emit(args: argparse.Namespace, summary: dict[str, Any], line: str) -> None:
    if args.json:
        print(json.dumps(summary, sort_keys=True))
    print(line, file=sys.stderr)


def _upload(args: argparse.Namespace) -> int:
    from scoutgcs.formats import read_mission
    from scoutgcs.link.client import upload

    mission = read_mission(args.file)
    with _connect(args) as conn, _progress_bar(sys.stderr.isatty()) as progress:
        report = upload(
            conn,
            mission,
            (_TYPES[args.mission_type],),
            verify=not args.no_verify,
            progress=progress,
        )
    summary = report.to_json()
    summary["file"] = args.file
    summary["verified"] = all(r.verified or r.cleared for r in report.lists)
    state = "verified" if summary["verified"] else "accepted (not verified)"
    lists = ", ".join(f"{r.mission_type} {r.items}" for r in report.lists)
    _emit(args, summary, f"uploaded {lists} items in {report.duration_s:.2f} s: {state}")
    return 0


def _download(args: argparse.Namespace) -> int:
    from scoutgcs.formats import format_for, write_mission
    from scoutgcs.link.client import Session, download
    from scoutgcs.mission import Autopilot, Mission, MissionType

    format_for(args.output)  # refuse an unknown suffix before touching the link
    kinds = (
        (MissionType.MISSION, MissionType.FENCE, MissionType.RALLY)
        if args.mission_type == "all"
        else (MissionType(_TYPES[args.mission_type]),)
    )
    with _connect(args) as conn, _progress_bar(sys.stderr.isatty()) as progress:
        session = Session(conn)
        lists = {kind: tuple(download(session, kind, progress=progress)) for kind in kinds}
        autopilot = session.autopilot
    mission_items = lists.get(MissionType.MISSION, ())
    home_deg_m = (math.nan, math.nan, math.nan)
    if autopilot == Autopilot.ARDUPILOT and mission_items:
        seq0 = mission_items[0]  # ArduPilot's seq 0 is the vehicle's home (AMSL)
        home_deg_m = (seq0.lat_deg, seq0.lon_deg, seq0.z)
    mission = Mission(
        items=mission_items,
        fence=lists.get(MissionType.FENCE, ()),
        rally=lists.get(MissionType.RALLY, ()),
        home_lat_deg=home_deg_m[0],
        home_lon_deg=home_deg_m[1],
        home_alt_amsl_m=home_deg_m[2],
        autopilot=autopilot,
    )
    write_mission(args.output, mission)
    counts = {kind.name.lower(): len(items) for kind, items in lists.items()}
    summary = {"ok": True, "file": args.output, "autopilot": autopilot.name.lower(), **counts}
    text = ", ".join(f"{k} {v}" for k, v in counts.items())
    _emit(args, summary, f"downloaded {text} items to {args.output}")
    return 0


def _clear(args: argparse.Namespace) -> int:
    from scoutgcs.link.client import clear

    with _connect(args) as conn:
        clear(conn, _TYPES[args.mission_type])
    _emit(
        args,
        {"ok": True, "cleared": args.mission_type},
        f"cleared the vehicle's {args.mission_type} list",
    )
    return 0
