"""Numeric flags are judged at parse time; --json failures and closed pipes end cleanly."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from scoutgcs.cli import EXIT_CLOSED_PIPE, _leaf_parsers, build_parser, main
from scoutgcs.cli.flag_ranges import NUMERIC_FLAG_RANGES
from scoutgcs.errors import EXIT_BAD_INPUT, EXIT_USAGE

HOSTILE = ("nan", "inf", "-inf", "1e308", "-1e308", "1e-9", "-1", "9" * 400)


def _flag_commands() -> list[tuple[str, tuple[str, ...]]]:
    """(flag, the subcommand words that take it) for every range-checked flag."""
    found: dict[str, tuple[str, ...]] = {}
    for leaf in _leaf_parsers(build_parser()):
        words = tuple(leaf.prog.split()[1:])
        for action in leaf._actions:
            if action.dest in NUMERIC_FLAG_RANGES and action.option_strings:
                found.setdefault(action.option_strings[-1], words)
    return sorted(found.items())


FLAGS = _flag_commands()


def test_every_range_names_a_flag_that_exists() -> None:
    dests = {flag.lstrip("-").replace("-", "_") for flag, _ in FLAGS}
    assert dests == set(NUMERIC_FLAG_RANGES)


@pytest.mark.parametrize(("flag", "words"), FLAGS)
@pytest.mark.parametrize("value", HOSTILE)
def test_a_value_out_of_range_exits_2_naming_the_flag_and_the_range(
    flag: str, words: tuple[str, ...], value: str, capsys: pytest.CaptureFixture[str]
) -> None:
    limits = NUMERIC_FLAG_RANGES[flag.lstrip("-").replace("-", "_")]
    inside = limits.holds(float(value))
    if inside:
        return  # 1e-9 is a fine radius
    assert main([*words, f"{flag}={value}"]) == EXIT_USAGE
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert f"argument {flag}" in err
    assert limits.text() in err or "invalid" in err, err  # "invalid float value: 'x'"


@settings(max_examples=40, deadline=None)
@given(value=st.floats(allow_nan=True, allow_infinity=True))
def test_the_height_range_is_exactly_what_the_parser_accepts(value: float) -> None:
    limits = NUMERIC_FLAG_RANGES["height"]
    parser = build_parser()
    argv = ["survey", "--map", "m", "--area", "a", "--start", "0,0", f"--height={value!r}"]
    try:
        parsed = parser.parse_args(argv)
    except Exception:  # the parser's usage error
        assert not limits.holds(value)
    else:
        assert limits.holds(value) and parsed.height == value


def test_json_usage_error_is_a_json_error_object(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["plan", "--speed", "nan", "--json"]) == EXIT_USAGE
    doc = json.loads(capsys.readouterr().out, parse_constant=_refuse)
    assert doc["ok"] is False and doc["status"] == "usage_error"
    assert doc["exit_code"] == EXIT_USAGE and "--speed" in doc["error"]


def test_json_failure_of_a_task_prints_one_error_object(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["survey", "--map", str(tmp_path / "none.npz"), "--area", "1,1;9,1;9,9"]
    assert main([*argv, "--start", "0,0", "--json"]) == EXIT_BAD_INPUT
    out, err = capsys.readouterr()
    (line,) = out.strip().splitlines()
    doc = json.loads(line, parse_constant=_refuse)
    assert doc == {
        "ok": False,
        "status": "invalid_input",
        "exit_code": EXIT_BAD_INPUT,
        "error": err.strip().removeprefix("scoutgcs: error: "),
    }


@pytest.mark.parametrize(
    "argv",
    [
        ["check", "none.plan"],
        ["view", "none.plan"],
        ["map", "info", "none.npz"],
        ["upload", "none.plan", "--connect", "udpout:127.0.0.1:9"],
        ["download", "-o", "x.plan", "--connect", "nowhere://x"],
        ["plan", "--map", "none.npz", "--start", "1,1", "--target", "9,9"],
    ],
)
def test_every_command_fails_with_the_one_json_error_object(
    argv: list[str], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch = pytest.MonkeyPatch()
    monkeypatch.chdir(tmp_path)
    try:
        assert main([*argv, "--json"]) == EXIT_BAD_INPUT
    finally:
        monkeypatch.undo()
    out, err = capsys.readouterr()
    (line,) = out.strip().splitlines()
    doc = json.loads(line, parse_constant=_refuse)
    assert {k: doc[k] for k in ("ok", "status", "exit_code")} == {
        "ok": False,
        "status": "invalid_input",
        "exit_code": EXIT_BAD_INPUT,
    }
    assert err.strip().splitlines()[-1] == f"scoutgcs: error: {doc['error']}"


def _refuse(constant: str) -> None:
    raise AssertionError(f"not strict JSON: {constant}")


@pytest.mark.parametrize("json_flag", [[], ["--json"]])
def test_a_closed_pipe_ends_quietly(tmp_path: Path, json_flag: list[str]) -> None:
    # `scoutgcs ... | head -1` after head has gone: the pipe has no reader left at all.
    read_fd, write_fd = os.pipe()
    os.close(read_fd)
    try:
        done = subprocess.run(
            [
                sys.executable,
                "-m",
                "scoutgcs",
                "map",
                "info",
                "builtin:city-block?size=60",
                *json_flag,
            ],
            stdout=write_fd,
            stderr=subprocess.PIPE,
            text=True,
            cwd=tmp_path,
            timeout=60,
        )
    finally:
        os.close(write_fd)
    assert done.stderr == ""  # no "Broken pipe", no "Exception ignored", no traceback
    # Output that was never read is no success: 141 (128 + SIGPIPE) from the CLI; rich's table
    # printer ends such a run with its own exit 1.
    assert done.returncode == (EXIT_CLOSED_PIPE if json_flag else 1)
