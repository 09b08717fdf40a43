"""Terrain data for the vehicle: the fake ArduPilot asks for the ground under terrain-frame items
while ``scoutgcs upload --terrain DEM`` holds the link, and gets the DEM's heights."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from scoutgcs.cli import main
from scoutgcs.errors import EXIT_OK
from scoutgcs.geodata.heights import RasterHeights
from tests.fakes_fixtures import fake_autopilot
from tests.geotiffs import ridge_terrain, write_tif

__all__ = ["fake_autopilot"]  # fixture used by name below

pytestmark = pytest.mark.timeout(60)
SPACING_M = 30


@pytest.fixture(scope="module")
def dem(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """3 km of valley and ridge at 10 m: room for the vehicle's 930 m x 810 m terrain blocks."""
    t = ridge_terrain(size_px=300, pixel_m=10.0)
    return write_tif(tmp_path_factory.mktemp("dem") / "dem.tif", t.dtm_m, pixel=10.0)


def _terrain_plan(dem: Path, out: Path) -> list[dict[str, Any]]:
    argv = [
        "plan",
        "--map",
        str(dem),
        "--start",
        "1000,1000",
        "--target",
        "2000,1800",
        "--alt-frame",
        "terrain",
        "--no-fence",
        "-o",
        str(out),
    ]
    assert main(argv) == EXIT_OK
    items: list[dict[str, Any]] = json.loads(out.read_text())["mission"]["items"]
    return [it for it in items if it["frame"] == 10]


def test_the_fake_ardupilot_gets_the_dem_under_every_terrain_frame_item(
    fake_autopilot: Callable[..., Any],
    dem: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    flown = _terrain_plan(dem, tmp_path / "t.plan")
    assert flown
    fake = fake_autopilot(flavor="ardupilot", terrain_spacing_m=SPACING_M)
    code = main(
        ["upload", str(tmp_path / "t.plan"), "--connect", fake.connect_url, "--terrain", str(dem)]
    )
    assert code == EXIT_OK, capsys.readouterr().err
    terrain = fake.terrain
    assert terrain.complete, (terrain.requests_sent, terrain.data_accepted)
    assert terrain.data_rejected == []
    assert terrain.data_accepted >= 56 * len(terrain.blocks)
    with RasterHeights(dem) as heights:
        for it in flown:
            lat, lon = it["params"][4], it["params"][5]
            got = terrain.height_at(lat, lon)
            want = float(heights(np.array([lat]), np.array([lon]))[0])
            # Whole metres on a 30 m grid of a smooth ridge: within a metre and a half.
            assert abs(got - want) < 1.5, (lat, lon, got, want)


def test_without_a_dem_the_vehicle_stays_without_terrain(
    fake_autopilot: Callable[..., Any], dem: Path, tmp_path: Path
) -> None:
    _terrain_plan(dem, tmp_path / "t.plan")
    fake = fake_autopilot(flavor="ardupilot", terrain_spacing_m=SPACING_M)
    assert main(["upload", str(tmp_path / "t.plan"), "--connect", fake.connect_url]) == EXIT_OK
    assert fake.terrain.blocks and not fake.terrain.complete
    assert fake.terrain.requests_sent >= 1 and fake.terrain.data_accepted == 0
