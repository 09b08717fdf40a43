"""``scoutgcs map info MAP``: what a map holds (extent, cells, occupancy, heights)."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from scoutgcs.config import MESH_MARGIN_M


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser("map", help="inspect obstacle maps")
    actions = parser.add_subparsers(dest="map_action", metavar="{info}", required=True)
    info = actions.add_parser("info", help="extent, resolution, occupied fraction, heights")
    info.add_argument("map", metavar="MAP", help="a map file or builtin:NAME[?key=value&...]")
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
    from scoutgcs.maps import load_map, map_summary

    source = with_extent(args.map, args.extent)
    summary = map_summary(load_map(source, resolution_m=args.resolution))
    if args.json:
        print(json.dumps(summary))
    else:
        _print_table(summary)
    return 0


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
    for name, value in rows:
        table.add_row(name, value)
    Console(file=sys.stdout, width=100, highlight=False).print(table)
