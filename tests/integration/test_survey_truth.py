"""What a written survey photographs, judged by the independent checker (tests/survey_checker.py)
against what `scoutgcs survey` reports: on a flat map, over overflown roofs, around a courtyard
enclosed by towers, and over an area file with a hole and two polygons.

The product counts map cells (1 m here) whose centre a picture sees; the checker measures exact
polygon areas. They agree within COVERAGE_TOL of the area (cell edges along the footprint
boundaries), photo counts agree exactly, and overlaps within OVERLAP_TOL.
"""

from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path

import numpy as np
import pytest
from shapely.geometry import Point, box

from scoutgcs.cli import main
from tests import survey_checker as checker

ORIGIN = (47.3977, 8.5456, 488.0)
ORIGIN_TEXT = ",".join(str(v) for v in ORIGIN)
AREA = box(10, 10, 190, 190)
AREA_TEXT = "10,10;190,10;190,190;10,190"
HFOV_DEG, VFOV_DEG = 70.0, 55.0  # the default camera
OVERFLOWN_BELOW_M = 30.0  # scouting height 35 m less the 5 m vertical clearance
COVERAGE_TOL = 0.01
OVERLAP_TOL = 0.02
COURTYARD = box(90, 90, 130, 130)


def _write_map(path: Path, heights_m: np.ndarray) -> Path:
    np.savez(path, heightmap_m=heights_m, resolution_m=1.0)
    return path


def _flat(tmp_path: Path) -> tuple[Path, np.ndarray]:
    hm = np.zeros((200, 200))
    return _write_map(tmp_path / "flat.npz", hm), hm


def _roofs(tmp_path: Path) -> tuple[Path, np.ndarray]:
    hm = np.zeros((200, 200))
    hm[60:100, 60:140] = 20.0
    hm[120:160, 40:90] = 25.0
    return _write_map(tmp_path / "roofs.npz", hm), hm


def _courtyard(tmp_path: Path) -> tuple[Path, np.ndarray]:
    hm = np.zeros((200, 200))
    hm[80:140, 80:140] = 80.0  # a ring of towers 10 m thick ...
    hm[90:130, 90:130] = 0.0  # ... round a 40 m courtyard
    return _write_map(tmp_path / "court.npz", hm), hm


def _survey(tmp_path: Path, map_path: Path, *extra: str, area: str = AREA_TEXT) -> dict:  # type: ignore[type-arg]
    out = io.StringIO()
    plan = tmp_path / f"{map_path.stem}.plan"
    argv = ["survey", "--map", str(map_path), "--area", area, "--start", "5,5"]
    with contextlib.redirect_stdout(out):
        code = main([*argv, "--origin", ORIGIN_TEXT, "-o", str(plan), "--json", *extra])
    assert code == 0
    summary = json.loads(out.getvalue())
    summary["plan"] = plan
    return summary


def _checked(summary: dict, hm: np.ndarray) -> tuple[list[checker.Shot], list[checker.Surface]]:  # type: ignore[type-arg]
    shots = checker.shots_from_plan(summary["plan"], ORIGIN)
    surfaces = checker.surfaces_from_heights(hm, 1.0, overflown_below_m=OVERFLOWN_BELOW_M)
    return shots, surfaces


def test_flat_map_coverage_and_overlap_match_the_checker(tmp_path: Path) -> None:
    map_path, hm = _flat(tmp_path)
    summary = _survey(tmp_path, map_path)
    shots, surfaces = _checked(summary, hm)
    cov = summary["coverage"]
    assert len(shots) == cov["photos"]
    seen_m2 = checker.covered(shots, surfaces, HFOV_DEG, VFOV_DEG).intersection(AREA).area
    assert cov["covered_m2"] == pytest.approx(seen_m2, abs=COVERAGE_TOL * AREA.area)
    assert seen_m2 == pytest.approx(AREA.area, rel=1e-3)
    measured = checker.overlap_on(shots, surfaces[0], HFOV_DEG, VFOV_DEG, surfaces)
    assert measured is not None
    ground = cov["overlap"]["ground"]
    assert ground["side"] == pytest.approx(measured.side, abs=OVERLAP_TOL) == 0.6
    assert ground["front"] == pytest.approx(measured.front, abs=OVERLAP_TOL) == 0.7
    assert cov["overlap"]["roofs"] is None


