"""`scoutgcs plan`'s summary line and --json metrics: named clearances, never infinity."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from scoutgcs.cli import main


def _low_block_map(tmp_path: Path) -> str:
    heights = np.zeros((30, 10))
    heights[10:20, :] = 20.0
    path = tmp_path / "low-block.npz"
    np.savez(path, heightmap_m=heights, resolution_m=1.0)
    return str(path)


def test_a_plan_high_over_a_roof_reports_both_clearances_in_words_never_inf(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["plan", "--map", _low_block_map(tmp_path), "--start", "1,5", "--target", "29,5"]
    assert main([*argv, "--json"]) == 0
    out, err = capsys.readouterr()
    planned, decided = err.strip().splitlines()[-2:]
    # The time objective (the default) says below the plan line why nothing was flown over,
    # after the sortie's time: 35 m up at 2.5 m/s, 28 m at 5 m/s, 25 m down at 1.5 m/s and the
    # last 10 m at 0.5 m/s.
    assert decided == (
        "flight time 56 s (take-off 14, legs 6, turns 0, holds 0, landing 37); "
        "the band plan is quickest: "
        "no obstacle taller than the band is worth flying over or under"
    )
    line = planned
    assert "inf" not in line
    assert "no obstacle beside the path reaches the flight height" in line
    assert "vertical clearance 15.00 m over the roofs flown over" in line
    assert re.search(r"with 2 waypoints .* in (\d+ ms|\d+\.\d s)$", line), line
    metrics = json.loads(out)["metrics"]
    assert metrics["min_horizontal_clearance_m"] is None and metrics["min_clearance_m"] is None
    assert metrics["min_vertical_clearance_m"] == pytest.approx(15.0)


def test_the_path_file_keeps_the_named_clearances(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "p.json"
    argv = ["plan", "--map", _low_block_map(tmp_path), "--start", "1,5", "--target", "29,5"]
    assert main([*argv, "-o", str(out)]) == 0
    metrics = json.loads(out.read_text(encoding="utf-8"))["metrics"]
    assert metrics["min_vertical_clearance_m"] == pytest.approx(15.0)
    assert "Infinity" not in out.read_text(encoding="utf-8")


def test_a_stuck_seed_plan_still_draws_its_picture_and_writes_nothing_else(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    scenario = Path(__file__).resolve().parents[2] / "missions" / "city-block-prism.toml"
    png, path_file = tmp_path / "seed.png", tmp_path / "seed.json"
    argv = ["plan", str(scenario), "--method", "seed", "--png", str(png), "-o", str(path_file)]
    assert main([*argv, "--json"]) == 4
    out, err = capsys.readouterr()
    summary = json.loads(out)
    assert summary["status"] == "stuck" and summary["outputs"] == [str(png)]
    assert png.stat().st_size > 0 and not path_file.exists()
    assert "stuck at" in err.strip().splitlines()[-1]


def test_a_reached_seed_plan_is_a_mission_of_few_waypoints(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["plan", "--map", "builtin:city-block", "--start", "5,5", "--target", "210,205"]
    assert main([*argv, "--method", "seed", "--json"]) == 0
    waypoints = json.loads(capsys.readouterr().out)["waypoints"]
    assert len(waypoints) < 20  # the walk takes ~200 steps of 1.4 m
    xy = np.asarray(waypoints)[:, :2]
    assert np.all(np.linalg.norm(np.diff(xy, axis=0), axis=1) > 0.01)  # no repeated lat/lon
