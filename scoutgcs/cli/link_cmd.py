"""``scoutgcs upload | download | clear``: the vehicle link from the command line.

Progress goes to stderr (a rich bar), the ``--json`` summary to stdout; a malformed URL is bad
input (exit 3); a port in use or a silent vehicle ends with exit 5 and one line, within
``--timeout``. An empty vehicle is not a failure: ``download`` says so and exits 0.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import TYPE_CHECKING, Any

from scoutgcs.cli import task_flags
from scoutgcs.config import LINK_COMMAND_TIMEOUT_S
from scoutgcs.errors import EXIT_INTERRUPTED
from scoutgcs.jsontext import dumps_json
from scoutgcs.wording import duration_text, list_count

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
    "which list(s) (default: the lists the file speaks for: all three for a .plan or .geojson, "
    "so the vehicle ends up holding exactly the file, as QGroundControl does; the one list a "
    "WPL, fence or rally file holds)"
)
DOWNLOAD_TYPES_HELP = (
    "which list(s) (default: every list FILE's format holds: all three for a .plan or .geojson, "
    "the mission for .waypoints/.txt, the fence for .fence.txt, the rally for .rally.txt)"
)
CLEAR_TYPES_HELP = "which list(s) (default all: mission, fence and rally, each cleared in turn)"


def _common(
    parser: argparse.ArgumentParser,
    *,
    types_default: str | None,
    types_help: str | None = None,
    many: bool = False,
) -> None:
    parser.add_argument(
        "--connect",
        metavar="URL",
        required=not many,
        action="append" if many else "store",
        default=[] if many else None,
        help="udpout:HOST:PORT, udpin:HOST:PORT, tcp:HOST:PORT, /dev/ttyUSB0:57600, udpin://..."
        + ("; one per FILE, in order, for several vehicles" if many else ""),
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
    up.add_argument(
        "file",
        metavar="FILE",
        nargs="*",
        help="a .plan, .geojson, .waypoints or .txt (WPL, MAVProxy fence or rally) file"
        " (several: one per vehicle, in parallel)",
    )
    up.add_argument(
        "--fleet", metavar="FLEET.toml", help="[[vehicle]] tables of file and connect, in parallel"
    )
    up.add_argument("--no-verify", action="store_true", help="skip the readback check")
    up.add_argument(
        "--autopilot",
        choices=("ardupilot", "px4"),
        default=None,
        help="autopilot a WPL FILE was written for (the format does not say; default: the "
        "connected vehicle's); the mission is retargeted to the vehicle's conventions either way",
    )
    up.add_argument(
        "--terrain",
        metavar="DEM.tif",
        help="answer the vehicle's terrain requests (terrain-frame missions) from this DEM, "
        "during the upload and until the vehicle stops asking",
    )
    _common(up, types_default=None, types_help=UPLOAD_TYPES_HELP, many=True)
    up.set_defaults(func=_upload)

    down = subparsers.add_parser(
        "download",
        help="download the vehicle's lists to a file (every list the format holds)",
        description="Download the vehicle's list(s) and write them to FILE (format by suffix).",
    )
    down.add_argument("-o", "--output", metavar="FILE", required=True, help="where to write")
    task_flags.add_loader_flag(down)
    _common(down, types_default=None, types_help=DOWNLOAD_TYPES_HELP)
    down.set_defaults(func=_download)

    clr = subparsers.add_parser(
        "clear",
        help="clear the vehicle's mission, fence and rally lists (or one of them)",
        description="Send MISSION_CLEAR_ALL for each list and wait for the vehicle's ACKs.",
    )
    _common(clr, types_default="all", types_help=CLEAR_TYPES_HELP)
    clr.set_defaults(func=_clear)


def _connect(args: argparse.Namespace) -> Connection:
    """Open the link and select the vehicle; starts the clock of the command's ``--timeout``."""
    import time

    from scoutgcs.config import LinkSettings
    from scoutgcs.errors import ConfigError, ConnectionFailed
    from scoutgcs.link.connection import connect, parse_url

    if not (args.timeout > 0 and math.isfinite(args.timeout)):
        raise ConfigError(f"--timeout {args.timeout}: expected a number of seconds > 0")
    try:
        parse_url(args.connect)
    except ConnectionFailed as exc:  # a malformed URL is bad input (exit 3), not a link failure
        raise ConfigError(f"--connect: {exc}") from None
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
        print(dumps_json(summary, sort_keys=True))
    print(line, file=sys.stderr)


