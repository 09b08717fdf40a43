"""The scenes the inspect and corridor tests fly, and bench/facades.py measures on.

One copy, so that the bench's numbers are about the scenes the tests hold to: the box among its
neighbours (``inspect``), the corridor runs over the built-in city and the OSM street grid with a
shortcut (``corridor``), and the road graph read back from that file (what networkx routes on).

It lives under tests/ rather than in the package: these are fixtures for judging scoutgcs, which
the package must not ship or depend on; the bench, a developer's tool beside the tests, already
imports its other judges from here (tests/plan_photos.py).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pymap3d

from scoutgcs.maps.base import ObstacleMap
from scoutgcs.maps.grid import save_npz
from scoutgcs.trajectory import GridSpec

if TYPE_CHECKING:
    import networkx as nx

ORIGIN = (47.3977, 8.5456, 488.0)
ORIGIN_TEXT = ",".join(str(v) for v in ORIGIN)

# --- inspect: the box among neighbours ---

BOX = (85.0, 90.0, 115.0, 110.0)
"""The building: 30 x 20 m, 25 m high."""
ROOF_M = 25.0
STANDOFF_M = 15.0


def box_among_neighbours(directory: Path) -> tuple[Path, np.ndarray]:
    """The box among neighbours, as ``scene.npz`` in ``directory``, and its heights: 12 m east a
    20 m block (taller than the lower orbits can pass over), 12 m north a 6 m shed (low enough to
    fly over from the second orbit up)."""
    h = np.zeros((200, 200))
    h[85:115, 90:110] = ROOF_M
    h[127:137, 85:115] = 20.0
    h[90:110, 122:128] = 6.0
    path = directory / "scene.npz"
    save_npz(path, ObstacleMap(GridSpec((200, 200), 1.0, (0.0, 0.0)), h))
    return path, h


def inspect_box_argv(scene: Path, *outputs: Path) -> list[str]:
    """``scoutgcs inspect`` of the box from (20, 20) at the standoff, with a JSON summary."""
    argv = ["inspect", "--map", str(scene), "--building", "100,100", "--start", "20,20"]
    argv += ["--standoff", str(STANDOFF_M), "--origin", ORIGIN_TEXT, "--json"]
    return [*argv, *(arg for out in outputs for arg in ("-o", str(out)))]


# --- corridor: lines over the built-in city, and its streets as an OSM file ---

CITY = "builtin:city-block"
STREETS_M = (5.0, 55.0, 105.0, 155.0, 205.0)
"""The centre lines of the built-in city's streets (both ways)."""
Edge = tuple[tuple[float, float], tuple[float, float]]


def corridor_argv(
    map_source: str, centre: Sequence[tuple[float, float]], width_m: float, *outputs: Path
) -> list[str]:
    """``scoutgcs corridor`` along ``centre`` from (5, 5), with a JSON summary."""
    path = ";".join(f"{x:g},{y:g}" for x, y in centre)
    argv = ["corridor", "--map", map_source, "--path", path, "--width", f"{width_m:g}"]
    argv += ["--start", "5,5", "--origin", ORIGIN_TEXT, "--json"]
    return [*argv, *(arg for out in outputs for arg in ("-o", str(out)))]


def street_grid(skip: set[tuple[int, int, str]]) -> list[Edge]:
    """The city's streets as edges between crossings, less those in ``skip`` ((i, j, "e") the
    block east of crossing i, j; "n" north)."""
    edges = []
    for i, x in enumerate(STREETS_M):
        for j, y in enumerate(STREETS_M):
            if i + 1 < len(STREETS_M) and (i, j, "e") not in skip:
                edges.append(((x, y), (STREETS_M[i + 1], y)))
            if j + 1 < len(STREETS_M) and (i, j, "n") not in skip:
                edges.append(((x, y), (x, STREETS_M[j + 1])))
    return edges


SHORTCUT_ROADS = [
    *street_grid({(2, 1, "n"), (1, 2, "e"), (3, 0, "n")}),
    ((55.0, 55.0), (155.0, 155.0)),
]
"""Three streets cut and a diagonal shortcut: the shortest route is no walk along the grid."""
ROAD_FROM, ROAD_TO = (6.0, 4.0), (204.0, 206.0)


def write_osm(path: Path, edges: Sequence[Edge]) -> None:
    """An OSM extract: one node per crossing, one highway way per edge, one non-road way."""
    root = ET.Element("osm", version="0.6")
    ids: dict[tuple[float, float], int] = {}
    for a, b in edges:
        for p in (a, b):
            if p not in ids:
                ids[p] = len(ids) + 1
                lat, lon, _ = pymap3d.enu2geodetic(p[0], p[1], 0.0, *ORIGIN)
                ET.SubElement(root, "node", id=str(ids[p]), lat=f"{lat:.9f}", lon=f"{lon:.9f}")
    for n, (a, b) in enumerate(edges):
        way = ET.SubElement(root, "way", id=str(1000 + n))
        ET.SubElement(way, "nd", ref=str(ids[a]))
        ET.SubElement(way, "nd", ref=str(ids[b]))
        ET.SubElement(way, "tag", k="highway", v="residential")
    river = ET.SubElement(root, "way", id="9999")  # not a road: left out
    ET.SubElement(river, "nd", ref="1")
    ET.SubElement(river, "nd", ref=str(len(ids)))
    ET.SubElement(river, "tag", k="waterway", v="river")
    ET.ElementTree(root).write(path)


def roads_argv(osm: Path, width_m: float = 20.0) -> list[str]:
    """``scoutgcs corridor`` along the shortest road route of ``osm`` from ROAD_FROM to ROAD_TO."""
    ends = [f"{x:g},{y:g}" for x, y in (ROAD_FROM, ROAD_TO)]
    argv = ["corridor", "--map", CITY, "--roads", str(osm), "--from", ends[0], "--to", ends[1]]
    return [*argv, "--width", f"{width_m:g}", "--start", "5,5", "--origin", ORIGIN_TEXT, "--json"]


def road_graph(osm: Path) -> nx.Graph:
    """The highways of ``osm`` as a networkx graph in local metres (edge weight: length), built
    from the file's own coordinates."""
    import networkx as nx

    tree = ET.parse(osm).getroot()
    pos = {}
    for n in tree.iter("node"):
        lat, lon = float(n.get("lat", "nan")), float(n.get("lon", "nan"))
        e, nn, _ = pymap3d.geodetic2enu(lat, lon, ORIGIN[2], *ORIGIN)
        pos[n.get("id")] = (e, nn)
    g = nx.Graph()
    for way in tree.iter("way"):
        if any(t.get("k") == "highway" for t in way.iter("tag")):
            a, b = (pos[nd.get("ref")] for nd in way.iter("nd"))
            g.add_edge(a, b, weight=math.dist(a, b))
    return g


def shortest_road(g: nx.Graph) -> tuple[tuple[float, float], tuple[float, float], float]:
    """The crossings nearest ROAD_FROM and ROAD_TO, and networkx's shortest route between them
    on ``g`` (metres)."""
    import networkx as nx

    src = min(g.nodes, key=lambda p: math.dist(p, ROAD_FROM))
    dst = min(g.nodes, key=lambda p: math.dist(p, ROAD_TO))
    return src, dst, float(nx.shortest_path_length(g, src, dst, weight="weight"))
