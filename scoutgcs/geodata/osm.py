"""OpenStreetMap XML buildings, assembled as OSM defines its areas.

A building is a closed way tagged ``building=*`` or a ``type=multipolygon`` relation whose outer
(and inner) rings may each be drawn with several ways, joined end to end (shapely ``linemerge``
and ``polygonize``). Extracts are often cut at a bounding box, and mappers leave rings open or
crossing: an open ring is closed, a crossing one made valid (both counted as repaired); a way
whose nodes are not in the file cannot be drawn and is dropped with its name and reason.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from scoutgcs.errors import MapError
from scoutgcs.geodata.buildings import Building, Tally, building_height, polygonal
from scoutgcs.geodata.georef import LON_MAX_DEG, check_lonlat_deg

if TYPE_CHECKING:
    import xml.etree.ElementTree as ET

    from shapely.geometry.base import BaseGeometry

__all__ = ["osm_buildings"]

Coord = tuple[float, float]


def _nodes(root: ET.Element, src: str) -> dict[str, Coord]:
    nodes: dict[str, Coord] = {}
    for node in root.iter("node"):
        ident = node.get("id", "?")
        values = []
        for key in ("lon", "lat"):
            text = node.get(key)
            if text is None:
                break  # a node without a position (deleted, or an osmChange stub): not drawable
            try:
                values.append(float(text))
            except ValueError:
                raise MapError(f"{src}: node {ident}: {key} {text!r} is not a number") from None
        if len(values) == 2:
            nodes[ident] = (values[0], values[1])
    if nodes:
        lon, lat = np.array(list(nodes.values())).T
        off = ~((np.abs(lat) <= 90.0) & (lon >= -180.0) & (lon <= LON_MAX_DEG))
        if off.any():
            i = int(np.argmax(off))
            check_lonlat_deg(lon[i : i + 1], lat[i : i + 1], f"{src}: node {list(nodes)[i]}")
    return nodes


def _tags(el: ET.Element) -> dict[str, str]:
    return {t.get("k", ""): t.get("v", "") for t in el.findall("tag")}


def _way_coords(way: ET.Element, nodes: dict[str, Coord]) -> tuple[list[Coord], list[str]]:
    """The way's positions, and the refs it names that the file does not hold."""
    refs = [nd.get("ref", "") for nd in way.findall("nd")]
    missing = [r for r in refs if r not in nodes]
    return [nodes[r] for r in refs if r in nodes], missing


def _closed_ring(coords: list[Coord], name: str, tally: Tally) -> BaseGeometry | None:
    from shapely.geometry import Polygon

    distinct = list(dict.fromkeys(coords))
    if len(distinct) < 3:
        tally.drop("ways with fewer than 3 distinct nodes", name)
        return None
    if coords[0] != coords[-1]:
        coords = [*coords, coords[0]]
        tally.repair("unclosed ways closed", name)
    return polygonal(Polygon(coords), name, tally)


def _rings(lines: list[list[Coord]], name: str, tally: Tally) -> BaseGeometry | None:
    """The area enclosed by ring pieces drawn as several ways (joined end to end)."""
    import shapely
    from shapely.geometry import LineString, Polygon
    from shapely.ops import linemerge, polygonize, unary_union

    pieces = [LineString(c) for c in lines if len(c) >= 2]
    if not pieces:
        return None
    merged = linemerge(pieces)
    faces = list(polygonize(unary_union(merged)))
    closed = shapely.get_parts(merged)
    open_rings = [g for g in closed if not g.is_ring and len(g.coords) >= 3]
    if open_rings:
        # A ring whose ways do not meet (a way missing or cut off): closed straight across.
        tally.repair("multipolygon rings with a gap closed", name)
        faces += [Polygon(g.coords) for g in open_rings]
    if not faces:
        return None
    area = unary_union([f if f.is_valid else shapely.make_valid(f) for f in faces])
    return polygonal(area, name, tally)


def _relation(
    rel: ET.Element,
    ways: dict[str, ET.Element],
    nodes: dict[str, Coord],
    name: str,
    tally: Tally,
) -> BaseGeometry | None:
    lines: dict[str, list[list[Coord]]] = {"outer": [], "inner": []}
    for member in rel.findall("member"):
        if member.get("type", "way") != "way":
            continue
        role = member.get("role") or "outer"
        if role not in lines:
            continue
        way = ways.get(member.get("ref", ""))
        if way is None:
            tally.drop("multipolygons with a member way missing from the file", name)
            return None
        coords, missing = _way_coords(way, nodes)
        if missing:
            tally.drop("multipolygons whose ways reference nodes missing from the file", name)
            return None
        lines[role].append(coords)
    outer = _rings(lines["outer"], name, tally)
    if outer is None:
        tally.drop("multipolygons without an outer ring", name)
        return None
    inner = _rings(lines["inner"], name, tally)
    area = outer if inner is None else outer.difference(inner)
    return polygonal(area, name, tally)


def osm_buildings(text: str, src: str) -> tuple[list[Building], Tally]:
    """Every building of an OSM XML document, and the account of what was repaired or dropped."""
    import xml.etree.ElementTree as ET

    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise MapError(f"{src}: not valid OSM XML ({exc})") from None
    nodes = _nodes(root, src)
    ways = {w.get("id", ""): w for w in root.iter("way")}
    members = {m.get("ref", "") for rel in root.iter("relation") for m in rel.findall("member")}
    tally = Tally()
    out: list[Building] = []
    for ident, way in ways.items():
        tags = _tags(way)
        if tags.get("building", "no") == "no":
            tally.ignored += ident not in members  # a ring of a relation is read with it
            continue
        name = f"way {ident}"
        coords, missing = _way_coords(way, nodes)
        if missing:
            tally.drop("ways referencing nodes missing from the file", name)
            continue
        geom = _closed_ring(coords, name, tally)
        if geom is not None:
            out.append(Building(geom, *building_height(tags, f"{src}: {name}"), name=name))
    for rel in root.iter("relation"):
        tags = _tags(rel)
        if tags.get("type") != "multipolygon" or tags.get("building", "no") == "no":
            tally.ignored += 1
            continue
        name = f"relation {rel.get('id', '?')}"
        geom = _relation(rel, ways, nodes, name, tally)
        if geom is not None:
            out.append(Building(geom, *building_height(tags, f"{src}: {name}"), name=name))
    return out, tally
