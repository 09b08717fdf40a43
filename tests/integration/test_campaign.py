"""`scoutgcs campaign` on a real Dask LocalCluster (2 worker processes on 127.0.0.1): the
blocks it plans, what a lost worker and a re-run do, and the faults it names in one line.

Every mission written is judged by `scoutgcs check` against the DSM/DTM (its own code path)."""

from __future__ import annotations

import contextlib
import io
import json
import os
import re
import signal
import socket
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from scoutgcs.cli import main
from tests.geotiffs import SW_CORNER_UTM, UTM32N, ridge_terrain, write_tif

distributed = pytest.importorskip("distributed")

MAX_FLIGHT_S = 420.0
SPEED = "8"
TOWER = (420.0, 330.0, 500.0, 410.0)
"""A 70 m tower (x0, y0, x1, y1 metres from the raster's SW corner): too tall to overfly."""


def _lonlat(points_m: list[tuple[float, float]]) -> list[tuple[float, float]]:
    from pyproj import Transformer

    tr = Transformer.from_crs(UTM32N, "EPSG:4326", always_xy=True)
    w, s = SW_CORNER_UTM
    return [tuple(tr.transform(w + x, s + y)) for x, y in points_m]  # type: ignore[misc]


def _box(x0: float, y0: float, x1: float, y1: float) -> list[tuple[float, float]]:
    return _lonlat([(x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0)])


