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
    from scoutgcs.errors import InputError, MapError
    from scoutgcs.mappage.data import ProfileLimits, positioned_count
    from scoutgcs.mappage.page import Page, PageFlight, write_page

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
    rasters: list[Any] = []
    terrain: Any = None
    notes: list[str] = []
    if args.map:
        try:
            rasters, terrain = _map_layers(args, flights)
        except (OSError, ValueError) as exc:
            raise MapError(f"--map {args.map}: {exc}") from None
    else:
        notes.append("no --map given: heights above ground are unknown, no terrain is drawn")
    limits = ProfileLimits(args.min_agl, args.max_alt)
    page = Page(
        title=", ".join(f.label for f in flights),
        flights=tuple(flights),
        rasters=tuple(rasters),
        notes=tuple(notes),
        terrain=terrain,
        limits=limits if args.min_agl is not None or args.max_alt is not None else None,
        tiles=args.tiles,
    )
    write_page(out, page)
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


def _map_layers(args: argparse.Namespace, flights: list[Any]) -> tuple[list[Any], Any]:
    """The raster layers and the ground model for ``--map`` around the flights."""
    from scoutgcs.errors import ConfigError
    from scoutgcs.mappage.data import flight_json
    from scoutgcs.mappage.layers import (
        LocalTerrain,
        RasterTerrain,
        geotiff_layers,
        local_map_layers,
    )

    lats, lons = [], []
    for f in flights:
        for p in flight_json(f.label, f.mission, "#000")["line"]:
            lats.append(p["lat"])
            lons.append(p["lon"])
    around = (min(lats), min(lons), max(lats), max(lons))
    source = Path(args.map)
    if source.suffix.lower() in (".tif", ".tiff"):
        dtm = Path(args.ground) if args.ground else None
        return geotiff_layers(source, dtm, around), RasterTerrain(source, dtm)
    if args.ground:
        raise ConfigError("--ground applies to a GeoTIFF --map (a DSM); this map has its ground")
    if not args.origin:
        raise ConfigError(f"--map {args.map} is a local map: give --origin LAT,LON,ALT to place it")
    from scoutgcs.maps import load_map
    from scoutgcs.mission.geo import GeoOrigin

    origin = GeoOrigin.parse(args.origin)
    obstacle_map = load_map(args.map)
    return local_map_layers(obstacle_map, origin), LocalTerrain(obstacle_map, origin)
