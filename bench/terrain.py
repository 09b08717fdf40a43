"""Terrain benchmark: heights above ground over a valley-to-ridge DSM, and a 100 M-cell raster.

Run ``python bench/terrain.py`` (a few minutes: it writes a 10 km x 10 km float32 GeoTIFF at 1 m,
about 400 MB, into a temporary folder and deletes it); ``--quick`` uses 4 km x 4 km instead.

1. Valley to ridge (150 m relief, buildings on the slopes): the flown legs of the terrain plan are
   sampled at a quarter cell and compared with the DTM: height above ground over open ground
   (nothing within 30 m), its worst case, the ceiling, and the height over every roof. Today's
   flat-ground plan (heights above home, the same obstacles) is shown beside it: how deep it would
   cut into the hill.
2. The large raster: a 2 km route planned end to end in a fresh process (windowed read), wall time
   and peak RSS, with the read time stated separately.

The table goes into bench/RESULTS.md between the terrain markers; the rest of that file is kept.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

RESULTS = Path(__file__).with_name("RESULTS.md")
UTM32N = "EPSG:32632"
WEST_M, SOUTH_M = 465_000.0, 5_247_000.0
HEIGHT_M = 35.0
CEILING_M = 120.0
OPEN_GROUND_M = 30.0
"""Samples with no obstacle within this distance are "over open ground"."""
RIDGE_PIXEL_M = 2.0
RIDGE_SIZE_PX = (1600, 800)
"""Columns (east) x rows (north) of the ridge raster: 3.2 km x 1.6 km."""
RELIEF_M = 150.0
ROUTE_START_M = (120.0, 400.0)
ROUTE_TARGET_M = (3050.0, 1250.0)
"""Route ends in metres from the raster's south-west corner (valley floor to the ridge)."""
ROUTE_HOUSES = 12
BIG_ROUTE_M = 2000.0
BIG_REPEATS = 3
SEED = 11


def _write(path: Path, heights_m: np.ndarray, pixel_m: float) -> Path:
    import rasterio
    from affine import Affine

    rows, cols = heights_m.shape
    transform = Affine(pixel_m, 0.0, WEST_M, 0.0, -pixel_m, SOUTH_M + rows * pixel_m)
    with rasterio.open(
        path,
        "w",
        driver="GTiff",
        height=rows,
        width=cols,
        count=1,
        dtype="float32",
        crs=UTM32N,
        transform=transform,
        nodata=-9999.0,
        tiled=True,
        blockxsize=256,
        blockysize=256,
    ) as ds:
        ds.write(heights_m.astype(np.float32), 1)
    return path


def ridge_rasters(folder: Path) -> tuple[Path, Path, np.ndarray, np.ndarray]:
    """DSM and DTM of a valley in the west rising 150 m to a ridge in the east, with buildings."""
    rng = np.random.default_rng(SEED)
    cols, rows = RIDGE_SIZE_PX
    x_m = (np.arange(cols) + 0.5) * RIDGE_PIXEL_M
    y_m = (np.arange(rows) + 0.5) * RIDGE_PIXEL_M
    span = cols * RIDGE_PIXEL_M
    rise = RELIEF_M / (1.0 + np.exp(-(x_m - 0.55 * span) / (0.09 * span)))
    undulation = 6.0 * np.sin(y_m / 170.0)[:, None] * np.cos(x_m / 230.0)[None, :]
    dtm = 420.0 + rise[None, :] + undulation
    dsm = dtm.copy()
    for _ in range(60):
        c, r = rng.integers(40, cols - 40), rng.integers(40, rows - 40)
        w, h = rng.integers(6, 16, size=2)
        top = rng.uniform(6.0, 22.0) if rng.random() > 0.15 else rng.uniform(45.0, 70.0)
        dsm[r : r + h, c : c + w] = dtm[r : r + h, c : c + w].max() + top
    # A row of low houses on the route itself, so the plan has roofs to fly over.
    for t in np.linspace(0.1, 0.9, ROUTE_HOUSES):
        x_m = ROUTE_START_M[0] + t * (ROUTE_TARGET_M[0] - ROUTE_START_M[0])
        y_m = ROUTE_START_M[1] + t * (ROUTE_TARGET_M[1] - ROUTE_START_M[1])
        c, r = int(x_m / RIDGE_PIXEL_M) - 6, rows - int(y_m / RIDGE_PIXEL_M) - 6
        top = rng.uniform(6.0, 18.0)
        dsm[r : r + 12, c : c + 12] = dtm[r : r + 12, c : c + 12].max() + top
    return (
        _write(folder / "ridge_dsm.tif", dsm, RIDGE_PIXEL_M),
        _write(folder / "ridge_dtm.tif", dtm, RIDGE_PIXEL_M),
        dsm,
        dtm,
    )


