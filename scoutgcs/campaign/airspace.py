"""Shared airspace over the whole campaign, judged from the written mission files.

Each mission is flown as ``scoutgcs check`` flies it (:mod:`scoutgcs.check.flown`, over the
DSM/DTM, timed by :mod:`scoutgcs.check.endurance`), shifted to its start in the campaign's
timetable; two different vehicles closer than the fleet check's separations (horizontally,
vertically and in time, ``CHECK_FLEET_*``) at once are a conflict. None of this uses the
planner's own positions or times. Altitude bands keep a site's vehicles apart; where vehicles of
neighbouring sites still meet (their blocks touch at the cells' border), :func:`deconflict`
holds the later one on the ground: disjoint time slots for that pair.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from scoutgcs.config import (
    CHECK_FLEET_HORIZONTAL_SEPARATION_M,
    CHECK_FLEET_SAMPLE_SPACING_M,
    CHECK_FLEET_TIME_WINDOW_S,
    CHECK_FLEET_VERTICAL_SEPARATION_M,
)
from scoutgcs.flight_time import FlightTimeModel

__all__ = [
    "GeoTrack",
    "ScheduledSortie",
    "airspace_conflicts",
    "conflicts",
    "deconflict",
    "flown_tracks",
    "geodetic_track",
    "local_tracks",
]


@dataclass(frozen=True)
class ScheduledSortie:
    file: Path
    vehicle: int
    start_s: float
    """Take-off time in the campaign's timetable."""


Track = np.ndarray
"""(N, 4): east, north (m, one frame for all), altitude AMSL (m), seconds after take-off."""


GeoTrack = tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...], tuple[float, ...]]
"""A flown track as it travels from a worker: latitudes, longitudes (deg), altitudes AMSL (m),
seconds after take-off."""


def geodetic_track(mission: Any, surface: Any, model: FlightTimeModel, radius_m: float) -> GeoTrack:
    """One mission flown as the check flies it: its cruise samples every few metres, timed."""
    from scoutgcs.check.endurance import sample_times_s, timeline
    from scoutgcs.check.flown import fly, route

    r = route(mission)
    if r is None or not r.flies:
        return ((), (), (), ())
    line = fly(r, surface, radius_m, model.cruise_speed_m_s)
    times = sample_times_s(line, timeline(line, model))
    step = max(1, int(CHECK_FLEET_SAMPLE_SPACING_M // max(line.spacing_m, 1e-9)))
    keep = np.flatnonzero(line.cruise)[::step]
    return (
        tuple(np.round(line.lat_deg[keep], 8).tolist()),
        tuple(np.round(line.lon_deg[keep], 8).tolist()),
        tuple(np.round(line.alt_amsl_m[keep], 3).tolist()),
        tuple(np.round(times[keep], 3).tolist()),
    )


def local_tracks(geo: Sequence[GeoTrack]) -> list[Track]:
    """Tracks in one frame (ENU at the first track's first point)."""
    from scoutgcs.mission.geo import GeoOrigin, geodetic2enu

    first = next((g for g in geo if g[0]), None)
    if first is None:
        return [np.zeros((0, 4)) for _ in geo]
    frame = GeoOrigin(first[0][0], first[1][0], 0.0)
    out: list[Track] = []
    for lat, lon, alt, t in geo:
        if not lat:
            out.append(np.zeros((0, 4)))
            continue
        enu = geodetic2enu(np.asarray(lat), np.asarray(lon), 0.0, frame)
        xy = np.asarray(enu, dtype=np.float64).reshape(-1, 3)[:, :2]
        out.append(np.column_stack([xy, np.asarray(alt), np.asarray(t)]))
    return out


def flown_tracks(
    files: Sequence[Path], dsm: Path, dtm: Path | None, model: FlightTimeModel, radius_m: float
) -> list[Track]:
    """Each mission flown as the check flies it: its cruise samples every few metres, timed."""
    from scoutgcs.check.raster_surface import RasterSurface
    from scoutgcs.mission.formats import read_mission

    with RasterSurface(dsm, dtm) as surface:
        geo = [geodetic_track(read_mission(f), surface, model, radius_m) for f in files]
    return local_tracks(geo)


def conflicts(
    tracks: Sequence[Track], vehicles: Sequence[int], starts_s: Sequence[float]
) -> list[tuple[int, int, float]]:
    """Pairs (sortie, sortie, campaign time s) of different vehicles within every separation."""
    from scipy.spatial import cKDTree

    parts = [t + np.array([0.0, 0.0, 0.0, s]) for t, s in zip(tracks, starts_s, strict=True)]
    if not parts or not sum(len(p) for p in parts):
        return []
    pts = np.concatenate(parts)
    who = np.concatenate([np.full(len(p), k) for k, p in enumerate(parts)])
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
        if vehicles[sa] == vehicles[sb]:
            continue
        if np.hypot(*(pts[a, :2] - pts[b, :2])) >= CHECK_FLEET_HORIZONTAL_SEPARATION_M:
            continue
        key = (min(sa, sb), max(sa, sb))
        found[key] = min(found.get(key, np.inf), float(pts[a, 3]))
    return [(i, j, t) for (i, j), t in sorted(found.items())]


def airspace_conflicts(
    sorties: Sequence[ScheduledSortie],
    dsm: Path,
    dtm: Path | None,
    model: FlightTimeModel,
    radius_m: float,
) -> list[tuple[str, str, float]]:
    """Pairs (file, file, time s) of different vehicles within every separation at once."""
    tracks = flown_tracks([s.file for s in sorties], dsm, dtm, model, radius_m)
    found = conflicts(tracks, [s.vehicle for s in sorties], [s.start_s for s in sorties])
    return [(str(sorties[i].file), str(sorties[j].file), t) for i, j, t in found]


def deconflict(
    tracks: Sequence[Track],
    vehicles: Sequence[int],
    durations_s: Sequence[float],
    turnaround_s: float,
) -> tuple[list[float], list[float], list[tuple[int, int, float]]]:
    """Start times with ground holds so no two vehicles meet: each vehicle flies its sorties
    (given in order) back to back with ``turnaround_s`` between; while two meet, the sortie
    that takes off later (the higher vehicle on a tie) waits ``CAMPAIGN_HOLD_STEP_S`` longer,
    and every later sortie of its vehicle with it. Returns (starts, holds, what still meets)."""
    from scoutgcs.config import CAMPAIGN_DECONFLICT_ROUNDS, CAMPAIGN_HOLD_STEP_S

    holds = [0.0] * len(tracks)

    def schedule() -> list[float]:
        clock: dict[int, float] = {}
        starts = []
        for k, v in enumerate(vehicles):
            t = clock.get(v, 0.0) + holds[k]
            starts.append(t)
            clock[v] = t + durations_s[k] + turnaround_s
        return starts

    starts = schedule()
    found = conflicts(tracks, vehicles, starts)
    for _ in range(CAMPAIGN_DECONFLICT_ROUNDS):
        if not found:
            break
        later = {max((i, j), key=lambda k: (starts[k], vehicles[k])) for i, j, _ in found}
        for k in later:
            holds[k] += CAMPAIGN_HOLD_STEP_S
        starts = schedule()
        found = conflicts(tracks, vehicles, starts)
    return starts, holds, found
