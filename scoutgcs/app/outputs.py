"""What a plan is written as: the path file, the mission files and the picture, chosen by suffix.

Here the planning stages meet the mission stages: a verified :class:`PlannedPath`, a
:class:`GeoOrigin` and :class:`MissionSettings` become one :class:`Mission` (items, geofence,
rally), which every mission format then writes. It is built once, however many files are asked for.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from scoutgcs.config import ROOF_MIN_HEIGHT_M, MissionSettings, PlannerSettings, VehicleLimits
from scoutgcs.errors import InputError
from scoutgcs.trajectory import FloatArray
from scoutgcs.wording import counted

if TYPE_CHECKING:
    import numpy as np
    from numpy.typing import NDArray

    from scoutgcs.app.pathfile import MapRef
    from scoutgcs.app.pipeline import PlannedPath, PlanOutcome
    from scoutgcs.app.render import PlanPicture
    from scoutgcs.maps.base import ObstacleMap
    from scoutgcs.mission.geo import GeoOrigin
    from scoutgcs.mission.items import Mission

__all__ = [
    "MISSION_SUFFIXES",
    "OUTPUT_SUFFIXES",
    "PlanWriteResult",
    "build_mission",
    "failure_picture",
    "mission_for_path_file",
    "mission_for_plan",
    "outcome_note",
    "path_picture",
    "plan_picture",
    "write_plan_outputs",
]

PATH_SUFFIX = ".json"
PICTURE_SUFFIX = ".png"
MISSION_SUFFIXES = (".plan", ".waypoints", ".geojson", ".txt")
"""Mission files by suffix; ".txt" is WPL, and "x.fence.txt" / "x.rally.txt" hold that list."""
OUTPUT_SUFFIXES = (PATH_SUFFIX, *MISSION_SUFFIXES, PICTURE_SUFFIX)


@dataclass(frozen=True)
class PlanWriteResult:
    """What :func:`write_plan_outputs` wrote, and what the user should be told about it."""

    written: tuple[Path, ...]
    mission: Mission | None = None
    warnings: tuple[str, ...] = field(default=())


def build_mission(
    path_enu: FloatArray,
    origin: GeoOrigin,
    settings: MissionSettings,
    *,
    obstacle_map: ObstacleMap | None,
    ceiling_m: float,
    ground_m: FloatArray | None = None,
) -> tuple[Mission, tuple[str, ...]]:
    """The mission that flies ``path_enu`` (local ENU, start first) from ``origin``, and notes.

    The geofence (when ``settings.fence``) bounds the map less a margin and excludes obstacles above
    ``ceiling_m``; it needs the map, which is why it is built here and not in the expansion. Without
    a map there is no fence, and a note says so.
    """
    from scoutgcs.mission.fence import geofence_from_heightmap, rally_for_settings
    from scoutgcs.mission.items import MissionItem, expand_mission

    notes: tuple[str, ...] = ()
    fence_items: tuple[MissionItem, ...] = ()
    if obstacle_map is not None:
        check_rally_points(settings, obstacle_map, ceiling_m, path_enu)
    if settings.fence and obstacle_map is None:
        notes = ("no map to draw a geofence from: the mission has none",)
    elif settings.fence and obstacle_map is not None:
        fence = geofence_from_heightmap(
            obstacle_map.heightmap_m,
            obstacle_map.grid,
            origin,
            settings,
            ceiling_m,
            path_enu=path_enu,
        )
        fence_items = tuple(fence.items)
        notes = tuple(fence.notes)
    mission = expand_mission(
        path_enu,
        origin,
        settings,
        fence=fence_items,
        rally=rally_for_settings(origin, settings),
        ground_m=ground_m,
    )
    return mission, notes


def check_rally_points(
    settings: MissionSettings, obstacle_map: ObstacleMap, ceiling_m: float, path_enu: FloatArray
) -> None:
    """Every rally point inside the map and, with a geofence, inside its boundary and outside
    its exclusions: a vehicle sent to a rally point beyond the fence breaches it on the way."""
    if not settings.rally_points_m:
        return
    from shapely.geometry import Point, Polygon

    from scoutgcs.errors import ConfigError
    from scoutgcs.mission.fence import fence_outlines_m

    x0, y0, x1, y1 = obstacle_map.grid.bounds_m
    outlines = (
        fence_outlines_m(obstacle_map.heightmap_m, obstacle_map.grid, settings, ceiling_m, path_enu)
        if settings.fence
        else None
    )
    for index, point in enumerate(settings.rally_points_m):
        x, y = float(point[0]), float(point[1])
        where = f"--rally {x:g},{y:g} (rally point {index + 1})"
        if not (x0 <= x <= x1 and y0 <= y <= y1):
            raise ConfigError(
                f"{where} is outside the map [{x0:.2f}, {x1:.2f}] x [{y0:.2f}, {y1:.2f}] m"
            )
        if outlines is None:
            continue
        if not Polygon(outlines.boundary_m).covers(Point(x, y)):
            raise ConfigError(f"{where} is outside the geofence (the map less --fence-margin)")
        if any(Polygon(o).contains(Point(x, y)) for o in outlines.exclusions_m):
            raise ConfigError(f"{where} is inside a geofence exclusion (an obstacle too tall)")


def mission_for_plan(
    planned: PlannedPath, origin: GeoOrigin, settings: MissionSettings
) -> tuple[Mission, tuple[str, ...]]:
    """The mission that flies ``planned`` from ``origin`` (see :func:`build_mission`).

    A take-off from a roof (allowed by ``--start-on-roof``) puts home on the roof: the vehicle
    measures relative altitudes from where it stands, so home's altitude rises by the roof's
    height and every relative altitude drops by it (AMSL and terrain heights stay the same).
    """
    import dataclasses

    import numpy as np

    from scoutgcs.planning.takeoff import roof_height_m

    roof_m = roof_height_m(planned.map, planned.start_m[:2])
    roof_m = roof_m if roof_m > ROOF_MIN_HEIGHT_M else 0.0
    path = np.asarray(planned.path3d.points_m, dtype=np.float64).copy()
    ground = terrain_under_path_m(planned)
    if roof_m > 0:
        origin = dataclasses.replace(origin, alt_amsl_m=origin.alt_amsl_m + roof_m)
        path[:, 2] -= roof_m
        ground = (np.zeros(len(path)) if ground is None else ground) - roof_m
    return build_mission(
        path,
        origin,
        settings,
        obstacle_map=planned.map,
        ceiling_m=float(planned.profile.ceiling_m),
        ground_m=ground,
    )


def terrain_under_path_m(planned: PlannedPath) -> FloatArray | None:
    """Local z of the ground under each waypoint over a terrain map (None: flat ground, z = 0)."""
    if not planned.map.has_terrain:
        return None
    return planned.map.ground_at_m(planned.path3d.xy_m)


def mission_for_path_file(
    path: str | Path, origin: GeoOrigin | None, settings: MissionSettings
) -> tuple[Mission, tuple[str, ...]]:
    """The mission for a path ``.json`` file: its own origin unless ``origin`` is given, and the
    geofence from the map it names (resolved against the file's folder)."""
    from scoutgcs.app.georoute import load_map_for_path
    from scoutgcs.app.pathfile import read_path_json
    from scoutgcs.config import VehicleLimits
    from scoutgcs.maps import resolve_map_source

    pf = read_path_json(path)
    chosen = origin if origin is not None else pf.origin
    if chosen is None:
        raise InputError(
            f"{path}: the path file has no origin; give --origin LAT,LON,ALT to place it on Earth"
        )
    obstacle_map = None
    if pf.map is not None and settings.fence:
        folder = Path(path).resolve().parent
        obstacle_map = load_map_for_path(
            resolve_map_source(pf.map.source, folder),
            pf.map.resolution_m,
            (chosen.lat_deg, chosen.lon_deg, chosen.alt_amsl_m),
            pf.waypoints_m,
            None if pf.map.ground is None else resolve_map_source(pf.map.ground, folder),
            ground_recorded=pf.map.ground_recorded,
        )
    ceiling_m = pf.settings.max_alt_m if pf.settings is not None else VehicleLimits().max_alt_m
    return build_mission(
        pf.waypoints_m, chosen, settings, obstacle_map=obstacle_map, ceiling_m=ceiling_m
    )


def outcome_note(outcome: PlanOutcome) -> str:
    """One short line: how long the verified path is, or where the method gave up."""
    m = outcome.metrics
    if outcome.planned is not None:
        from scoutgcs.app.pipeline import clearance_summary

        waypoints = counted(int(m["waypoint_count"]), "waypoint")
        return f"ok, {float(m['length_m']):.0f} m, {waypoints}, {clearance_summary(m)}"
    plan = outcome.plan
    if plan is not None and plan.path is not None:
        return f"{outcome.status} after {plan.path.length_m:.0f} m (path drawn to where it stopped)"
    return outcome.status


def fence_for_picture(
    obstacle_map: ObstacleMap,
    settings: MissionSettings,
    ceiling_m: float,
    path_enu: FloatArray | None,
) -> tuple[FloatArray | None, tuple[FloatArray, ...]]:
    """The geofence a mission would get, to draw: its boundary (None if it has no fence, or if no
    fence fits: the mission file says why) and its exclusion outlines, in local ENU metres."""
    from scoutgcs.errors import ConfigError
    from scoutgcs.mission.fence import fence_outlines_m

    if not settings.fence:
        return None, ()
    try:
        outlines = fence_outlines_m(
            obstacle_map.heightmap_m, obstacle_map.grid, settings, ceiling_m, path_enu
        )
    except ConfigError:
        return None, ()
    return outlines.boundary_m, outlines.exclusions_m


def plan_picture(
    planned: PlannedPath,
    others: dict[str, PlanOutcome] | None = None,
    title: str = "",
    mission_settings: MissionSettings | None = None,
) -> PlanPicture:
    """The picture of ``planned`` (labelled by its method), with other methods' paths beside it,
    its via points and the geofence its mission gets.

    Another method's path is drawn even when it stalled or collided, so the picture shows why.
    """
    from scoutgcs.app.render import AltitudeProfile, PlanPicture

    method = str(planned.metrics.get("method", "default"))
    paths = {method: planned.path3d.points_m}
    for label, outcome in (others or {}).items():
        if outcome.planned is not None:
            paths[label] = outcome.planned.path3d.points_m
        elif outcome.plan is not None and outcome.plan.path is not None:
            import numpy as np

            xy = outcome.plan.path.points_m
            paths[label] = np.column_stack([xy, np.full(len(xy), planned.start_m[2])])
    prof = planned.profile
    boundary, exclusions = fence_for_picture(
        planned.map,
        mission_settings or MissionSettings(),
        float(prof.ceiling_m),
        planned.path3d.points_m,
    )
    return PlanPicture(
        grid=planned.map.grid,
        heightmap_m=planned.map.heightmap_m,
        inflated=planned.blocked,
        paths=paths,
        start_m=planned.start_m,
        target_m=planned.target_m,
        profile=AltitudeProfile(
            prof.distance_m,
            prof.floor_m,
            float(prof.ceiling_m),
            float(prof.height_m),
            **_terrain_profile(planned.map, prof.samples_xy_m, planned.vehicle),
        ),
        title=title,
        ground_m=planned.map.ground if planned.map.has_terrain else None,
        via_m=planned.via_m,
        fence_boundary_m=boundary,
        fence_exclusions_m=exclusions,
    )


def path_picture(
    obstacle_map: ObstacleMap,
    blocked: NDArray[np.bool_] | None,
    paths: dict[str, FloatArray],
    ends_m: tuple[tuple[float, float, float], tuple[float, float, float]],
    vehicle: VehicleLimits,
    settings: PlannerSettings,
    title: str = "",
    notes: dict[str, str] | None = None,
    via_m: tuple[tuple[float, float], ...] = (),
) -> PlanPicture:
    """The picture of ``paths`` (N x 3 ENU each) over a map, with the floor along the first one
    and the geofence a mission would get (default mission settings).

    For paths that did not come out of the pipeline whole: a path file, a failed plan.
    """
    from scoutgcs.app.render import AltitudeProfile, PlanPicture
    from scoutgcs.planning.altitude import leg_floors_m
    from scoutgcs.trajectory import cumulative_distance_m, resample_polyline

    first = next(iter(paths.values()))
    samples = resample_polyline(first[:, :2], settings.sample_spacing_m)
    m = obstacle_map
    boundary, exclusions = fence_for_picture(m, MissionSettings(), vehicle.max_alt_m, None)
    return PlanPicture(
        grid=m.grid,
        heightmap_m=m.heightmap_m,
        inflated=blocked,
        paths=paths,
        start_m=ends_m[0],
        target_m=ends_m[1],
        profile=AltitudeProfile(
            cumulative_distance_m(samples),
            leg_floors_m(
                samples, m.heightmap_m, m.grid, vehicle, m.ground if m.has_terrain else None
            ),
            vehicle.max_alt_m,
            settings.scout_height_m,
            **_terrain_profile(m, samples, vehicle),
        ),
        title=title,
        notes=dict(notes or {}),
        ground_m=m.ground if m.has_terrain else None,
        via_m=via_m,
        fence_boundary_m=boundary,
        fence_exclusions_m=exclusions,
    )


def failure_picture(outcome: PlanOutcome) -> PlanPicture | None:
    """The picture of a failed plan's partial path (the seed method's walk up to where it stopped),
    or None when planning never drew a path (bad endpoints, unreachable)."""
    import numpy as np

    plan = outcome.plan
    if plan is None or plan.path is None or outcome.start_m is None or outcome.target_m is None:
        return None
    vehicle, settings = outcome.vehicle, outcome.settings
    assert vehicle is not None and settings is not None
    xy = plan.path.points_m
    method = str(outcome.metrics.get("method", settings.method))
    return path_picture(
        outcome.map,
        outcome.blocked,
        {method: np.column_stack([xy, np.full(len(xy), outcome.start_m[2])])},
        (outcome.start_m, outcome.target_m),
        vehicle,
        settings,
        title=f"{method} method: {outcome.status} (path drawn to where it stopped)",
        notes={method: outcome_note(outcome)},
    )


def _terrain_profile(
    m: ObstacleMap, samples_xy_m: FloatArray, vehicle: VehicleLimits
) -> dict[str, FloatArray]:
    """Ground, obstacle tops and the ceiling above ground along profile samples (terrain maps
    only: an empty dict over flat ground)."""
    import numpy as np

    from scoutgcs.planning.altitude import leg_ceilings_m

    if not m.has_terrain:
        return {}
    cells = m.grid.metres2cell(samples_xy_m)
    ix = np.clip(cells[:, 0], 0, m.shape[0] - 1)
    iy = np.clip(cells[:, 1], 0, m.shape[1] - 1)
    ground = np.asarray(m.ground[ix, iy], dtype=np.float64)
    tops = m.heightmap_m[ix, iy]
    return {
        "ground_m": ground,
        "obstacle_top_m": ground + np.where(np.isfinite(tops), tops, 0.0),
        "ceiling_profile_m": leg_ceilings_m(samples_xy_m, m.ground, m.grid, vehicle),
    }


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


def _check_outputs(paths: Sequence[Path], origin: GeoOrigin | None) -> None:
    for p in paths:
        suffix = p.suffix.lower()
        if suffix not in OUTPUT_SUFFIXES:
            known = " ".join(OUTPUT_SUFFIXES)
            raise InputError(f"output {p}: unsupported suffix {p.suffix!r} (expected {known})")
        if not p.parent.is_dir():
            raise InputError(f"output {p}: directory {p.parent} does not exist")
        if p.is_dir():
            raise InputError(f"output {p}: is a directory; expected a file name")
        if suffix in MISSION_SUFFIXES and origin is None:
            raise InputError(
                f"output {p}: a mission file needs the map's geodetic origin "
                "(--origin LAT,LON,ALT or [origin] in the scenario)"
            )


def write_plan_outputs(
    outputs: Sequence[str | Path],
    planned: PlannedPath,
    *,
    origin: GeoOrigin | None = None,
    mission_settings: MissionSettings | None = None,
    picture: Callable[[], PlanPicture] | None = None,
) -> PlanWriteResult:
    """Write ``planned`` to each output by suffix; every output is checked before any is written.

    ``.json`` is the local path file; ``.plan``/``.waypoints``/``.geojson`` the mission (needs
    ``origin``); ``.png`` the picture (``picture`` builds it, by default from ``planned`` alone).
    """
    from scoutgcs.app.pathfile import PathFile, PathSettings, write_path_json
    from scoutgcs.atomic import all_or_nothing
    from scoutgcs.mission.formats import dropped_lists, format_for, write_mission

    paths = [Path(o) for o in outputs]
    _check_outputs(paths, origin)
    mission: Mission | None = None
    warnings: list[str] = []
    if origin is not None and any(p.suffix.lower() in MISSION_SUFFIXES for p in paths):
        mission, notes = mission_for_plan(planned, origin, mission_settings or MissionSettings())
        warnings.extend(f"geofence: {n}" for n in notes)
    with all_or_nothing():  # every output lands, or none does
        for p in paths:
            suffix = p.suffix.lower()
            if suffix == PATH_SUFFIX:
                write_path_json(
                    p,
                    PathFile(
                        planned.path3d.points_m,
                        planned.start_m,
                        planned.target_m,
                        origin,
                        dict(planned.metrics),
                        # A map built in memory has no source to reload it from.
                        map_ref_for(p, planned.map) if planned.map.source else None,
                        PathSettings.from_settings(planned.vehicle, planned.settings),
                    ),
                )
            elif suffix == PICTURE_SUFFIX:
                from scoutgcs.app.render import render_plan

                drawn = (
                    picture()
                    if picture is not None
                    else plan_picture(planned, mission_settings=mission_settings)
                )
                render_plan(drawn, p)
            else:
                assert mission is not None
                write_mission(p, mission)
                dropped = dropped_lists(p, mission)
                if dropped:
                    kind = format_for(p).SUFFIXES[0]
                    warnings.append(f"{p}: {kind} files cannot hold the {' and '.join(dropped)}")
    return PlanWriteResult(tuple(paths), mission, tuple(warnings))