def _flown_samples(path_m: np.ndarray, spacing_m: float) -> np.ndarray:
    from scoutgcs.planning.verify import sample_legs

    samples, _ = sample_legs(path_m, spacing_m)
    return samples


def ridge_rows(folder: Path) -> list[str]:
    from scipy.ndimage import distance_transform_edt

    from scoutgcs.app.pipeline import TerrainOptions, plan_path
    from scoutgcs.config import PlannerSettings, VehicleLimits
    from scoutgcs.maps.base import ObstacleMap

    dsm, dtm, _, _ = ridge_rasters(folder)
    start, target = ROUTE_START_M, ROUTE_TARGET_M
    settings = PlannerSettings(scout_height_m=HEIGHT_M)
    vehicle = VehicleLimits(max_alt_m=CEILING_M)
    t0 = time.perf_counter()
    planned = plan_path(
        dsm, start, target, vehicle=vehicle, settings=settings, terrain=TerrainOptions(ground=dtm)
    )
    terrain_s = time.perf_counter() - t0
    m = planned.map
    res = m.resolution_m
    obstacle = np.isfinite(m.heightmap_m) & (m.heightmap_m > 0)
    far_m = distance_transform_edt(~obstacle) * res

    def stats(path_m: np.ndarray) -> dict[str, float]:
        s = _flown_samples(path_m, res / 4)
        cells = m.grid.metres2cell(s[:, :2])
        ix = np.clip(cells[:, 0], 0, m.shape[0] - 1)
        iy = np.clip(cells[:, 1], 0, m.shape[1] - 1)
        agl = s[:, 2] - m.ground[ix, iy]
        open_ground = far_m[ix, iy] > OPEN_GROUND_M
        roof = obstacle[ix, iy]
        over_roof = s[roof, 2] - (m.ground[ix, iy] + m.heightmap_m[ix, iy])[roof]
        dev = np.abs(agl[open_ground] - HEIGHT_M)
        return {
            "open_share": float(np.mean(np.abs(agl[open_ground] - HEIGHT_M) <= 3.0)),
            "open_worst": float(dev.max()),
            "open_p95": float(np.quantile(dev, 0.95)),
            "min_agl": float(agl.min()),
            "max_agl": float(agl.max()),
            "min_over_roof": float(over_roof.min()) if over_roof.size else float("nan"),
            "roof_samples": int(roof.sum()),
        }

    ours = stats(planned.path3d.points_m)
    flat_map = ObstacleMap(m.grid, m.heightmap_m, unknown=m.unknown, source="flat")
    flat = plan_path(
        flat_map, planned.start_m[:2], planned.target_m[:2], vehicle=vehicle, settings=settings
    )
    theirs = stats(flat.path3d.points_m)
    relief = float(np.ptp(m.ground_at_m(planned.path3d.xy_m)))
    return [
        f"Valley to ridge: {RIDGE_SIZE_PX[0] * RIDGE_PIXEL_M / 1000:.1f} km x "
        f"{RIDGE_SIZE_PX[1] * RIDGE_PIXEL_M / 1000:.1f} km at {RIDGE_PIXEL_M:g} m, "
        f"{RELIEF_M:g} m relief ({relief:.0f} m climbed by the route), 60 buildings and "
        f"{ROUTE_HOUSES} houses (6-18 m) on the route; "
        f"h = {HEIGHT_M:g} m AGL, ceiling {CEILING_M:g} m AGL, climb limit 1 m per 1.414 m; "
        f"flown legs sampled every {res / 4:.2f} m.",
        "",
        "| plan | over open ground within h ± 3 m | worst / p95 deviation there | min AGL | "
        "max AGL | min height over roofs | waypoints | time |",
        "|---|---|---|---|---|---|---|---|",
        f"| terrain (AGL QP) | {100 * ours['open_share']:.1f} % | {ours['open_worst']:.2f} / "
        f"{ours['open_p95']:.2f} m | {ours['min_agl']:.1f} m | {ours['max_agl']:.1f} m | "
        f"{ours['min_over_roof']:.1f} m ({ours['roof_samples']} samples) | "
        f"{len(planned.path3d)} | {terrain_s:.2f} s |",
        f"| flat ground (above home) | {100 * theirs['open_share']:.1f} % | "
        f"{theirs['open_worst']:.1f} / {theirs['open_p95']:.1f} m | {theirs['min_agl']:.1f} m | "
        f"{theirs['max_agl']:.1f} m | {theirs['min_over_roof']:.1f} m | {len(flat.path3d)} | "
        f"- |",
        "",
        f"Targets: within ±3 m over open ground, never below h − 10 m = {HEIGHT_M - 10:g} m, "
        f"never above {CEILING_M:g} m, ≥ 5 m over every roof. The flat plan's min AGL is how "
        "deep it cuts into the hill (negative: below the ground).",
    ]


