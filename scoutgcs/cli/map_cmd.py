"""``scoutgcs map info MAP``: what a map holds (extent, cells, occupancy, heights)."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from scoutgcs.config import MESH_MARGIN_M


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser("map", help="inspect obstacle maps")
    actions = parser.add_subparsers(dest="map_action", metavar="{info}", required=True)
    info = actions.add_parser("info", help="extent, resolution, occupied fraction, heights")
    info.add_argument("map", metavar="MAP", help="a map file or builtin:NAME[?key=value&...]")
    info.add_argument("--ground", metavar="DTM.tif", help="bare-earth DTM for a DSM map")
    info.add_argument(
        "--origin",
        metavar="LAT,LON,ALT",
        help="geodetic position of local (0, 0, 0) for a map without its own, altitude AMSL",
    )
    info.add_argument(
        "--coords",
        choices=("local", "wgs84"),
        default="local",
        help="local (default), or wgs84: also give the corners as LAT,LON (needs a placed map)",
    )
    info.add_argument("--json", action="store_true", help="print a JSON object instead of a table")
    info.add_argument(
        "--resolution",
        type=float,
        metavar="R",
        help="cell size in metres for sources without one (meshes, .npy, .png, built-ins)",
    )
    info.add_argument(
        "--extent",
        metavar="X0,Y0,X1,Y1|M",
        help=f"for a mesh: the map's extent in metres, or a margin of ground around the mesh "
        f"(default {MESH_MARGIN_M:g} m)",
    )
    info.set_defaults(func=_info)


def with_extent(source: str, extent: str | None) -> str:
    """``source`` with ``--extent`` as its mesh option: four numbers are the extent, one a margin.

    Written into the source, the choice travels with it into path files, so pictures redraw it.
    """
    if extent is None:
        return source
    from pathlib import PurePath

    from scoutgcs.errors import ConfigError
    from scoutgcs.maps.mesh import MESH_SUFFIXES
    from scoutgcs.maps.registry import split_options

    name, query = split_options(source)
    if PurePath(name).suffix.lower() not in MESH_SUFFIXES or source.startswith("builtin:"):
        raise ConfigError(
            f"--extent {extent}: only a mesh map ({' '.join(MESH_SUFFIXES)}) takes an extent; "
            f"{source} has its own"
        )
    key = "extent" if "," in extent else "margin"
    return f"{name}?{'&'.join(filter(None, [query, f'{key}={extent.strip()}']))}"


def _info(args: argparse.Namespace) -> int:
    from scoutgcs.app.georoute import load_job_map, origin_for_map
    from scoutgcs.jsontext import dumps_json
    from scoutgcs.maps import map_summary

    source = with_extent(args.map, args.extent)
    m = load_job_map(source, ground=args.ground, resolution_m=args.resolution)
    origin = origin_for_map(m, args.origin)
    for note in m.notes:
        print(f"scoutgcs: warning: {note}", file=sys.stderr)
    summary = map_summary(m)
    if m.geo is None and origin is not None:
        summary["origin"] = {
            "lat_deg": origin.lat_deg,
            "lon_deg": origin.lon_deg,
            "alt_amsl_m": origin.alt_amsl_m,
        }
    if args.coords == "wgs84":
        summary["corners_latlon"] = _corners_latlon(m, origin, args.map)
    if args.json:
        print(dumps_json(summary))
    else:
        _print_table(summary)
    return 0


def _corners_latlon(m: Any, origin: Any, source: str) -> list[list[float]]:
    """The map's corners (SW, SE, NE, NW) as [lat, lon], for ``--coords wgs84``."""
    import numpy as np

    from scoutgcs.errors import ConfigError
    from scoutgcs.mission.geo import enu2geodetic

    if origin is None:
        raise ConfigError(
            f"--coords wgs84: {source} has no geodetic reference; give --origin LAT,LON,ALT"
        )
    x0, y0, x1, y1 = m.bounds_m
    corners = np.array([[x0, y0, 0.0], [x1, y0, 0.0], [x1, y1, 0.0], [x0, y1, 0.0]])
    lat, lon, _ = enu2geodetic(corners, origin)
    return [
        [float(a), float(b)] for a, b in zip(np.atleast_1d(lat), np.atleast_1d(lon), strict=True)
    ]


def _print_table(summary: dict[str, Any]) -> None:
    from rich.console import Console
    from rich.table import Table

    table = Table(show_header=False)
    table.add_column("field", style="bold")
    table.add_column("value")
    x0, y0, x1, y1 = summary["bounds_m"]
    width, height = summary["extent_m"]
    z_res = summary["z_resolution_m"]
    max_h = summary["max_height_m"]
    rows = [
        ("map", str(summary["source"])),
        ("kind", summary["kind"]),
        ("shape (cells)", " x ".join(str(n) for n in summary["shape"]) + " (x by y)"),
        ("resolution", f"{summary['resolution_m']:g} m" + (f" (z {z_res:g} m)" if z_res else "")),
        ("extent", f"{width:g} m x {height:g} m"),
        ("bounds", f"x {x0:g}..{x1:g} m, y {y0:g}..{y1:g} m"),
        ("occupied", f"{100 * summary['occupied_fraction']:.1f} %"),
        ("unknown", f"{100 * summary['unknown_fraction']:.1f} %"),
        ("max height", "unbounded" if max_h is None else f"{max_h:g} m"),
        ("axes", str(summary["axes"])),
        *([("map edge", str(summary["edge"]))] if summary["edge"] else []),
    ]
    rows += _terrain_rows(summary)
    if "origin" in summary:
        o = summary["origin"]
        rows.append(
            (
                "local origin",
                f"{o['lat_deg']:.6f}, {o['lon_deg']:.6f}, {o['alt_amsl_m']:.1f} m AMSL",
            )
        )
    if "corners_latlon" in summary:
        rows.append(
            ("corners", "; ".join(f"{a:.6f}, {b:.6f}" for a, b in summary["corners_latlon"]))
        )
    for name, value in rows:
        table.add_row(name, value)
    Console(file=sys.stdout, width=100, highlight=False).print(table)


def _terrain_rows(summary: dict[str, Any]) -> list[tuple[str, str]]:
    """Rows for a georeferenced or terrain map: where it is and how high its ground lies."""
    rows: list[tuple[str, str]] = []
    if "crs" in summary:
        lon0, lat0, lon1, lat1 = summary["bounds_lonlat"]
        home = summary["home"]
        g0, g1 = summary["ground_range_amsl_m"]
        rows += [
            ("CRS", str(summary["crs"])),
            ("lat/lon extent", f"lat {lat0:.6f}..{lat1:.6f}, lon {lon0:.6f}..{lon1:.6f}"),
            (
                "local origin",
                f"{home['lat_deg']:.6f}, {home['lon_deg']:.6f}, {home['alt_amsl_m']:.1f} m AMSL"
                " (x, y count from here)",
            ),
            ("ground", f"{g0:.1f}..{g1:.1f} m AMSL"),
        ]
    elif "ground_range_m" in summary:
        g0, g1 = summary["ground_range_m"]
        rows.append(("ground", f"{g0:.1f}..{g1:.1f} m"))
    if "max_obstacle_height_m" in summary:
        rows.append(("obstacles", f"up to {summary['max_obstacle_height_m']:.1f} m above ground"))
    return rows
