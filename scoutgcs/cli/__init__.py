"""The command line: parse, call the library, print one line per error, return an exit code.

Each subcommand lives in its own module here and registers itself through ``register(subparsers)``;
this module only builds the parser and maps :class:`~scoutgcs.errors.ScoutError` to exit codes.
"""

from __future__ import annotations

import argparse
import importlib
import re
import sys
import traceback
from collections.abc import Sequence
from typing import Any

from scoutgcs import __version__
from scoutgcs.errors import EXIT_USAGE, ScoutError

# One module per subcommand (scoutgcs/cli/<name>.py), in the order --help lists them.
COMMAND_MODULES: list[str] = [
    "demo_cmd",
    "plan_cmd",
    "survey_cmd",
    "map_cmd",
    "render_cmd",
    "export_cmd",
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
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name in COMMAND_MODULES:
        importlib.import_module(f"scoutgcs.cli.{name}").register(sub)
    _accept_debug_everywhere(sub)
    return parser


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
    try:
        args = parser.parse_args(args_list)
    except _UsageError as exc:
        print(exc, file=sys.stderr)
        return EXIT_USAGE
    except SystemExit as exc:  # --help and --version
        return int(exc.code or 0)
    if not getattr(args, "func", None):
        parser.print_help(sys.stderr)
        return EXIT_USAGE
    try:
        return int(args.func(args) or 0)
    except ScoutError as exc:
        if args.debug:
            traceback.print_exc()
        print(f"scoutgcs: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("scoutgcs: interrupted", file=sys.stderr)
        return 130


def run() -> None:
    """Console-script entry point."""
    sys.exit(main())
