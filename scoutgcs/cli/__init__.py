"""The command line: parse, call the library, print one line per error, return an exit code.

Each subcommand lives in its own module here and registers itself through ``register(subparsers)``;
this module only builds the parser and maps :class:`~scoutgcs.errors.ScoutError` to exit codes.
What every command shares is enforced here once: numeric flags in range at parse time
(:mod:`scoutgcs.cli.flag_ranges`), every file input a regular file and no output over an input
(:mod:`scoutgcs.cli.file_args`), the one JSON error object on stdout with ``--json``
(:mod:`scoutgcs.cli.json_errors`), and a quiet end when the reader of stdout goes away
(``scoutgcs ... | head -1``).
"""

from __future__ import annotations

import argparse
import importlib
import os
import re
import signal
import sys
import threading
import traceback
import warnings
from collections.abc import Mapping, Sequence
from typing import Any

from scoutgcs import __version__
from scoutgcs.config import MAP_BYTES_PER_CELL, MAX_CELLS_FLAG, MAX_MAP_CELLS
from scoutgcs.errors import EXIT_BAD_INPUT, EXIT_USAGE, ScoutError

# One module per subcommand (scoutgcs/cli/<name>.py), in the order --help lists them.
COMMAND_MODULES: list[str] = [
    "demo_cmd",
    "plan_cmd",
    "survey_cmd",
    "inspect_cmd",
    "corridor_cmd",
    "campaign_cmd",
    "check_cmd",
    "map_cmd",
    "render_cmd",
    "export_cmd",
    "view_cmd",
    "link_cmd",
    "fakes_cmd",
]


