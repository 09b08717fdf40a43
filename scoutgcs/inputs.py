"""Reading files a user hands us, within stated limits, so that hostile text fails in one line.

Every text reader (mission files, path JSON, scenario TOML) comes through here: a file is refused
by its size before it is read (``INPUT_FILE_MAX_BYTES``), JSON by its nesting depth before it is
parsed (``INPUT_MAX_NESTING``; deeper documents make the parsers recurse until Python gives up),
integer literals by their digit count (``INPUT_MAX_INT_DIGITS``; Python refuses to convert more
than 4,300 digits, with a three-line error), and operating-system failures such as a file name
too long become one line naming the file. Only regular files are read: a FIFO would block the open
until some writer came (past any ``--timeout``), and a device never ends, so both are refused
from ``stat`` before anything is opened (:func:`check_regular_file`).
"""

from __future__ import annotations

import json
import math
import os
import re
import stat
from pathlib import Path
from typing import Any

import numpy as np

from scoutgcs.config import INPUT_FILE_MAX_BYTES, INPUT_MAX_INT_DIGITS, INPUT_MAX_NESTING
from scoutgcs.errors import InputError

__all__ = [
    "check_json_nesting",
    "check_regular_file",
    "loads_json",
    "loads_toml",
    "non_regular_kind",
    "read_text_file",
    "show_number",
]

SHOW_INT_LIMIT = 10**20
SHOW_TEXT_CHARS = 40
LOG10_2 = math.log10(2)
_JSON_STRING = re.compile(r'"(?:[^"\\]|\\.)*"', re.DOTALL)


def show_number(value: object) -> str:
    """A value for a one-line message: a huge integer as its size, not thousands of digits."""
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) >= SHOW_INT_LIMIT:
        sign = "a negative" if value < 0 else "an"
        return f"{sign} integer of about {value.bit_length() * LOG10_2:.0f} digits"
    text = repr(value)
    return text if len(text) <= SHOW_TEXT_CHARS else f"{text[:SHOW_TEXT_CHARS]}..."


_NON_REGULAR_KINDS = (
    (stat.S_ISFIFO, "a FIFO (named pipe)"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISSOCK, "a socket"),
    (stat.S_ISDIR, "a directory"),
)


def non_regular_kind(mode: int) -> str | None:
    """What a ``st_mode`` is when it is not a regular file ("a FIFO (named pipe)", ...)."""
    for test, kind in _NON_REGULAR_KINDS:
        if test(mode):
            return kind
    return None


def check_regular_file(
    path: str | os.PathLike[str],
    *,
    error: type[InputError],
    what: str,
    max_bytes: int | None = None,
) -> int:
    """The size of ``path`` if it is a regular file within ``max_bytes``; else ``error``.

    Judged by ``stat`` alone, before any open: opening a FIFO blocks until a writer comes.
    """
    p = Path(path)
    try:
        info = os.stat(p)
    except FileNotFoundError:
        raise error(f"{p}: cannot read {what} (no such file)") from None
    except (OSError, ValueError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) else str(exc)
        raise error(f"{p}: cannot read {what} ({reason or type(exc).__name__})") from None
    kind = non_regular_kind(info.st_mode)
    if kind is not None:
        raise error(f"{p}: is {kind}, expected a regular {what} file")
    if max_bytes is not None and info.st_size > max_bytes:
        raise error(
            f"{p}: {info.st_size:,} bytes is over the {max_bytes:,}-byte limit for {what} files"
        )
    return int(info.st_size)


def read_text_file(path: str | os.PathLike[str], *, error: type[InputError], what: str) -> str:
    """The UTF-8 text of ``path``; ``error`` (one line naming the file) for anything else.

    ``what`` names the kind of file in the size message ("mission", "path", "scenario").
    """
    p = Path(path)
    check_regular_file(p, error=error, what=what, max_bytes=INPUT_FILE_MAX_BYTES)
    try:
        with p.open("rb") as handle:
            size_bytes = os.fstat(handle.fileno()).st_size
            if size_bytes > INPUT_FILE_MAX_BYTES:
                raise error(
                    f"{p}: {size_bytes:,} bytes is over the {INPUT_FILE_MAX_BYTES:,}-byte limit "
                    f"for {what} files"
                )
            data = handle.read(INPUT_FILE_MAX_BYTES + 1)
    except FileNotFoundError:
        raise error(f"{p}: cannot read {what} (no such file)") from None
    except IsADirectoryError:
        raise error(f"{p}: is a directory, expected a {what} file") from None
    except OSError as exc:
        raise error(f"{p}: cannot read {what} ({exc.strerror or type(exc).__name__})") from None
    if len(data) > INPUT_FILE_MAX_BYTES:  # it grew while we read it (a pipe or a device)
        raise error(f"{p}: over the {INPUT_FILE_MAX_BYTES:,}-byte limit for {what} files")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error(f"{p}: not UTF-8 text (byte {exc.start})") from None


def check_json_nesting(text: str, *, error: type[InputError]) -> None:
    """Refuse JSON whose arrays and objects nest deeper than ``INPUT_MAX_NESTING``, unparsed."""
    brackets = _JSON_STRING.sub("", text).encode("utf-8", "replace")
    raw = np.frombuffer(brackets, dtype=np.uint8)
    opens = (raw == ord("[")) | (raw == ord("{"))
    closes = (raw == ord("]")) | (raw == ord("}"))
    at = np.flatnonzero(opens | closes)
    if not len(at):
        return
    depth = np.cumsum(np.where(opens[at], 1, -1), dtype=np.int64)
    deepest = int(depth.max())
    if deepest > INPUT_MAX_NESTING:
        raise error(
            f"arrays and objects nest {deepest} deep; at most {INPUT_MAX_NESTING} levels expected"
        )


def _bounded_int(error: type[InputError]) -> Any:
    def parse(digits: str) -> int:
        if len(digits.lstrip("-")) > INPUT_MAX_INT_DIGITS:
            raise error(
                f"an integer literal of {len(digits.lstrip('-')):,} digits; at most "
                f"{INPUT_MAX_INT_DIGITS} expected"
            )
        return int(digits)

    return parse


def loads_json(text: str, *, error: type[InputError]) -> Any:
    """``json.loads`` within the nesting and digit limits (syntax errors stay JSONDecodeError)."""
    check_json_nesting(text, error=error)
    try:
        return json.loads(text, parse_int=_bounded_int(error))
    except RecursionError:  # nesting hidden from the scan; never expected, but never a traceback
        raise error(f"nested too deeply; at most {INPUT_MAX_NESTING} levels expected") from None


def loads_toml(text: str, *, error: type[InputError]) -> dict[str, Any]:
    """``tomllib.loads`` within the limits; every failure is ``error`` with one line."""
    try:
        import tomllib
    except ImportError:  # Python 3.10
        import tomli as tomllib  # type: ignore[no-redef]

    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error(f"not valid TOML ({exc})") from None
    except RecursionError:
        raise error(f"nested too deeply; at most {INPUT_MAX_NESTING} levels expected") from None
    except ValueError as exc:  # an integer over Python's 4,300-digit conversion limit
        raise error(f"not valid TOML ({str(exc).splitlines()[0]})") from None
