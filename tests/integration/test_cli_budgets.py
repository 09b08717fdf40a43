"""Jobs size themselves before they start: too big is one line at once, naming a real flag."""

from __future__ import annotations

import re
import time
from pathlib import Path

import pytest

from scoutgcs.cli import _leaf_parsers, build_parser, main
from scoutgcs.config import SITES_MAX
from scoutgcs.errors import EXIT_BAD_INPUT, EXIT_INFEASIBLE, EXIT_USAGE

AT_ONCE_S = 5.0
"""A refusal from the request alone: map loading and the parse, nothing planned."""
SQUARE_300 = "20,20;280,20;280,280;20,280"
SURVEY = ["survey", "--map", "builtin:city-block?size=300", "--area", SQUARE_300, "--start", "5,5"]


def _flags(command: str) -> set[str]:
    leaf = next(p for p in _leaf_parsers(build_parser()) if p.prog.split()[-1] == command)
    return {s for a in leaf._actions for s in a.option_strings}


def _refused(argv: list[str], code: int, capsys: pytest.CaptureFixture[str]) -> str:
    start_s = time.perf_counter()
    assert main(argv) == code
    assert time.perf_counter() - start_s < AT_ONCE_S
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    for flag in re.findall(r"--[a-z][a-z-]+", err):  # every flag a message names exists
        assert flag in _flags(argv[0]), (flag, err)
    return err


@pytest.mark.parametrize(
    "extra",
    [
        ["--hfov", "0.001"],
        ["--side-overlap", "0.99999"],
        ["--front-overlap", "0.99999"],
        ["--height", "1e-9"],
    ],
)
def test_the_testers_runaway_cameras_are_usage_errors(
    extra: list[str], capsys: pytest.CaptureFixture[str]
) -> None:
    err = _refused([*SURVEY, *extra], EXIT_USAGE, capsys)
    assert extra[0] in err and "out of range" in err


def test_lanes_closer_than_the_floor_are_refused_before_any_lane(
    capsys: pytest.CaptureFixture[str],
) -> None:
    err = _refused([*SURVEY, "--hfov", "1", "--height", "10"], EXIT_BAD_INPUT, capsys)
    assert "apart; at least 1 m expected" in err


def test_a_ten_kilometre_square_is_refused_at_once(capsys: pytest.CaptureFixture[str]) -> None:
    area = "10,10;9990,10;9990,9990;10,9990"
    argv = ["survey", "--map", "builtin:city-block?size=10000&resolution=10", "--area", area]
    err = _refused([*argv, "--start", "5,5"], EXIT_BAD_INPUT, capsys)
    assert "km of lanes" in err and "--area" in err


def test_a_survey_over_the_item_list_is_refused_before_it_is_flown(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # 260 m wide at 5.6 m spacing: 46 rows, at least 187 items; PX4 takes 500, and the laid
    # lanes (cut around the city's towers) are more.
    argv = [*SURVEY, "--height", "10", "--origin", "47,8,400", "--autopilot", "px4"]
    err = _refused([*argv, "-o", str(tmp_path / "s.plan")], EXIT_BAD_INPUT, capsys)
    assert "mission items for a vehicle" in err and "the px4 limit is 500" in err
    assert list(tmp_path.iterdir()) == []


def test_one_flight_too_long_for_an_altitude_profile_names_the_sortie_flags(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # An open 1.7 km square at 10 m height: 300 lanes 5.6 m apart, 507 km in straight lines.
    import numpy as np

    open_map = tmp_path / "open.npz"
    np.savez(open_map, occupancy=np.zeros((170, 170)), resolution_m=10.0)
    area = "10,10;1690,10;1690,1690;10,1690"
    argv = ["survey", "--map", str(open_map), "--area", area, "--start", "5,5", "--height", "10"]
    err = _refused([*argv, "--lane-angle", "0"], EXIT_BAD_INPUT, capsys)
    assert "507 km in one flight" in err and "--max-flight-time or --max-distance" in err


def _sites(count: int) -> list[str]:
    return [f"--visit={10 + (7 * k) % 80},{10 + (13 * k) % 80}" for k in range(count)]


@pytest.mark.parametrize("count", [2_000, 800, SITES_MAX + 1])
def test_too_many_sites_are_refused_before_any_distance_field(
    count: int, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["plan", "--map", "builtin:random?size=100&seed=1", "--start", "5,5", *_sites(count)]
    err = _refused(argv, EXIT_BAD_INPUT, capsys)
    assert f"{count:,} sites; at most {SITES_MAX:,}" in err


def test_sites_over_the_item_list_are_refused_before_any_distance_field(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["plan", "--map", "builtin:random?size=100&seed=1", "--start", "5,5"]
    argv += [*_sites(250), "--at-site", "photo", "--origin", "47,8,400", "--autopilot", "px4"]
    err = _refused([*argv, "-o", str(tmp_path / "s.plan")], EXIT_BAD_INPUT, capsys)
    assert "at least 503 mission items" in err and "--vehicles" in err


def test_timeout_bounds_planning_with_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["plan", "--map", "builtin:city-block?size=3000&resolution=2", "--start", "5,5"]
    start_s = time.perf_counter()
    assert main([*argv, "--target", "2990,2990", "--timeout", "0.05"]) == EXIT_INFEASIBLE
    assert time.perf_counter() - start_s < 20.0
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert err.startswith("scoutgcs: error: planning ran past --timeout 0.05 s (while ")
