"""Preflight check benchmark: ``scoutgcs check`` of a 50 km flight over a 100 M-cell DSM.

Run ``python bench/check.py`` (a few minutes: it writes a 10 km x 10 km DSM and DTM at 1 m as
tiled, deflate-compressed float32 GeoTIFFs into a temporary folder and deletes them); ``--quick``
uses 4 km x 4 km and a 20 km flight.

The flight is a lawnmower of east-west lanes over the raster, terrain-following 50 m above the
ground (so every sample needs the DTM as well as the DSM within the vehicle's radius). The check
runs in a fresh process; its wall time (reading, sampling, every check) and peak RSS are
reported, with the interpreter's start and imports stated apart. Only the windows along the
flight are read: the cells read are counted by the windows' sizes.

The table goes into bench/RESULTS.md between the check markers; the rest of that file is kept.
"""

from __future__ import annotations

import argparse
import itertools
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

UTM32N = "EPSG:32632"
WEST_M, SOUTH_M = 465_000.0, 5_247_000.0
TILE_PX = 256
FLIGHT_AGL_M = 50.0
REPEATS = 3


def write_rasters(folder: Path, size_px: int) -> tuple[Path, Path, float]:
    """A DSM and DTM at 1 m: rolling ground (about 130 m of relief) and a 100 m block grid of
    12 m buildings, written tile row by tile row. Returns the paths and seconds spent."""
    import rasterio
    from affine import Affine
    from rasterio.windows import Window

    t0 = time.perf_counter()
    transform = Affine(1.0, 0.0, WEST_M, 0.0, -1.0, SOUTH_M + size_px)
    profile = {
        "driver": "GTiff",
        "height": size_px,
        "width": size_px,
        "count": 1,
        "dtype": "float32",
        "crs": UTM32N,
        "transform": transform,
        "tiled": True,
        "blockxsize": TILE_PX,
        "blockysize": TILE_PX,
        "compress": "deflate",
        "BIGTIFF": "YES",
    }
    dsm, dtm = folder / "dsm.tif", folder / "dtm.tif"
    cols = np.arange(size_px, dtype=np.float64)
    with rasterio.open(dsm, "w", **profile) as ds_s, rasterio.open(dtm, "w", **profile) as ds_t:
        for r0 in range(0, size_px, TILE_PX):
            rows = np.arange(r0, min(r0 + TILE_PX, size_px), dtype=np.float64)[:, None]
            ground = 400.0 + 60.0 * np.sin(cols / 900.0) * np.cos(rows / 700.0) + cols / 100.0
            block = ((cols % 100) < 25) & ((rows % 100) < 25)
            window = Window(0, r0, size_px, len(rows))
            ds_t.write(ground.astype(np.float32), 1, window=window)
            ds_s.write((ground + np.where(block, 12.0, 0.0)).astype(np.float32), 1, window=window)
    return dsm, dtm, time.perf_counter() - t0


def write_mission(path: Path, size_px: int, flight_m: float) -> float:
    """A terrain-following lawnmower of east-west lanes, ``flight_m`` long in all; its length."""
    from pyproj import Transformer

    from scoutgcs.mission.formats import write_mission as write
    from scoutgcs.mission.items import Autopilot, MavCmd, MavFrame, Mission, MissionItem, deg2e7

    margin = 250.0  # take-off and landing between the buildings (they stand in x, y % 100 < 25)
    widest_m = size_px - 2 * margin
    lanes = max(2, round(flight_m / widest_m))
    spacing = widest_m / (lanes - 1)
    # Lanes as long as the flight needs: lanes x lane + (lanes - 1) x spacing = flight_m.
    lane_m = min(widest_m, (flight_m - (lanes - 1) * spacing) / lanes)
    to_lonlat = Transformer.from_crs(UTM32N, "EPSG:4326", always_xy=True)
    corners: list[tuple[float, float]] = []
    for k in range(lanes):
        y = margin + k * spacing
        west, east = margin, margin + round(lane_m / 100) * 100  # ends between the buildings
        xs = (west, east) if k % 2 == 0 else (east, west)
        corners += [(xs[0], y), (xs[1], y)]
    length = float(sum(np.hypot(b[0] - a[0], b[1] - a[1]) for a, b in itertools.pairwise(corners)))

    def item(seq: int, command: int, frame: int, xy: tuple[float, float], z: float) -> MissionItem:
        lon, lat = to_lonlat.transform(WEST_M + xy[0], SOUTH_M + xy[1])
        return MissionItem(seq, frame, command, int(seq == 0), x=deg2e7(lat), y=deg2e7(lon), z=z)

    terrain = MavFrame.GLOBAL_TERRAIN_ALT
    ground0 = (
        400.0
        + 60.0 * np.sin(corners[0][0] / 900.0) * np.cos((size_px - corners[0][1]) / 700.0)
        + corners[0][0] / 100.0
    )
    items = [item(0, MavCmd.NAV_WAYPOINT, MavFrame.GLOBAL, corners[0], float(ground0))]
    items.append(item(1, MavCmd.NAV_TAKEOFF, terrain, corners[0], FLIGHT_AGL_M))
    items += [
        item(len(items) + k, MavCmd.NAV_WAYPOINT, terrain, xy, FLIGHT_AGL_M)
        for k, xy in enumerate(corners[1:])
    ]
    items.append(item(len(items), MavCmd.NAV_LAND, terrain, corners[-1], 0.0))
    lon0, lat0 = to_lonlat.transform(WEST_M + corners[0][0], SOUTH_M + corners[0][1])
    mission = Mission(
        items=tuple(items),
        home_lat_deg=lat0,
        home_lon_deg=lon0,
        home_alt_amsl_m=float(ground0),
        autopilot=Autopilot.ARDUPILOT,
    )
    write(path, mission)
    return length


