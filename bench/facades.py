"""Building inspections and corridor scans against QGroundControl's rules (python bench/facades.py).

Each of ours is judged from the written ``.plan`` alone: pictures read back with json
(tests/plan_photos.py), collisions counted by ``scoutgcs check`` on the file. The scenes are the
ones the inspect and corridor tests fly (tests/scenes.py).

Inspect: a 30 x 20 x 25 m box, a 20 m block 12 m east of it, a 6 m shed 12 m north; standoff
15 m. Facade covered = share of each side seen by enough pictures for the front overlap (in the
field of view, at most 45 deg off square, within twice the standoff, line of sight clear: 3
pictures for the front overlap 0.7; 6 = 3 x 2 for both overlaps, the side overlap 0.6 asking for
two orbits);
standoff = share of camera-on path within 1 m of 15 m where no neighbour is within 2 m. QGC's
Structure Scan rule, re-implemented: the footprint offset by the scan distance (mitred corners),
ceil((roof - bottom) / layer) orbits at the same layer spacing, the first half a layer above the
bottom, the camera turned 90 deg off the track (ROI_WPNEXT_OFFSET), no map; legs that pass within
the radius horizontally and the clearance vertically of an obstacle are counted.

Corridor: 2 km x 40 m over the 2 km city, straight along a street and with a right-angle turn.
Coverage = flyable corridor cells inside some nadir picture. Bound = 1.15 x flyable area / lane
spacing + transit. QGC's Corridor Scan rule: ceil(width / spacing) offset lines end to end at the
scouting height, no map; legs crossing the inflated footprint are counted. Roads: an OSM
extract written here, the corridor's centre line against networkx's shortest path on the graph
read back from the same file.

Results go into bench/RESULTS.md between the facades markers; other sections are kept.
"""

from __future__ import annotations

import contextlib
import io
import itertools
import json
import math
import re
import sys
import tempfile
from pathlib import Path

import numpy as np
from shapely.geometry import LineString, Point, box

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


from scoutgcs.cli import main
from scoutgcs.config import PlannerSettings, VehicleLimits
from scoutgcs.maps import load_map
from scoutgcs.planning.geometry import segments_free
from scoutgcs.planning.problem import blocked_footprint
from tests.plan_photos import box_facade_coverage, nadir_coverage, read_plan_photos
from tests.scenes import (
    BOX,
    ORIGIN,
    ORIGIN_TEXT,
    ROOF_M,
    SHORTCUT_ROADS,
    STANDOFF_M,
    box_among_neighbours,
    corridor_argv,
    inspect_box_argv,
    road_graph,
    roads_argv,
    shortest_road,
    write_osm,
)

BOTTOM_M = 6.0
HFOV_DEG, VFOV_DEG, FRONT, SIDE = 70.0, 55.0, 0.7, 0.6
CITY = "builtin:city-block?size=2000"
RESULTS = Path(__file__).with_name("RESULTS.md")
START, END = "<!-- bench:facades:start -->", "<!-- bench:facades:end -->"


def _run(*argv: str) -> tuple[int, dict[str, object]]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(list(argv))
    text = out.getvalue()
    return code, (json.loads(text) if text.strip().startswith("{") else {})


def _check_errors(files: list[str], map_source: str) -> int:
    _, report = _run("check", *files, "--map", map_source, "--origin", ORIGIN_TEXT, "--json")
    files_ = report.get("files", [])
    assert isinstance(files_, list)
    count = sum(
        1 for f in files_ for x in f.get("findings", []) if x.get("severity") == "error"
    ) + sum(1 for x in report.get("fleet", []) if x.get("severity") == "error")  # type: ignore[union-attr]
    return count


def _leg_hits(h: np.ndarray, a: np.ndarray, b: np.ndarray, z: float, v: VehicleLimits) -> bool:
    """Whether a level leg at height z passes within the radius of a column reaching z - clear."""
    n = max(2, int(np.linalg.norm(b - a) / 0.25))
    pts = a + np.linspace(0, 1, n)[:, None] * (b - a)
    reach = math.ceil(v.radius_m) + 1
    for p in pts:
        i, j = int(p[0]), int(p[1])
        win = h[max(0, i - reach) : i + reach + 1, max(0, j - reach) : j + reach + 1]
        ii, jj = np.nonzero(win > z - v.vertical_clearance_m)
        if not len(ii):
            continue
        cx = ii + max(0, i - reach) + 0.5
        cy = jj + max(0, j - reach) + 0.5
        d = np.hypot(np.maximum(np.abs(cx - p[0]) - 0.5, 0), np.maximum(np.abs(cy - p[1]) - 0.5, 0))
        if np.any(d < v.radius_m):
            return True
    return False


