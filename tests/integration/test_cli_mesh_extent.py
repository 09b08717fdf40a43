"""A mesh map's edge: a stated margin of ground by default, or the extent the user gives."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from scoutgcs.app.pathfile import read_path_json
from scoutgcs.cli import main
from scoutgcs.config import MESH_MARGIN_M
from scoutgcs.errors import EXIT_BAD_INPUT, EXIT_OK
from scoutgcs.maps import load_map
from scoutgcs.maps.mesh import box_city_mesh, export_mesh


def _lone_box(folder: Path) -> Path:
    """A single 20 m box (x 0..10, y 0..10) with no ground around it."""
    path = folder / "box.obj"
    export_mesh(box_city_mesh(np.array([[0.0, 0.0, 10.0, 10.0, 60.0]])), path)
    return path


def test_a_lone_box_gets_ground_around_it_to_be_flown_round(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    box = _lone_box(tmp_path)
    assert main(["map", "info", str(box), "--json"]) == EXIT_OK
    summary = json.loads(capsys.readouterr().out)
    m = MESH_MARGIN_M
    assert summary["bounds_m"] == [-m, -m, 10 + m, 10 + m]
    assert f"plus {m:g} m of open ground" in summary["edge"]
    argv = ["plan", "--map", str(box), "--start", "-5,5", "--target", "15,5", "--json"]
    assert main(argv) == EXIT_OK  # round the 60 m box, which the old map edge made impossible
    assert json.loads(capsys.readouterr().out)["status"] == "ok"


@pytest.mark.parametrize(
    ("extent", "bounds"), [("3", [-3.0, -3.0, 13.0, 13.0]), ("-20,-5,30,15", [-20, -5, 30, 15])]
)
def test_extent_flag_sets_a_margin_or_the_bounds(
    extent: str, bounds: list[float], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    box = _lone_box(tmp_path)
    assert main(["map", "info", str(box), "--extent", extent, "--json"]) == EXIT_OK
    assert json.loads(capsys.readouterr().out)["bounds_m"] == bounds


def test_the_extent_travels_with_the_path_file_so_the_picture_redraws_it(tmp_path: Path) -> None:
    first = tmp_path / "first"
    first.mkdir()
    box = _lone_box(first)
    path_json = first / "box.json"
    argv = ["plan", "--map", str(box), "--start", "-10,5", "--target", "25,5", "-o", str(path_json)]
    assert main([*argv, "--extent", "-15,-15,30,25"]) == EXIT_OK
    pf = read_path_json(path_json)
    assert pf.map is not None and pf.map.source == "box.obj?extent=-15,-15,30,25"
    moved = Path(shutil.move(first, tmp_path / "moved"))
    from scoutgcs.maps import resolve_map_source

    again = load_map(resolve_map_source(pf.map.source, moved))
    assert again.bounds_m == (-15.0, -15.0, 30.0, 25.0)
    assert main(["render", str(moved / "box.json"), "-o", str(tmp_path / "box.png")]) == EXIT_OK


def test_extent_on_a_grid_map_is_bad_input(capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["plan", "--map", "builtin:city-block", "--start", "5,5", "--target", "9,9"]
    assert main([*argv, "--extent", "5"]) == EXIT_BAD_INPUT
    assert "only a mesh map" in capsys.readouterr().err
