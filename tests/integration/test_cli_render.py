"""``scoutgcs render``: pictures from path files and scenarios; bad input is one line, exit 3."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from scoutgcs.cli import main
from scoutgcs.errors import EXIT_BAD_INPUT
from scoutgcs.maps.mesh import box_city_mesh, export_mesh

DEFAULT_RGB = (0xD6, 0x27, 0x28)
SEED_RGB = (0x1F, 0x77, 0xB4)
MAP = "builtin:random?size=40&seed=3"
SCENARIO = f"""
[map]
source = "{MAP}"
[start]
x = 1.0
y = 1.0
[target]
x = 38.0
y = 38.0
[origin]
lat_deg = 47.3977
lon_deg = 8.5456
alt_amsl_m = 488.0
[mission]
fence_margin_m = 0.5
"""


def _has_colour(png: Path, rgb: tuple[int, int, int], tol: int = 40) -> bool:
    with Image.open(png) as img:
        pixels = np.asarray(img.convert("RGB"), dtype=np.int32)
    return bool((np.abs(pixels - np.array(rgb)).max(axis=2) < tol).sum() > 50)


def _assert_picture(png: Path) -> None:
    with Image.open(png) as img:
        assert img.format == "PNG"
        assert img.size[0] > 1000 and img.size[1] > 600


@pytest.fixture(scope="module")
def planned_json(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("plan") / "path.json"
    code = main(["plan", "--map", MAP, "--start", "1,1", "--target", "38,38", "-o", str(out)])
    assert code == 0
    return out


def _one_line_error(capsys: pytest.CaptureFixture[str], *needles: str) -> None:
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    for needle in needles:
        assert needle in err


def test_render_from_a_scenario_draws_the_default_and_the_seed_path(tmp_path: Path) -> None:
    scenario = tmp_path / "grid.toml"
    scenario.write_text(SCENARIO)
    out = tmp_path / "grid.png"
    assert main(["render", str(scenario), "-o", str(out)]) == 0
    _assert_picture(out)
    assert _has_colour(out, DEFAULT_RGB)
    assert _has_colour(out, SEED_RGB)  # drawn although the seed method collided here


def test_render_from_a_path_file_draws_its_path_over_the_map_it_names(
    planned_json: Path, tmp_path: Path
) -> None:
    doc = json.loads(planned_json.read_text())
    assert doc["map"]["source"].startswith(MAP) and doc["map"]["resolution_m"] == 1.0
    assert doc["settings"]["radius_m"] == 1.0 and doc["settings"]["projection"] == "band"
    out = tmp_path / "path.png"
    assert main(["render", str(planned_json), "-o", str(out)]) == 0
    _assert_picture(out)
    assert _has_colour(out, DEFAULT_RGB)
    assert not _has_colour(out, SEED_RGB, tol=20)  # a path file holds one path


def test_a_path_file_finds_its_mesh_map_after_the_folder_moves(tmp_path: Path) -> None:
    boxes_m = np.array([[15.0, 10.0, 25.0, 50.0, 80.0], [35.0, 20.0, 45.0, 30.0, 10.0]])
    first = tmp_path / "first"
    first.mkdir()
    export_mesh(box_city_mesh(boxes_m, (0.0, 0.0, 60.0, 60.0)), first / "town.obj")
    path_json = first / "town.json"
    argv = ["plan", "--map", str(first / "town.obj"), "--start", "5,30", "--target", "55,30"]
    assert main([*argv, "-o", str(path_json)]) == 0
    assert json.loads(path_json.read_text())["map"]["source"] == "town.obj"
    moved = shutil.move(first, tmp_path / "moved")
    out = tmp_path / "town.png"
    assert main(["render", str(Path(moved) / "town.json"), "-o", str(out)]) == 0
    assert _has_colour(out, DEFAULT_RGB)


def test_a_path_file_without_settings_is_drawn_with_the_defaults(
    planned_json: Path, tmp_path: Path
) -> None:
    doc = json.loads(planned_json.read_text())
    del doc["settings"]
    older = tmp_path / "older.json"
    older.write_text(json.dumps(doc))
    out = tmp_path / "older.png"
    assert main(["render", str(older), "-o", str(out)]) == 0
    assert _has_colour(out, DEFAULT_RGB)


@pytest.mark.parametrize(
    ("name", "change", "needles"),
    [
        ("nomap.json", lambda d: d.pop("map"), ('no "map" field',)),
        ("badres.json", lambda d: d["map"].update(resolution_m=-1), ("map.resolution_m",)),
        (
            "badkey.json",
            lambda d: d["map"].update(scale=2),
            ("map needs source and resolution_m (and optionally ground)",),
        ),
        ("badground.json", lambda d: d["map"].update(ground=3), ("map.ground",)),
        ("badradius.json", lambda d: d["settings"].update(radius_m="1"), ("settings.radius_m",)),
        ("badproj.json", lambda d: d["settings"].update(projection="x"), ("projection",)),
        ("gone.json", lambda d: d["map"].update(source="gone.npz"), ("gone.npz", "not found")),
    ],
)
def test_a_path_file_with_a_bad_map_or_settings_field_is_refused(
    planned_json: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], name, change, needles
) -> None:
    doc = json.loads(planned_json.read_text())
    change(doc)
    bad = tmp_path / name
    bad.write_text(json.dumps(doc))
    out = tmp_path / "pic.png"
    capsys.readouterr()
    assert main(["render", str(bad), "-o", str(out)]) == EXIT_BAD_INPUT
    _one_line_error(capsys, name, *needles)
    assert not out.exists()


@pytest.mark.parametrize(
    ("inp", "outp", "needle"),
    [
        ("missing.json", "pic.png", "file not found"),
        ("missing.toml", "pic.png", "file not found"),
        ("plan.txt", "pic.png", "expected a path file (.json) or a scenario (.toml)"),
        ("PATH", "pic.jpg", "written as .png"),
        ("PATH", "no/such/dir/pic.png", "does not exist"),
    ],
)
def test_render_refuses_bad_input_and_output_names_and_writes_nothing(
    planned_json: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    inp: str,
    outp: str,
    needle: str,
) -> None:
    (tmp_path / "plan.txt").write_text("not a plan")
    source = planned_json if inp == "PATH" else tmp_path / inp
    before = sorted(tmp_path.rglob("*"))
    capsys.readouterr()
    assert main(["render", str(source), "-o", str(tmp_path / outp)]) == EXIT_BAD_INPUT
    _one_line_error(capsys, needle)
    assert sorted(tmp_path.rglob("*")) == before


def test_render_of_an_infeasible_scenario_exits_with_the_planning_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    scenario = tmp_path / "blocked.toml"
    scenario.write_text(SCENARIO.replace("x = 38.0\ny = 38.0", "x = 60.0\ny = 38.0"))
    out = tmp_path / "blocked.png"
    capsys.readouterr()
    assert main(["render", str(scenario), "-o", str(out)]) == EXIT_BAD_INPUT
    _one_line_error(capsys, "target")
    assert not out.exists()
