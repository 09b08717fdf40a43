"""`scoutgcs plan --visit ...` in-process: best order, actions at sites, sorties, bad input."""

from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path

import numpy as np
import pytest

from scoutgcs.cli import main
from scoutgcs.mission.formats import read_mission
from scoutgcs.mission.items import MavCmd

CITY = "builtin:city-block"
ORIGIN = "47.3977,8.5456,488"
SITES = ["100,5", "5,100", "215,215", "105,105", "205,5", "5,205"]


def _plan(*extra: str) -> tuple[int, dict[str, object]]:
    out = io.StringIO()
    visits = [a for s in SITES for a in ("--visit", s)]
    with contextlib.redirect_stdout(out):
        code = main(["plan", "--map", CITY, "--start", "5,5", *visits, "--json", *extra])
    return code, (json.loads(out.getvalue()) if out.getvalue() else {})


def test_best_order_is_no_longer_than_the_given_one_and_visits_each_site(tmp_path: Path) -> None:
    code, best = _plan("--order", "best")
    assert code == 0 and best["exact"] is True
    assert sorted(best["order"]) == list(range(1, len(SITES) + 1))  # type: ignore[arg-type]
    assert best["ordered_length_m"] < best["given_length_m"]  # type: ignore[operator]
    flight = best["flights"][0]  # type: ignore[index]
    wps = np.asarray(flight["waypoints"])
    sites = [tuple(map(float, s.split(","))) for s in SITES]
    hit = [int(np.argmin(np.linalg.norm(wps[:, :2] - s, axis=1))) for s in sites]
    assert all(np.allclose(wps[h, :2], s) for h, s in zip(hit, sites, strict=True))
    # Visited in the reported order; back at the start.
    assert [hit[i - 1] for i in best["order"]] == sorted(hit)  # type: ignore[union-attr]
    assert wps[-1, :2].tolist() == [5.0, 5.0]


def test_photo_and_loiter_at_each_site_are_mission_items(tmp_path: Path) -> None:
    plan = tmp_path / "sites.plan"
    code, _ = _plan(
        "--order", "best", "--at-site", "photo+loiter:7", "--origin", ORIGIN, "-o", str(plan)
    )
    assert code == 0
    items = read_mission(plan).items
    shots = [i for i, it in enumerate(items) if it.command == MavCmd.IMAGE_START_CAPTURE]
    assert len(shots) == len(SITES)
    assert all(
        items[i - 1].command == MavCmd.NAV_WAYPOINT and items[i - 1].param1 == 7.0 for i in shots
    )
    assert not any(it.command == MavCmd.DO_SET_CAM_TRIGG_DIST for it in items)


def test_target_makes_the_flight_land_there(tmp_path: Path) -> None:
    code, summary = _plan("--order", "best", "--target", "215,5")
    assert code == 0
    wps = summary["flights"][0]["waypoints"]  # type: ignore[index]
    assert wps[-1][:2] == [215.0, 5.0]


def test_max_flight_time_splits_into_sorties_that_each_fit(tmp_path: Path) -> None:
    code, summary = _plan(
        "--order",
        "best",
        "--max-flight-time",
        "180",
        "--speed",
        "5",
        "-o",
        str(tmp_path / "s.json"),
    )
    assert code == 0
    flights = summary["flights"]
    assert isinstance(flights, list) and len(flights) >= 2
    assert all(f["flight_time_s"] <= 180 for f in flights)
    assert sorted(i for f in flights for i in f["sites"]) == list(range(1, len(SITES) + 1))
    assert len(list(tmp_path.glob("s-*.json"))) == len(flights)


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--at-site", "dance"], "--at-site"),
        (["--at-site", "loiter:-3"], "loiter needs seconds"),
        (["--visit", "200,200"], "site 7 (200.00, 200.00) m is inside an obstacle"),
        (["--max-distance", "100"], "over --max-distance 100 m"),
        (["--vehicles", "9"], "only 6 units"),
    ],
)
def test_bad_site_input_is_one_line_naming_the_value(
    extra: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    code, _ = _plan(*extra)
    err = capsys.readouterr().err
    assert code in (3, 4) and message in err and "Traceback" not in err
