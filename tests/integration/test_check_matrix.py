"""Jobs x map kinds x altitude frames, each mission written by the planner and judged by
``scoutgcs check`` (which shares none of the planner's code).

The full cross product is large; this keeps one case per (job, map, frame) combination that
exercises something the others do not, on tiny maps. A combination that fails today because of
a known planner defect would be marked ``xfail(strict=True)`` naming the defect, so that fixing
it turns the case into an unexpected pass that must be unmarked; none is marked today.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from scoutgcs.cli import main
from tests.geotiffs import SW_CORNER_UTM, ridge_terrain, write_tif

ROOT = Path(__file__).resolve().parents[2]
ORIGIN = "47.3977,8.5456,488"
FOOTPRINT_LONLAT = (10.0700, 48.1355)


def _footprints(path: Path) -> Path:
    lon0, lat0 = FOOTPRINT_LONLAT

    def square(dlon: float, dlat: float, size: float = 0.0003) -> list[list[float]]:
        lon, lat = lon0 + dlon, lat0 + dlat
        return [
            [lon, lat],
            [lon + size, lat],
            [lon + size, lat + size],
            [lon, lat + size],
            [lon, lat],
        ]

    features = [
        {
            "type": "Feature",
            "properties": {"height": h},
            "geometry": {"type": "Polygon", "coordinates": [square(dlon, dlat)]},
        }
        for h, dlon, dlat in ((20, 0.0005, 0.0005), (60, 0.0012, 0.0003), (8, 0.0002, 0.0013))
    ]
    path.write_text(json.dumps({"type": "FeatureCollection", "features": features}))
    return path


def _point_cloud(path: Path) -> Path:
    """120 m square of ground returns on a 10 % slope, with one 15 m roof (class 6)."""
    import laspy
    import pyproj

    rng = np.random.default_rng(1)
    west, south = SW_CORNER_UTM
    x, y = rng.uniform(0, 120, (2, 60_000))
    roof = (x > 40) & (x < 60) & (y > 40) & (y < 60)
    z = np.where(roof, 400 + 0.1 * 40 + 15, 400 + 0.1 * x)
    header = laspy.LasHeader(point_format=3, version="1.4")
    header.scales = np.array([0.01, 0.01, 0.01])
    header.offsets = np.array([west, south, 0.0])
    header.add_crs(pyproj.CRS.from_epsg(32632))
    las = laspy.LasData(header)
    las.x, las.y, las.z = x + west, y + south, z
    las.classification = np.where(roof, 6, 2).astype(np.uint8)
    las.return_number = np.ones(len(x), np.uint8)
    las.number_of_returns = np.ones(len(x), np.uint8)
    las.write(path)
    return path


@pytest.fixture(scope="module")
def maps(tmp_path_factory: pytest.TempPathFactory) -> dict[str, list[str]]:
    """Each map kind's flags, the same for the job and for the check."""
    folder = tmp_path_factory.mktemp("maps")
    terrain = ridge_terrain(size_px=100, pixel_m=2.0)
    dsm = write_tif(folder / "dsm.tif", terrain.dsm_m, pixel=2.0)
    dtm = write_tif(folder / "dtm.tif", terrain.dtm_m, pixel=2.0)
    return {
        "builtin": ["--map", "builtin:city-block", "--origin", ORIGIN],
        "mesh": [
            "--map",
            str(ROOT / "missions" / "mesh-city.obj"),
            "--resolution",
            "2",
            "--origin",
            ORIGIN,
        ],
        "geotiff": ["--map", str(dsm), "--ground", str(dtm)],
        "geotiff-dsm": ["--map", str(dsm)],
        "footprints": ["--map", str(_footprints(folder / "buildings.geojson"))],
        "las": ["--map", str(_point_cloud(folder / "town.las"))],
    }


@dataclass(frozen=True)
class Job:
    """A planning command's own flags (the map's come from ``maps``)."""

    command: list[str]
    check_flags: tuple[str, ...] = ()
    fleet: bool = False


