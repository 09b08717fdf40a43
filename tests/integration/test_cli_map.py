"""``scoutgcs map info`` in-process: table and JSON output, exit codes, one-line errors."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from scoutgcs.cli import main
from scoutgcs.errors import EXIT_BAD_INPUT, EXIT_OK, EXIT_USAGE

DATA = Path(__file__).resolve().parents[1] / "data" / "maps"


def test_map_info_json_describes_a_3d_grid(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["map", "info", str(DATA / "layers.npz"), "--json"]) == EXIT_OK
    out = json.loads(capsys.readouterr().out)
    assert out["kind"] == "3D"
    assert out["shape"] == [4, 3, 5]
    assert out["resolution_m"] == 1.0 and out["z_resolution_m"] == 2.0
    assert out["bounds_m"] == [100.0, -50.0, 104.0, -47.0]
    assert out["max_height_m"] == 10.0
    assert out["occupied_fraction"] == pytest.approx(3 / 12)
    assert out["unknown_fraction"] == pytest.approx(1 / 60)


def test_map_info_table_says_unbounded_for_a_2d_image(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["map", "info", str(DATA / "tiny.png")]) == EXIT_OK
    captured = capsys.readouterr()
    assert "unbounded" in captured.out
    assert "6 x 4" in captured.out and "2D" in captured.out
    assert "12.5 %" in captured.out  # 3 of 24 cells (the grey one counts as occupied)
    assert captured.err == ""


def test_map_info_rasterises_a_mesh_at_the_requested_resolution(
    capsys: pytest.CaptureFixture[str],
) -> None:
    mesh = f"{DATA / 'two_buildings.obj'}?margin=0"
    assert main(["map", "info", mesh, "--resolution", "0.5", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["shape"] == [40, 20] and out["max_height_m"] == pytest.approx(40.0)
    assert out["kind"] == "2.5D"


def test_map_info_json_of_a_builtin_city_gives_its_extent_and_a_partial_fill(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(["map", "info", "builtin:city-block?size=120&seed=4", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["extent_m"] == [120.0, 120.0]
    assert 0.0 < out["occupied_fraction"] < 1.0


def test_map_info_of_a_saved_map_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    np.savez(tmp_path / "hm.npz", heightmap_m=np.full((3, 2), 7.5), resolution_m=2.0)
    assert main(["map", "info", str(tmp_path / "hm.npz")]) == 0
    out = capsys.readouterr().out
    assert "7.5 m" in out and "6 m x 4 m" in out


@pytest.mark.parametrize(
    "argv",
    [
        ["map", "info", "no/such/map.npz"],
        ["map", "info", "map.tif"],
        ["map", "info", str(DATA / "open_box.stl")],
        ["map", "info", str(DATA / "empty.obj")],
        ["map", "info", "builtin:moon"],
        ["map", "info", "builtin:random?colour=red"],
        ["map", "info", "builtin:random?resolution=-1"],
    ],
)
def test_bad_map_exits_3_with_exactly_one_stderr_line(
    argv: list[str], capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(argv) == EXIT_BAD_INPUT
    captured = capsys.readouterr()
    lines = captured.err.splitlines()
    assert len(lines) == 1
    assert lines[0].startswith("scoutgcs: error: ")
    assert "Traceback" not in captured.err
    assert captured.out == ""


def test_bad_map_with_debug_shows_the_traceback(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--debug", "map", "info", "no/such/map.npz"]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert "Traceback" in err and "MapError" in err
    assert err.splitlines()[-1] == "scoutgcs: error: no/such/map.npz: map file not found"


def test_map_without_an_action_is_a_usage_error(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["map"]) == EXIT_USAGE
    assert "info" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("name", "needle"),
    [("layers.npz", "array axis 0 is x (east)"), ("tiny.png", "image row 0 is the north edge")],
)
def test_map_info_says_which_way_the_file_axes_run(
    name: str, needle: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["map", "info", str(DATA / name), "--json"]) == EXIT_OK
    assert needle in json.loads(capsys.readouterr().out)["axes"]
    assert main(["map", "info", str(DATA / name)]) == EXIT_OK
    table = capsys.readouterr().out
    assert "axes" in table and "extent" in table and "(x by y)" in table


def test_an_endpoint_outside_an_npz_map_names_the_axis_order(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "wide.npz"
    np.savez(path, occupancy=np.zeros((40, 20)), resolution_m=1.0)  # 40 m east, 20 m north
    argv = ["plan", "--map", str(path), "--start", "1,1", "--target", "10,30"]
    assert main(argv) == EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip()
    assert "outside the map [0.00, 40.00] x [0.00, 20.00] m" in err
    assert "array axis 0 is x (east), axis 1 y (north)" in err and len(err.splitlines()) == 1