class _Parser(argparse.ArgumentParser):
    """argparse that raises instead of exiting, so ``main`` stays in charge of the exit code."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        # "-5,12" or "-33.9,151.2,10" (west or south of the origin) is a value, not an unknown
        # option: argparse only knows bare negative numbers. No option starts with a digit.
        self._negative_number_matcher = re.compile(r"^-\.?\d[\d.,eE+-]*$")

    def error(self, message: str) -> None:  # type: ignore[override]
        raise _UsageError(f"{self.prog}: {message}")


class _UsageError(Exception):
    pass


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="scoutgcs",
        description="Plan a scouting UAV's flight over an obstacle map and fly it on an autopilot.",
    )
    parser.add_argument("--version", action="version", version=f"scoutgcs {__version__}")
    parser.add_argument("--debug", action="store_true", help="show the full traceback on errors")
    parser.add_argument(
        MAX_CELLS_FLAG,
        type=_cell_count,
        default=MAX_MAP_CELLS,
        metavar="N",
        help=f"map size budget: most cells a map may have (default {MAX_MAP_CELLS:,})",
    )
    parser.add_argument("--band", type=_band_number, default=None, metavar="N", help=_BAND_HELP)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name in COMMAND_MODULES:
        importlib.import_module(f"scoutgcs.cli.{name}").register(sub)
    _accept_debug_everywhere(sub)
    from scoutgcs.cli.flag_ranges import check_ranges

    for leaf in _leaf_parsers(parser):
        check_ranges(leaf)
        if leaf.prog.split()[-1] not in _NO_MAP_COMMANDS:
            # Also after the subcommand; SUPPRESS keeps a top-level value when it is not given.
            leaf.add_argument(
                MAX_CELLS_FLAG,
                type=_cell_count,
                default=argparse.SUPPRESS,
                metavar="N",
                help=f"map size budget in cells (default {MAX_MAP_CELLS:,})",
            )
            leaf.add_argument(
                "--band", type=_band_number, default=argparse.SUPPRESS, metavar="N", help=_BAND_HELP
            )
    return parser


_BAND_HELP = "the band of a multi-band GeoTIFF that holds the heights (1-based)"


def _band_number(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected a band number (1, 2, ...), got {text!r}"
        ) from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a band number from 1, got {value}")
    return value


_NO_MAP_COMMANDS = frozenset({"upload", "download", "clear", "fake-autopilot", "link-proxy"})
"""Subcommands that never load a map, so ``--max-cells`` would only clutter their help."""


def _leaf_parsers(parser: argparse.ArgumentParser) -> list[argparse.ArgumentParser]:
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if not subs:
        return [parser]
    unique = {id(p): p for action in subs for p in action.choices.values()}
    return [leaf for p in unique.values() for leaf in _leaf_parsers(p)]


def _cell_count(text: str) -> int:
    try:
        value = int(text.replace("_", "").replace(",", ""))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected a whole number of cells, got {text!r}"
        ) from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected at least 1 cell, got {value}")
    return value


def _accept_debug_everywhere(sub: argparse._SubParsersAction[Any]) -> None:
    """Let ``--debug`` follow the subcommand too (``scoutgcs plan ... --debug``).

    SUPPRESS keeps a subcommand from resetting a ``--debug`` given before it.
    """
    for child in set(sub.choices.values()):
        if "--debug" not in child._option_string_actions:
            child.add_argument(
                "--debug",
                action="store_true",
                default=argparse.SUPPRESS,
                help="show the full traceback on errors",
            )
        for action in child._actions:
            if isinstance(action, argparse._SubParsersAction):
                _accept_debug_everywhere(action)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI in-process; exit code 0 ok, 2 usage, 3 bad input, 4 infeasible, 5 link."""
    args_list = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    stdout = _Watched(sys.stdout)
    try:
        args = parser.parse_args(args_list)
    except _UsageError as exc:
        print(exc, file=sys.stderr)
        if "--json" in args_list:
            _print_json_error(stdout, EXIT_USAGE, str(exc))
        return EXIT_USAGE
    except SystemExit as exc:  # --help and --version
        return int(exc.code or 0)
    if not getattr(args, "func", None):
        parser.print_help(sys.stderr)
        return EXIT_USAGE
    caught: list[warnings.WarningMessage] = []
    previous_handler = _handle_sigterm()
    wants_json = bool(getattr(args, "json", False))
    previous_stdout, sys.stdout = sys.stdout, stdout  # type: ignore[assignment]
    try:
        from scoutgcs.cli.file_args import check_file_args

        check_file_args(args)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("default")
            code = _run_command(args)
    except BrokenPipeError:
        return _quiet_after_closed_pipe()
    except ScoutError as exc:
        # The error line says what went wrong; library warnings on the way there (numpy
        # overflow, Pillow's size warning) would only bury it.
        if args.debug:
            traceback.print_exc()
            _print_warnings(caught)
        print(f"scoutgcs: error: {exc}", file=sys.stderr)
        if wants_json:
            from scoutgcs.cli.json_errors import summary_of

            _print_json_error(stdout, exc.exit_code, str(exc), summary_of(exc))
        return exc.exit_code
    except OSError as exc:
        # A file the operating system refused (a name too long, a full disk) on a path no
        # module turned into an InputError first: still one line naming it, never a traceback.
        if args.debug:
            traceback.print_exc()
        print(f"scoutgcs: error: {_os_error_line(exc)}", file=sys.stderr)
        if wants_json:
            _print_json_error(stdout, EXIT_BAD_INPUT, _os_error_line(exc))
        return EXIT_BAD_INPUT
    except MemoryError as exc:
        # A legitimately large input on a machine with less free memory than it needs: the
        # budget (--max-cells) refuses what no machine could hold; this is the rest.
        if args.debug:
            traceback.print_exc()
        print(f"scoutgcs: error: {_memory_error_line(exc)}", file=sys.stderr)
        if wants_json:
            _print_json_error(stdout, EXIT_BAD_INPUT, _memory_error_line(exc))
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("scoutgcs: interrupted", file=sys.stderr)
        return 130
    except _Terminated:
        print("scoutgcs: terminated", file=sys.stderr)
        return EXIT_TERMINATED
    finally:
        sys.stdout = previous_stdout
        if previous_handler is not None:
            signal.signal(signal.SIGTERM, previous_handler)
    _print_warnings(caught)
    return code


class _Watched:
    """stdout that remembers whether anything was written, so that a failed ``--json`` command
    that printed its own summary is not given a second JSON document."""

    def __init__(self, stream: Any) -> None:
        self._stream = stream
        self.written = False

    def write(self, text: str) -> int:
        if text:
            self.written = True
        return int(self._stream.write(text))

    def __getattr__(self, name: str) -> Any:
        return getattr(self._stream, name)


