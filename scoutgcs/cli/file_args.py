"""The files a command line names: inputs must be regular files, and no output may be an input.

Checked once for every command before it starts: a FIFO or a device given as a map, scenario,
mission or area would block its reader (past any ``--timeout``) or never end, and an output that
is one of the inputs (``plan --map b.geojson -o b.geojson``, or the same file through a link)
would replace what the command is reading. Both are refused with exit 3 and one line.
"""

from __future__ import annotations

import argparse
import os
from collections.abc import Iterator

from scoutgcs.errors import InputError
from scoutgcs.inputs import non_regular_kind

INPUT_DESTS = frozenset(
    {"area", "file", "fleet", "ground", "input", "map", "scenario", "visit", "terrain"}
)
"""Options and arguments that name files to read (some also take other values, e.g.
``--area "x,y;..."``: only a value naming an existing file is judged)."""
OUTPUT_DESTS = frozenset({"output", "png"})


def _values(args: argparse.Namespace, dests: frozenset[str]) -> Iterator[tuple[str, str]]:
    for dest in sorted(dests):
        value = getattr(args, dest, None)
        for item in value if isinstance(value, list) else [value]:
            if isinstance(item, str) and item:
                yield dest, item


_POSITIONAL_NAMES = {"file": "FILE", "input": "IN", "scenario": "SCENARIO", "output": "-o"}


def _flag(dest: str) -> str:
    return _POSITIONAL_NAMES.get(dest, f"--{dest.replace('_', '-')}")


def _stat(path: str) -> os.stat_result | None:
    try:
        return os.stat(path)
    except (OSError, ValueError):  # no such file, a name too long, a NUL byte: the reader says
        return None


def check_file_args(args: argparse.Namespace) -> None:
    """Refuse a non-regular input file, and an output that is (the same file as) an input."""
    inputs: list[tuple[str, str, os.stat_result]] = []
    for dest, value in _values(args, INPUT_DESTS):
        info = _stat(value)
        if info is None:
            continue
        kind = non_regular_kind(info.st_mode)
        if kind is not None and kind != "a directory":  # a folder of tiles is read by name
            raise InputError(f"{_flag(dest)} {value}: is {kind}, expected a regular file")
        inputs.append((dest, value, info))
    for dest, value in _values(args, OUTPUT_DESTS):
        out = _stat(value)
        if out is None:
            continue
        for in_dest, in_value, info in inputs:
            if (out.st_dev, out.st_ino) == (info.st_dev, info.st_ino):
                raise InputError(
                    f"{_flag(dest)} {value}: is the same file as the input {_flag(in_dest)} "
                    f"{in_value}; an output never replaces an input (name another file)"
                )
