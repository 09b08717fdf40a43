"""``scoutgcs render IN -o PIC.png``: draw a plan from a path file, or plan a scenario both ways.

A path ``.json`` is drawn over the map it names (its ``"map"`` field, which ``scoutgcs plan``
writes); a file without one is refused, since a path drawn without its obstacles explains nothing.
A scenario ``.toml`` is planned with the default method and with the seed method, and the seed's
path is drawn even when it stalled or collided: that is what the comparison is for.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from scoutgcs.errors import InputError, MapError

if TYPE_CHECKING:
    from scoutgcs.app.pipeline import PlanOutcome
    from scoutgcs.app.render import PlanPicture

SCENARIO_SUFFIX = ".toml"
PATH_SUFFIX = ".json"
COMPARED_METHOD = "seed"
"""The method drawn beside the default one for a scenario."""


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "render",
        help="draw a plan picture from a path .json or a scenario .toml",
        description="Draw the map from above, a 3D view and the altitude profile. A path .json "
        "is drawn over the map it names; a scenario .toml is planned with the default and the "
        "seed method and both paths are drawn.",
    )
    p.add_argument("input", metavar="IN", help="path file (.json) or scenario (.toml)")
    p.add_argument("-o", "--output", required=True, metavar="PIC.png", help="picture to write")
    p.set_defaults(func=_render)


def _render(args: argparse.Namespace) -> int:
    from scoutgcs.app.render import render_plan

    source = Path(args.input)
    out = Path(args.output)
    # Check everything cheap before planning: bad input must leave nothing behind.
    if out.suffix.lower() != ".png":
        raise InputError(
            f"output {out}: pictures are written as .png, got {out.suffix or '(none)'!r}"
        )
    if not out.parent.is_dir():
        raise InputError(f"output {out}: directory {out.parent} does not exist")
    suffix = source.suffix.lower()
    if suffix not in (PATH_SUFFIX, SCENARIO_SUFFIX):
        raise InputError(
            f"{source}: expected a path file (.json) or a scenario (.toml), "
            f"got suffix {source.suffix or '(none)'!r}"
        )
    if not source.is_file():
        raise InputError(f"{source}: file not found")
    if suffix == PATH_SUFFIX:
        picture = picture_from_path_file(source)
    else:
        picture = picture_from_scenario(source)
    render_plan(picture, out)
    print(f"wrote {out}", file=sys.stderr)
    return 0


def picture_from_scenario(path: Path) -> PlanPicture:
    """Plan the scenario at ``path`` with the default and the seed method; the picture of both.

    Raises the default method's error when it finds no verified path (nothing to draw then).
    """
    from scoutgcs.app.pictures import outcome_note, plan_picture
    from scoutgcs.app.pipeline import TerrainOptions, plan_outcome
    from scoutgcs.app.scenario import load_scenario
    from scoutgcs.geodata import is_georeferenced
    from scoutgcs.maps import load_map
    from scoutgcs.maps.base import ObstacleMap

    sc = load_scenario(path)
    # A georeferenced scenario is read around its own points (and in its coordinates).
    terrain = TerrainOptions(coords=sc.coords, ground=sc.ground)
    m: ObstacleMap | str = (
        sc.map_source
        if is_georeferenced(sc.map_source)
        else load_map(sc.map_source, resolution_m=sc.map_resolution_m)
    )
    outcomes: dict[str, PlanOutcome] = {}
    for method in ("default", COMPARED_METHOD):
        outcomes[method] = plan_outcome(
            m,
            sc.start,
            sc.target,
            vehicle=sc.vehicle,
            settings=dataclasses.replace(sc.planner, method=method),
            via=sc.via,
            map_resolution_m=sc.map_resolution_m,
            terrain=terrain,
        )
    default = outcomes["default"]
    if default.error is not None:
        raise default.error
    assert default.planned is not None
    pic = plan_picture(
        default.planned, {COMPARED_METHOD: outcomes[COMPARED_METHOD]}, mission_settings=sc.mission
    )
    notes = {method: outcome_note(o) for method, o in outcomes.items()}
    title = f"{path.name}: default vs seed method ({sc.planner.projection} projection)"
    return _in_map_metres(
        dataclasses.replace(pic, title=title, notes=notes), sc.map_source, default.planned.map.geo
    )


def _in_map_metres(pic: PlanPicture, source: str, geo: Any) -> PlanPicture:
    """``pic`` drawn in the map's own metres (a georeferenced plan is framed at home)."""
    from scoutgcs.app.georoute import user_frame_for
    from scoutgcs.app.pictures import in_map_metres
    from scoutgcs.mission.geo import GeoOrigin

    if geo is None:
        return pic
    if isinstance(geo, GeoOrigin):
        origin = geo
    else:
        origin = GeoOrigin(geo.lat_deg, geo.lon_deg, geo.alt_amsl_m)
    return in_map_metres(pic, user_frame_for(source, "local", origin).map_offset_m)


def picture_from_path_file(path: Path) -> PlanPicture:
    """The picture of the path file at ``path``, over the map and with the settings it names."""
    import numpy as np

    from scoutgcs.app.georoute import load_map_for_path
    from scoutgcs.app.pathfile import PathSettings, read_path_json
    from scoutgcs.app.pictures import path_picture
    from scoutgcs.app.pipeline import blocked_footprint
    from scoutgcs.config import PlannerSettings, VehicleLimits
    from scoutgcs.maps import resolve_map_source
    from scoutgcs.wording import counted

    pf = read_path_json(path)
    if pf.map is None:
        raise InputError(
            f'{path}: no "map" field, so there is no map to draw the path over '
            "(re-plan with scoutgcs plan -o, which records it)"
        )
    try:
        folder = path.resolve().parent
        m = load_map_for_path(
            resolve_map_source(pf.map.source, folder),
            pf.map.resolution_m,
            None
            if pf.origin is None
            else (pf.origin.lat_deg, pf.origin.lon_deg, pf.origin.alt_amsl_m),
            np.asarray(pf.waypoints_m),
            None if pf.map.ground is None else resolve_map_source(pf.map.ground, folder),
            ground_recorded=pf.map.ground_recorded,
        )
    except MapError as exc:
        raise MapError(f"{path}: map: {exc}") from None
    notes: dict[str, str] = {}
    settings = pf.settings
    if settings is None:
        settings = PathSettings.from_settings(VehicleLimits(), PlannerSettings())
        notes["settings"] = "not in the file; drawn with the defaults"
    vehicle, planner = settings.vehicle(), settings.planner()
    _, blocked = blocked_footprint(m, vehicle, planner)
    waypoints = np.asarray(pf.waypoints_m)
    method = pf.metrics.get("method")
    label = method if isinstance(method, str) and method else "default"
    length = pf.metrics.get("length_m")
    if isinstance(length, int | float):
        notes[label] = f"{float(length):.0f} m, {counted(len(waypoints), 'waypoint')}"
    pic = path_picture(
        m,
        blocked,
        {label: waypoints},
        (pf.start_m, pf.target_m),
        vehicle,
        planner,
        title=f"{path.name} ({settings.projection} projection, radius {settings.radius_m:g} m)",
        notes=notes,
    )
    source = resolve_map_source(pf.map.source, folder)
    return _in_map_metres(pic, source, pf.origin)
