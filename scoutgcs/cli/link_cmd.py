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

from scoutgcs.config import LINK_COMMAND_TIMEOUT_S
from scoutgcs.errors import EXIT_INTERRUPTED

if TYPE_CHECKING:
    from scoutgcs.link.client import Session
    from scoutgcs.link.connection import Connection

_TYPES = {"mission": 0, "fence": 1, "rally": 2, "all": 255}


def _timeout_help() -> str:
    """--timeout's help, with the defaults and the retry budget taken from the settings."""
    from scoutgcs.config import LINK_COMMAND_TIMEOUT_S, LinkSettings

    s = LinkSettings()
    return (
        f"bound in seconds on the whole command: heartbeat wait (at most "
        f"{s.heartbeat_timeout_s:g} s of it), transfers and readback (default "
        f"{LINK_COMMAND_TIMEOUT_S:g}). Retry budget per transfer: a resend after an adaptive "
        f"timeout of {s.min_timeout_s:g}-{s.max_timeout_s:g} s, up to {s.max_retries} in a row "
        f"without progress ({s.silent_retries} if the vehicle never answers); an upload restarts "
        f"up to {s.upload_attempts} times, a download {s.download_attempts} times; a busy "
        f"vehicle gets {s.busy_retries} retries after {s.busy_wait_s:g} s"
    )


UPLOAD_TYPES_HELP = (
    "which list(s) (default: all for a .plan or .geojson, so the vehicle ends up holding exactly "
    "the file, as QGroundControl does; mission for a .waypoints)"
)


