"""A road network and the shortest route along it: the centre line of a corridor scan.

Roads come from an OpenStreetMap extract (``.osm`` XML: every way tagged ``highway``) or a GeoJSON
file of LineStrings (read here as latitude and longitude; the caller places them in the local
frame). Each way's consecutive nodes
become edges weighted by their length in metres; the route is networkx's shortest path between the
nodes nearest the two ends given.
"""

from __future__ import annotations

import itertools
import json
import math
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import TYPE_CHECKING, Any

from scoutgcs.errors import ConfigError, InputError, PlanningError
from scoutgcs.wording import position_text

if TYPE_CHECKING:
    import networkx as nx

Point2 = tuple[float, float]


def _osm_ways(path: Path) -> list[list[tuple[float, float]]]:
    """(lat, lon) of the nodes of every highway way, in way order."""
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError) as exc:
        raise InputError(f"roads {path}: not a readable OSM XML file ({exc})") from None
    nodes = {
        n.get("id"): (float(n.get("lat", "nan")), float(n.get("lon", "nan")))
        for n in root.iter("node")
    }
    ways = []
    for way in root.iter("way"):
        if not any(t.get("k") == "highway" for t in way.iter("tag")):
            continue
        refs = [nd.get("ref") for nd in way.iter("nd")]
        ways.append([nodes[r] for r in refs if r in nodes])
    return ways


def _geojson_ways(path: Path) -> list[list[tuple[float, float]]]:
    try:
        doc: Any = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise InputError(f"roads {path}: not a readable GeoJSON file ({exc})") from None
    feats = doc.get("features", [doc]) if isinstance(doc, dict) else []
    ways = []
    for f in feats:
        geom = f.get("geometry", f) if isinstance(f, dict) else {}
        if isinstance(geom, dict) and geom.get("type") == "LineString":
            ways.append([(float(c[1]), float(c[0])) for c in geom.get("coordinates", [])])
    return ways


def road_ways(path_text: str) -> list[list[tuple[float, float]]]:
    """The (lat, lon) polylines of the roads in an ``.osm`` or GeoJSON file."""
    path = Path(path_text)
    if not path.is_file():
        raise InputError(f"roads {path}: no such file")
    ways = _osm_ways(path) if path.suffix.lower() == ".osm" else _geojson_ways(path)
    ways = [w for w in ways if len(w) >= 2]
    if not ways:
        raise InputError(f"roads {path}: no road (a way tagged highway, or a LineString) in it")
    return ways


def road_graph(ways_m: list[list[Point2]]) -> nx.Graph:
    """The road graph of local polylines: nodes are (x, y) tuples (to the millimetre), edges
    weighted by their length in metres."""
    import networkx as nx

    graph: nx.Graph = nx.Graph()
    for way in ways_m:
        pts = [(round(float(x), 3), round(float(y), 3)) for x, y in way]
        for a, b in itertools.pairwise(pts):
            if a != b:
                graph.add_edge(a, b, weight=math.dist(a, b))
    return graph


def nearest_node(graph: nx.Graph, point: Point2) -> Point2:
    return min(graph.nodes, key=lambda n: math.dist(n, point))  # type: ignore[no-any-return]


def road_route(graph: nx.Graph, from_m: Point2, to_m: Point2) -> list[Point2]:
    """The shortest road route from the node nearest ``from_m`` to the one nearest ``to_m``."""
    import networkx as nx

    a, b = nearest_node(graph, from_m), nearest_node(graph, to_m)
    try:
        route: list[Point2] = nx.shortest_path(graph, a, b, weight="weight")
    except nx.NetworkXNoPath:
        raise PlanningError(
            f"roads: no road joins --from {position_text(*from_m)} and --to {position_text(*to_m)}"
        ) from None
    if len(route) < 2:
        raise ConfigError("--from and --to are the same road node: the route has no length")
    return route