_CHILD = """
import json, resource, sys, time
t0 = time.perf_counter()
import pyproj, rasterio, scipy.ndimage, shapely  # the libraries a check loads, timed apart
from pathlib import Path
from scoutgcs.check import CheckLimits, MapSpec, check_missions
import rasterio.io
reads = []
original = rasterio.io.DatasetReader.read
def counting(self, *a, **k):
    out = original(self, *a, **k)
    reads.append(out.size)
    return out
rasterio.io.DatasetReader.read = counting
mission, dsm, dtm = sys.argv[1:4]
t1 = time.perf_counter()
report = check_missions([mission], MapSpec(dsm, Path(dtm)), CheckLimits())
t2 = time.perf_counter()
figures = report.files[0].figures
print(json.dumps({"wall_s": t2 - t1, "import_s": t1 - t0, "cells_read": sum(reads),
    "reads": len(reads), "samples": figures["samples"], "findings": len(report.findings),
    "errors": sum(f.severity.value == "error" for f in report.findings),
    "min_agl_m": figures["min_agl_m"], "flight_time_s": figures["flight_time_s"],
    "rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


def rows(folder: Path, size_px: int, flight_m: float) -> list[str]:
    dsm, dtm, write_s = write_rasters(folder, size_px)
    mission = folder / "lawnmower.plan"
    length = write_mission(mission, size_px, flight_m)
    size_mb = (dsm.stat().st_size + dtm.stat().st_size) / 1e6
    runs = []
    for _ in range(REPEATS):
        out = subprocess.run(
            [sys.executable, "-c", _CHILD, str(mission), str(dsm), str(dtm)],
            check=True,
            capture_output=True,
            text=True,
        )
        runs.append(json.loads(out.stdout))
    wall = statistics.median(r["wall_s"] for r in runs)
    rss = max(r["rss_mb"] for r in runs)
    first = runs[0]
    km = size_px / 1000
    cells = size_px * size_px
    return [
        f"A {length / 1000:.1f} km terrain-following lawnmower ({FLIGHT_AGL_M:g} m above the "
        f"ground, vehicle radius 1 m) over a {km:g} km x {km:g} km DSM + DTM at 1 m "
        f"({cells / 1e6:.0f} M cells each, {TILE_PX} px deflate tiles, {size_mb:.0f} MB on disk, "
        f"written in {write_s:.0f} s); `check` in a fresh process, median of {len(runs)}.",
        "",
        "| check (read + sample + every check) | peak RSS | samples | windows read | cells read "
        "| of the rasters | findings (errors) | min AGL | flight time |",
        "|---|---|---|---|---|---|---|---|---|",
        f"| {wall:.2f} s (worst {max(r['wall_s'] for r in runs):.2f} s) | {rss:.0f} MB | "
        f"{first['samples']:,} | {first['reads']} | {first['cells_read'] / 1e6:.1f} M | "
        f"{first['cells_read'] / (2 * cells):.1%} | {first['findings']} ({first['errors']}) | "
        f"{first['min_agl_m']:.1f} m | {first['flight_time_s'] / 60:.0f} min |",
        "",
        "Targets: ≤ 5 s and ≤ 1.5 GB peak RSS. Not counted in the time: starting the interpreter "
        "and importing scoutgcs, rasterio, pyproj, scipy.ndimage and shapely, "
        f"{statistics.median(r['import_s'] for r in runs):.1f} s (a CLI run pays it once).",
    ]


def write_results(table: str) -> None:
    from sections import write_section  # bench/ is on sys.path when a bench runs as a script

    write_section("check", "Preflight check", table)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="4 km x 4 km, a 20 km flight")
    parser.add_argument("--no-write", action="store_true", help="print only")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        size, flight = (4000, 20_000.0) if args.quick else (10_000, 50_000.0)
        table = "\n".join(rows(Path(tmp), size, flight))
    print(table)
    if not args.no_write:
        write_results(table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
