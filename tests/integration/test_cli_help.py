"""What ``--help`` promises: every default is stated with its unit, and the entry points work."""

from __future__ import annotations

import argparse
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from scoutgcs.cli import build_parser, main

ROOT = Path(__file__).resolve().parents[2]


def _subparsers(parser: argparse.ArgumentParser) -> Iterator[tuple[str, argparse.ArgumentParser]]:
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, child in action.choices.items():
                yield name, child
                yield from ((f"{name} {n}", c) for n, c in _subparsers(child))


def _options_with_defaults() -> list[tuple[str, str, str]]:
    rows = []
    for command, parser in _subparsers(build_parser()):
        for action in parser._actions:
            flag_only = action.nargs == 0
            if (
                action.option_strings
                and not flag_only
                and action.default not in (None, [], "==SUPPRESS==")
            ):
                rows.append((command, action.option_strings[-1], action.help or ""))
    return rows


@pytest.mark.parametrize(("command", "option", "help_text"), _options_with_defaults())
def test_every_option_with_a_default_states_it(command: str, option: str, help_text: str) -> None:
    assert "default" in help_text, f"scoutgcs {command} {option}: help does not state its default"


@pytest.mark.parametrize(
    ("command", "option", "needles"),
    [
        ("demo", "--outdir", ("default scoutgcs-demo",)),
        ("demo", "--seed", ("default 1",)),
        ("demo", "--loss", ("default 0.1",)),
        ("plan", "--trigger-distance", ("metres", "default")),
        ("plan", "--overlap", ("default 0.7",)),
        ("plan", "--max-climb", ("m per m", "deg", "m/s of climb")),
        ("plan", "--origin", ("AMSL", "degrees")),
        ("fake-autopilot", "--loss", ("default 0",)),
        ("fake-autopilot", "--latency", ("seconds", "default 0")),
        ("link-proxy", "--latency", ("seconds", "default 0")),
    ],
)
def test_help_names_the_unit_and_default(
    command: str, option: str, needles: tuple[str, ...]
) -> None:
    parser = dict(_subparsers(build_parser()))[command]
    (action,) = [a for a in parser._actions if option in a.option_strings]
    text = argparse.HelpFormatter("x")._expand_help(action)
    for needle in needles:
        assert needle in text, f"{command} {option}: {text!r} lacks {needle!r}"


def test_python_dash_m_scoutgcs_runs_the_cli() -> None:
    done = subprocess.run(
        [sys.executable, "-m", "scoutgcs", "--version"],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=60,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith("scoutgcs ")


@pytest.mark.parametrize("where", ["before", "after"])
def test_debug_is_accepted_before_or_after_the_subcommand(
    where: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    command = ["map", "info", str(tmp_path / "missing.npz")]
    argv = ["--debug", *command] if where == "before" else [*command, "--debug"]
    assert main(argv) == 3
    err = capsys.readouterr().err
    assert "Traceback" in err and "missing.npz: map file not found" in err


def test_without_debug_an_error_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["map", "info", str(tmp_path / "missing.npz")]) == 3
    assert len(capsys.readouterr().err.strip().splitlines()) == 1