def _common(
    parser: argparse.ArgumentParser, *, types_default: str | None, types_help: str | None = None
) -> None:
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
        help=types_help or f"which list(s) (default {types_default})",
    )
    parser.add_argument(
        "--sysid",
        type=int,
        default=None,
        help="the vehicle's system id (needed when several autopilots share the link; default: "
        "the only autopilot heard)",
    )
    parser.add_argument("--compid", type=int, default=None, help="the vehicle's component id")
    parser.add_argument(
        "--signing-key", metavar="HEX", default=None, help="MAVLink 2 signing key (64 hex digits)"
    )
    parser.add_argument(
        "--timeout",
        type=float,
        default=LINK_COMMAND_TIMEOUT_S,
        metavar="S",
        help=_timeout_help(),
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
    up.add_argument(
        "--autopilot",
        choices=("ardupilot", "px4"),
        default=None,
        help="autopilot a .waypoints FILE was written for (the format does not say; "
        "default: the connected vehicle's)",
    )
    _common(up, types_default=None, types_help=UPLOAD_TYPES_HELP)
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
    """Open the link and select the vehicle; starts the clock of the command's ``--timeout``."""
    import time

    from scoutgcs.config import LinkSettings
    from scoutgcs.errors import ConfigError
    from scoutgcs.link.connection import connect

    if not (args.timeout > 0 and math.isfinite(args.timeout)):
        raise ConfigError(f"--timeout {args.timeout}: expected a number of seconds > 0")
    args.deadline_s = time.monotonic() + args.timeout

    def waiting(elapsed_s: float, limit_s: float) -> None:
        print(
            f"waiting for a vehicle heartbeat on {args.connect} ({elapsed_s:.0f} of {limit_s:g} s)",
            file=sys.stderr,
        )

    return connect(
        args.connect,
        sysid=args.sysid,
        compid=args.compid,
        signing_key=args.signing_key,
        timeout_s=min(args.timeout, LinkSettings().heartbeat_timeout_s),
        on_wait=waiting,
    )


def _session(args: argparse.Namespace, conn: Connection) -> Session:
    """The link session, bounded by the command's ``--timeout``."""
    from scoutgcs.link.client import Session

    return Session(conn, deadline_s=args.deadline_s, timeout_s=args.timeout)


def _vehicle_json(conn: Connection) -> dict[str, Any]:
    vehicle = conn.vehicle
    if vehicle is None:
        return {}
    return {"sysid": vehicle.sysid, "compid": vehicle.compid}


def _vehicle_text(conn: Connection) -> str:
    vehicle = conn.vehicle
    if vehicle is None:
        return ""
    return f" (vehicle sysid {vehicle.sysid} compid {vehicle.compid}, {vehicle.autopilot_label})"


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


def _readable_for_some_autopilot(path: str) -> None:
    """Refuse a broken .waypoints before connecting: it must read for ArduPilot or for PX4."""
    from scoutgcs.errors import MissionFormatError
    from scoutgcs.mission.formats import read_mission
    from scoutgcs.mission.items import Autopilot

    try:
        read_mission(path, autopilot=Autopilot.ARDUPILOT)
    except MissionFormatError as first:
        try:
            read_mission(path, autopilot=Autopilot.PX4)
        except MissionFormatError:
            raise first from None


def _upload(args: argparse.Namespace) -> int:
    from scoutgcs.link.client import upload
    from scoutgcs.mission.formats import format_for, qgc_wpl, read_mission
    from scoutgcs.mission.items import Autopilot, autopilot_from_name

    # A .waypoints file does not name its autopilot (line 0 is home on ArduPilot only): without
    # --autopilot it is read for the vehicle that answers. Every other file is checked up front.
    names_itself = format_for(args.file).SUFFIXES != qgc_wpl.SUFFIXES
    chosen = autopilot_from_name(args.autopilot) if args.autopilot else None
    mission = read_mission(args.file, autopilot=chosen) if names_itself or chosen else None
    if args.mission_type is None:
        args.mission_type = "all" if format_for(args.file).HOLDS_FENCE else "mission"
    if mission is None:
        _readable_for_some_autopilot(args.file)
    with _connect(args) as conn, _progress_bar(sys.stderr.isatty()) as progress:
        if mission is None:
            vehicle = conn.vehicle.autopilot if conn.vehicle else Autopilot.GENERIC
            stack = Autopilot.PX4 if vehicle == Autopilot.PX4 else Autopilot.ARDUPILOT
            mission = read_mission(args.file, autopilot=stack)
        where = _Where(progress)
        try:
            report = upload(
                _session(args, conn),
                mission,
                (_TYPES[args.mission_type],),
                verify=not args.no_verify,
                progress=where,
            )
        except KeyboardInterrupt:
            print(
                f"scoutgcs: interrupted: {where.what_the_vehicle_holds(conn, args)}",
                file=sys.stderr,
            )
            return EXIT_INTERRUPTED
    summary = report.to_json()
    summary["file"] = args.file
    summary["verified"] = all(r.verified or r.cleared for r in report.lists)
    state = "verified" if summary["verified"] else "accepted (not verified)"
    sent = ", ".join(f"{r.mission_type} {r.items}" for r in report.lists if not r.cleared)
    cleared = ", ".join(r.mission_type for r in report.lists if r.cleared)
    text = (f"uploaded {sent} items" if sent else "uploaded nothing") + (
        f" and cleared {cleared} (empty in the file)" if cleared else ""
    )
    for lst in report.lists:
        for note in lst.readback_notes:
            print(f"note: {lst.mission_type} readback: {note}", file=sys.stderr)
    _emit(args, summary, f"{text} in {report.duration_s:.2f} s{_vehicle_text(conn)}: {state}")
    return 0


class _Where:
    """Remembers how far an upload got (the progress stages), to say what an interrupt left."""

    def __init__(self, inner: Callable[[str, int, int], None] | None) -> None:
        self.inner = inner
        self.stage = ""
        self.done = 0
        self.total = 0

    def __call__(self, stage: str, done: int, total: int) -> None:
        self.stage, self.done, self.total = stage, done, total
        if self.inner is not None:
            self.inner(stage, done, total)

    def what_the_vehicle_holds(self, conn: Connection, args: argparse.Namespace) -> str:
        from scoutgcs.mission.items import Autopilot

        check = f"check with: scoutgcs download --connect {args.connect} -o check.plan"
        verb, _, name = self.stage.partition(" ")
        vehicle = conn.vehicle.autopilot if conn.vehicle else Autopilot.GENERIC
        if verb == "verify":
            return f"the vehicle had ACCEPTED the {name} list, not yet verified; {check}"
        if not verb:
            return f"before any item went out; the vehicle keeps what it held; {check}"
        stored = f"after the vehicle stored {self.done} of {self.total} {name} items"
        if vehicle == Autopilot.ARDUPILOT and name == "mission":
            held = (
                "ArduPilot writes missions in place, so it may now hold a partial mission (the "
                f"new items up to {max(self.done - 1, 0)}, then old ones): do not fly it"
            )
        elif vehicle == Autopilot.PX4 or name == "fence":  # ArduPilot buffers fences
            held = f"the vehicle keeps its previous {name} list until an upload completes"
        else:
            held = "the vehicle may hold its previous, a partial or the new list"
        return f"{stored}; {held}; {check}, then upload again or clear"


def _download(args: argparse.Namespace) -> int:
    """Write what the vehicle holds so that ``upload`` takes the file back unchanged.

    The current flag is reset to seq 0 (the vehicle marks its active item, or none). A vehicle
    with nothing to write (ArduPilot: only its home) is an error and no file is written, since
    the formats refuse a file without items; lists the format cannot hold are named, not hidden.
    """
    from dataclasses import replace

    from scoutgcs.errors import ConfigError, LinkError
    from scoutgcs.link.client import download
    from scoutgcs.mission.formats import format_for, write_mission
    from scoutgcs.mission.items import Autopilot, Mission, MissionType

    fmt = format_for(args.output)  # refuse an unknown suffix before touching the link
    if args.mission_type in ("fence", "rally") and not fmt.HOLDS_FENCE:
        raise ConfigError(
            f"{args.output}: a {fmt.SUFFIXES[0]} file holds only the mission list, not the "
            f"{args.mission_type}; write a .plan or .geojson"
        )
    kinds = (
        (MissionType.MISSION, MissionType.FENCE, MissionType.RALLY)
        if args.mission_type == "all"
        else (MissionType(_TYPES[args.mission_type]),)
    )
    with _connect(args) as conn, _progress_bar(sys.stderr.isatty()) as progress:
        session = _session(args, conn)
        lists = {kind: tuple(download(session, kind, progress=progress)) for kind in kinds}
        autopilot = session.autopilot
    mission_items = tuple(
        replace(item, current=int(item.seq == 0)) for item in lists.get(MissionType.MISSION, ())
    )
    home_deg_m = (math.nan, math.nan, math.nan)
    if autopilot == Autopilot.ARDUPILOT and mission_items:
        seq0 = mission_items[0]  # ArduPilot's seq 0 is the vehicle's home (AMSL)
        home_deg_m = (seq0.lat_deg, seq0.lon_deg, seq0.z)
    real_items = len(mission_items) - (1 if autopilot == Autopilot.ARDUPILOT else 0)
    left_out = [
        kind.name.lower()
        for kind in (MissionType.FENCE, MissionType.RALLY)
        if lists.get(kind) and not fmt.HOLDS_FENCE
    ]
    kept = [
        kind for kind in (MissionType.FENCE, MissionType.RALLY) if kind.name.lower() not in left_out
    ]
    if real_items <= 0 and not any(lists.get(kind) for kind in kept):
        every = args.mission_type == "all" and not left_out
        asked = (
            "mission, fence and rally lists are" if every else f"{kinds[0].name.lower()} list is"
        )
        home = " (only its home at seq 0)" if mission_items and real_items == 0 else ""
        dropped = f" and its {' and '.join(left_out)} cannot go in {fmt.SUFFIXES[0]}"
        raise LinkError(
            f"download: the vehicle's {asked} empty{home}{dropped if left_out else ''}; "
            f"nothing written to {args.output}"
        )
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
    summary = {
        "ok": True,
        "file": args.output,
        "autopilot": autopilot.name.lower(),
        "vehicle": _vehicle_json(conn),
        "left_out": left_out,
        **counts,
    }
    text = ", ".join(f"{k} {v}" for k, v in counts.items())
    note = f" ({' and '.join(left_out)} left out: {fmt.SUFFIXES[0]} cannot hold them)"
    _emit(
        args,
        summary,
        f"downloaded {text} items to {args.output}{note if left_out else ''}{_vehicle_text(conn)}",
    )
    return 0


def _clear(args: argparse.Namespace) -> int:
    from scoutgcs.link.client import clear

    with _connect(args) as conn:
        clear(_session(args, conn), _TYPES[args.mission_type])
    _emit(
        args,
        {"ok": True, "cleared": args.mission_type, "vehicle": _vehicle_json(conn)},
        f"cleared the vehicle's {args.mission_type} list{_vehicle_text(conn)}",
    )
    return 0
