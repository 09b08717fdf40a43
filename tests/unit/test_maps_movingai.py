"""Moving AI ``.map`` grids: the public benchmark file reads as published, and the exact planner on
it matches the brute-force oracle; malformed files are one line naming the line."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from scoutgcs.errors import MapError
from scoutgcs.maps import load_map
from scoutgcs.planning.geometry import clearance_field_m
from scoutgcs.planning.path2d.base import PlanningProblem, PlanStatus
from scoutgcs.planning.path2d.default import DefaultPlanner
from tests.exact_oracle import oracle_length_cells

MAPS = Path(__file__).resolve().parents[1] / "data" / "maps"
RANDOM_32 = MAPS / "movingai_random-32-32-20.map"
"""The Moving AI Lab's MAPF benchmark map random-32-32-20 (provenance: data/maps/README.md)."""


def _write(path: Path, rows: list[str], *, height: int | None = None, width: int | None = None,
           kind: str = "octile") -> Path:  # fmt: skip
    h = len(rows) if height is None else height
    w = len(rows[0]) if width is None else width
    path.write_text(f"type {kind}\nheight {h}\nwidth {w}\nmap\n" + "".join(r + "\n" for r in rows))
    return path


def test_the_public_random_map_reads_as_published() -> None:
    m = load_map(RANDOM_32)
    assert m.shape == (32, 32) and not m.has_heights
    blocked = np.isinf(m.heightmap_m)
    assert int(blocked.sum()) == RANDOM_32.read_text().count("@") == 205
    rows = RANDOM_32.read_text().splitlines()[4:]
    # Cell (x, y) is column x of the row y up from the bottom (the first row is the north edge).
    for x, y in [(0, 0), (2, 0), (0, 31), (10, 31), (31, 15)]:
        assert bool(blocked[x, y]) == (rows[31 - y][x] == "@")


@pytest.mark.parametrize(
    ("start", "target"), [((2.5, 0.5), (31.5, 31.5)), ((31.5, 0.5), (0.5, 31.5))]
)
def test_the_exact_planner_on_the_public_map_matches_the_brute_force_oracle(
    start: tuple[float, float], target: tuple[float, float]
) -> None:
    m = load_map(RANDOM_32)
    blocked = np.isinf(m.heightmap_m)
    problem = PlanningProblem(m.grid, blocked, clearance_field_m(blocked, 1.0), start, target)
    result = DefaultPlanner().plan(problem)
    oracle = oracle_length_cells(blocked, start, target)
    assert math.isfinite(oracle)
    assert result.status is PlanStatus.REACHED and result.path is not None
    assert oracle - 1e-6 <= result.path.length_m <= 1.002 * oracle + 1e-6


@settings(max_examples=40, deadline=None)
@given(grid=st.lists(st.text(alphabet=".GS@OTW", min_size=5, max_size=5), min_size=1, max_size=6))
def test_any_grid_of_symbols_reads_back_cell_for_cell(tmp_path_factory: pytest.TempPathFactory,
                                                      grid: list[str]) -> None:  # fmt: skip
    path = _write(tmp_path_factory.mktemp("m") / "g.map", grid)
    blocked = np.isinf(load_map(path).heightmap_m)
    expected = np.array([[c in "@OTW" for c in row] for row in grid])[::-1].T
    np.testing.assert_array_equal(blocked, expected)


def test_crlf_rows_and_a_chosen_resolution_are_accepted(tmp_path: Path) -> None:
    path = tmp_path / "w.map"
    path.write_bytes(b"type octile\r\nheight 2\r\nwidth 3\r\nmap\r\n@..\r\n...\r\n")
    m = load_map(path, resolution_m=0.5)
    assert m.grid.extent_m == (1.5, 1.0) and bool(np.isinf(m.heightmap_m[0, 1]))


@pytest.mark.parametrize(
    ("text", "problem"),
    [
        ("type hex\nheight 1\nwidth 1\nmap\n.\n", "line 1: expected 'type octile'"),
        ("type octile\nwidth 1\nheight 1\nmap\n.\n", "line 2: expected 'height N'"),
        ("type octile\nheight 1\nwidth -4\nmap\n.\n", "line 3: expected 'width N'"),
        ("type octile\nheight 0\nwidth 1\nmap\n", "line 2: the height must be at least 1"),
        ("type octile\nheight 1\nwidth 1\nmop\n.\n", "line 4: expected 'map'"),
        ("type octile\nheight 2\nwidth 2\nmap\n..\n", "the header says 2 rows, the file has 1"),
        ("type octile\nheight 2\nwidth 2\nmap\n..\n...\n", "line 6: 3 symbols"),
        ("type octile\nheight 1\nwidth 2\nmap\n.x\n", "line 5, column 2: symbol 'x'"),
        ("type octile\nheight 1\nwidth 1\nmap\n.\n.\n.\n", "more rows than the header"),
        ("", "line 1: expected 'type octile'"),
        ("type octile\nheight 100000\nwidth 100000\nmap\n", "over the map budget"),
    ],
)
def test_a_malformed_map_is_one_line_naming_where(tmp_path: Path, text: str, problem: str) -> None:
    path = tmp_path / "bad.map"
    path.write_text(text)
    with pytest.raises(MapError) as caught:
        load_map(path)
    message = str(caught.value)
    assert "\n" not in message and str(path) in message
    assert problem in message
