"""``--min-agl`` on the command line over a cliff: held by default, lowered on request, a floor
the climb limit cannot reach refused in one line (exit 4), terrain-frame items at the cliff."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from scoutgcs.cli import main
from scoutgcs.errors import EXIT_INFEASIBLE, EXIT_OK, EXIT_USAGE
from tests.geotiffs import write_tif

PIXEL_M = 2.0


@pytest.fixture(scope="module")
def cliff(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """300 m x 120 m of level ground with a 40 m cliff face running north-south at 200 m east."""
    d = tmp_path_factory.mktemp("cli-cliff")
    cols = np.arange(150) * PIXEL_M + PIXEL_M / 2
    dtm = np.tile(np.where(cols >= 200.0, 440.0, 400.0), (60, 1))
    return write_tif(d / "dsm.tif", dtm, pixel=PIXEL_M), write_tif(
        d / "dtm.tif", dtm, pixel=PIXEL_M
    )


def _plan(cliff: tuple[Path, Path], *extra: str) -> list[str]:
    dsm, dtm = cliff
    ends = ["--start", "10,60", "--target", "290,60", "--height", "30"]
    return ["plan", "--map", str(dsm), "--ground", str(dtm), *ends, *extra]


def _summary(capsys: pytest.CaptureFixture[str]) -> dict[str, object]:
    out: dict[str, object] = json.loads(capsys.readouterr().out)
    return out


def test_the_default_floor_holds_two_thirds_of_the_height_and_min_agl_lowers_it(
    cliff: tuple[Path, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    assert main([*_plan(cliff), "--json"]) == EXIT_OK
    held = _summary(capsys)["metrics"]
    assert isinstance(held, dict)
    assert float(held["min_height_above_ground_m"]) >= 20.0 - 1e-6
    assert held["min_agl_floor_m"] == pytest.approx(20.0)
    assert main([*_plan(cliff, "--min-agl", "5"), "--json"]) == EXIT_OK
    lowered = _summary(capsys)["metrics"]
    assert isinstance(lowered, dict)
    # Only the vertical clearance left: the cliff edge is crossed lower.
    assert float(lowered["min_height_above_ground_m"]) < 20.0


def test_a_floor_the_climb_limit_cannot_keep_is_one_line_exit_4_naming_where(
    cliff: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "p.plan"
    argv = _plan(cliff, "--max-climb", "0.2", "--alt-frame", "terrain", "-o", str(out))
    assert main(argv) == EXIT_INFEASIBLE
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert re.search(r"\(\d+\.\d, -?\d+\.\d\)", err) and "m above the ground there" in err, err
    assert not out.exists()


def test_a_negative_min_agl_is_one_line_exit_2(
    cliff: tuple[Path, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(_plan(cliff, "--min-agl", "-3")) == EXIT_USAGE
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--min-agl" in err


def test_the_terrain_frame_mission_gets_items_at_the_cliff(
    cliff: tuple[Path, Path], tmp_path: Path
) -> None:
    plan, path = tmp_path / "t.plan", tmp_path / "t.json"
    argv = _plan(cliff, "--alt-frame", "terrain", "-o", str(plan), "-o", str(path))
    assert main(argv) == EXIT_OK
    waypoints = json.loads(path.read_text())["waypoints"]
    items = json.loads(plan.read_text())["mission"]["items"]
    flown = [it for it in items if it["command"] in (16, 22) and it["frame"] == 10]
    assert len(flown) > len(waypoints)  # the take-off, every waypoint after it, and more
    # Two items at the cliff face: one at its foot, high above the ground below, one at its top.
    east_m = np.array([it["params"][5] for it in flown])
    heights_m = np.array([float(it["params"][6]) for it in flown])
    order = np.argsort(east_m)
    assert np.max(np.abs(np.diff(heights_m[order]))) > 30.0