def test_hover_pictures_match_the_checker(tmp_path: Path) -> None:
    map_path, hm = _roofs(tmp_path)
    summary = _survey(tmp_path, map_path, "--capture", "hover")
    shots, surfaces = _checked(summary, hm)
    cov = summary["coverage"]
    assert len(shots) == cov["photos"]
    seen_m2 = checker.covered(shots, surfaces, HFOV_DEG, VFOV_DEG).intersection(AREA).area
    assert cov["covered_m2"] == pytest.approx(seen_m2, abs=COVERAGE_TOL * AREA.area)


def _pictures_per_lane(shots: list[checker.Shot]) -> dict[int, list[checker.Shot]]:
    lanes: dict[int, list[checker.Shot]] = {}
    for s in shots:
        lanes.setdefault(s.lane, []).append(s)
    return lanes


def test_every_lane_is_photographed_at_its_entry_and_exit(tmp_path: Path) -> None:
    map_path, hm = _flat(tmp_path)
    summary = _survey(tmp_path, map_path, "--lane-angle", "0")
    shots, _ = _checked(summary, hm)
    lanes = _pictures_per_lane(shots)
    assert len(lanes) == summary["lane_count"]
    for pictures in lanes.values():
        xs = sorted(s.x_m for s in pictures)
        # Lanes run the whole area (x 10..190) and both ends are photographed.
        assert xs[0] == pytest.approx(10.0, abs=0.05) and xs[-1] == pytest.approx(190.0, abs=0.05)
        assert max(np.diff(xs)) <= summary["trigger_distance_m"] + 1e-3


def test_roofs_get_less_overlap_than_asked_and_the_report_says_so(tmp_path: Path) -> None:
    map_path, hm = _roofs(tmp_path)
    summary = _survey(tmp_path, map_path)
    shots, surfaces = _checked(summary, hm)
    cov = summary["coverage"]
    seen_m2 = checker.covered(shots, surfaces, HFOV_DEG, VFOV_DEG).intersection(AREA).area
    assert cov["covered_m2"] == pytest.approx(seen_m2, abs=COVERAGE_TOL * AREA.area)
    assert seen_m2 < 0.99 * AREA.area  # gaps on the roofs, which the report must not hide
    assert cov["coverage"] < 0.99
    assert any("roofs" in reason for reason in cov["uncovered_m2"])
    roofs = [checker.overlap_on(shots, s, HFOV_DEG, VFOV_DEG, surfaces) for s in surfaces[1:]]
    worst_side = min(o.side for o in roofs if o is not None)
    worst_front = min(o.front for o in roofs if o is not None)
    reported = cov["overlap"]["roofs"]
    assert reported["highest_top_m"] == 25.0
    assert max(reported["side"], 0.0) == pytest.approx(worst_side, abs=OVERLAP_TOL)
    assert max(reported["front"], 0.0) == pytest.approx(worst_front, abs=OVERLAP_TOL)
    assert reported["side"] < 0.6 and reported["front"] < 0.7


def test_overlap_at_surface_keeps_the_asked_overlap_on_the_highest_roofs(tmp_path: Path) -> None:
    map_path, hm = _roofs(tmp_path)
    summary = _survey(tmp_path, map_path, "--overlap-at", "surface")
    shots, surfaces = _checked(summary, hm)
    cov = summary["coverage"]
    seen_m2 = checker.covered(shots, surfaces, HFOV_DEG, VFOV_DEG).intersection(AREA).area
    assert cov["covered_m2"] == pytest.approx(seen_m2, abs=COVERAGE_TOL * AREA.area)
    assert seen_m2 == pytest.approx(AREA.area, rel=1e-3)
    for surface in surfaces:
        measured = checker.overlap_on(shots, surface, HFOV_DEG, VFOV_DEG, surfaces)
        assert measured is not None
        assert measured.side >= 0.6 - OVERLAP_TOL and measured.front >= 0.7 - OVERLAP_TOL
    assert cov["overlap"]["kept_at"] == "surface"
    assert cov["overlap"]["roofs"]["side"] >= 0.6 - 1e-6
    assert cov["overlap"]["roofs"]["front"] >= 0.7 - 1e-6