def _region(path: Path, *boxes: tuple[float, float, float, float]) -> Path:
    feats = [
        {
            "type": "Feature",
            "properties": {},
            "geometry": {"type": "Polygon", "coordinates": [_box(*b)]},
        }
        for b in boxes
    ]
    path.write_text(json.dumps({"type": "FeatureCollection", "features": feats}), encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def data(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    d = tmp_path_factory.mktemp("campaign-data")
    t = ridge_terrain(size_px=300, pixel_m=2.0, relief_m=40.0)
    dsm = t.dsm_m.copy()
    rows = dsm.shape[0]
    x0, y0, x1, y1 = (int(v / 2.0) for v in TOWER)
    dsm[rows - y1 : rows - y0, x0:x1] += 70.0
    lat_lon = _lonlat([(80.0, 260.0)])[0]
    return {
        "dsm": write_tif(d / "dsm.tif", dsm),
        "dtm": write_tif(d / "dtm.tif", t.dtm_m),
        "region": _region(d / "region.geojson", (100.0, 150.0, 400.0, 400.0)),
        "launch": f"{lat_lon[1]:.7f},{lat_lon[0]:.7f}",
        "folder": d,
    }


@pytest.fixture(scope="module")
def cluster() -> Iterator[Any]:
    from scoutgcs.campaign.run import LOCAL_CLUSTER_OPTIONS

    with distributed.LocalCluster(n_workers=2, **LOCAL_CLUSTER_OPTIONS) as c:
        yield c


def _run(
    data: dict[str, Any], out: Path, *extra: str, region: Path | None = None, page: bool = False
) -> tuple[int, dict[str, Any], str]:
    stdout, stderr = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
        code = main(
            [
                "campaign",
                "--area", str(region or data["region"]),
                "--map", str(data["dsm"]),
                "--ground", str(data["dtm"]),
                "--vehicles", "2",
                "--launch", data["launch"],
                "--max-flight-time", str(MAX_FLIGHT_S),
                "--speed", SPEED,
                *([] if page else ["--no-page"]),
                "-o", str(out),
                "--json",
                *extra,
            ]
        )  # fmt: skip
    text = stdout.getvalue()
    return code, (json.loads(text) if text.strip() else {}), stderr.getvalue()


def _missions(out: Path) -> dict[str, str]:
    return {
        p.relative_to(out).as_posix(): p.read_text() for p in sorted(out.glob("vehicle-*/*.plan"))
    }


def _check(data: dict[str, Any], *files: Path) -> int:
    with contextlib.redirect_stderr(io.StringIO()):
        return main(
            ["check", *map(str, files), "--map", str(data["dsm"]), "--ground", str(data["dtm"]),
             "--max-flight-time", str(MAX_FLIGHT_S), "--speed", SPEED]
        )  # fmt: skip


@pytest.fixture(scope="module")
def on_cluster(
    data: dict[str, Any], cluster: Any, tmp_path_factory: pytest.TempPathFactory
) -> dict[str, Any]:
    out = tmp_path_factory.mktemp("campaign") / "out"
    code, summary, err = _run(data, out, "--scheduler", cluster.scheduler_address)
    assert code == 0, err
    return {"out": out, "summary": summary}


def test_campaign_on_two_workers_covers_the_region_in_sorties_that_pass_check(
    data: dict[str, Any], on_cluster: dict[str, Any]
) -> None:
    out, summary = on_cluster["out"], on_cluster["summary"]
    assert 4 <= summary["blocks"] <= 8
    assert summary["blocks_ok"] == summary["blocks"] and summary["workers"] == 2
    assert summary["coverage"] >= 0.99
    files = sorted(out.glob("vehicle-*/*.plan"))
    assert len(files) == summary["sorties"] >= summary["blocks"]
    assert summary["max_sortie_time_s"] <= MAX_FLIGHT_S
    for f in files:  # each on its own: one vehicle flies its sorties one after another
        assert _check(data, f) == 0, f
    # The first sorties of the vehicles do fly at once: as a fleet they keep apart.
    firsts = [sorted(d.glob("*.plan"))[0] for d in sorted(out.glob("vehicle-*"))]
    assert len(firsts) == 2 and _check(data, *firsts) == 0
    blocks = json.loads((out / "campaign.geojson").read_text())["features"]
    assert {b["properties"]["status"] for b in blocks} == {"ok"}
    assert {b["properties"]["scout_height_m"] for b in blocks} == {35.0, 45.0}


def test_the_local_scheduler_plans_the_same_missions_as_the_cluster(
    data: dict[str, Any], on_cluster: dict[str, Any], tmp_path: Path
) -> None:
    code, _, err = _run(data, tmp_path / "local", "--workers", "1")
    assert code == 0, err
    assert _missions(tmp_path / "local") == _missions(on_cluster["out"])


def test_a_second_run_plans_nothing_new(data: dict[str, Any], on_cluster: dict[str, Any]) -> None:
    out = on_cluster["out"]
    before = _missions(out)
    t0 = time.perf_counter()
    code, summary, err = _run(data, out, "--scheduler", "tcp://127.0.0.1:9")  # never contacted
    assert code == 0, err
    assert summary["blocks_cached"] == summary["blocks"] and summary["blocks_planned"] == 0
    assert _missions(out) == before
    assert time.perf_counter() - t0 < 10


def test_killing_a_worker_mid_run_loses_no_block(
    data: dict[str, Any], cluster: Any, on_cluster: dict[str, Any], tmp_path: Path
) -> None:
    from distributed import Client

    from scoutgcs.campaign.job import plan_campaign
    from scoutgcs.cli import build_parser
    from scoutgcs.cli.campaign_cmd import request_from_args

    args = build_parser().parse_args(
        ["campaign", "--area", str(data["region"]), "--map", str(data["dsm"]), "--ground",
         str(data["dtm"]), "--vehicles", "2", "--launch", data["launch"], "--max-flight-time",
         str(MAX_FLIGHT_S), "--speed", SPEED, "-o", str(tmp_path)]
    )  # fmt: skip
    killed: list[int] = []
    cache = tmp_path / ".campaign-cache"

    def kill_once_a_block_is_done_and_another_runs() -> None:
        with Client(cluster) as probe:
            pids = probe.run(os.getpid)
            deadline = time.monotonic() + 30
            while time.monotonic() < deadline:
                busy = [w for w, keys in probe.processing().items() if keys and w in pids]
                if busy and any(cache.glob("*.json")):
                    os.kill(pids[busy[0]], signal.SIGKILL)
                    killed.append(pids[busy[0]])
                    return
                time.sleep(0.02)

    def start_killer(futures: Any) -> None:
        threading.Thread(target=kill_once_a_block_is_done_and_another_runs, daemon=True).start()

    result = plan_campaign(
        request_from_args(args), tmp_path, scheduler=cluster.scheduler_address,
        progress=False, on_submitted=start_killer,
    )  # fmt: skip
    assert killed, "no worker was killed while a block ran"
    assert len(result.results) == on_cluster["summary"]["blocks"]
    assert {r.status for r in result.results.values()} == {"ok"}
    reference = {
        p.stem: json.loads(p.read_text())["missions"]
        for p in (on_cluster["out"] / ".campaign-cache").glob("*.json")
    }
    assert {r.key: list(r.missions) for r in result.results.values()} == reference


def test_a_block_that_fails_is_named_with_its_reason_and_the_rest_is_written(
    data: dict[str, Any], cluster: Any, tmp_path: Path
) -> None:
    x0, y0, x1, y1 = TOWER
    region = _region(
        tmp_path / "r.geojson", (x0 + 10, y0 + 10, x1 - 10, y1 - 10), (150, 200, 250, 280)
    )
    out = tmp_path / "out"
    code, summary, err = _run(
        data, out, "--scheduler", cluster.scheduler_address, region=region, page=True
    )
    assert code == 4
    assert (
        len(summary["blocks_failed"]) == 1
        and "no lane fits" in summary["blocks_failed"][0]["reason"]
    )
    assert summary["blocks_ok"] >= 1 and sorted((tmp_path / "out").glob("vehicle-*/*.plan"))
    assert "failed: survey: no lane fits" in err
    blocks = json.loads((out / "campaign.geojson").read_text())["features"]
    assert sorted(b["properties"]["status"] for b in blocks) == ["failed", "ok"]
    # The map page draws the written missions and the blocks by status.
    html = (out / "campaign.html").read_text()
    assert "blocks failed" in html and "blocks planned" in html
    assert re.search(r"vehicle \d sortie 1", html)


def _one_line(err: str) -> str:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    return lines[0]


def test_a_region_outside_the_dsm_is_one_line(data: dict[str, Any], tmp_path: Path) -> None:
    far = _region(tmp_path / "far.geojson", (5000.0, 5000.0, 5200.0, 5200.0))
    t0 = time.perf_counter()
    code, _, err = _run(data, tmp_path / "out", region=far)
    assert code == 3 and "lies outside the DSM" in _one_line(err)
    assert time.perf_counter() - t0 < 10


def test_a_scheduler_that_does_not_answer_is_named_in_one_line(
    data: dict[str, Any], tmp_path: Path
) -> None:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    address = f"tcp://127.0.0.1:{port}"
    t0 = time.perf_counter()
    code, _, err = _run(data, tmp_path / "out", "--scheduler", address)
    assert code == 5 and address in _one_line(err)
    assert time.perf_counter() - t0 < 10


def test_a_worker_that_cannot_read_the_data_is_named(cluster: Any, tmp_path: Path) -> None:
    from distributed import Client

    from scoutgcs.campaign.rasters import raster_source
    from scoutgcs.campaign.run import check_workers
    from scoutgcs.errors import MapError

    tif = write_tif(tmp_path / "gone.tif", np.zeros((4, 4)))
    source = raster_source(str(tif), "DSM", "dsm.vrt")
    tif.unlink()  # gone before the workers look: as on a worker without the share mounted
    with (
        Client(cluster) as client,
        pytest.raises(MapError, match=r"^worker tcp://127\.0\.0\.1:\d+: cannot read"),
    ):
        check_workers(client, [source])


def _tiles(folder: Path, heights: Any, *, odd: dict[str, Any] | None = None) -> Path:
    folder.mkdir()
    n = heights.shape[0] // 2
    w, s = SW_CORNER_UTM
    for r in range(2):
        for c in range(2):
            part = heights[r * n : (r + 1) * n, c * n : (c + 1) * n]
            kw: dict[str, Any] = {"west": w + c * n * 2.0, "south": s + (1 - r) * n * 2.0}
            if odd and (r, c) == (1, 1):
                kw.update(odd)
            write_tif(folder / f"t{r}{c}.tif", part, **kw)
    return folder


def test_a_folder_of_tiles_reads_as_the_one_raster_it_was_cut_from(tmp_path: Path) -> None:
    import rasterio

    from scoutgcs.campaign.rasters import raster_source

    t = ridge_terrain(size_px=40, pixel_m=2.0)
    whole = write_tif(tmp_path / "whole.tif", t.dsm_m)
    src = raster_source(str(_tiles(tmp_path / "tiles", t.dsm_m)), "DSM", "dsm.vrt")
    vrt = src.materialise(tmp_path / "built")
    with rasterio.open(vrt) as a, rasterio.open(whole) as b:
        assert a.transform == b.transform and a.shape == b.shape
        assert np.array_equal(a.read(1), b.read(1))
    assert len(src.identity) == 4


@pytest.mark.parametrize(
    ("odd", "said"), [({"crs": "EPSG:32633"}, "tile CRS"), ({"pixel": 1.0}, "tile pixel")]
)
def test_tiles_that_do_not_share_a_crs_or_resolution_name_the_odd_tile(
    data: dict[str, Any], tmp_path: Path, odd: dict[str, Any], said: str
) -> None:
    t = ridge_terrain(size_px=40, pixel_m=2.0)
    folder = _tiles(tmp_path / "tiles", t.dsm_m, odd=odd)
    stdout, stderr = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
        code = main(
            ["campaign", "--area", str(data["region"]), "--map", str(folder), "--vehicles", "1",
             "--launch", data["launch"], "--max-flight-time", "400", "-o", str(tmp_path / "o")]
        )  # fmt: skip
    line = _one_line(stderr.getvalue())
    assert code == 3 and said in line and "t11.tif" in line


def test_the_airspace_check_sees_two_vehicles_flying_one_line_at_once_but_not_apart(
    data: dict[str, Any], on_cluster: dict[str, Any]
) -> None:
    from scoutgcs.campaign.airspace import ScheduledSortie, airspace_conflicts
    from scoutgcs.flight_time import FlightTimeModel

    assert on_cluster["summary"]["airspace_conflicts"] == 0
    f = sorted(on_cluster["out"].glob("vehicle-01/*.plan"))[0]
    model = FlightTimeModel(cruise_speed_m_s=float(SPEED))

    def conflicts(second_start_s: float) -> int:
        pair = [ScheduledSortie(f, 0, 0.0), ScheduledSortie(f, 1, second_start_s)]
        return len(airspace_conflicts(pair, data["dsm"], data["dtm"], model, 1.0))

    assert conflicts(5.0) == 1
    assert conflicts(MAX_FLIGHT_S + 60.0) == 0


def test_a_worker_without_scoutgcs_is_named_before_any_block(data: dict[str, Any]) -> None:
    import subprocess
    import sys

    from distributed import Client

    from scoutgcs.campaign.rasters import raster_source
    from scoutgcs.campaign.run import check_workers
    from scoutgcs.errors import MapError

    # A real worker process in which scoutgcs cannot be imported, as on a machine without it.
    code = (
        "import sys; sys.modules['scoutgcs'] = None; "
        "from distributed.cli.dask_worker import main; main()"
    )
    from scoutgcs.campaign.run import LOCAL_CLUSTER_OPTIONS

    with distributed.LocalCluster(n_workers=0, **LOCAL_CLUSTER_OPTIONS) as cluster:
        worker = subprocess.Popen(
            [sys.executable, "-c", code, cluster.scheduler_address, "--nworkers", "1",
             "--nthreads", "1", "--no-nanny", "--host", "127.0.0.1"],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        )  # fmt: skip
        try:
            with Client(cluster) as client:
                source = raster_source(str(data["dsm"]), "DSM", "dsm.vrt")
                with pytest.raises(
                    MapError, match=r"^worker tcp://127\.0\.0\.1:\d+: cannot import scoutgcs"
                ):
                    check_workers(client, [source])
        finally:
            worker.terminate()
            worker.wait(10)


def test_a_campaign_over_folders_of_tiles_checks_against_the_mosaic_it_wrote(
    data: dict[str, Any], cluster: Any, tmp_path: Path
) -> None:
    import rasterio

    with rasterio.open(data["dsm"]) as a, rasterio.open(data["dtm"]) as b:
        dsm, dtm = a.read(1), b.read(1)
    tiles = {"dsm": _tiles(tmp_path / "dsm", dsm), "dtm": _tiles(tmp_path / "dtm", dtm)}
    region = _region(tmp_path / "r.geojson", (150.0, 200.0, 250.0, 280.0))
    out = tmp_path / "out"
    on_tiles = {**data, **tiles}
    code, summary, err = _run(
        on_tiles, out, "--scheduler", cluster.scheduler_address, region=region
    )
    assert code == 0, err
    assert summary["dsm"].endswith("dsm.vrt") and summary["blocks_ok"] == summary["blocks"] >= 1
    files = sorted(out.glob("vehicle-*/*.plan"))
    assert files
    for f in files:
        assert _check({"dsm": summary["dsm"], "dtm": summary["dtm"]}, f) == 0


def _check_json(data: dict[str, Any], f: Path) -> dict[str, Any]:
    stdout = io.StringIO()
    with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(io.StringIO()):
        main(
            ["check", str(f), "--map", str(data["dsm"]), "--ground", str(data["dtm"]),
             "--max-flight-time", str(MAX_FLIGHT_S), "--speed", SPEED, "--json"]
        )  # fmt: skip
    report: dict[str, Any] = json.loads(stdout.getvalue())
    return report["files"][0]


def test_every_sortie_is_within_the_flight_time_as_the_check_times_the_written_file(
    data: dict[str, Any], on_cluster: dict[str, Any]
) -> None:
    from pyproj import Geod

    out, summary = on_cluster["out"], on_cluster["summary"]
    said = {s["file"]: s for v in summary["vehicles"] for s in v["sorties"]}
    launches = {v["vehicle"]: v["launch"] for v in summary["vehicles"]}
    assert said
    for name, sortie in said.items():
        judged = _check_json(data, out / name)
        assert not [f for f in judged["findings"] if f["check"] == "flight-time"], name
        flown_s = judged["figures"]["flight_time_s"]
        assert flown_s <= MAX_FLIGHT_S
        # One flight-time model: the summary's figure is the check's, transit included.
        assert abs(flown_s - sortie["flight_time_s"]) < 1.0, name
        home = judged["figures"]["home"]
        lat, lon = launches[int(name.split("/")[0].removeprefix("vehicle-"))]
        _, _, apart_m = Geod(ellps="WGS84").inv(lon, lat, home["lon_deg"], home["lat_deg"])
        assert apart_m < 1.0, name  # the sortie takes off at the vehicle's launch spot
    assert summary["max_sortie_time_s"] <= MAX_FLIGHT_S
    assert summary["collisions"] == 0 and summary["check"]["errors"] == {}


def test_a_tower_on_the_transit_line_is_overflown_and_the_check_passes_the_block(
    data: dict[str, Any], cluster: Any, tmp_path: Path
) -> None:
    import rasterio

    with rasterio.open(data["dsm"]) as ds:
        dsm = ds.read(1).astype(np.float64)
    rows = dsm.shape[0]
    tower_m = 50.0  # taller than the scouting height (35 m): a transit at it would hit it
    x0, y0, x1, y1 = 300, 262, 340, 288  # across the line from the launch to the block
    dsm[rows - y1 // 2 : rows - y0 // 2, x0 // 2 : x1 // 2] += tower_m
    towered = {**data, "dsm": write_tif(tmp_path / "towered.tif", dsm)}
    region = _region(tmp_path / "east.geojson", (520.0, 290.0, 580.0, 350.0))
    out = tmp_path / "out"
    code, summary, err = _run(towered, out, "--scheduler", cluster.scheduler_address, region=region)
    assert code == 0, err
    assert summary["blocks_ok"] == summary["blocks"] and summary["collisions"] == 0
    files = sorted(out.glob("vehicle-*/*.plan"))
    assert files
    for f in files:
        judged = _check_json(towered, f)
        assert judged["status"] == "ok", judged["findings"]
        assert judged["figures"]["max_agl_m"] >= tower_m + 5.0  # over it, not beside it


def test_a_mission_the_check_finds_colliding_makes_its_block_a_collision_never_ok(
    data: dict[str, Any], on_cluster: dict[str, Any], tmp_path: Path
) -> None:
    import rasterio

    from scoutgcs.campaign.tasks import check_mission_texts, status_of

    summary = on_cluster["summary"]
    first = summary["vehicles"][0]["sorties"][0]
    text = (on_cluster["out"] / first["file"]).read_text()
    tasks = json.loads((on_cluster["out"] / "campaign.geojson").read_text())["features"]
    block = next(b for b in tasks if b["properties"]["block"] == first["block"])
    lon, lat = np.asarray(block["geometry"]["coordinates"][0]).mean(axis=0)
    with rasterio.open(data["dsm"]) as ds:
        dsm = ds.read(1).astype(np.float64)
        row, col = ds.index(*_lonlat_to_utm(lon, lat))
    dsm[row - 60 : row + 60, col - 60 : col + 60] += 150.0  # a block grown since it was planned
    grown = write_tif(tmp_path / "grown.tif", dsm)
    from scoutgcs.campaign.tasks import check_limits_for
    from scoutgcs.cli import build_parser
    from scoutgcs.cli.campaign_cmd import request_from_args

    args = build_parser().parse_args(
        ["campaign", "--area", str(data["region"]), "--map", str(data["dsm"]), "--ground",
         str(data["dtm"]), "--vehicles", "2", "--launch", data["launch"], "--max-flight-time",
         str(MAX_FLIGHT_S), "--speed", SPEED, "-o", str(tmp_path / "o")]
    )  # fmt: skip
    from scoutgcs.campaign.job import build_tasks

    req = request_from_args(args)
    task = build_tasks(req, tmp_path / "scratch")[3][0]
    found = check_mission_texts([text], tmp_path, grown, data["dtm"], check_limits_for(task), "b")
    assert found["check_errors"].get("collision", 0) >= 1
    assert "collision" in found["check_first"] and found["check_first"].startswith("sortie 1:")
    assert status_of(found["check_errors"]) == "collision"
    clean = check_mission_texts(
        [text], tmp_path, data["dsm"], data["dtm"], check_limits_for(task), "b"
    )
    assert status_of(clean["check_errors"]) == "ok"


def _lonlat_to_utm(lon: float, lat: float) -> tuple[float, float]:
    from pyproj import Transformer

    x, y = Transformer.from_crs("EPSG:4326", UTM32N, always_xy=True).transform(lon, lat)
    return float(x), float(y)


def test_a_blocks_window_does_not_grow_when_its_launch_site_moves_away(
    data: dict[str, Any], tmp_path: Path
) -> None:
    from shapely.geometry import Polygon

    from scoutgcs.campaign.job import build_tasks
    from scoutgcs.campaign.tasks import plan_block
    from scoutgcs.cli import build_parser
    from scoutgcs.cli.campaign_cmd import request_from_args

    region = _region(tmp_path / "small.geojson", (400.0, 470.0, 470.0, 530.0))
    seen = {}
    for name, (x, y) in {"near": (380.0, 450.0), "far": (40.0, 40.0)}.items():
        lon, lat = _lonlat([(x, y)])[0]
        args = build_parser().parse_args(
            ["campaign", "--area", str(region), "--map", str(data["dsm"]), "--ground",
             str(data["dtm"]), "--vehicles", "1", "--launch", f"{lat:.7f},{lon:.7f}",
             "--max-flight-time", str(MAX_FLIGHT_S), "--speed", SPEED, "-o", str(tmp_path)]
        )  # fmt: skip
        frame, _, _, tasks, _, _ = build_tasks(request_from_args(args), tmp_path / name)
        assert len(tasks) == 1
        window_m2 = frame.to_m(Polygon(tasks[0].window_lonlat)).area
        seen[name] = (window_m2, plan_block(tasks[0]))
    (near_m2, near), (far_m2, far) = seen["near"], seen["far"]
    assert near.status == far.status == "ok", (near.reason, far.reason)
    assert far.transit_m > near.transit_m + 400.0
    assert far_m2 == pytest.approx(near_m2, rel=1e-6)
    assert far.window_cells == near.window_cells
    assert far.peak_rss_mb > 0 and far.check_errors == {}


def test_the_map_cell_budget_reaches_the_workers(
    data: dict[str, Any], cluster: Any, tmp_path: Path
) -> None:
    code, summary, _ = _run(
        data, tmp_path / "out", "--scheduler", cluster.scheduler_address, "--max-cells", "5000"
    )
    assert code == 4 and summary["blocks_ok"] == 0 and summary["blocks_failed"]
    for f in summary["blocks_failed"]:
        assert "map budget of 5,000 cells" in f["reason"] and "--max-cells" in f["reason"]


def test_a_launch_site_on_an_obstacle_is_one_line(data: dict[str, Any], tmp_path: Path) -> None:
    x0, y0, x1, y1 = TOWER
    lon, lat = _lonlat([((x0 + x1) / 2, (y0 + y1) / 2)])[0]
    code, _, err = _run({**data, "launch": f"{lat:.7f},{lon:.7f}"}, tmp_path / "out")
    line = _one_line(err)
    assert code == 3 and "--launch 1" in line and "free ground" in line


def test_launch_spots_are_spread_onto_free_ground_only(data: dict[str, Any]) -> None:
    from scoutgcs.campaign.transit import free_ground
    from scoutgcs.geodata.georef import EnuFrame

    x0, y0, x1, y1 = TOWER
    lonlat = np.array(_lonlat([((x0 + x1) / 2, (y0 + y1) / 2), (x0 - 0.5, 370.0), (80.0, 260.0)]))
    frame = EnuFrame(float(lonlat[2, 1]), float(lonlat[2, 0]), 0.0)
    points = frame.lonlat2enu(lonlat[:, 0], lonlat[:, 1])[:, :2]
    assert free_ground(data["dsm"], data["dtm"], frame, points, 1.0).tolist() == [
        False,
        False,
        True,
    ]
