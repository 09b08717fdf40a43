"""Every file input is a regular file of bounded size, and no output replaces an input."""

from __future__ import annotations

import os
import time
from pathlib import Path

import pytest

from scoutgcs.cli import main
from scoutgcs.config import MAP_WHOLE_READ_MAX_BYTES
from scoutgcs.errors import EXIT_BAD_INPUT

CITY = "builtin:city-block?size=100"
PLAN = ["plan", "--map", CITY, "--start", "5,5", "--target", "90,90", "--cost", "length"]
FIFO_WAIT_LIMIT_S = 5.0
AT_ONCE_S = 10.0
"""Imports and the parse on a busy machine; reading the file whole would take far longer."""


def _one_error_line(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("scoutgcs: error: "), err
    return err


@pytest.mark.parametrize(
    ("name", "argv"),
    [
        ("s.toml", ["plan", "{}"]),
        ("m.plan", ["export", "{}", "-o", "out.waypoints"]),
        ("m.waypoints", ["render", "{}", "-o", "out.png"]),
        ("b.geojson", ["map", "info", "{}"]),
        ("b.osm", [*PLAN[:1], "--map", "{}", *PLAN[3:]]),
        ("a.geojson", ["survey", "--map", CITY, "--area", "{}", "--start", "5,5"]),
        ("s.geojson", [*PLAN, "--visit", "{}"]),
        ("fleet.toml", ["upload", "--fleet", "{}"]),
    ],
)
def test_a_fifo_input_is_refused_at_once(
    tmp_path: Path, name: str, argv: list[str], capsys: pytest.CaptureFixture[str]
) -> None:
    fifo = tmp_path / name
    os.mkfifo(fifo)  # no writer ever comes: opening it would block forever
    start_s = time.perf_counter()
    code = main([str(fifo) if a == "{}" else a for a in argv])
    assert time.perf_counter() - start_s < FIFO_WAIT_LIMIT_S
    assert code == EXIT_BAD_INPUT
    assert "FIFO" in _one_error_line(capsys)


def test_a_character_device_is_no_mission(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["export", os.devnull, "-o", "never.plan"]) == EXIT_BAD_INPUT
    assert "character device" in _one_error_line(capsys)


@pytest.mark.parametrize(
    ("name", "argv"),
    [
        ("huge.geojson", ["map", "info", "{}"]),
        ("huge.geojson", ["plan", "--map", "{}", "--start", "5,5", "--target", "9,9"]),
        ("huge.osm", ["plan", "--map", "{}", "--start", "5,5", "--target", "9,9"]),
        ("huge.stl", ["survey", "--map", "{}", "--area", "1,1;5,1;5,5", "--start", "1,1"]),
    ],
)
def test_a_whole_read_map_over_the_size_limit_is_refused_unread(
    tmp_path: Path, name: str, argv: list[str], capsys: pytest.CaptureFixture[str]
) -> None:
    big = tmp_path / name
    with open(big, "wb") as handle:  # sparse: no disk used, nothing worth reading
        handle.truncate(MAP_WHOLE_READ_MAX_BYTES + 1)
    start_s = time.perf_counter()
    assert main([str(big) if a == "{}" else a for a in argv]) == EXIT_BAD_INPUT
    assert time.perf_counter() - start_s < AT_ONCE_S
    assert f"{MAP_WHOLE_READ_MAX_BYTES:,}-byte limit" in _one_error_line(capsys)


def _plan_files(tmp_path: Path) -> Path:
    out = tmp_path / "p.json"
    assert main([*PLAN, "-o", str(out)]) == 0
    return out


def test_export_over_its_own_input_is_refused_and_the_input_kept(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = _plan_files(tmp_path)
    before = path.read_bytes()
    link = tmp_path / "link.json"
    link.symlink_to(path)
    capsys.readouterr()
    for argv in (["export", str(path), "-o", str(path)], ["export", str(link), "-o", str(path)]):
        assert main(argv) == EXIT_BAD_INPUT
        assert "never replaces an input" in _one_error_line(capsys)
    assert path.read_bytes() == before


def test_plan_refuses_to_write_over_its_map(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    geo = tmp_path / "b.geojson"
    geo.write_text('{"type": "FeatureCollection", "features": []}')
    before = geo.read_bytes()
    argv = ["plan", "--map", str(geo), "--start", "5,5", "--target", "9,9", "-o", str(geo)]
    assert main(argv) == EXIT_BAD_INPUT
    assert f"-o {geo}: is the same file as the input --map" in _one_error_line(capsys)
    assert geo.read_bytes() == before


def test_survey_refuses_to_write_over_its_area(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    area = tmp_path / "a.geojson"
    area.write_text(
        '{"type": "Polygon", "coordinates": [[[8.54, 47.39], [8.541, 47.39], [8.541, 47.391], '
        "[8.54, 47.39]]]}"
    )
    before = area.read_bytes()
    argv = ["survey", "--map", CITY, "--area", str(area), "--start", "5,5", "--png", str(area)]
    assert main(argv) == EXIT_BAD_INPUT
    assert "is the same file as the input --area" in _one_error_line(capsys)
    assert area.read_bytes() == before


@pytest.mark.parametrize(
    ("fifo", "table"),
    [
        ("city.osm", 'source = "city.osm"'),
        ("dtm.tif", f'source = "{CITY}"\nground = "dtm.tif"'),
    ],
)
def test_a_scenario_naming_a_fifo_map_is_refused_at_once(
    tmp_path: Path, fifo: str, table: str, capsys: pytest.CaptureFixture[str]
) -> None:
    os.mkfifo(tmp_path / fifo)
    scenario = tmp_path / "s.toml"
    scenario.write_text(f"[map]\n{table}\n[start]\nx = 1\ny = 1\n[target]\nx = 2\ny = 2\n")
    start_s = time.perf_counter()
    assert main(["plan", str(scenario)]) == EXIT_BAD_INPUT
    assert time.perf_counter() - start_s < FIFO_WAIT_LIMIT_S
    assert "FIFO" in _one_error_line(capsys)
