"""``scoutgcs view FILE... [-o PAGE.html]``: the map page for mission files and path JSON.

Each FILE is read the way ``export`` reads it (.plan, .waypoints/.txt, .geojson, MAVProxy text;
a path .json becomes its mission at its own origin or ``--origin``). ``--map`` (and ``--ground``)
adds the terrain and the obstacles and gives every point its height above ground; a local map
needs ``--origin`` to be placed. The page is one offline HTML file (see
:mod:`scoutgcs.mappage.page`); a file with no positioned item, or a map that cannot be read, is
refused with one line and no page is written.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

DEFAULT_PAGE = "scoutgcs-view.html"


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "view",
        help="the map page (offline HTML) of mission files and path JSON",
        description="Write one self-contained, offline HTML map page of the missions: every "
        "positioned item with a popup, the geofence and rally points, the terrain and obstacles "
        "when --map is given, and an altitude profile linked to the map.",
    )
    parser.add_argument("files", metavar="FILE", nargs="+", help="mission files or path .json")
    parser.add_argument(
        "-o",
        "--output",
        metavar="PAGE.html",
        default=DEFAULT_PAGE,
        help=f"the page to write (default {DEFAULT_PAGE})",
    )
    parser.add_argument(
        "--map", metavar="MAP", help="obstacle map or DSM GeoTIFF under the flights"
    )
    parser.add_argument("--ground", metavar="DTM", help="ground model (DTM GeoTIFF) for --map")
    parser.add_argument(
        "--origin",
        metavar="LAT,LON,ALT",
        help="geodetic position of a local map's (0, 0, 0), or of a path .json without one",
    )
    parser.add_argument("--min-agl", type=float, metavar="M", help="floor drawn on the profile")
    parser.add_argument("--max-alt", type=float, metavar="M", help="ceiling drawn on the profile")
    parser.add_argument(
        "--tiles",
        metavar="URL",
        help="an online base map (e.g. https://tile.openstreetmap.org/{z}/{x}/{y}.png); the page "
        "then loads tiles from there, and only from there",
    )
    parser.add_argument("--json", action="store_true", help="print a JSON summary on stdout")
    parser.set_defaults(func=_view)


def _read(path: str, origin_text: str | None) -> Any:
    from scoutgcs.mission.formats import read_mission

    if Path(path).suffix.lower() == ".json":
        from scoutgcs.app.missions import mission_for_path_file
        from scoutgcs.config import MissionSettings
        from scoutgcs.mission.geo import GeoOrigin

        origin = GeoOrigin.parse(origin_text) if origin_text else None
        mission, _notes = mission_for_path_file(path, origin, MissionSettings())
        return mission
    return read_mission(path)


def _view(args: argparse.Namespace) -> int:
    from scoutgcs.check.flown import route
    from scoutgcs.check.run import MapSpec, map_surface
    from scoutgcs.errors import InputError, MapError
    from scoutgcs.mappage.data import ProfileLimits, positioned_count
    from scoutgcs.mappage.page import Page, PageFlight, write_page
    from scoutgcs.mission.geo import GeoOrigin

    out = Path(args.output)
    if out.suffix.lower() not in (".html", ".htm"):
        raise InputError(f"output {args.output}: expected a page name ending in .html")
    if not out.parent.is_dir():
        raise InputError(f"output {args.output}: directory {out.parent} does not exist")
    inputs = {Path(f).resolve() for f in args.files}
    if out.resolve() in inputs:
        raise InputError(f"output {args.output} is also an input; choose another page name")
    flights = []
    for name in args.files:
        mission = _read(name, args.origin)
        if positioned_count(mission) == 0:
            raise InputError(f"{name}: no positioned mission item, so there is nothing to draw")
        flights.append(PageFlight(Path(name).name, mission))
    routes = [r for f in flights if (r := route(f.mission)) is not None]
    spec = MapSpec(
        source=args.map,
        ground=Path(args.ground) if args.ground else None,
        origin=GeoOrigin.parse(args.origin) if args.origin and args.map else None,
    )
    notes: list[str] = []
    if not args.map:
        notes.append("no --map given: heights above ground are unknown, no terrain is drawn")
    limits = ProfileLimits(args.min_agl, args.max_alt)
    try:
        with map_surface(spec, routes) as (surface, _local):
            rasters = _layers(args, surface, routes)
            page = Page(
                title=", ".join(f.label for f in flights),
                flights=tuple(flights),
                rasters=tuple(rasters),
                notes=tuple(notes),
                surface=surface,
                limits=limits if args.min_agl is not None or args.max_alt is not None else None,
                tiles=args.tiles,
            )
            write_page(out, page)
    except (OSError, ValueError) as exc:
        if isinstance(exc, InputError | MapError):
            raise
        raise MapError(f"--map {args.map}: {exc}") from None
    summary = {
        "page": str(out),
        "bytes": out.stat().st_size,
        "flights": [
            {"file": name, "positioned_items": positioned_count(f.mission)}
            for name, f in zip(args.files, flights, strict=True)
        ],
        "layers": [r.name for r in rasters],
    }
    if args.json:
        print(json.dumps(summary, allow_nan=False))
    else:
        print(
            f"{out}: map page of {len(flights)} flight(s), {out.stat().st_size / 1e6:.2f} MB",
            file=sys.stderr,
        )
    return 0


def _layers(args: argparse.Namespace, surface: Any, routes: list[Any]) -> list[Any]:
    """The raster layers of ``--map`` around the flights: a GeoTIFF's hillshade and obstacles
    by window, or the drawn arrays of the map the surface holds."""
    from scoutgcs.check.grid_surface import GridSurface
    from scoutgcs.mappage.layers import geotiff_layers, local_map_layers
    from scoutgcs.mission.geo import enu2geodetic

    if surface is None:
        return []
    if isinstance(surface, GridSurface):
        return local_map_layers(surface.obstacle_map, surface.origin)
    lats, lons = [], []
    for r in routes:
        lats.append(r.home.lat_deg)
        lons.append(r.home.lon_deg)
        for mv in r.moves:
            if mv.xy_m is not None:
                lat, lon, _ = enu2geodetic(np.array([*mv.xy_m, 0.0]), r.frame)
                lats.append(float(lat))  # type: ignore[arg-type]
                lons.append(float(lon))  # type: ignore[arg-type]
    around = (min(lats), min(lons), max(lats), max(lons))
    dsm = Path(args.map) if args.map else Path(args.ground)
    dtm = Path(args.ground) if args.ground and args.map else None
    return geotiff_layers(dsm, dtm, around)
