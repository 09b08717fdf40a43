"""Campaign bench: a synthetic region over a tiled 1 m DSM/DTM, many vehicles, 1 and 2 workers.

The full size is 100 km² (10 km x 10 km at 1 m: 100 M cells in 16 tiles), 20 vehicles and 3
launch sites: ``python bench/campaign.py``. ``--km 3`` runs a 9 km² region the same way. Each
run is a fresh ``scoutgcs campaign`` process on a local Dask cluster (no cache); the figures come
from its summary (the collisions are those the check found in the written missions; the serial
phases of the client process) and from the per-block records it caches (plan time, CPU time,
peak RSS of each worker process, transit length, window cells).
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).parent))

from terrain import SOUTH_M, UTM32N, WEST_M, big_tiles

FULL_KM = 10.0
"""The target size: 10 km x 10 km at 1 m, 100 M cells."""
EDGE_M = 60.0
"""The region stays this far inside the raster."""


def _lat_lon(x_m: float, y_m: float) -> tuple[float, float]:
    from pyproj import Transformer

    lon, lat = Transformer.from_crs(UTM32N, "EPSG:4326", always_xy=True).transform(
        WEST_M + x_m, SOUTH_M + y_m
    )
    return lat, lon


def _region(path: Path, size_m: float) -> None:
    ring = [(EDGE_M, EDGE_M), (size_m - EDGE_M, EDGE_M), (size_m - EDGE_M, size_m - EDGE_M),
            (EDGE_M, size_m - EDGE_M), (EDGE_M, EDGE_M)]  # fmt: skip
    coords = [[lon, lat] for lat, lon in (_lat_lon(x, y) for x, y in ring)]
    doc = {"type": "Polygon", "coordinates": [coords]}
    path.write_text(json.dumps(doc), encoding="utf-8")


def _street(x_m: float, y_m: float, size_m: float) -> tuple[float, float]:
    """The point of the street grid near (x, y): the terrain's buildings fill the first 25 m of
    every 100 m in columns and in rows from the north, and a take-off spot must be free ground."""
    col = math.floor(x_m / 100.0) * 100.0 + 62.5
    row = math.floor((size_m - y_m) / 100.0) * 100.0 + 62.5
    return col, size_m - row


def run_once(folder: Path, size_m: float, workers: int, args: argparse.Namespace) -> dict[str, Any]:
    """One fresh campaign run; its summary with per-block figures added."""
    sites = [(0.25, 0.3), (0.75, 0.3), (0.5, 0.75)]
    launches = []
    for fx, fy in sites:
        lat, lon = _lat_lon(*_street(fx * size_m, fy * size_m, size_m))
        launches += ["--launch", f"{lat:.7f},{lon:.7f}"]
    out = folder / f"out-{workers}"
    cmd = [
        sys.executable, "-m", "scoutgcs", "campaign", "--area", str(folder / "region.geojson"),
        "--map", str(folder / "dsm"), "--ground", str(folder / "dtm"), *launches,
        "--vehicles", str(args.vehicles), "--max-flight-time", str(args.max_flight_time),
        "--speed", str(args.speed), "--workers", str(workers), "--no-page", "-o", str(out),
        "--json",
    ]  # fmt: skip
    import os

    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    wall = time.perf_counter() - t0
    load = os.getloadavg()[1]  # the machine's load over the last 5 minutes, for the reader
    if not proc.stdout.strip():
        raise SystemExit(f"campaign failed: {proc.stderr.strip().splitlines()[-1:]}")
    summary: dict[str, Any] = json.loads(proc.stdout)
    records = [json.loads(p.read_text()) for p in (out / ".campaign-cache").glob("*.json")]
    summary["process_wall_s"] = wall
    summary["block_plan_s"] = [r["plan_time_s"] for r in records]
    summary["block_cpu_s"] = [r["cpu_s"] for r in records]
    summary["peak_rss_mb"] = max((r["peak_rss_mb"] for r in records), default=0.0)
    by_worker: dict[str, float] = {}
    for r in records:
        by_worker[r["worker"]] = max(by_worker.get(r["worker"], 0.0), r["peak_rss_mb"])
    summary["peak_rss_by_worker_mb"] = sorted(by_worker.values())
    summary["transit_m"] = [r.get("transit_m", 0.0) for r in records]
    summary["window_cells"] = [r.get("window_cells", 0) for r in records]
    summary["exit_code"] = proc.returncode
    summary["load_avg"] = load
    return summary


def bench(km: float, args: argparse.Namespace, workers: list[int]) -> dict[str, Any]:
    """One synthetic raster of ``km`` side, and a fresh campaign on each worker count."""
    size_px = round(km * 1000)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        write_s = big_tiles(folder / "dsm", folder / "dtm", size_px, args.tiles)
        _region(folder / "region.geojson", float(size_px))
        runs = {w: run_once(folder, float(size_px), w, args) for w in workers}
    return {"km": km, "write_s": write_s, "runs": runs}


def _row(b: dict[str, Any], w: int) -> str:
    s = b["runs"][w]
    n = max(len(s["block_plan_s"]), 1)
    per_block, per_block_cpu = sum(s["block_plan_s"]) / n, sum(s["block_cpu_s"]) / n
    area_km2 = (b["km"] * 1000 - 2 * EDGE_M) ** 2 / 1e6
    return (
        f"| {area_km2:.2f} km² | {w} | {s['blocks']} ({s['blocks_ok']} ok) | {s['sorties']} | "
        f"{100 * (s['coverage'] or 0):.2f} % | {s['collisions']} | {s['airspace_conflicts']} | "
        f"{s['max_sortie_time_s']:.0f} s / {s['max_flight_time_s']:.0f} s | "
        f"{s['process_wall_s']:.1f} s | "
        f"{' / '.join(f'{m:.0f}' for m in s['peak_rss_by_worker_mb'])} MB | {per_block:.2f} s "
        f"({per_block_cpu:.2f} s CPU) | {sum(s['block_cpu_s']) / area_km2:.1f} s | "
        f"{s['load_avg']:.1f} |"
    )


def _area_km2(b: dict[str, Any]) -> float:
    return float((b["km"] * 1000 - 2 * EDGE_M) ** 2 / 1e6)


def _phases(b: dict[str, Any], w: int) -> str:
    s = b["runs"][w]
    phases = ", ".join(f"{k.removesuffix('_s')} {v:.1f}" for k, v in s["phases_s"].items())
    transit = s["transit_m"] or [0.0]
    cells = s["window_cells"] or [0]
    errors = s["check"]["errors"] or "none"
    return (
        f"- {b['km']:g} km side, {w} worker(s): {phases}; transit {min(transit):.0f}.."
        f"{max(transit):.0f} m; largest window {max(cells) / 1e6:.2f} M cells; check errors "
        f"{errors}, warnings {s['check']['warnings'] or 'none'}"
    )


def table(results: list[dict[str, Any]], args: argparse.Namespace) -> str:
    rows = [
        f"Synthetic rolling terrain with a 100 m grid of 12 m buildings, 1 m DSM+DTM in "
        f"{args.tiles}x{args.tiles} tiles per side, {args.vehicles} vehicles, 3 launch sites, "
        f"--max-flight-time {args.max_flight_time:g} s, --speed {args.speed:g} m/s; each run a "
        "fresh process on a local Dask cluster, no cache. The machine (2 cores) is shared: "
        "'machine load' is its 5-minute load average after the run; times under a higher load "
        "are longer for reasons of their own.",
        "",
        "| region | workers | blocks | sorties | coverage | collisions (check) | airspace "
        "conflicts | longest sortie / limit | wall | peak RSS per worker | per block (wall, CPU) "
        "| CPU s per km² | machine load |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for b in results:
        for w in sorted(b["runs"]):
            rows.append(_row(b, w))
    rows += ["", "Serial phases of the client process (s), transits and windows:", ""]
    for b in results:
        for w in sorted(b["runs"]):
            rows.append(_phases(b, w))
    big = results[-1]
    runs = big["runs"]
    area_km2 = _area_km2(big)
    cpu_per_km2 = sum(runs[min(runs)]["block_cpu_s"]) / area_km2
    efficiency = 1.0
    paired = [b for b in reversed(results) if 1 in b["runs"] and 2 in b["runs"]]
    if paired:
        p = paired[0]
        ratio = p["runs"][2]["process_wall_s"] / p["runs"][1]["process_wall_s"]
        rows += [
            "",
            f"2 workers / 1 worker wall time, at {_area_km2(p):.1f} km²: {ratio:.2f} "
            "(target ≤ 0.6).",
        ]
        efficiency = min(1.0, 1.0 / (2 * ratio))
    if len(results) > 1:
        small = results[0]
        s_cost = sum(small["runs"][min(small["runs"])]["block_cpu_s"]) / _area_km2(small)
        rows.append(
            f"CPU per km² at {area_km2:.1f} km² / at {_area_km2(small):.1f} km²: "
            f"{cpu_per_km2 / s_cost:.2f} (target ≤ 1.2)."
        )
    serial_s = sum(v for k, v in runs[max(runs)]["phases_s"].items() if k != "blocks_s")
    est_blocks_h = 1000 * cpu_per_km2 / (64 * efficiency) / 3600
    est_serial_h = serial_s * 1000 / area_km2 / 3600
    rows.append(
        f"Estimate, not measured: a 1,000 km² campaign on 64 workers ≈ "
        f"{est_blocks_h + est_serial_h:.2f} h of wall time, from the model wall = area x CPU-s "
        f"per km² ({cpu_per_km2:.1f} s, measured at {area_km2:.1f} km²) / (64 workers x "
        f"{efficiency:.2f}, the 2-worker efficiency measured here) + the client's serial phases "
        f"({serial_s:.0f} s at {area_km2:.1f} km², taken to grow with the area: "
        f"{est_serial_h:.2f} h). It assumes one core per worker and that the per-km² cost stays "
        "as measured (a block's window is its own, whatever its transit; only the transit's "
        "line reads grow with the distance to the site, and with 3 launch sites over 1,000 km² "
        "most blocks would lie beyond a 30 min sortie's reach: such a region needs more sites)."
    )
    if big["km"] < FULL_KM:
        rows.append(
            f"This run is smaller than the target of {FULL_KM * FULL_KM:g} km² over a 100 M-cell "
            f"raster; the full size is `python bench/campaign.py` (default --km {FULL_KM:g})."
        )
    return "\n".join(rows)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--km", type=float, default=FULL_KM, help="region side (default 10 km)")
    parser.add_argument("--ref-km", type=float, default=3.0, help="reference side (9 km²)")
    parser.add_argument("--tiles", type=int, default=4, help="tiles per side (default 4: 16)")
    parser.add_argument("--vehicles", type=int, default=20)
    # 30 min sorties at 15 m/s: the farthest corner of the 10 km square is 5.6 km from its
    # nearest launch site, and the way there and back must leave room for a block.
    parser.add_argument("--max-flight-time", type=float, default=1800.0)
    parser.add_argument("--speed", type=float, default=15.0)
    parser.add_argument("--workers", default="1,2", help="worker counts to run (default 1,2)")
    parser.add_argument(
        "--ref-workers", default="1", help="worker counts for the reference region (default 1)"
    )
    parser.add_argument("--json", metavar="FILE", help="also keep every run's figures here")
    parser.add_argument("--no-write", action="store_true", help="print only")
    args = parser.parse_args(argv)
    workers = [int(w) for w in args.workers.split(",")]
    ref_workers = [int(w) for w in args.ref_workers.split(",")]
    results = [bench(args.ref_km, args, ref_workers)] if 0 < args.ref_km < args.km else []
    results.append(bench(args.km, args, workers))
    text = table(results, args)
    print(text)
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=1, default=str), encoding="utf-8")
    if not args.no_write:
        from sections import write_section

        write_section("campaign", "Campaign", text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