def qgc_structure_scan(h: np.ndarray, v: VehicleLimits) -> tuple[int, int, int, float]:
    """QGC's rule on the box: (orbits, legs, legs that hit, length m)."""
    ring = np.asarray(
        box(*BOX).buffer(STANDOFF_M, join_style="mitre").exterior.coords, dtype=np.float64
    )
    layer_m = 2 * STANDOFF_M * math.tan(math.radians(VFOV_DEG) / 2) * (1 - SIDE)
    # QGC: ceil(structure height above the bottom / layer height) layers, the first half a
    # layer above the bottom.
    count = max(1, math.ceil((ROOF_M - BOTTOM_M) / layer_m))
    heights = BOTTOM_M + layer_m / 2 + layer_m * np.arange(count)
    legs = hits = 0
    length = 0.0
    for z in heights:
        for a, b in itertools.pairwise(ring):
            legs += 1
            hits += _leg_hits(h, a, b, float(z), v)
            length += float(np.linalg.norm(b - a))
    return len(heights), legs, hits, length


def inspect_rows() -> list[str]:
    rows = [
        "| scene | method | orbits | length km | facade covered % (S, E, N, W) "
        "| in >= 6 pictures % (S, E, N, W) | standoff held % | collisions |",
        "|---|---|---|---|---|---|---|---|",
    ]
    v = VehicleLimits()
    with tempfile.TemporaryDirectory() as tmp:
        scene, h = box_among_neighbours(Path(tmp))
        plan = Path(tmp) / "box.plan"
        code, summary = _run(*inspect_box_argv(scene, plan))
        assert code == 0, summary
        photos = read_plan_photos(plan, ORIGIN)
        need = math.floor(1 / (1 - FRONT) + 1e-9)
        cov = box_facade_coverage(
            photos,
            BOX,
            ROOF_M,
            h,
            1.0,
            hfov_deg=HFOV_DEG,
            vfov_deg=VFOV_DEG,
            need=need,
            max_range_m=2 * STANDOFF_M,
        )
        both = box_facade_coverage(
            photos,
            BOX,
            ROOF_M,
            h,
            1.0,
            hfov_deg=HFOV_DEG,
            vfov_deg=VFOV_DEG,
            need=need * math.floor(1 / (1 - SIDE) + 1e-9),
            max_range_m=2 * STANDOFF_M,
        )
        both_sides = ", ".join(f"{100 * both[k]:.0f}" for k in ("south", "east", "north", "west"))
        held = _standoff_held(photos.camera_on_m, h)
        errors = _check_errors([str(plan)], str(scene))
        sides = ", ".join(f"{100 * cov[k]:.0f}" for k in ("south", "east", "north", "west"))
        flights = summary["flights"]
        assert isinstance(flights, list)
        length = sum(f["length_m"] for f in flights) / 1000
        orbits = len(summary["orbit_heights_m"])  # type: ignore[arg-type]
        rows.append(
            f"| box among neighbours | scoutgcs | {orbits} | {length:.2f} | {sides} "
            f"| {both_sides} | {100 * held:.1f} | {errors} (scoutgcs check) |"
        )
        orbits, legs, hits, qlen = qgc_structure_scan(h, v)
        rows.append(
            f"| box among neighbours | QGC Structure Scan rule | {orbits} | {qlen / 1000:.2f} "
            f"| – | – | 100 (no map) | {hits} of {legs} legs |"
        )
    return rows


def _standoff_held(points: np.ndarray, h: np.ndarray) -> float:
    """Share of camera-on samples within 1 m of the standoff, where no neighbour is near."""
    building = box(*BOX)
    ii, jj = np.nonzero(h > 0)
    cells = np.column_stack([ii + 0.5, jj + 0.5])
    others = np.array([c for c in cells if not building.contains(Point(c))])
    good = total = 0
    for p in points:
        tall = others[h[others[:, 0].astype(int), others[:, 1].astype(int)] > p[2] - 5.0]
        near = np.min(np.max(np.abs(tall - p[:2]) - 0.5, axis=1)) if len(tall) else np.inf
        if near > 2.0:
            total += 1
            good += abs(building.distance(Point(p[:2])) - STANDOFF_M) <= 1.0
    return good / max(total, 1)


def qgc_corridor(centre: list[tuple[float, float]], width_m: float, spacing_m: float) -> np.ndarray:
    """QGC's Corridor Scan rule: offset lines end to end, back and forth, no map."""
    n = max(1, math.ceil(width_m / spacing_m))
    line = LineString(centre)
    path: list[np.ndarray] = []
    for k in range(n):
        off = (k - (n - 1) / 2) * spacing_m
        row = line if off == 0 else line.offset_curve(off, join_style="mitre")
        pts = np.asarray(row.coords)
        path.extend(pts[::-1] if k % 2 else pts)
    return np.asarray(path)