def test_a_courtyard_enclosed_by_towers_is_reported_not_covered(tmp_path: Path) -> None:
    map_path, hm = _courtyard(tmp_path)
    summary = _survey(tmp_path, map_path)
    cov = summary["coverage"]
    enclosed = cov["uncovered_m2"]["enclosed by obstacles too tall to overfly"]
    assert enclosed == pytest.approx(COURTYARD.area, rel=0.05)
    shots, surfaces = _checked(summary, hm)
    assert not any(COURTYARD.contains(Point(s.x_m, s.y_m)) for s in shots)
    seen = checker.covered(shots, surfaces, HFOV_DEG, VFOV_DEG).intersection(AREA)
    # Pictures from beside the towers reach into the yard geometrically; the report never counts
    # the yard, so compare what lies outside it.
    outside_m2 = seen.difference(COURTYARD).area
    assert cov["covered_m2"] == pytest.approx(outside_m2, abs=COVERAGE_TOL * AREA.area)
    assert cov["coverage"] >= 0.99


def _ring_lonlat(ring: list[tuple[float, float]]) -> list[list[float]]:
    import pymap3d

    out = []
    for x, y in ring:
        lat, lon, _ = pymap3d.enu2geodetic(x, y, 0.0, *ORIGIN)
        out.append([float(lon), float(lat)])
    return out


def test_an_area_file_with_a_hole_and_two_polygons_is_surveyed_whole(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    map_path, hm = _flat(tmp_path)
    outer = [(10, 10), (120, 10), (120, 190), (10, 190), (10, 10)]
    hole = [(40, 60), (90, 60), (90, 140), (40, 140), (40, 60)]
    second = [(140, 10), (190, 10), (190, 190), (140, 190), (140, 10)]

    def feature(*rings: list[tuple[float, float]]) -> dict[str, object]:
        coords = [_ring_lonlat(r) for r in rings]
        return {"type": "Feature", "geometry": {"type": "Polygon", "coordinates": coords}}

    features = [feature(outer, hole), feature(second)]
    area_file = tmp_path / "area.geojson"
    area_file.write_text(json.dumps({"type": "FeatureCollection", "features": features}))
    capsys.readouterr()
    summary = _survey(tmp_path, map_path, "--lane-angle", "90", area=str(area_file))
    assert "read 2 polygons, 1 hole" in capsys.readouterr().err
    assert summary["area"] == {"polygons": 2, "holes": 1}
    shots, surfaces = _checked(summary, hm)
    hole_inner = box(40, 60, 90, 140).buffer(-1.0)
    assert not any(hole_inner.contains(Point(s.x_m, s.y_m)) for s in shots)
    assert any(s.x_m > 135 for s in shots) and any(s.x_m < 115 for s in shots)
    area = box(10, 10, 120, 190).difference(box(40, 60, 90, 140)).union(box(140, 10, 190, 190))
    cov = summary["coverage"]
    assert cov["area_m2"] == pytest.approx(area.area, rel=1e-3)
    seen_m2 = checker.covered(shots, surfaces, HFOV_DEG, VFOV_DEG).intersection(area).area
    assert cov["covered_m2"] == pytest.approx(seen_m2, abs=COVERAGE_TOL * area.area)
    assert seen_m2 >= 0.99 * area.area


def test_without_the_immediate_trigger_the_checker_sees_the_gap_at_each_lane_start(
    tmp_path: Path,
) -> None:
    map_path, hm = _flat(tmp_path)
    # At 20 % overlaps the trigger distance exceeds half a footprint (a lane's first distance
    # picture does not reach back to where it starts) and neighbouring lanes do not fill in.
    low = ("--front-overlap", "0.2", "--side-overlap", "0.2")
    summary = _survey(tmp_path, map_path, "--lane-angle", "0", *low)
    assert summary["coverage"]["coverage"] >= 0.999
    plan = summary["plan"]
    doc = json.loads(plan.read_text())
    for item in doc["mission"]["items"]:
        if item["command"] == checker.DO_SET_CAM_TRIGG_DIST:
            item["params"][2] = 0  # what the mission used to say
    old = tmp_path / "old.plan"
    old.write_text(json.dumps(doc))
    shots = checker.shots_from_plan(old, ORIGIN)
    surfaces = checker.surfaces_from_heights(hm, 1.0, overflown_below_m=OVERFLOWN_BELOW_M)
    seen_m2 = checker.covered(shots, surfaces, HFOV_DEG, VFOV_DEG).intersection(AREA).area
    # No picture at either end of a lane: a strip at each end goes unseen.
    assert len(shots) < summary["coverage"]["photos"] - summary["lane_count"]
    assert seen_m2 < 0.97 * AREA.area
