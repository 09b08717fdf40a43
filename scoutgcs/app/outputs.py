"""Writing a flight plan by output suffix: the path files, the mission files, the picture.

Every job's :class:`~scoutgcs.app.flightplan.FlightPlan` is written here, the same way: each
sortie becomes one mission (:func:`scoutgcs.app.missions.sortie_mission`) that every mission
format writes, and one path file; a plan of several sorties or vehicles gives each output name
the sortie's suffix before its extension (``survey.plan`` -> ``survey-1.plan``,
``survey-v2.plan``). Every output is checked and every mission built before anything is written,
so a bad output or a mission over the item limit leaves no file half done; and the files land
together (:func:`scoutgcs.atomic.all_or_nothing`): a write failing half way leaves every target
as it was.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from scoutgcs.config import MissionSettings
from scoutgcs.errors import InputError

if TYPE_CHECKING:
    from scoutgcs.app.flightplan import FlightPlan, Sortie
    from scoutgcs.app.pathfile import MapRef
    from scoutgcs.maps.base import ObstacleMap
    from scoutgcs.mission.formats.options import WriteOptions
    from scoutgcs.mission.geo import GeoOrigin
    from scoutgcs.mission.items import Mission

__all__ = [
    "MISSION_SUFFIXES",
    "OUTPUT_SUFFIXES",
    "PAGE_SUFFIX",
    "PATH_SUFFIX",
    "PICTURE_SUFFIX",
    "PlanWriteResult",
    "check_outputs",
    "sortie_output",
    "write_outputs",
]

PATH_SUFFIX = ".json"
PICTURE_SUFFIX = ".png"
PAGE_SUFFIX = ".html"
"""The map page (:mod:`scoutgcs.mappage`), drawn from the same missions the mission files hold."""
MISSION_SUFFIXES = (".plan", ".waypoints", ".geojson", ".txt", ".kml", ".kmz")
"""Mission files by suffix; ".txt" is WPL, and "x.fence.txt" / "x.rally.txt" hold that list."""
OUTPUT_SUFFIXES = (PATH_SUFFIX, *MISSION_SUFFIXES, PICTURE_SUFFIX, PAGE_SUFFIX)

Drawer = Callable[[Path], object]
"""Draws the plan's picture into the given .png file."""


@dataclass(frozen=True)
class PlanWriteResult:
    """What was written, the mission of each sortie (None: no mission file was asked for), and
    what the user should be told about it."""

    written: tuple[Path, ...]
    missions: tuple[Mission | None, ...] = ()
    warnings: tuple[str, ...] = field(default=())

    @property
    def mission(self) -> Mission | None:
        """The first sortie's mission (a route has only one)."""
        return self.missions[0] if self.missions else None


def sortie_output(out: Path, plan: FlightPlan, sortie: Sortie) -> Path:
    """Where ``sortie``'s copy of output ``out`` goes."""
    return out.with_name(f"{out.stem}{plan.suffix(sortie)}{out.suffix}") if plan.several else out


def map_ref_for(out: Path, m: ObstacleMap) -> MapRef:
    """How the path file at ``out`` names the map ``m`` came from, and its ground model if any."""
    from scoutgcs.app.pathfile import MapRef

    ground = _map_source_for(out, m.ground_source) if m.ground_source else None
    return MapRef(_map_source_for(out, m.source), m.resolution_m, ground)


def _map_source_for(out: Path, source: str) -> str:
    """``source`` as the file at ``out`` should name it: a map file relative to its directory.

    Relative names keep a folder of examples movable; ``builtin:`` names and sources that are not
    existing files are kept as they are.
    """
    import os

    from scoutgcs.maps.registry import split_options

    name, query = split_options(source)
    options = f"?{query}" if query else ""
    src = Path(name)
    if not src.is_file():
        return source
    try:
        return Path(os.path.relpath(src.resolve(), out.resolve().parent)).as_posix() + options
    except ValueError:  # another drive on Windows
        return str(src.resolve()) + options


def check_outputs(paths: Sequence[Path], origin: GeoOrigin | None) -> None:
    """Refuse an output no writer takes, or that cannot be written, before anything is."""
    for p in paths:
        suffix = p.suffix.lower()
        if suffix not in OUTPUT_SUFFIXES:
            known = " ".join(OUTPUT_SUFFIXES)
            raise InputError(f"output {p}: unsupported suffix {p.suffix!r} (expected {known})")
        if not p.parent.is_dir():
            raise InputError(f"output {p}: directory {p.parent} does not exist")
        if p.is_dir():
            raise InputError(f"output {p}: is a directory; expected a file name")
        if suffix in (*MISSION_SUFFIXES, PAGE_SUFFIX) and origin is None:
            raise InputError(
                f"output {p}: a mission file needs the map's geodetic origin "
                "(--origin LAT,LON,ALT or [origin] in the scenario)"
            )


