"""`scoutgcs corridor`: lanes along a line or the shortest road route, judged from the written
.plan (pictures read back with json, ``scoutgcs check`` on the file) and against networkx."""

from __future__ import annotations

import contextlib
import io
import itertools
import json
import math
from pathlib import Path

import numpy as np
import pytest

from scoutgcs.cli import main
from scoutgcs.maps import load_map
from tests.plan_photos import nadir_coverage, read_plan_photos
from tests.scenes import (
    CITY,
    ORIGIN,
    ORIGIN_TEXT,
    SHORTCUT_ROADS,
    corridor_argv,
    road_graph,
    roads_argv,
    shortest_road,
    write_osm,
)

HEIGHT_M, CLEARANCE_M = 35.0, 5.0
HFOV_DEG, VFOV_DEG = 70.0, 55.0


def _run(*argv: str) -> tuple[int, dict[str, object]]:
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = main(list(argv))
    text = out.getvalue()
    return code, (json.loads(text) if text.strip().startswith("{") else {})


def _coverage_from_plan(plan: Path, centre: list[tuple[float, float]], width_m: float) -> float:
    m = load_map(CITY)
    h = np.asarray(m.heightmap_m)
    return nadir_coverage(
        read_plan_photos(plan, ORIGIN),
        centre,
        width_m,
        h,
        1.0,
        height_m=HEIGHT_M,
        clearance_m=CLEARANCE_M,
        hfov_deg=HFOV_DEG,
        vfov_deg=VFOV_DEG,
    )


def test_corridor_covers_the_flyable_strip_and_passes_the_check(tmp_path: Path) -> None:
    plan = tmp_path / "c.plan"
    centre = [(10.0, 105.0), (105.0, 105.0), (105.0, 210.0)]
    code, _summary = _run(*corridor_argv(CITY, centre, 40.0, plan))
    assert code == 0
    assert _coverage_from_plan(plan, centre, 40.0) >= 0.99
    code, report = _run("check", str(plan), "--map", CITY, "--origin", ORIGIN_TEXT, "--json")
    assert code == 0, report
    items = json.loads(plan.read_text())["mission"]["items"]
    triggers = [it["params"][0] for it in items if it["command"] == 206]
    assert triggers[0] > 0 and triggers[-1] == 0  # on along the lanes, off before the way home


def test_corridor_follows_the_shortest_road_route(tmp_path: Path) -> None:
    osm = tmp_path / "roads.osm"
    write_osm(osm, SHORTCUT_ROADS)
    code, summary = _run(*roads_argv(osm))
    assert code == 0
    # The same graph, built here from the file's own coordinates.
    g = road_graph(osm)
    src, dst, want = shortest_road(g)
    centre = np.asarray(summary["centre_m"], dtype=float)
    got = float(np.linalg.norm(np.diff(centre, axis=0), axis=1).sum())
    assert got == pytest.approx(want, abs=0.01)
    assert want < 400.0 - 1.0  # the shortcut is taken: not a walk along the street grid
    assert math.dist(centre[0], src) < 0.01 and math.dist(centre[-1], dst) < 0.01
    # Every leg of the centre line is a road of the file.
    for a, b in itertools.pairwise(centre):
        assert any(
            (math.dist(a, u) < 0.01 and math.dist(b, v) < 0.01)
            or (math.dist(a, v) < 0.01 and math.dist(b, u) < 0.01)
            for u, v in g.edges
        )


def test_corridor_refuses_roads_that_do_not_join_the_points(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    osm = tmp_path / "apart.osm"
    write_osm(osm, [((5.0, 5.0), (55.0, 5.0)), ((155.0, 205.0), (205.0, 205.0))])
    got = main(
        [
            "corridor",
            "--map",
            CITY,
            "--roads",
            str(osm),
            "--from",
            "5,5",
            "--to",
            "205,205",
            "--width",
            "20",
            "--start",
            "5,5",
            "--origin",
            ORIGIN_TEXT,
        ]
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert got == 4 and len(err) == 1 and "no road joins" in err[0]


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["--path", "5,105", "--width", "40"], "at least 2 distinct points"),
        (["--path", "5,105;5,105", "--width", "40"], "at least 2 distinct points"),
        (["--path", "5,105;200,105", "--width", "0"], "--width 0"),
        (["--path", "5,105;x,105", "--width", "40"], "--path vertex"),
    ],
)
def test_corridor_refuses_bad_input_in_one_line(
    capsys: pytest.CaptureFixture[str], argv: list[str], words: str
) -> None:
    got = main(["corridor", "--map", CITY, "--start", "5,5", *argv])
    err = capsys.readouterr().err.strip().splitlines()
    assert got == 3 and len(err) == 1 and words in err[0]


def test_corridor_shared_by_two_vehicles_in_sorties_passes_the_fleet_check(tmp_path: Path) -> None:
    plan = tmp_path / "f.plan"
    code, summary = _run(
        "corridor",
        "--map",
        CITY,
        "--path",
        "10,105;210,105;210,210;10,210",
        "--width",
        "40",
        "--start",
        "5,5",
        "--vehicles",
        "2",
        "--max-flight-time",
        "200",
        "--origin",
        ORIGIN_TEXT,
        "--json",
        "-o",
        str(plan),
    )
    assert code == 0
    flights = summary["flights"]
    assert isinstance(flights, list) and len(flights) >= 3
    assert {f["vehicle"] for f in flights} == {1, 2}
    assert all(f["flight_time_s"] <= 200 for f in flights)
    files = sorted(str(p) for p in tmp_path.glob("f-*.plan"))
    assert len(files) == len(flights)
    # The vehicles fly at once; a vehicle's sorties one after another (each checked alone).
    together = [f for f in files if f.endswith("-1.plan")]
    assert len(together) == 2
    for group in [together, *([f] for f in files if f not in together)]:
        code, report = _run("check", *group, "--map", CITY, "--origin", ORIGIN_TEXT, "--json")
        assert code == 0, report