@contextmanager
def _terrain_service(dem: str | None) -> Iterator[Any]:
    """A terrain responder over ``dem`` for the length of the link (None without a DEM)."""
    if dem is None:
        yield None
        return
    from scoutgcs.geodata.heights import RasterHeights
    from scoutgcs.link.terrain import TerrainResponder

    with RasterHeights(dem) as heights:
        yield TerrainResponder(heights)


def _upload(args: argparse.Namespace) -> int:
    """Read FILE (refused before connecting if broken), fit it to the vehicle, upload, verify.

    A WPL file does not name its autopilot: without ``--autopilot`` it is read for the vehicle
    that answers. What the readers or the retargeting changed is said on stderr, once.
    """
    from scoutgcs.cli.notes import warn_notes
    from scoutgcs.link.client import upload
    from scoutgcs.mission.formats import lists_in_file, notes, read_mission
    from scoutgcs.mission.items import Autopilot, autopilot_from_name

    if args.fleet or len(args.file) > 1 or len(args.connect) > 1:
        from scoutgcs.cli.fleet_upload import upload_several

        return upload_several(args)
    if len(args.file) != 1 or len(args.connect) != 1:
        from scoutgcs.errors import ConfigError

        raise ConfigError("upload: give FILE --connect URL (or several pairs, or --fleet)")
    args.file, args.connect = args.file[0], args.connect[0]
    chosen = autopilot_from_name(args.autopilot) if args.autopilot else None
    mission = read_mission(args.file, autopilot=chosen)
    if args.mission_type is not None:
        kinds = [_TYPES[args.mission_type]]
    else:
        kinds = [int(kind) for kind in lists_in_file(args.file, mission)]
        if len(kinds) == len(_TYPES) - 1:
            kinds = [_TYPES["all"]]  # the file speaks for every list: empty ones are cleared
    with (
        _terrain_service(args.terrain) as terrain,
        _connect(args) as conn,
        _progress_bar(sys.stderr.isatty()) as progress,
    ):
        if terrain is not None:
            conn.listeners.append(terrain)
        vehicle = conn.vehicle.autopilot if conn.vehicle else Autopilot.GENERIC
        if chosen is None and vehicle == Autopilot.PX4:
            mission = read_mission(args.file, autopilot=vehicle)  # a WPL home line is not an item
        warn_notes(args.file, notes(mission))
        where = _Where(progress)
        try:
            report = upload(
                _session(args, conn),
                mission,
                kinds,
                verify=not args.no_verify,
                progress=where,
            )
        except KeyboardInterrupt:
            held = where.what_the_vehicle_holds(conn, args)
            if args.json:
                from scoutgcs.cli.json_errors import error_document

                error = error_document(EXIT_INTERRUPTED, f"interrupted: {held}")
                print(dumps_json(error, sort_keys=True))
            print(f"scoutgcs: interrupted: {held}", file=sys.stderr)
            return EXIT_INTERRUPTED
        if terrain is not None:
            from scoutgcs.link.terrain import serve_terrain

            serve_terrain(conn, terrain)
    warn_notes(args.file, report.changes)
    summary = report.to_json()
    summary["file"] = args.file
    summary["verified"] = all(r.verified for r in report.lists)
    state = "verified" if summary["verified"] else "accepted (not verified)"
    # Count what the vehicle holds: only ArduPilot keeps a home at seq 0 (a file's home line
    # went nowhere on PX4).
    home_at_seq0 = report.autopilot == Autopilot.ARDUPILOT.name.lower()
    sent = ", ".join(
        list_count(r.mission_type, r.items, home_at_seq0) for r in report.lists if not r.cleared
    )
    cleared = " and ".join(r.mission_type for r in report.lists if r.cleared)
    text = (f"uploaded {sent}" if sent else "uploaded nothing") + (
        f" and cleared the {cleared} {'list' if ' and ' not in cleared else 'lists'} "
        "(empty in the file)"
        if cleared
        else ""
    )
    for lst in report.lists:
        for note in lst.readback_notes:
            print(f"note: {lst.mission_type} readback: {note}", file=sys.stderr)
    took = duration_text(report.duration_s)
    _emit(args, summary, f"{text} in {took}{_vehicle_text(conn)}: {state}")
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