def _path_file(out: Path, plan: FlightPlan, sortie: Sortie) -> None:
    from scoutgcs.app.pathfile import PathFile, PathSettings, write_path_json

    pts = sortie.points_m
    start = (float(pts[0, 0]), float(pts[0, 1]), float(pts[0, 2]))
    target = (float(pts[-1, 0]), float(pts[-1, 1]), float(pts[-1, 2]))
    metrics = {**sortie.metrics, "flight_time_s": sortie.time.total_s}
    m = plan.map
    write_path_json(
        out,
        PathFile(
            pts,
            start,
            target,
            plan.origin,
            metrics,
            # A map built in memory has no source to reload it from.
            map_ref_for(out, m) if m is not None and m.source else None,
            PathSettings.from_settings(plan.vehicle_limits, plan.settings),
            sortie.home.position_m,
        ),
    )


def write_outputs(
    outputs: Sequence[str | Path],
    plan: FlightPlan,
    *,
    picture: Drawer | None = None,
    mission_settings: MissionSettings | None = None,
    write_options: WriteOptions | None = None,
) -> PlanWriteResult:
    """Write every sortie of ``plan`` to each output by suffix; everything is checked (and every
    mission built) before any file is written.

    ``.json`` is the path file; ``.plan``/``.waypoints``/``.geojson``/``.txt`` the mission (needs
    the plan's origin); ``.png`` the picture, drawn once for the whole plan by ``picture``.
    """
    from scoutgcs.app.missions import sortie_mission
    from scoutgcs.atomic import all_or_nothing
    from scoutgcs.mission.formats import dropped_lists, format_for, loader_notes, write_mission
    from scoutgcs.mission.formats.options import DEFAULT_OPTIONS

    paths = [Path(o) for o in outputs]
    check_outputs(paths, plan.origin)
    if picture is None and any(p.suffix.lower() == PICTURE_SUFFIX for p in paths):
        raise InputError("output .png: this plan has no picture to draw")
    warnings: list[str] = []
    missions: list[Mission | None] = []
    for sortie in plan.sorties:
        mission = None
        wanted = (*MISSION_SUFFIXES, PAGE_SUFFIX)
        if plan.origin is not None and any(p.suffix.lower() in wanted for p in paths):
            mission, notes = sortie_mission(plan, sortie, mission_settings)
            warnings.extend(f"geofence: {n}" for n in notes if f"geofence: {n}" not in warnings)
        missions.append(mission)
    written: list[Path] = []
    with all_or_nothing():  # every output of the job (sorties, vehicles, page) lands, or none
        for p in paths:
            suffix = p.suffix.lower()
            if suffix == PICTURE_SUFFIX:
                assert picture is not None
                picture(p)
                written.append(p)
                continue
            if suffix == PAGE_SUFFIX:
                _map_page(p, plan, missions)
                written.append(p)
                continue
            for sortie, mission in zip(plan.sorties, missions, strict=True):
                out = sortie_output(p, plan, sortie)
                if suffix == PATH_SUFFIX:
                    _path_file(out, plan, sortie)
                else:
                    assert mission is not None
                    options = write_options or DEFAULT_OPTIONS
                    write_mission(out, mission, options=options)
                    warnings.extend(
                        n for n in loader_notes(out, mission, options) if n not in warnings
                    )
                    dropped = dropped_lists(out, mission)
                    if dropped:
                        kind = format_for(out).SUFFIXES[0]
                        warnings.append(
                            f"{out}: {kind} files cannot hold the {' and '.join(dropped)}"
                        )
                written.append(out)
    return PlanWriteResult(tuple(written), tuple(missions), tuple(warnings))


def _map_page(out: Path, plan: FlightPlan, missions: Sequence[Mission | None]) -> None:
    """The plan's map page: every sortie's mission as its file holds it, over the plan's map,
    each named as its file is, with the sites numbered as the summary numbers them."""
    from scoutgcs.check.grid_surface import GridSurface
    from scoutgcs.mappage.data import ProfileLimits
    from scoutgcs.mappage.layers import local_map_layers
    from scoutgcs.mappage.page import Page, PageFlight, Raster, Site, write_page
    from scoutgcs.mission.geo import enu2geodetic

    assert plan.origin is not None
    flights = []
    for sortie, mission in zip(plan.sorties, missions, strict=True):
        assert mission is not None
        name = plan.label(sortie) if plan.several else plan.job
        flights.append(PageFlight(name, mission))
    rasters: tuple[Raster, ...] = ()
    surface: GridSurface | None = None
    if plan.map is not None:
        rasters = tuple(local_map_layers(plan.map, plan.origin))
        surface = GridSurface(plan.map, plan.origin)
    sites = []
    for k, (x, y) in enumerate(plan.sites_m):
        lat, lon, _ = enu2geodetic(np.array([x, y, 0.0]), plan.origin)
        sites.append(Site(f"site {k + 1}", float(lat), float(lon)))
    limits = plan.vehicle_limits
    write_page(
        out,
        Page(
            title=f"{out.stem}: {plan.job}, {len(plan.sorties)} mission(s)",
            flights=tuple(flights),
            rasters=rasters,
            surface=surface,
            limits=ProfileLimits(
                limits.min_agl_floor_m(plan.settings.scout_height_m), limits.max_alt_m
            ),
            sites=tuple(sites),
        ),
    )
