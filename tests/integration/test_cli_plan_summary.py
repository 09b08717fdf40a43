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
    line = err.strip().splitlines()[-1]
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
