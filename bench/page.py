"""The map page's size and opening time in headless Chromium, for the demo and a regional survey.

Two pages, built by ``scoutgcs view`` itself:
- the demo mission (the example city-block plan over the built-in city), target <= 2 MB;
- a 50 km, 1,000-item survey over a 100 M-cell DSM (10,000 x 10,000 one-metre cells, written
  here as a tiled, compressed GeoTIFF with a DTM beside it), target <= 20 MB and open <= 2 s.
"Open" is from navigation to the page's script having drawn everything (``scoutgcs.ready``), in
a browser that has opened one page before (a field laptop's browser is running). The table goes
into bench/RESULTS.md between the map-page markers.

    python -m bench.page [--no-write] [--keep DIR]
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
BIG_SIDE_PX = 10_000
BIG_LANES = 10
BIG_LANE_M = 5_000.0
BIG_ITEMS = 1_000
BIG_SORTIES = 2
OPEN_TRIALS = 3


def write_big_rasters(folder: Path) -> tuple[Path, Path]:
    """The terrain bench's 100 M-cell DSM, with its DTM beside it."""
    from bench.terrain import big_raster

    dsm, dtm = folder / "big-dsm.tif", folder / "big-dtm.tif"
    big_raster(dsm, BIG_SIDE_PX, dtm)
    return dsm, dtm


def write_big_survey(folder: Path) -> list[Path]:
    """A 50 km lawnmower over the raster: 10 lanes of 5 km and 1,000 waypoints in two sorties of
    500 (a mission stays within ArduPilot's item limit), as QGC .plan files."""
    from bench.terrain import SOUTH_M, UTM32N, WEST_M
    from scoutgcs.geodata.georef import crs2lonlat
    from scoutgcs.mission.formats import write_mission
    from scoutgcs.mission.items import Autopilot, MavCmd, MavFrame, Mission, MissionItem

    per_lane = BIG_ITEMS // BIG_LANES
    paths = []
    for sortie in range(BIG_SORTIES):
        xs, ys = [], []
        for lane in range(
            sortie * BIG_LANES // BIG_SORTIES, (sortie + 1) * BIG_LANES // BIG_SORTIES
        ):
            y = SOUTH_M + 2_000 + lane * 500.0
            run = np.linspace(WEST_M + 2_000, WEST_M + 2_000 + BIG_LANE_M, per_lane)
            xs.extend(run if lane % 2 == 0 else run[::-1])
            ys.extend([y] * per_lane)
        lon, lat = crs2lonlat(UTM32N, np.array(xs), np.array(ys))
        rel = MavFrame.GLOBAL_RELATIVE_ALT_INT
        home_lat, home_lon = float(lat[0]), float(lon[0])
        items = [
            MissionItem(0, MavFrame.GLOBAL, MavCmd.NAV_WAYPOINT, current=1,
                        x=round(home_lat * 1e7), y=round(home_lon * 1e7), z=430.0),
            MissionItem(1, rel, MavCmd.NAV_TAKEOFF, z=60.0),
        ]  # fmt: skip
        for la, lo in zip(lat, lon, strict=True):
            items.append(MissionItem(len(items), rel, MavCmd.NAV_WAYPOINT, x=round(la * 1e7),
                                     y=round(lo * 1e7), z=60.0))  # fmt: skip
        items.append(MissionItem(len(items), rel, MavCmd.NAV_RETURN_TO_LAUNCH))
        mission = Mission(items=tuple(items), autopilot=Autopilot.ARDUPILOT,
                          home_lat_deg=home_lat, home_lon_deg=home_lon,
                          home_alt_amsl_m=430.0)  # fmt: skip
        path = folder / f"big-survey-{sortie + 1}.plan"
        write_mission(path, mission)
        paths.append(path)
    return paths


def build_page(args: list[str]) -> tuple[dict[str, object], float]:
    import contextlib
    import io

    from scoutgcs.cli import main

    out = io.StringIO()
    started = time.perf_counter()
    with contextlib.redirect_stdout(out):
        code = main(["view", *args, "--json"])
    elapsed = time.perf_counter() - started
    if code != 0:
        raise SystemExit(f"view failed ({code}) for {args}")
    return json.loads(out.getvalue()), elapsed


