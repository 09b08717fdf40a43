"""Grid maps in the Moving AI Lab's ``.map`` format: the benchmark set grid planners are judged on.

The format (movingai.com/benchmarks/formats.html) is four header lines, ``type octile``,
``height H``, ``width W``, ``map``, then H rows of W symbols, row 0 at the top (north). Its own
symbols say what is passable for a walker: ``.`` and ``G`` ground, ``S`` swamp; ``@`` and ``O`` out
of bounds, ``T`` trees and ``W`` water are not passable from the ground. A 2D map has no heights,
so everything not passable becomes an obstacle of unbounded height, as a dark pixel does: the same
obstacles every published result on these maps used.
"""

from __future__ import annotations

from pathlib import Path
from typing import IO

import numpy as np

from scoutgcs.config import DEFAULT_MAP_RESOLUTION_M
from scoutgcs.errors import MapError
from scoutgcs.maps.base import ObstacleMap
from scoutgcs.maps.budget import check_map_cells
from scoutgcs.maps.grid import occupancy_map
from scoutgcs.maps.registry import register_suffix
from scoutgcs.trajectory import frozen_in_place

FREE_SYMBOLS = b".GS"
BLOCKED_SYMBOLS = b"@OTW"
HEADER_LINE_MAX_BYTES = 256
"""A header line longer than this is not a Moving AI header (read no further)."""


def load_movingai(path: Path, resolution_m: float | None) -> ObstacleMap:
    """A ``.map`` file as a 2D occupancy map: one cell per symbol, 1 m unless told otherwise."""
    src = str(path)
    try:
        with path.open("rb") as fh:
            width, height = _header(fh, src)
            check_map_cells(src, (width, height), "the header says the map")
            body = fh.read(height * (width + 2))  # rows may end in CR LF
            if fh.read(HEADER_LINE_MAX_BYTES).strip():
                raise MapError(f"{src}: more rows than the header's height {height}")
    except OSError as exc:
        raise MapError(f"{src}: not a readable .map file ({exc.strerror or exc})") from None
    symbols = _rows(body, width, height, src)
    lookup = np.full(256, 255, dtype=np.uint8)
    lookup[np.frombuffer(FREE_SYMBOLS, dtype=np.uint8)] = 0
    lookup[np.frombuffer(BLOCKED_SYMBOLS, dtype=np.uint8)] = 1
    kind = lookup[symbols]
    if np.any(kind == 255):
        row, col = (int(v) for v in np.argwhere(kind == 255)[0])
        raise MapError(
            f"{src}: line {row + 5}, column {col + 1}: symbol {chr(symbols[row, col])!r} is not a "
            f"Moving AI map symbol (expected one of {(FREE_SYMBOLS + BLOCKED_SYMBOLS).decode()})"
        )
    # Rows run north to south, columns west to east; maps are [ix (east), iy (north)].
    occupancy = frozen_in_place(kind[::-1, :].T.astype(np.float64))
    res = DEFAULT_MAP_RESOLUTION_M if resolution_m is None else resolution_m
    return occupancy_map(occupancy, res, source=src)


def _header(fh: IO[bytes], src: str) -> tuple[int, int]:
    """Width and height from the four header lines, each checked by name."""
    lines = []
    for number, expected in enumerate(("type octile", "height H", "width W", "map"), start=1):
        raw = fh.readline(HEADER_LINE_MAX_BYTES + 1)
        text = raw.decode("ascii", "replace").strip()
        if len(raw) > HEADER_LINE_MAX_BYTES or not text:
            raise MapError(f"{src}: line {number}: expected {expected!r} (a Moving AI map header)")
        lines.append(text)
    if lines[0] != "type octile":
        raise MapError(f"{src}: line 1: expected 'type octile', got {lines[0][:40]!r}")
    if lines[3] != "map":
        raise MapError(f"{src}: line 4: expected 'map', got {lines[3][:40]!r}")
    height = _size(lines[1], "height", 2, src)
    width = _size(lines[2], "width", 3, src)
    return width, height


def _size(line: str, name: str, number: int, src: str) -> int:
    key, _, value = line.partition(" ")
    if key != name or not value.strip().isdigit() or len(value.strip()) > 9:
        raise MapError(
            f"{src}: line {number}: expected '{name} N' (a whole number), got {line[:40]!r}"
        )
    size = int(value)
    if size < 1:
        raise MapError(f"{src}: line {number}: the {name} must be at least 1, got {size}")
    return size


def _rows(body: bytes, width: int, height: int, src: str) -> np.ndarray:  # type: ignore[type-arg]
    """The H x W symbol grid; a short, long or missing row is named by its line."""
    lines = body.replace(b"\r\n", b"\n").split(b"\n")
    while lines and not lines[-1].strip():
        lines.pop()
    if len(lines) != height:
        raise MapError(f"{src}: the header says {height} rows, the file has {len(lines)}")
    for index, line in enumerate(lines):
        if len(line) != width:
            raise MapError(
                f"{src}: line {index + 5}: {len(line)} symbols, the header says width {width}"
            )
    return np.frombuffer(b"".join(lines), dtype=np.uint8).reshape(height, width)


register_suffix((".map",), load_movingai)