def corridor_rows() -> list[str]:
    rows = [
        "| corridor | method | rows | length km | bound km | coverage % | collisions |",
        "|---|---|---|---|---|---|---|",
    ]
    m = load_map(CITY)
    h = np.asarray(m.heightmap_m)
    v, planner = VehicleLimits(), PlannerSettings()
    _, blocked = blocked_footprint(m, v, planner)
    cases = {
        "2 km straight": [(5.0, 105.0), (1995.0, 105.0)],
        "2 km with a turn": [(5.0, 105.0), (1005.0, 105.0), (1005.0, 1105.0)],
    }
    with tempfile.TemporaryDirectory() as tmp:
        for name, centre in cases.items():
            plan = Path(tmp) / "c.plan"
            code, summary = _run(*corridor_argv(CITY, centre, 40.0, plan))
            assert code == 0, summary
            photos = read_plan_photos(plan, ORIGIN)
            cov = nadir_coverage(
                photos,
                centre,
                40.0,
                h,
                1.0,
                height_m=planner.scout_height_m,
                clearance_m=v.vertical_clearance_m,
                hfov_deg=HFOV_DEG,
                vfov_deg=VFOV_DEG,
            )
            flights = summary["flights"]
            assert isinstance(flights, list)
            length = sum(f["length_m"] for f in flights)
            lanes = float(summary["lane_length_m"])  # type: ignore[arg-type]
            spacing = float(summary["lane_spacing_m"])  # type: ignore[arg-type]
            flyable = float(summary["coverage"]["flyable_m2"])  # type: ignore[index]
            bound = 1.15 * flyable / spacing + (length - lanes)
            errors = _check_errors([str(plan)], CITY)
            rows.append(
                f"| {name} | scoutgcs | {summary['row_count']} | {length / 1000:.2f} "
                f"| {bound / 1000:.2f} | {100 * cov:.2f} | {errors} (scoutgcs check) |"
            )
            path = qgc_corridor(centre, 40.0, spacing)
            a, b = path[:-1], path[1:]
            hits = int(np.sum(~segments_free(blocked, m.grid, a, b)))
            qlen = float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())
            rows.append(
                f"| {name} | QGC Corridor Scan rule | {max(1, math.ceil(40.0 / spacing))} "
                f"| {qlen / 1000:.2f} | – | – | {hits} of {len(a)} legs |"
            )
    return rows


def roads_rows() -> list[str]:
    """The corridor's centre line on a road grid with a shortcut, against networkx."""

    rows = [
        "| road network | route m (ours) | shortest m (networkx) | legs on roads |",
        "|---|---|---|---|",
    ]
    with tempfile.TemporaryDirectory() as tmp:
        osm = Path(tmp) / "roads.osm"
        write_osm(osm, SHORTCUT_ROADS)
        code, summary = _run(*roads_argv(osm))
        assert code == 0, summary
        g = road_graph(osm)
        *_, want = shortest_road(g)
        centre = np.asarray(summary["centre_m"], dtype=float)
        got = float(np.linalg.norm(np.diff(centre, axis=0), axis=1).sum())
        on_roads = sum(
            any(
                min(math.dist(a, u) + math.dist(b, v), math.dist(a, v) + math.dist(b, u)) < 0.02
                for u, v in g.edges
            )
            for a, b in itertools.pairwise(centre)
        )
        rows.append(
            f"| 5 x 5 street grid, 3 streets cut, one diagonal | {got:.2f} | {want:.2f} "
            f"| {on_roads} of {len(centre) - 1} |"
        )
    return rows


def write_results(table: str) -> None:
    text = RESULTS.read_text(encoding="utf-8")
    block = f"{START}\n{table}\n{END}"
    if START in text:
        text = re.sub(re.escape(START) + ".*?" + re.escape(END), lambda _: block, text, flags=re.S)
    else:
        text = text.rstrip() + "\n\n## Building inspection and corridor scans\n\n" + block + "\n"
    RESULTS.write_text(text, encoding="utf-8")


def main_bench() -> int:
    rows = ["**inspect**", "", *inspect_rows(), "", "**corridor**", "", *corridor_rows(), ""]
    rows += ["**roads**", "", *roads_rows(), ""]
    notes = __doc__.split("\n\n", 1)[1].split("Results go")[0].strip()
    rows.append("\n\n".join(p.replace("\n", " ") for p in notes.split("\n\n")))
    table = "\n".join(rows)
    write_results(table)
    print(table)
    return 0


if __name__ == "__main__":
    raise SystemExit(main_bench())