def open_times_s(pages: list[Path]) -> dict[Path, list[float]]:
    from playwright.sync_api import sync_playwright

    from tests.browser import CHROMIUM_ARGS, chromium_path

    path = chromium_path()
    if path is None:
        raise SystemExit("bench.page needs Chromium: apt-get install chromium")
    times: dict[Path, list[float]] = {p: [] for p in pages}
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=path, args=CHROMIUM_ARGS)
        warm = browser.new_page()
        warm.goto(pages[0].resolve().as_uri())  # the browser has opened a page before
        warm.close()
        for page_path in pages:
            for _ in range(OPEN_TRIALS):
                page = browser.new_page(viewport={"width": 1200, "height": 800})
                errors: list[str] = []
                page.on("pageerror", lambda e, errors=errors: errors.append(str(e)))
                started = time.perf_counter()
                page.goto(page_path.resolve().as_uri())
                page.wait_for_function("window.scoutgcsPage && window.scoutgcsPage.ready")
                times[page_path].append(time.perf_counter() - started)
                if errors:
                    raise SystemExit(f"{page_path}: page errors {errors}")
                page.close()
        browser.close()
    return times


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--no-write", action="store_true")
    parser.add_argument("--keep", type=Path, help="keep the generated rasters and pages here")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        folder = args.keep or Path(tmp)
        folder.mkdir(parents=True, exist_ok=True)
        started = time.perf_counter()
        dsm, dtm = write_big_rasters(folder)
        surveys = write_big_survey(folder)
        made_s = time.perf_counter() - started
        demo_page, big_page = folder / "demo.html", folder / "big.html"
        demo, demo_build_s = build_page(
            [str(ROOT / "missions" / "city-block.plan"), "--map", "builtin:city-block",
             "--origin", "47.3977,8.5456,488", "-o", str(demo_page)]
        )  # fmt: skip
        big, big_build_s = build_page(
            [*map(str, surveys), "--map", str(dsm), "--ground", str(dtm), "--min-agl", "40",
             "-o", str(big_page)]
        )  # fmt: skip
        times = open_times_s([demo_page, big_page])
    rows = [
        "| page | size | target | build | open in Chromium, median / worst of 3 | target |",
        "|---|---|---|---|---|---|",
    ]
    for name, summary, build_s, page_path, size_target, open_target in (
        ("demo mission over the built-in city", demo, demo_build_s, demo_page, 2.0, None),
        ("50 km, 1,000 items in 2 sorties over a 100 M-cell DSM + DTM", big, big_build_s,
         big_page, 20.0, 2.0),
    ):  # fmt: skip
        mb = int(summary["bytes"]) / 1e6  # type: ignore[call-overload]
        t = times[page_path]
        size_verdict = "met" if mb <= size_target else "MISSED"
        if open_target is None:
            open_verdict = "-"
        else:
            open_verdict = f"<= {open_target:g} s ({'met' if max(t) <= open_target else 'MISSED'})"
        rows.append(
            f"| {name} | {mb:.2f} MB | <= {size_target:g} MB ({size_verdict}) | {build_s:.1f} s "
            f"| {statistics.median(t):.2f} / {max(t):.2f} s | {open_verdict} |"
        )
        print(rows[-1], flush=True)
    table = (
        f"Pages written by `scoutgcs view`, opened in headless Debian Chromium through Playwright "
        f"(to the page's own ready flag, the browser warm). The big DSM and DTM are "
        f"{BIG_SIDE_PX:,} x {BIG_SIDE_PX:,} one-metre cells each ({BIG_SIDE_PX**2 / 1e6:.0f} M), "
        f"made here in {made_s:.0f} s; the page reads only the window around the flight, "
        f"decimated to 1,024 px, and the profile keeps at most 1,500 samples.\n\n" + "\n".join(rows)
    )
    if not args.no_write:
        from bench.sections import write_section

        write_section("map-page", "Map page", table)
    return 0 if math.isfinite(big_build_s) else 1


if __name__ == "__main__":
    raise SystemExit(main())
