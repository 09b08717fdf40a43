"""`scoutgcs inspect`: orbits around a box building among neighbours, judged from the written .plan
(pictures read back with json, the independent ``scoutgcs check`` on the file), and bad input."""

from __future__ import annotations

import contextlib
import io
import json
import math
from pathlib import Path

import numpy as np
import pytest

from scoutgcs.cli import main
from tests.plan_photos import box_facade_coverage, read_plan_photos
from tests.scenes import (
    BOX,
    ORIGIN,
    ORIGIN_TEXT,
    ROOF_M,
    STANDOFF_M,
    box_among_neighbours,
    inspect_box_argv,
)


def _scene(tmp_path: Path) -> Path:
    return box_among_neighbours(tmp_path)[0]


def _run(*argv: str) -> tuple[int, dict[str, object]]:
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = main(list(argv))
    text = out.getvalue()
    return code, (json.loads(text) if text.strip().startswith("{") else {})


@pytest.fixture(scope="module")
def inspected(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, dict[str, object]]:
    tmp = tmp_path_factory.mktemp("inspect")
    scene = _scene(tmp)
    plan = tmp / "box.plan"
    code, summary = _run(*inspect_box_argv(scene, plan, tmp / "box.json"))
    assert code == 0
    return scene, plan, summary


def test_inspect_mission_passes_the_independent_check(
    inspected: tuple[Path, Path, dict[str, object]],
) -> None:
    scene, plan, _ = inspected
    code, report = _run("check", str(plan), "--map", str(scene), "--origin", ORIGIN_TEXT, "--json")
    assert code == 0, report


def test_inspect_covers_the_open_facade_at_the_requested_overlap(
    inspected: tuple[Path, Path, dict[str, object]],
) -> None:
    scene, plan, summary = inspected
    heights = np.load(scene).get("heightmap_m", None)
    assert heights is not None
    photos = read_plan_photos(plan, ORIGIN)
    need = math.floor(1 / (1 - 0.7) + 1e-9)  # default front overlap 0.7: 3 pictures per point
    cov = box_facade_coverage(
        photos,
        BOX,
        ROOF_M,
        heights,
        1.0,
        hfov_deg=70.0,
        vfov_deg=55.0,
        need=need,
        max_range_m=2 * STANDOFF_M,
    )
    for side in ("south", "west", "north"):
        assert cov[side] >= 0.95, cov
    # Both overlaps: 3 pictures along each orbit, and 2 orbits for the side overlap 0.6.
    both = box_facade_coverage(
        photos,
        BOX,
        ROOF_M,
        heights,
        1.0,
        hfov_deg=70.0,
        vfov_deg=55.0,
        need=2 * need,
        max_range_m=2 * STANDOFF_M,
    )
    for side in ("south", "west", "north"):
        assert both[side] >= 0.95, both
    # The side behind the neighbour is covered or said not to be, per side.
    facade = summary["facade"]
    assert isinstance(facade, dict)
    east = next(s for s in facade["sides"] if s["from_m"] == [115.0, 90.0])
    assert east["coverage"] == pytest.approx(cov["east"], abs=0.05)


def test_inspect_orbits_hold_the_standoff_where_no_neighbour_bends_them(
    inspected: tuple[Path, Path, dict[str, object]],
) -> None:
    from shapely.geometry import Point, box

    scene, plan, _ = inspected
    heights = np.load(scene)["heightmap_m"]
    photos = read_plan_photos(plan, ORIGIN)
    building = box(*BOX)
    near_free = []
    ii, jj = np.nonzero(heights > 0)
    cells = np.column_stack([ii + 0.5, jj + 0.5])
    inside = building.contains
    others = np.array([c for c in cells if not inside(Point(c))])
    for p in photos.camera_on_m:
        tall = others[heights[others[:, 0].astype(int), others[:, 1].astype(int)] > p[2] - 5.0]
        d_neighbour = np.min(np.max(np.abs(tall - p[:2]) - 0.5, axis=1)) if len(tall) else np.inf
        if d_neighbour > 2.0:  # the orbit is not bent here
            near_free.append(building.distance(Point(p[:2])))
    assert len(near_free) > 100
    assert np.all(np.abs(np.array(near_free) - STANDOFF_M) <= 1.0)


def test_inspect_points_the_camera_at_the_facade(
    inspected: tuple[Path, Path, dict[str, object]],
) -> None:
    _, plan, _ = inspected
    items = json.loads(plan.read_text())["mission"]["items"]
    commands = [it["command"] for it in items]
    assert 115 in commands  # CONDITION_YAW
    assert 205 in commands  # DO_MOUNT_CONTROL (ArduPilot)
    pitches = [it["params"][0] for it in items if it["command"] == 205]
    assert pitches[0] == 0.0 and all(-45.0 <= p <= 0.0 for p in pitches)
    # Lifted over the shed, the camera tilts down to the orbit's own height.
    assert min(pitches) < -5.0


@pytest.mark.parametrize(
    ("argv", "code", "words"),
    [
        (["--building", "20,20"], 3, "no building there"),
        (["--building", "100,100", "--standoff", "2"], 3, "below the vehicle radius"),
        (["--building", "100,100", "--bottom", "1"], 3, "--bottom 1"),
        (["--footprint", "10,10;20,20"], 3, "--footprint"),
    ],
)
def test_inspect_refuses_bad_input_in_one_line(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    argv: list[str],
    code: int,
    words: str,
) -> None:
    scene = _scene(tmp_path)
    got = main(["inspect", "--map", str(scene), "--start", "20,20", *argv])
    err = capsys.readouterr().err.strip().splitlines()
    assert got == code
    assert len(err) == 1 and words in err[0] and "Traceback" not in err[0]


