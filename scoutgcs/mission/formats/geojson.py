"""GeoJSON (RFC 7946) FeatureCollection <-> :class:`Mission`, for GIS tools and web maps.

Features: the flight ``LineString`` ([lon, lat, alt AMSL] of the mission items that name a place,
the relative ones lifted by the home altitude when it is known), one ``Polygon`` per fence polygon
(for display), and one Feature per item of every list, with a ``Point`` where the item names a
place (:attr:`MissionItem.located`) and ``null`` geometry where it does not: DO_* and CONDITION_*
items, RTL, and a TAKEOFF or LAND at lat/lon 0,0 ("here"), which no map should draw at 0,0.
The item Features keep every wire field in their properties (x/y as degE7, params with null for
NaN), so reading the file back restores the Mission exactly; the display Features are ignored on
reading. A Point's third coordinate is the
item's z in its own frame (``frame``, ``alt_m``): not the ellipsoidal height RFC 7946 suggests,
which no autopilot flies by.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Any

from scoutgcs.config import GEOJSON_MATCH_TOL_DEG
from scoutgcs.errors import InputError, MissionFormatError
from scoutgcs.mission.fence import fence_shapes
from scoutgcs.mission.formats._util import integer, json_float, number
from scoutgcs.mission.formats.jsontext import json_object, parse_json_object
from scoutgcs.mission.formats.options import DEFAULT_OPTIONS, WriteOptions
from scoutgcs.mission.items import (
    Autopilot,
    MavCmd,
    MavFrame,
    Mission,
    MissionItem,
    MissionType,
    with_one_current,
)

SUFFIXES = (".geojson",)
HOLDS_FENCE = True
LISTS = (MissionType.MISSION, MissionType.FENCE, MissionType.RALLY)

FORMAT_VERSION = 1
MEMBER = "scoutgcs"
ROLE_ITEM = "mission_item"
ROLE_PATH = "flight_path"
ROLE_FENCE = "fence_polygon"
_LISTS = {"mission": MissionType.MISSION, "fence": MissionType.FENCE, "rally": MissionType.RALLY}
_WIRE_INT_FIELDS = ("seq", "frame", "command", "current", "autocontinue", "x", "y", "mission_type")


def _name(enum: type[MavCmd] | type[MavFrame], value: int) -> str:
    try:
        return enum(value).name
    except ValueError:
        return str(value)


def _amsl_m(item: MissionItem, mission: Mission) -> float:
    """The item's altitude above mean sea level, where the frame and the home allow it."""
    relative = item.frame in (MavFrame.GLOBAL_RELATIVE_ALT, MavFrame.GLOBAL_RELATIVE_ALT_INT)
    if relative and mission.has_home:
        return mission.home_alt_amsl_m + item.z
    return item.z


def _line_reference(flight: list[MissionItem]) -> str:
    """What the flight line's third coordinates are: AMSL, except that terrain-frame items can
    only give their height above the ground beneath (the mission holds no terrain model)."""
    terrain = (MavFrame.GLOBAL_TERRAIN_ALT, MavFrame.GLOBAL_TERRAIN_ALT_INT)
    if any(it.frame in terrain for it in flight):
        return "amsl; terrain-frame items: metres above the ground beneath"
    return "amsl"


def _item_feature(item: MissionItem, list_name: str) -> dict[str, Any]:
    geometry = None
    if item.located:
        geometry = {
            "type": "Point",
            "coordinates": [item.lon_deg, item.lat_deg, json_float(item.z)],
        }
    return {
        "type": "Feature",
        "geometry": geometry,
        "properties": {
            "role": ROLE_ITEM,
            "list": list_name,
            "command_name": _name(MavCmd, item.command),
            "frame_name": _name(MavFrame, item.frame),
            **{key: int(getattr(item, key)) for key in _WIRE_INT_FIELDS},
            "params": [json_float(p) for p in item.params],
            "z": json_float(item.z),
            "alt_m": json_float(item.z),
        },
    }


def dumps(
    mission: Mission, *, strict: bool = False, options: WriteOptions = DEFAULT_OPTIONS
) -> str:
    """The GeoJSON text for ``mission`` (every list; ``strict`` and ``options`` are unused)."""
    features: list[dict[str, Any]] = []
    flight = [it for it in mission.items if it.located]
    if len(flight) >= 2:
        features.append(
            {
                "type": "Feature",
                "geometry": {
                    "type": "LineString",
                    "coordinates": [
                        [it.lon_deg, it.lat_deg, json_float(_amsl_m(it, mission))] for it in flight
                    ],
                },
                "properties": {"role": ROLE_PATH, "altitude": _line_reference(flight)},
            }
        )
    for polygon in fence_shapes(mission.fence).polygons:
        ring = [[lon, lat] for lat, lon in polygon.vertices_deg]
        features.append(
            {
                "type": "Feature",
                "geometry": {"type": "Polygon", "coordinates": [[*ring, ring[0]]]},
                "properties": {"role": ROLE_FENCE, "inclusion": polygon.inclusion},
            }
        )
    for list_name, kind in _LISTS.items():
        features += [_item_feature(it, list_name) for it in mission.items_of(kind)]
    body = {
        "type": "FeatureCollection",
        MEMBER: {
            "version": FORMAT_VERSION,
            "autopilot": int(mission.autopilot),
            "home": [
                json_float(mission.home_lat_deg),
                json_float(mission.home_lon_deg),
                json_float(mission.home_alt_amsl_m),
            ],
        },
        "features": features,
    }
    return json.dumps(body, indent=2, allow_nan=False) + "\n"


