"""The check of one or more mission files: read each, fly it over the map, run every check.

The map is read the way the check needs it, never through the planner: a GeoTIFF DSM/DTM by
window along each flown line, a georeferenced vector or point-cloud map (footprints, LiDAR) over
the area the missions span, and a local map (``.npz``, ``builtin:``, mesh) placed by ``--origin``.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from scoutgcs.check.clearance import (
    collision_findings,
    height_figures,
    height_findings,
    unknown_findings,
)
from scoutgcs.check.climb import climb_figures, climb_findings
from scoutgcs.check.endurance import endurance_findings, sample_times_s, timeline
from scoutgcs.check.findings import Finding, Severity, is_failure
from scoutgcs.check.fleet import Sortie, fleet_findings
from scoutgcs.check.flown import FlownLine, Route, fly, route
from scoutgcs.check.geofence import Lists, fence_findings
from scoutgcs.check.grid_surface import GridSurface
from scoutgcs.check.home import home_findings
from scoutgcs.check.limits import CheckLimits
from scoutgcs.check.raster_surface import RasterSurface
from scoutgcs.check.surface import NoSurface, Surface
from scoutgcs.config import GEO_WINDOW_MARGIN_M
from scoutgcs.errors import ConfigError
from scoutgcs.mission.formats import notes as reader_notes
from scoutgcs.mission.formats import read_mission
from scoutgcs.mission.geo import GeoOrigin
from scoutgcs.mission.items import Mission

_GEOTIFF = (".tif", ".tiff", ".asc", ".vrt")
_METRES_PER_DEG_LAT = 111_320.0
"""About a degree of latitude in metres: enough to widen a window by a margin."""


@dataclass(frozen=True)
class MapSpec:
    """The map to check against: a source (None: no map), a DTM, and where a local map lies."""

    source: str | None = None
    ground: Path | None = None
    origin: GeoOrigin | None = None
    resolution_m: float | None = None
    """Cell size for sources without one of their own (meshes, built-ins), as for ``plan``."""


@dataclass(frozen=True)
class FileReport:
    file: str
    findings: list[Finding]
    figures: dict[str, object]
    notes: list[str] = field(default_factory=list)

    @property
    def failed(self) -> bool:
        return is_failure(self.findings)


@dataclass(frozen=True)
class CheckReport:
    files: list[FileReport]
    fleet: list[Finding]
    local_origin: GeoOrigin | None
    """Set for a local map placed by ``--origin``: positions are also given in its metres."""
    map_description: str

    @property
    def findings(self) -> list[Finding]:
        return [f for r in self.files for f in r.findings] + self.fleet

    @property
    def failed(self) -> bool:
        return is_failure(self.findings)


def check_missions(paths: Sequence[str | Path], spec: MapSpec, limits: CheckLimits) -> CheckReport:
    """Check every mission in ``paths`` (a fleet when there are several)."""
    missions = [(str(p), read_mission(p)) for p in paths]
    routes = [(name, mission, route(mission)) for name, mission in missions]
    # A fence or rally file given beside missions (MAVProxy and Mission Planner keep them apart)
    # applies to every one of them; with no mission at all, the rally points of each file are
    # checked against every fence given.
    flights = any(m.items for _, m in missions)
    side_fences = [(n, m.fence) for n, m in missions if not m.items and m.fence]
    side_rally = [(n, m.rally) for n, m in missions if not m.items and m.rally]
    with map_surface(spec, [r for _, _, r in routes if r is not None]) as (surface, local):
        reports: list[FileReport] = []
        sorties: list[Sortie] = []
        for name, mission, r in routes:
            if flights and not mission.items:
                note = "checked with the missions given beside it"
                reports.append(FileReport(name, [], {"flies": False}, [note]))
                continue
            fences = [("", mission.fence), *((n, f) for n, f in side_fences if n != name)]
            rallies = [("", mission.rally), *(side_rally if flights else [])]
            report, sortie = _check_one(name, mission, r, surface, limits, fences, rallies)
            reports.append(report)
            if sortie is not None:
                sorties.append(sortie)
        description = surface.description if surface is not None else "no map"
    return CheckReport(reports, fleet_findings(sorties), local, description)


def _check_one(
    name: str,
    mission: Mission,
    r: Route | None,
    surface: Surface | None,
    limits: CheckLimits,
    fences: Lists,
    rallies: Lists,
) -> tuple[FileReport, Sortie | None]:
    notes = reader_notes(mission)
    if r is None or not r.flies:
        findings = fence_findings(fences, rallies, None, name)
        return FileReport(name, findings, {"flies": False}, notes), None
    if surface is None:
        stated = r.home.file_amsl_m
        surface = NoSurface(stated if math.isfinite(stated) else 0.0)
    assert surface is not None
    line = fly(r, surface, limits.radius_m, limits.flight_time.cruise_speed_m_s)
    tl = timeline(line, limits.flight_time)
    findings = [
        *home_findings(line, name),
        *collision_findings(line, limits, name),
        *height_findings(line, limits, name),
        *climb_findings(line, limits, name),
        *endurance_findings(line, tl, limits, name),
        *fence_findings(fences, rallies, line, name),
        *unknown_findings(line, limits, name),
        *_ending_findings(line, name),
    ]
    findings.sort(key=lambda f: (f.severity is not Severity.ERROR, f.item is None, f.item or 0))
    figures: dict[str, object] = {
        "flies": True,
        **height_figures(line),
        **climb_figures(line),
        "flight_time_s": tl.sortie.total_s,
        "flight_time": tl.sortie.as_dict(),
        "length_m": _length_m(line),
        "home": {
            "lat_deg": r.home.lat_deg,
            "lon_deg": r.home.lon_deg,
            "alt_amsl_m": line.home_amsl_m,
        },
        "samples": len(line.alt_amsl_m),
        "sample_spacing_m": line.spacing_m,
    }
    return (
        FileReport(name, findings, figures, [*notes, *line.notes]),
        Sortie(name, line, sample_times_s(line, tl)),
    )


def _ending_findings(line: FlownLine, name: str) -> list[Finding]:
    if line.route.ends_landed:
        return []
    return [
        Finding(
            "ending",
            Severity.WARNING,
            "the mission ends in the air (no landing or return to launch): the flight time "
            "leaves out the way back",
            name,
        )
    ]


def _length_m(line: FlownLine) -> float:
    xy = line.path_m[:, :2]
    return float(np.linalg.norm(np.diff(xy, axis=0), axis=1).sum()) if len(xy) > 1 else 0.0


@contextmanager
def map_surface(
    spec: MapSpec, routes: list[Route]
) -> Iterator[tuple[Surface | None, GeoOrigin | None]]:
    """The map as a surface, open while the caller samples it (the checks, the map page); and
    the local origin, if any. A footprints or LiDAR map is read over the area ``routes`` span."""
    source = spec.source
    if source is None and spec.ground is None:
        if spec.origin is not None:
            raise ConfigError("--origin places a local --map; without a map it has no use")
        yield None, None
        return
    if source is None or Path(source).suffix.lower() in _GEOTIFF:
        if spec.origin is not None:
            raise ConfigError(
                f"--origin is not used with the georeferenced map {source or spec.ground}: "
                "it carries its own CRS"
            )
        with RasterSurface(Path(source) if source else None, spec.ground) as raster:
            yield raster, None
        return
    from scoutgcs.geodata import is_georeferenced

    if is_georeferenced(source):
        if spec.origin is not None:
            raise ConfigError(
                f"--origin is not used with the georeferenced map {source}: it carries its CRS"
            )
        grid: Surface = _georeferenced_grid(source, spec, routes)
        yield grid, None
        return
    if spec.ground is not None:
        raise ConfigError(
            f"--ground is a DTM for a GeoTIFF or footprints map; {source} is a local map"
        )
    if spec.origin is None:
        raise ConfigError(
            f"--origin LAT,LON,ALT is needed to place the local map {source} on Earth (as for plan)"
        )
    from scoutgcs.maps import load_map

    m = load_map(source, resolution_m=spec.resolution_m)
    local: Surface = GridSurface(m, spec.origin, description=source)
    yield local, spec.origin


def _georeferenced_grid(source: str, spec: MapSpec, routes: list[Route]) -> GridSurface:
    """A footprints or LiDAR map over the area every route spans, ENU at the first home."""
    from scoutgcs.geodata import GeoRequest, load_georeferenced

    if not routes:
        raise ConfigError(f"{source}: no mission places anything on the map")
    home = routes[0].home
    corners: list[tuple[float, float]] = []
    for r in routes:
        for mv in r.moves:
            if mv.xy_m is not None:
                from scoutgcs.mission.geo import enu2geodetic

                lat, lon, _ = enu2geodetic(np.array([*mv.xy_m, 0.0]), r.frame)
                corners.append((float(lon), float(lat)))  # type: ignore[arg-type]
        corners.append((r.home.lon_deg, r.home.lat_deg))
    lons = [c[0] for c in corners]
    lats = [c[1] for c in corners]
    # The window around the flights, widened so that the radius around every leg is on it.
    dlat = GEO_WINDOW_MARGIN_M / _METRES_PER_DEG_LAT
    dlon = dlat / max(math.cos(math.radians(home.lat_deg)), 1e-6)
    west, east = min(lons) - dlon, max(lons) + dlon
    south, north = min(lats) - dlat, max(lats) + dlat
    area = ((west, south), (east, south), (east, north), (west, north))
    request = GeoRequest(
        home_lonlat=(home.lon_deg, home.lat_deg),
        points=(("home", home.lon_deg, home.lat_deg),),
        area_lonlat=area,
        ground=spec.ground,
        resolution_m=spec.resolution_m,
    )
    m = load_georeferenced(source, request)
    assert m.geo is not None
    origin = GeoOrigin(m.geo.lat_deg, m.geo.lon_deg, m.geo.alt_amsl_m)
    return GridSurface(m, origin, description=source)