def test_inspect_footprint_file_that_is_a_line_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    scene = _scene(tmp_path)
    line = tmp_path / "line.geojson"
    line.write_text(
        json.dumps({"type": "LineString", "coordinates": [[8.5457, 47.3978], [8.5458, 47.3979]]})
    )
    got = main(
        [
            "inspect",
            "--map",
            str(scene),
            "--start",
            "20,20",
            "--footprint",
            str(line),
            "--origin",
            ORIGIN_TEXT,
        ]
    )
    err = capsys.readouterr().err
    assert got == 3 and "no GeoJSON Polygon" in err and str(line) in err


def test_inspect_splits_orbits_into_sorties_within_the_flight_time(tmp_path: Path) -> None:
    scene = _scene(tmp_path)
    code, summary = _run(
        "inspect",
        "--map",
        str(scene),
        "--building",
        "100,100",
        "--start",
        "20,20",
        "--max-flight-time",
        "220",
        "--json",
    )
    assert code == 0
    flights = summary["flights"]
    assert isinstance(flights, list) and len(flights) >= 2
    assert all(f["flight_time_s"] <= 220 for f in flights)


def test_inspect_shared_by_two_vehicles_keeps_them_apart(tmp_path: Path) -> None:
    scene = _scene(tmp_path)
    plan = tmp_path / "two.plan"
    code, summary = _run(
        "inspect",
        "--map",
        str(scene),
        "--building",
        "100,100",
        "--start",
        "20,20",
        "--vehicles",
        "2",
        "--origin",
        ORIGIN_TEXT,
        "--json",
        "-o",
        str(plan),
    )
    assert code == 0
    files = [str(tmp_path / "two-v1.plan"), str(tmp_path / "two-v2.plan")]
    heights = [f["metrics"]["orbit_count"] for f in summary["flights"]]  # type: ignore[index, union-attr]
    assert sum(heights) == len(summary["orbit_heights_m"])  # type: ignore[arg-type]
    code, report = _run("check", *files, "--map", str(scene), "--origin", ORIGIN_TEXT, "--json")
    assert code == 0, report  # the fleet check included: no two vehicles meet


def test_inspect_roof_pass_looks_down_over_the_roof_and_passes_the_check(tmp_path: Path) -> None:
    import pymap3d

    scene = _scene(tmp_path)
    plan = tmp_path / "roof.plan"
    lat, lon, _ = pymap3d.enu2geodetic(100.0, 100.0, 0.0, *ORIGIN)
    start_lat, start_lon, _ = pymap3d.enu2geodetic(20.0, 20.0, 0.0, *ORIGIN)
    code, summary = _run(
        "inspect",
        "--map",
        str(scene),
        "--coords",
        "wgs84",
        "--building",
        f"{lat},{lon}",
        "--start",
        f"{start_lat},{start_lon}",
        "--roof",
        "--origin",
        ORIGIN_TEXT,
        "--json",
        "-o",
        str(plan),
    )
    assert code == 0
    items = json.loads(plan.read_text())["mission"]["items"]
    pitches = [it["params"][0] for it in items if it["command"] == 205]
    assert pitches[0] == -90.0  # the roof lanes come first, camera straight down
    photos = read_plan_photos(plan, ORIGIN)
    down = photos.photos_m[photos.pitch_deg == -90.0]
    assert len(down) > 10
    x0, y0, x1, y1 = BOX
    inside = (down[:, 0] >= x0 - 0.01) & (down[:, 0] <= x1 + 0.01)
    assert np.all(inside & (down[:, 1] >= y0 - 0.01) & (down[:, 1] <= y1 + 0.01))
    assert summary["positions"] != "local"  # positions shown as typed: LAT,LON
    code, report = _run("check", str(plan), "--map", str(scene), "--origin", ORIGIN_TEXT, "--json")
    assert code == 0, report


def test_inspect_for_px4_puts_the_heading_in_the_waypoints_and_passes_the_check(
    tmp_path: Path,
) -> None:
    scene = _scene(tmp_path)
    plan = tmp_path / "px4.plan"
    code, _ = _run(
        "inspect",
        "--map",
        str(scene),
        "--building",
        "100,100",
        "--start",
        "20,20",
        "--autopilot",
        "px4",
        "--origin",
        ORIGIN_TEXT,
        "--json",
        "-o",
        str(plan),
    )
    assert code == 0
    items = json.loads(plan.read_text())["mission"]["items"]
    commands = {it["command"] for it in items}
    assert 115 not in commands and 1000 in commands  # no CONDITION_YAW; the gimbal manager
    assert any(it["command"] == 16 and it["params"][3] is not None for it in items)
    photos = read_plan_photos(plan, ORIGIN)
    cov = box_facade_coverage(
        photos,
        BOX,
        ROOF_M,
        np.load(scene)["heightmap_m"],
        1.0,
        hfov_deg=70.0,
        vfov_deg=55.0,
        need=3,
        max_range_m=2 * STANDOFF_M,
    )
    assert min(cov["south"], cov["west"], cov["north"]) >= 0.95, cov
    code, report = _run("check", str(plan), "--map", str(scene), "--origin", ORIGIN_TEXT, "--json")
    assert code == 0, report


def test_inspect_says_when_keeping_a_fleet_apart_breaks_the_endurance(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    scene = _scene(tmp_path)
    got = main(
        [
            "inspect",
            "--map",
            str(scene),
            "--building",
            "100,100",
            "--start",
            "20,20",
            "--vehicles",
            "2",
            "--max-flight-time",
            "200",
        ]
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert got == 4 and len(err) == 1 and "to keep clear of the other vehicles" in err[0]