def _read_item(index: int, feature: Mapping[str, Any], props: Mapping[str, Any]) -> MissionItem:
    where = f"feature {index} ({props.get('command_name', 'item')})"
    values = {}
    for key in _WIRE_INT_FIELDS:
        if key not in props:
            raise MissionFormatError(f"{where}: missing property {key!r}")
        values[key] = integer(props[key], f"{where} {key}")
    params = props.get("params")
    if not isinstance(params, list) or len(params) != 4:
        raise MissionFormatError(f"{where}: params must be a list of 4 numbers or nulls")
    p = [number(v, f"{where} params[{i}]", allow_null=True) for i, v in enumerate(params)]
    item = MissionItem(
        **values,
        param1=p[0],
        param2=p[1],
        param3=p[2],
        param4=p[3],
        z=number(props.get("z"), f"{where} z", allow_null=True),
    )
    try:
        item.validate()
    except MissionFormatError as exc:
        raise MissionFormatError(f"{where}: {str(exc).split(': ', 1)[-1]}") from None
    geometry = feature.get("geometry")
    if item.located or geometry is not None:
        coords = json_object(geometry, f"{where} geometry").get("coordinates")
        if not isinstance(coords, list) or len(coords) < 2:
            raise MissionFormatError(f"{where}: expected a Point [lon, lat, alt]")
        lon = number(coords[0], f"{where} longitude")
        lat = number(coords[1], f"{where} latitude")
        # Properties are authoritative; a moved Point means someone edited only half the item.
        if not (
            abs(lat - item.lat_deg) <= GEOJSON_MATCH_TOL_DEG
            and abs(lon - item.lon_deg) <= GEOJSON_MATCH_TOL_DEG
        ):
            raise MissionFormatError(
                f"{where}: Point ({lat}, {lon}) disagrees with its x/y properties "
                f"({item.lat_deg}, {item.lon_deg})"
            )
    return item


def _parse(text: str) -> Mission:
    root = parse_json_object(text, "a GeoJSON FeatureCollection")
    if root.get("type") != "FeatureCollection":
        raise MissionFormatError(f"type {root.get('type')!r} is not 'FeatureCollection'")
    if MEMBER not in root:
        raise MissionFormatError(f"no {MEMBER!r} member: not a mission written by scoutgcs")
    meta = json_object(root[MEMBER], MEMBER)
    if meta.get("version") != FORMAT_VERSION:
        raise MissionFormatError(
            f"{MEMBER} version {meta.get('version')!r} is not supported, expected {FORMAT_VERSION}"
        )
    try:
        autopilot = Autopilot(integer(meta.get("autopilot"), f"{MEMBER} autopilot"))
    except ValueError:
        raise MissionFormatError(f"{MEMBER} autopilot {meta.get('autopilot')!r} unknown") from None
    home_raw = meta.get("home")
    if not isinstance(home_raw, list) or len(home_raw) != 3:
        raise MissionFormatError(f"{MEMBER} home: expected [lat, lon, alt AMSL]")
    home = [number(v, f"{MEMBER} home", allow_null=True) for v in home_raw]
    features = root.get("features")
    if not isinstance(features, list):
        raise MissionFormatError("features: expected a JSON array")
    lists: dict[str, list[MissionItem]] = {name: [] for name in _LISTS}
    for index, feature_any in enumerate(features):
        feature = json_object(feature_any, f"feature {index}")
        props = json_object(feature.get("properties") or {}, f"feature {index} properties")
        if props.get("role") != ROLE_ITEM:
            continue
        list_name = props.get("list")
        if not isinstance(list_name, str) or list_name not in _LISTS:
            raise MissionFormatError(
                f"feature {index}: list {list_name!r} is not one of mission, fence, rally"
            )
        lists[str(list_name)].append(_read_item(index, feature, props))
    items, note = with_one_current(lists["mission"])  # the flag in a file is advisory
    return Mission(
        items=items,
        fence=tuple(lists["fence"]),
        rally=tuple(lists["rally"]),
        home_lat_deg=home[0],
        home_lon_deg=home[1],
        home_alt_amsl_m=home[2],
        autopilot=autopilot,
        extras={"notes": [note] if note else []},
    )


def loads(
    text: str, source_name: str = "<string>", *, autopilot: Autopilot | None = None
) -> Mission:
    """Parse GeoJSON written by :func:`dumps`; ``autopilot`` is ignored (the file names it)."""
    try:
        return _parse(text)
    except InputError as exc:
        raise type(exc)(f"{source_name}: {exc}") from None