def _print_json_error(
    stdout: _Watched, code: int, message: str, summary: Mapping[str, Any] | None = None
) -> None:
    """The error object (:mod:`scoutgcs.cli.json_errors`) on stdout as strict JSON, unless the
    command already printed its own document there."""
    if stdout.written:
        return
    from scoutgcs.cli.json_errors import error_document
    from scoutgcs.jsontext import dumps_json

    try:
        print(dumps_json(error_document(code, message, summary)), file=stdout)
        stdout.flush()
    except BrokenPipeError:
        _quiet_after_closed_pipe()


EXIT_CLOSED_PIPE = 128 + signal.SIGPIPE
"""The shell's code for a writer whose reader went away (``... | head -1``)."""


def _quiet_after_closed_pipe() -> int:
    """The reader of stdout is gone: no error line, and nothing more for Python to flush at exit
    (which would print "Exception ignored ... BrokenPipeError")."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.__stdout__.fileno() if sys.__stdout__ else 1)
        os.close(devnull)
    except (OSError, ValueError):
        pass
    return EXIT_CLOSED_PIPE


def _os_error_line(exc: OSError) -> str:
    name = "" if exc.filename is None else str(exc.filename)
    if len(name) > MESSAGE_PATH_CHARS:
        name = f"{name[:MESSAGE_PATH_CHARS]}... ({len(name):,} characters)"
    reason = exc.strerror or type(exc).__name__
    return f"{name}: {reason}" if name else reason


def _memory_error_line(exc: MemoryError) -> str:
    detail = str(exc).splitlines()[0] if str(exc) else "an allocation failed"
    return (
        f"out of memory ({detail}): the input needs more memory than is free here; a map takes "
        f"about {MAP_BYTES_PER_CELL} bytes a cell to plan over"
    )


MESSAGE_PATH_CHARS = 120
"""A file name longer than this is cut in messages (the OS refused it anyway)."""

EXIT_TERMINATED = 128 + signal.SIGTERM
"""The shell's code for a process ended by SIGTERM."""


class _Terminated(BaseException):
    """SIGTERM, raised like KeyboardInterrupt so that every ``finally`` (temporary files of an
    atomic write, sockets) runs instead of the process vanishing mid-write."""


def _raise_terminated(signum: int, frame: object) -> None:
    raise _Terminated


def _handle_sigterm() -> Any:
    """Turn SIGTERM into :class:`_Terminated` while a command runs; the previous handler, or None
    where signals cannot be handled (not the main thread)."""
    if threading.current_thread() is not threading.main_thread():
        return None
    return signal.signal(signal.SIGTERM, _raise_terminated)


def _run_command(args: argparse.Namespace) -> int:
    from scoutgcs.deadline import planning_deadline

    timeout_s = args.timeout if getattr(args, "planning_deadline", False) else None
    with planning_deadline(timeout_s):
        if args.band is not None:
            from scoutgcs.geodata.geotiff import raster_band

            with raster_band(args.band):
                return _within_budget(args)
        return _within_budget(args)


def _within_budget(args: argparse.Namespace) -> int:
    if args.max_cells == MAX_MAP_CELLS:  # the default: no need to import the map package
        return int(args.func(args) or 0)
    from scoutgcs.maps.budget import map_cell_budget

    with map_cell_budget(args.max_cells):
        return int(args.func(args) or 0)


def _print_warnings(caught: Sequence[warnings.WarningMessage]) -> None:
    """Each library warning as one line (never the source line Python would add)."""
    seen: set[str] = set()
    for item in caught:
        text = f"scoutgcs: warning: {item.category.__name__}: {str(item.message).splitlines()[0]}"
        if text not in seen:
            seen.add(text)
            print(text, file=sys.stderr)


def run() -> None:
    """Console-script entry point."""
    try:
        code = main()
        sys.stdout.flush()
    except BrokenPipeError:
        code = _quiet_after_closed_pipe()
    sys.exit(code)