def _check_vehicle_values(lists: dict[Any, tuple[Any, ...]], args: argparse.Namespace) -> None:
    """A value no mission file can hold (inf, out of range) came from the vehicle, not a file:
    say so, naming the vehicle, the list, the item and the field, before anything is built."""
    from scoutgcs.errors import MissionFormatError, TransferFailed

    for kind, items in lists.items():
        for item in items:
            try:
                item.validate(where=f"{kind.name.lower()} ")
            except MissionFormatError as exc:
                raise TransferFailed(
                    f"download: the vehicle at {args.connect} sent {exc}; "
                    f"nothing written to {args.output}"
                ) from None


def _download(args: argparse.Namespace) -> int:
    """Write what the vehicle holds so that ``upload`` takes the file back unchanged.

    By default every list the output format holds is downloaded (a .plan gets all three, so an
    empty fence in the file means the vehicle had none). The current flag is reset to seq 0 (the
    vehicle marks its active item, or none). The home is ArduPilot's seq 0, else the vehicle's
    HOME_POSITION, else the first positioned item, and a note says which. A vehicle with nothing
    to write (ArduPilot: only its home) ends with exit 0 and a message, and no file is written,
    since the formats refuse a file without items; lists the format cannot hold are named.
    """
    from dataclasses import replace

    from scoutgcs.cli.notes import warn_notes
    from scoutgcs.errors import ConfigError
    from scoutgcs.link.client import download, vehicle_home
    from scoutgcs.link.traps import second_home
    from scoutgcs.mission.formats import format_for, loader_notes, write_mission
    from scoutgcs.mission.items import Autopilot, Mission, MissionType
    from scoutgcs.mission.retarget import planned_home

    fmt = format_for(args.output)  # refuse an unknown suffix before touching the link
    if args.mission_type is None:
        kinds = tuple(fmt.LISTS)
    elif args.mission_type == "all":
        kinds = (MissionType.MISSION, MissionType.FENCE, MissionType.RALLY)
    else:
        kinds = (MissionType(_TYPES[args.mission_type]),)
        if kinds[0] not in fmt.LISTS:
            held = " and ".join(k.name.lower() for k in fmt.LISTS)
            raise ConfigError(
                f"{args.output}: a {fmt.SUFFIXES[0]} file holds only the {held} list, not the "
                f"{args.mission_type}; write a .plan or .geojson"
            )
    notes: list[str] = []
    with _connect(args) as conn, _progress_bar(sys.stderr.isatty()) as progress:
        session = _session(args, conn)
        lists = {kind: tuple(download(session, kind, progress=progress)) for kind in kinds}
        _check_vehicle_values(lists, args)
        autopilot = session.autopilot
        trap = second_home(lists.get(MissionType.MISSION, ()), autopilot)
        if trap is not None:
            notes.append(trap)
        mission_items = tuple(
            replace(item, current=int(item.seq == 0)) for item in lists.get(MissionType.MISSION, ())
        )
        home_deg_m: tuple[float, float, float] | None = None
        if autopilot == Autopilot.ARDUPILOT and mission_items:
            seq0 = mission_items[0]  # ArduPilot's seq 0 is the vehicle's home (AMSL)
            home_deg_m = (seq0.lat_deg, seq0.lon_deg, seq0.z)
        elif mission_items:
            stack = Autopilot.PX4 if autopilot == Autopilot.PX4 else Autopilot.GENERIC
            bare = Mission(items=mission_items, autopilot=stack)
            home_deg_m = planned_home(bare, vehicle_home(session), notes)
    real_items = len(mission_items) - (1 if autopilot == Autopilot.ARDUPILOT else 0)
    left_out = [
        kind.name.lower()
        for kind in (MissionType.FENCE, MissionType.RALLY)
        if lists.get(kind) and kind not in fmt.LISTS
    ]
    kept = [kind for kind in kinds if kind != MissionType.MISSION and kind in fmt.LISTS]
    if real_items <= 0 and not any(lists.get(kind) for kind in kept):
        names = [k.name.lower() for k in kinds]
        asked = (
            f"{', '.join(names[:-1])} and {names[-1]} lists are"
            if len(names) > 1
            else f"{names[0]} list is"
        )
        only_home = " (only its home at seq 0)" if mission_items and real_items == 0 else ""
        dropped = f" and its {' and '.join(left_out)} cannot go in {fmt.SUFFIXES[0]}"
        # An empty vehicle is an answer, not a link failure: exit 0, say so, write nothing.
        _emit(
            args,
            {
                "ok": True,
                "file": None,
                "empty": True,
                "autopilot": autopilot.name.lower(),
                "vehicle": _vehicle_json(conn),
            },
            f"download: the vehicle's {asked} empty{only_home}{dropped if left_out else ''}; "
            f"nothing written to {args.output}",
        )
        return 0
    home = home_deg_m if home_deg_m is not None else (math.nan, math.nan, math.nan)
    mission = Mission(
        items=mission_items,
        fence=lists.get(MissionType.FENCE, ()),
        rally=lists.get(MissionType.RALLY, ()),
        home_lat_deg=home[0],
        home_lon_deg=home[1],
        home_alt_amsl_m=home[2],
        autopilot=autopilot,
    )
    options = task_flags.write_options(args)
    write_mission(args.output, mission, options=options)
    warn_notes(args.output, notes)
    for note in loader_notes(args.output, mission, options):
        print(f"scoutgcs: note: {note}", file=sys.stderr)
    counts = {kind.name.lower(): len(items) for kind, items in lists.items()}
    summary = {
        "ok": True,
        "file": args.output,
        "autopilot": autopilot.name.lower(),
        "vehicle": _vehicle_json(conn),
        "left_out": left_out,
        "notes": notes,
        **counts,
    }
    present = {k: v for k, v in counts.items() if v or k == "mission"}
    text = ", ".join(list_count(k, v, autopilot == Autopilot.ARDUPILOT) for k, v in present.items())
    empty = [k for k in counts if k not in present]
    text += f" (no {' or '.join(empty)} on the vehicle)" if empty else ""
    note = f" ({' and '.join(left_out)} left out: {fmt.SUFFIXES[0]} cannot hold them)"
    _emit(
        args,
        summary,
        f"downloaded {text} to {args.output}{note if left_out else ''}{_vehicle_text(conn)}",
    )
    return 0


def _clear(args: argparse.Namespace) -> int:
    """Clear the named list, or (default) each of the three in turn, so no list is left behind.

    Each list is cleared with its own MISSION_CLEAR_ALL rather than one for MAV_MISSION_TYPE_ALL,
    which not every stack answers.
    """
    from scoutgcs.link.client import clear
    from scoutgcs.mission.items import MissionType

    kinds = (
        (MissionType.MISSION, MissionType.FENCE, MissionType.RALLY)
        if args.mission_type == "all"
        else (MissionType(_TYPES[args.mission_type]),)
    )
    with _connect(args) as conn:
        session = _session(args, conn)
        for kind in kinds:
            clear(session, kind)
    names = [kind.name.lower() for kind in kinds]
    lists = (
        "mission, fence and rally lists" if len(names) == len(_TYPES) - 1 else f"{names[0]} list"
    )
    summary = {
        "ok": True,
        "cleared": args.mission_type,
        "lists": names,
        "vehicle": _vehicle_json(conn),
    }
    _emit(args, summary, f"cleared the vehicle's {lists}{_vehicle_text(conn)}")
    return 0
