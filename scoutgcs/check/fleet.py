"""Fleet checks over several missions flown at once: distinct take-off spots, and no two
vehicles at one place, at one height, at one time.

Every sortie launches at time 0 and is timed from its take-off by the flight-time model
(:mod:`.endurance`). Two vehicles closer than ``CHECK_FLEET_HORIZONTAL_SEPARATION_M``
horizontally and ``CHECK_FLEET_VERTICAL_SEPARATION_M`` vertically within
``CHECK_FLEET_TIME_WINDOW_S`` of each other are a conflict.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from scoutgcs.check.findings import Finding, Severity
from scoutgcs.check.flown import FlownLine
from scoutgcs.config import (
    CHECK_FLEET_HORIZONTAL_SEPARATION_M,
    CHECK_FLEET_MIN_HOME_DISTANCE_M,
    CHECK_FLEET_SAMPLE_SPACING_M,
    CHECK_FLEET_TIME_WINDOW_S,
    CHECK_FLEET_VERTICAL_SEPARATION_M,
)
from scoutgcs.mission.geo import GeoOrigin, geodetic2enu
from scoutgcs.trajectory import FloatArray


@dataclass(frozen=True)
class Sortie:
    """One vehicle's flown line with the time at each sample."""

    file: str
    line: FlownLine
    times_s: FloatArray


def _kept(s: Sortie) -> NDArray[np.int64]:
    """The samples the fleet check compares: every few metres of the straight legs."""
    step = max(1, int(CHECK_FLEET_SAMPLE_SPACING_M // max(s.line.spacing_m, 1e-9)))
    return np.flatnonzero(s.line.cruise)[::step].astype(np.int64)


def _track(s: Sortie, frame: GeoOrigin) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Positions (local to ``frame``), AMSL altitudes and times of the compared samples."""
    keep = _kept(s)
    enu = geodetic2enu(s.line.lat_deg[keep], s.line.lon_deg[keep], frame.alt_amsl_m, frame)
    xy = np.asarray(enu[..., :2], dtype=np.float64).reshape(-1, 2)
    return xy, s.line.alt_amsl_m[keep], s.times_s[keep]


def fleet_findings(sorties: list[Sortie]) -> list[Finding]:
    if len(sorties) < 2:
        return []
    home = sorties[0].line.route.home
    frame = GeoOrigin(home.lat_deg, home.lon_deg, 0.0)
    found: list[Finding] = []
    homes = [
        geodetic2enu(s.line.route.home.lat_deg, s.line.route.home.lon_deg, 0.0, frame)[:2]
        for s in sorties
    ]
    for (i, a), (j, b) in itertools.combinations(enumerate(sorties), 2):
        apart = float(np.hypot(*(homes[i] - homes[j])))
        if apart < CHECK_FLEET_MIN_HOME_DISTANCE_M:
            found.append(
                Finding(
                    "fleet-home",
                    Severity.ERROR,
                    f"takes off {apart:.1f} m from {b.file}'s take-off spot (at least "
                    f"{CHECK_FLEET_MIN_HOME_DISTANCE_M:g} m apart)",
                    a.file,
                    item=None,
                    lat_deg=a.line.route.home.lat_deg,
                    lon_deg=a.line.route.home.lon_deg,
                )
            )
    tracks = [_track(s, frame) for s in sorties]
    scale = np.array(
        [
            CHECK_FLEET_HORIZONTAL_SEPARATION_M,
            CHECK_FLEET_HORIZONTAL_SEPARATION_M,
            CHECK_FLEET_VERTICAL_SEPARATION_M,
            CHECK_FLEET_TIME_WINDOW_S,
        ]
    )
    for (i, a), (j, b) in itertools.combinations(enumerate(sorties), 2):
        conflict = _first_conflict(tracks[i], tracks[j], scale)
        if conflict is None:
            continue
        ka, kb = conflict
        xa, za, ta = tracks[i][0][ka], tracks[i][1][ka], tracks[i][2][ka]
        xb, zb, tb = tracks[j][0][kb], tracks[j][1][kb], tracks[j][2][kb]
        sample_a = _sample_index(a, ka)
        found.append(
            Finding(
                "fleet-separation",
                Severity.ERROR,
                f"meets {b.file} (its item {int(b.line.item[_sample_index(b, kb)])}): "
                f"{float(np.hypot(*(xa - xb))):.1f} m apart horizontally and "
                f"{abs(float(za - zb)):.1f} m vertically, at {ta:.0f} s and {tb:.0f} s after "
                "take-off",
                a.file,
                item=int(a.line.item[sample_a]),
                lat_deg=float(a.line.lat_deg[sample_a]),
                lon_deg=float(a.line.lon_deg[sample_a]),
            )
        )
    return found


def _sample_index(s: Sortie, k: int) -> int:
    return int(_kept(s)[k])


def _first_conflict(
    a: tuple[FloatArray, FloatArray, FloatArray],
    b: tuple[FloatArray, FloatArray, FloatArray],
    scale: FloatArray,
) -> tuple[int, int] | None:
    """The earliest pair of points (index in a, index in b) within every separation at once."""
    pa = np.column_stack([a[0], a[1], a[2]]) / scale
    pb = np.column_stack([b[0], b[1], b[2]]) / scale
    if not len(pa) or not len(pb):
        return None
    # Chebyshev distance < 1 in scaled units: within each separation; then the true horizontal
    # distance decides.
    pairs = cKDTree(pa).query_ball_tree(cKDTree(pb), r=1.0, p=np.inf)
    best: tuple[float, int, int] | None = None
    for ka, near in enumerate(pairs):
        for kb in near:
            dxy = float(np.hypot(*(a[0][ka] - b[0][kb])))
            dz = abs(float(a[1][ka] - b[1][kb]))
            dt = abs(float(a[2][ka] - b[2][kb]))
            if (
                dxy < CHECK_FLEET_HORIZONTAL_SEPARATION_M
                and dz < CHECK_FLEET_VERTICAL_SEPARATION_M
                and dt < CHECK_FLEET_TIME_WINDOW_S
            ):
                when = min(float(a[2][ka]), float(b[2][kb]))
                if best is None or when < best[0]:
                    best = (when, ka, kb)
    return None if best is None else (best[1], best[2])