def big_raster(path: Path, size_px: int, dtm_path: Path | None = None) -> float:
    """A size x size DSM at 1 m: rolling terrain with a 100 m block grid of buildings, written
    in row blocks so memory stays small; with ``dtm_path``, its ground (DTM) beside it. Returns
    seconds spent writing."""
    import contextlib

    import rasterio
    from affine import Affine
    from rasterio.windows import Window

    t0 = time.perf_counter()
    transform = Affine(1.0, 0.0, WEST_M, 0.0, -1.0, SOUTH_M + size_px)
    cols = np.arange(size_px, dtype=np.float64)
    profile = {
        "driver": "GTiff",
        "height": size_px,
        "width": size_px,
        "count": 1,
        "dtype": "float32",
        "crs": UTM32N,
        "transform": transform,
        "tiled": True,
        "blockxsize": 512,
        "blockysize": 512,
        "BIGTIFF": "YES",
    }
    with contextlib.ExitStack() as stack:
        ds = stack.enter_context(rasterio.open(path, "w", **profile))
        dtm = (
            None
            if dtm_path is None
            else stack.enter_context(rasterio.open(dtm_path, "w", **profile))
        )
        step = 512
        for r0 in range(0, size_px, step):
            rows = np.arange(r0, min(r0 + step, size_px), dtype=np.float64)[:, None]
            ground, surface = big_heights(cols, rows)
            window = Window(0, r0, size_px, len(rows))
            ds.write(surface.astype(np.float32), 1, window=window)
            if dtm is not None:
                dtm.write(ground.astype(np.float32), 1, window=window)
    return time.perf_counter() - t0


