"""Shared airspace over the whole campaign, judged from the written mission files.

Each mission is flown as ``scoutgcs check`` flies it (:mod:`scoutgcs.check.flown`, over the
DSM/DTM, timed by :mod:`scoutgcs.check.endurance`), shifted to its start in the campaign's
timetable; two different vehicles closer than the fleet check's separations (horizontally,
vertically and in time, ``CHECK_FLEET_*``) at once are a conflict. None of this uses the
planner's own positions or times.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from scoutgcs.config import (
    CHECK_FLEET_HORIZONTAL_SEPARATION_M,
    CHECK_FLEET_SAMPLE_SPACING_M,
    CHECK_FLEET_TIME_WINDOW_S,
    CHECK_FLEET_VERTICAL_SEPARATION_M,
)
from scoutgcs.flight_time import FlightTimeModel

__all__ = ["ScheduledSortie", "airspace_conflicts"]


@dataclass(frozen=True)
class ScheduledSortie:
    file: Path
    vehicle: int
    start_s: float
    """Take-off time in the campaign's timetable."""


def airspace_conflicts(
    sorties: Sequence[ScheduledSortie],
    dsm: Path,
    dtm: Path | None,
    model: FlightTimeModel,
    radius_m: float,
) -> list[tuple[str, str, float]]:
    """Pairs (file, file, time s) of different vehicles within every separation at once."""
    from scipy.spatial import cKDTree

    from scoutgcs.check.endurance import sample_times_s, timeline
    from scoutgcs.check.flown import fly, route
    from scoutgcs.check.raster_surface import RasterSurface
    from scoutgcs.mission.formats import read_mission
    from scoutgcs.mission.geo import GeoOrigin, geodetic2enu

    points: list[np.ndarray] = []
    owner: list[np.ndarray] = []
    frame: GeoOrigin | None = None
    with RasterSurface(dsm, dtm) as surface:
        for k, s in enumerate(sorties):
            r = route(read_mission(s.file))
            if r is None or not r.flies:
                continue
            line = fly(r, surface, radius_m, model.cruise_speed_m_s)
            times = sample_times_s(line, timeline(line, model)) + s.start_s
            step = max(1, int(CHECK_FLEET_SAMPLE_SPACING_M // max(line.spacing_m, 1e-9)))
            keep = np.flatnonzero(line.cruise)[::step]
            if frame is None:
                frame = GeoOrigin(r.home.lat_deg, r.home.lon_deg, 0.0)
            enu = geodetic2enu(line.lat_deg[keep], line.lon_deg[keep], 0.0, frame)
            xy = np.asarray(enu, dtype=np.float64).reshape(-1, 3)[:, :2]
            points.append(np.column_stack([xy, line.alt_amsl_m[keep], times[keep]]))
            owner.append(np.full(len(keep), k))
    if not points:
        return []
    pts = np.concatenate(points)
    who = np.concatenate(owner)
    scale = np.array(
        [
            CHECK_FLEET_HORIZONTAL_SEPARATION_M,
            CHECK_FLEET_HORIZONTAL_SEPARATION_M,
            CHECK_FLEET_VERTICAL_SEPARATION_M,
            CHECK_FLEET_TIME_WINDOW_S,
        ]
    )
    pairs = cKDTree(pts / scale).query_pairs(r=1.0, p=np.inf, output_type="ndarray")
    found: dict[tuple[int, int], float] = {}
    for a, b in pairs:
        sa, sb = int(who[a]), int(who[b])
        if sorties[sa].vehicle == sorties[sb].vehicle:
            continue
        if np.hypot(*(pts[a, :2] - pts[b, :2])) >= CHECK_FLEET_HORIZONTAL_SEPARATION_M:
            continue
        key = (min(sa, sb), max(sa, sb))
        found.setdefault(key, float(pts[a, 3]))
    return [(str(sorties[i].file), str(sorties[j].file), t) for (i, j), t in sorted(found.items())]
