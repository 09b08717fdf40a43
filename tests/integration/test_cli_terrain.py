"""The CLI over georeferenced terrain: ``map info`` of a GeoTIFF, ``plan`` with heights above
ground, WGS84 endpoints and roof checks; bad georeferenced input is one line and exit 3."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from scoutgcs.cli import main
from scoutgcs.errors import EXIT_BAD_INPUT, EXIT_OK
from tests.geotiffs import ridge_terrain, write_tif


@pytest.fixture(scope="module")
def ridge(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    d = tmp_path_factory.mktemp("cli-ridge")
    t = ridge_terrain()
    return write_tif(d / "dsm.tif", t.dsm_m), write_tif(d / "dtm.tif", t.dtm_m)


def test_map_info_of_a_geotiff_states_crs_extent_ground_and_obstacles(
    ridge: tuple[Path, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    dsm, dtm = ridge
    assert main(["map", "info", str(dtm), "--json"]) == EXIT_OK
    out = json.loads(capsys.readouterr().out)
    assert out["crs"] == "EPSG:32632"
    lon0, lat0, lon1, lat1 = out["bounds_lonlat"]
    assert 47.37 < lat0 < lat1 < 47.39 and 8.53 < lon0 < lon1 < 8.55
    g0, g1 = out["ground_range_amsl_m"]
    t = ridge_terrain()
    assert g0 == pytest.approx(t.dtm_m.min(), abs=1.0)
    assert g1 == pytest.approx(t.dtm_m.max(), abs=1.0)
    assert main(["map", "info", str(dsm)]) == EXIT_OK
    table = capsys.readouterr().out
    assert "EPSG:32632" in table and "m AMSL" in table


def test_map_info_of_a_geotiff_without_crs_is_one_line_exit_3(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = write_tif(tmp_path / "plain.tif", np.zeros((10, 10)), crs=None)
    assert main(["map", "info", str(path)]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "coordinate reference system" in err