def big_heights(cols: np.ndarray, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Ground and surface (AMSL, m) of the large raster at pixel columns and rows (row 0 north):
    rolling terrain and a 100 m block grid of 12 m buildings."""
    ground = 400.0 + 60.0 * np.sin(cols / 900.0) * np.cos(rows / 700.0) + cols / 100.0
    block = ((cols % 100) < 25) & ((rows % 100) < 25)
    return ground, ground + np.where(block, 12.0, 0.0)


def big_tiles(dsm_dir: Path, dtm_dir: Path, size_px: int, tiles_per_side: int) -> float:
    """The large raster (DSM and DTM) cut into tiles_per_side² GeoTIFF tiles of one pixel grid,
    each written in row blocks; returns seconds spent writing."""
    import rasterio
    from affine import Affine
    from rasterio.windows import Window

    t0 = time.perf_counter()
    n = size_px // tiles_per_side
    dsm_dir.mkdir(parents=True, exist_ok=True)
    dtm_dir.mkdir(parents=True, exist_ok=True)
    for tr in range(tiles_per_side):
        for tc in range(tiles_per_side):
            transform = Affine(1.0, 0.0, WEST_M + tc * n, 0.0, -1.0, SOUTH_M + size_px - tr * n)
            profile = {
                "driver": "GTiff", "height": n, "width": n, "count": 1, "dtype": "float32",
                "crs": UTM32N, "transform": transform, "tiled": True, "blockxsize": 512,
                "blockysize": 512, "nodata": -9999.0,
            }  # fmt: skip
            cols = np.arange(tc * n, (tc + 1) * n, dtype=np.float64)
            name = f"tile_{tr:02d}_{tc:02d}.tif"
            with (
                rasterio.open(dsm_dir / name, "w", **profile) as ds,
                rasterio.open(dtm_dir / name, "w", **profile) as dtm,
            ):
                for r0 in range(0, n, 512):
                    rows = np.arange(tr * n + r0, tr * n + min(r0 + 512, n), dtype=np.float64)
                    ground, surface = big_heights(cols, rows[:, None])
                    window = Window(0, r0, n, len(rows))
                    ds.write(surface.astype(np.float32), 1, window=window)
                    dtm.write(ground.astype(np.float32), 1, window=window)
    return time.perf_counter() - t0


_CHILD = """
import json, resource, sys, time
t0 = time.perf_counter()
import pyproj, rasterio, scipy.ndimage, osqp  # the libraries a terrain plan loads, timed apart
from scoutgcs.app.pipeline import plan_path
from scoutgcs.config import PlannerSettings
path, x0, y0, x1, y1 = sys.argv[1], *map(float, sys.argv[2:6])
t1 = time.perf_counter()
p = plan_path(path, (x0, y0), (x1, y1), settings=PlannerSettings(scout_height_m=35.0))
t2 = time.perf_counter()
m = p.metrics
print(json.dumps({"wall_s": t2 - t1, "import_s": t1 - t0,
    "read_s": float(m["plan_time_s"]) - float(m["pipeline_time_s"]),
    "cells": p.map.heightmap_m.size, "ok": p.report.ok, "waypoints": len(p.path3d),
    "rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


def big_rows(folder: Path, size_px: int) -> list[str]:
    path = folder / "big_dsm.tif"
    write_s = big_raster(path, size_px)
    size_mb = path.stat().st_size / 1e6
    mid = size_px / 2.0
    args = [
        str(path),
        f"{mid - BIG_ROUTE_M / 2}",
        f"{mid - 300}",
        f"{mid + BIG_ROUTE_M / 2}",
        f"{mid + 300}",
    ]
    runs = []
    for _ in range(BIG_REPEATS):
        out = subprocess.run(
            [sys.executable, "-c", _CHILD, *args], check=True, capture_output=True, text=True
        )
        runs.append(json.loads(out.stdout))
    wall = statistics.median(r["wall_s"] for r in runs)
    read = statistics.median(r["read_s"] for r in runs)
    rss = max(r["rss_mb"] for r in runs)
    km = size_px / 1000
    return [
        f"Large raster: {km:g} km x {km:g} km at 1 m ({size_px * size_px / 1e6:.0f} M cells, "
        f"{size_mb:.0f} MB float32 tiled GeoTIFF, written in {write_s:.1f} s); a "
        f"{BIG_ROUTE_M / 1000 * 1.04:.1f} km route (2 km east, 600 m north), DSM only, in a fresh "
        f"process, median of {len(runs)}.",
        "",
        "| end to end (read + plan + verify) | of which windowed read | cells read | peak RSS | "
        "verified | waypoints |",
        "|---|---|---|---|---|---|",
        f"| {wall:.2f} s (worst {max(r['wall_s'] for r in runs):.2f} s) | {read:.2f} s | "
        f"{runs[0]['cells'] / 1e6:.1f} M | {rss:.0f} MB | {all(r['ok'] for r in runs)} | "
        f"{runs[0]['waypoints']} |",
        "",
        "Targets: ≤ 3 s end to end and ≤ 1.5 GB peak RSS. Not counted in the time: starting the "
        "interpreter and importing scoutgcs, rasterio, pyproj, scipy.ndimage and osqp, "
        f"{statistics.median(r['import_s'] for r in runs):.1f} s (a CLI run pays it once).",
    ]


def write_results(table: str) -> None:
    from sections import write_section  # bench/ is on sys.path when a bench runs as a script

    write_section("terrain", "Terrain", table)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="4 km x 4 km large raster")
    parser.add_argument("--no-write", action="store_true", help="print only")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        rows = ridge_rows(folder)
        rows += ["", *big_rows(folder, 4000 if args.quick else 10_000)]
    table = "\n".join(rows)
    print(table)
    if not args.no_write:
        write_results(table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