def _jobs(map_kind: str) -> dict[str, Job]:
    on_ridge = map_kind.startswith("geotiff")
    start = "150,100" if on_ridge else "5,5"
    target = {
        "geotiff": "180,180",
        "mesh": "195,195",
        "footprints": "200,100",
        "las": "110,110",
    }.get(map_kind, "210,205")
    visits = (
        ["--visit", "170,150", "--visit", "120,150"]
        if on_ridge
        else ["--visit", "100,5", "--visit", "5,100", "--visit", "105,105"]
    )
    area = "120,80;180,80;180,140;120,140" if on_ridge else "0,0;100,0;100,100;0,100"
    return {
        "route": Job(["plan", "--start", "10,20" if on_ridge else "5,5", "--target", target]),
        "visit": Job(["plan", "--start", start, *visits]),
        "survey": Job(["survey", "--start", start, "--area", area]),
        "sorties": Job(
            ["plan", "--start", start, *visits, "--max-flight-time", "150"],
            check_flags=("--max-flight-time", "150"),
        ),
        "vehicles": Job(
            ["survey", "--start", start, "--area", area, "--vehicles", "2"], fleet=True
        ),
        "inspect": Job(
            [
                "inspect",
                "--start",
                "10,20" if on_ridge else start,
                "--building",
                "70,100" if on_ridge else "130,130",
            ]
        ),
        "corridor": Job(
            [
                "corridor",
                "--start",
                start,
                "--path",
                "20,60;180,60;180,150" if on_ridge else "5,105;105,105;105,215",
                "--width",
                "30",
            ]
        ),
    }


CASES = [
    pytest.param("route", "builtin", "relative", id="route-builtin-relative"),
    pytest.param("route", "builtin", "amsl", id="route-builtin-amsl"),
    pytest.param("route", "mesh", "relative", id="route-mesh-relative"),
    pytest.param("route", "geotiff", "relative", id="route-geotiff-relative"),
    pytest.param("route", "geotiff", "terrain", id="route-geotiff-terrain"),
    pytest.param("route", "footprints", "relative", id="route-footprints-relative"),
    pytest.param("route", "las", "terrain", id="route-las-terrain"),
    pytest.param("visit", "builtin", "relative", id="visit-builtin-relative"),
    pytest.param("visit", "geotiff", "relative", id="visit-geotiff-relative"),
    pytest.param("survey", "builtin", "amsl", id="survey-builtin-amsl"),
    pytest.param("survey", "geotiff", "relative", id="survey-geotiff-relative"),
    pytest.param("survey", "geotiff-dsm", "relative", id="survey-geotiff-dsm-relative"),
    pytest.param("visit", "geotiff", "amsl", id="visit-geotiff-amsl"),
    pytest.param("sorties", "geotiff", "relative", id="sorties-geotiff-relative"),
    pytest.param("vehicles", "geotiff", "amsl", id="vehicles-geotiff-amsl"),
    pytest.param("survey", "footprints", "relative", id="survey-footprints-relative"),
    pytest.param("visit", "las", "relative", id="visit-las-relative"),
    pytest.param("sorties", "builtin", "relative", id="sorties-builtin-relative"),
    pytest.param("vehicles", "builtin", "relative", id="vehicles-builtin-relative"),
    pytest.param("inspect", "builtin", "amsl", id="inspect-builtin-amsl"),
    pytest.param("inspect", "geotiff", "relative", id="inspect-geotiff-relative"),
    pytest.param("corridor", "builtin", "relative", id="corridor-builtin-relative"),
    pytest.param("corridor", "geotiff", "relative", id="corridor-geotiff-relative"),
]


@pytest.mark.timeout(60)
@pytest.mark.parametrize(("job_name", "map_kind", "frame"), CASES)
def test_the_planners_missions_pass_check(
    job_name: str,
    map_kind: str,
    frame: str,
    maps: dict[str, list[str]],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    job = _jobs(map_kind)[job_name]
    out = tmp_path / "mission.plan"
    map_flags = maps[map_kind]
    code = main([*job.command, *map_flags, "--alt-frame", frame, "-o", str(out)])
    assert code == 0, capsys.readouterr().err[-600:]
    written = sorted(str(p) for p in tmp_path.glob("mission*.plan"))
    assert written
    for mission in written:
        code = main(["check", mission, *map_flags, *job.check_flags])
        assert code == 0, capsys.readouterr().err[-800:]
    if job.fleet:
        assert len(written) > 1
        code = main(["check", *written, *map_flags])
        assert code == 0, capsys.readouterr().err[-800:]
