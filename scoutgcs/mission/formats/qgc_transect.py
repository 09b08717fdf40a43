"""A QGroundControl TransectStyle ComplexItem (``survey``; ``CorridorScan`` later) around items we
planned ourselves.

QGC keeps a survey as its polygon and camera numbers plus the items it flies
(``TransectStyleComplexItem.Items``), and uploads those items as they are until the survey is
edited. Editing it (moving a vertex, changing the angle or spacing) makes QGC regenerate its own
lanes, which know nothing of the obstacles scoutgcs planned around. A QGC survey holds one
polygon and no holes (``QGCMapPolygon::loadFromJson`` reads one array of vertices), so a
multi-polygon area is written as one survey per polygon, in flight order, when the flight does
all of one polygon's lanes before the next (:func:`survey_pieces`), and refused otherwise; the
.plan's note says that QGC shows a hole as ground to survey. The keys and versions are the
ones QGC's loaders read: ``SurveyComplexItem::_loadV4V5`` (version 5), ``TransectStyleComplexItem::
_load`` (version 2), ``CameraCalc::load`` (version 2, manual camera) and ``QGCMapPolygon::
loadFromJson``; the test suite holds that table.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

from scoutgcs.errors import MissionFormatError
from scoutgcs.mission.formats.options import TransectArea
from scoutgcs.mission.items import MavCmd, MavFrame, MissionItem

COMPLEX_ITEM_TYPE = "ComplexItem"
SURVEY_VERSION = 5
TRANSECT_VERSION = 2
CAMERA_CALC_VERSION = 2
MANUAL_CAMERA_NAME = "Manual (no camera specs)"
"""QGC's canonical manual camera (``CameraCalc::canonicalManualCameraName``): only the footprint
numbers, which is what we have (a field of view, not a sensor model)."""
ENTRY_LOCATION_TOP_LEFT = 0
SURVEY_CAMERA_COMMANDS = frozenset(
    {MavCmd.DO_SET_CAM_TRIGG_DIST, MavCmd.IMAGE_START_CAPTURE, MavCmd.DO_SET_CAM_TRIGG_INTERVAL}
)
_END_COMMANDS = frozenset({MavCmd.NAV_LAND, MavCmd.NAV_RETURN_TO_LAUNCH})

# QGC AltMode (QGroundControlQmlGlobal.h) for CameraCalc's DistanceMode.
_DISTANCE_MODE = {
    MavFrame.GLOBAL: 2,
    MavFrame.GLOBAL_INT: 2,
    MavFrame.GLOBAL_RELATIVE_ALT: 1,
    MavFrame.GLOBAL_RELATIVE_ALT_INT: 1,
    MavFrame.GLOBAL_TERRAIN_ALT: 4,
    MavFrame.GLOBAL_TERRAIN_ALT_INT: 4,
}


def survey_span(items: Sequence[MissionItem]) -> tuple[int, int]:
    """[start, end) of the items the ComplexItem wraps: after the take-off and its speed change,
    up to the final landing or return. Raises when there are no located items in between."""
    start = 0
    for index, item in enumerate(items):
        if item.command == MavCmd.DO_CHANGE_SPEED:
            start = index + 1
            break
        if item.command == MavCmd.NAV_TAKEOFF:
            start = index + 1
    end = len(items) - 1 if items and items[-1].command in _END_COMMANDS else len(items)
    if not any(it.located for it in items[start:end]):
        raise MissionFormatError(
            "--qgc-survey: the mission has no waypoints between its take-off and its end to "
            "wrap in a QGC survey"
        )
    return start, end


def _work_items(items: Sequence[MissionItem]) -> list[int]:
    """Indices of the located items where the survey works: reached with distance triggering
    on (a lane), or followed by a camera command before the next located item (a lane's entry,
    a hover picture)."""
    work: list[int] = []
    triggering = False
    last_located: int | None = None
    for index, item in enumerate(items):
        if item.located:
            if triggering:
                work.append(index)
            last_located = index
        elif item.command in SURVEY_CAMERA_COMMANDS:
            if last_located is not None and (not work or work[-1] != last_located):
                work.append(last_located)
            if item.command == MavCmd.DO_SET_CAM_TRIGG_DIST:
                triggering = item.param1 > 0
    return work


def _polygon_of(item: MissionItem, polygons: Sequence[Any]) -> int:
    """The polygon (index) holding ``item``, or the nearest one (a lane ends inside its polygon,
    at the edge margin; degrees are close enough to choose between polygons apart)."""
    from shapely.geometry import Point

    point = Point(item.lon_deg, item.lat_deg)
    return min(range(len(polygons)), key=lambda k: float(polygons[k].distance(point)))


def survey_pieces(
    items: Sequence[MissionItem], start: int, end: int, area: TransectArea
) -> list[tuple[int, int, int]]:
    """The span [start, end) cut into one (lo, hi, polygon index) per polygon flown, in flight
    order: a QGC survey holds one polygon, so a multi-polygon area is written as one survey per
    polygon (the index is into :meth:`TransectArea.polygons`). A polygon's piece ends with its
    last lane (and the camera commands after it); the way on to the next polygon goes with the
    next survey, as the way from the take-off to the first lane goes with the first.

    Raises when the flight goes back to a polygon it has left: its lanes are not one piece.
    """
    polygons = area.polygons()
    if len(polygons) == 1:
        return [(start, end, 0)]
    from shapely.geometry import Polygon

    shapes = [
        Polygon(
            [(lon, lat) for lat, lon in p.outline_deg],
            [[(b, a) for a, b in h] for h in p.holes_deg],
        )
        for p in polygons
    ]
    span = items[start:end]
    runs: list[tuple[int, int]] = []  # (polygon, index in span of its last work item)
    for index in _work_items(span):
        k = _polygon_of(span[index], shapes)
        if runs and runs[-1][0] == k:
            runs[-1] = (k, index)
            continue
        if any(polygon == k for polygon, _ in runs):
            raise MissionFormatError(
                f"--qgc-survey: {area.source} has {len(polygons)} polygons and the flight goes "
                f"back to polygon {k + 1} after polygon {runs[-1][0] + 1}, so its lanes cannot "
                "be one QGC survey item each (a QGC survey holds one polygon); write the plan "
                "without --qgc-survey, or survey each polygon on its own"
            )
        runs.append((k, index))
    if not runs:
        raise MissionFormatError(
            f"--qgc-survey: {area.source} has {len(polygons)} polygons and the mission takes no "
            "pictures to tell their lanes apart; write the plan without --qgc-survey"
        )
    pieces: list[tuple[int, int, int]] = []
    lo = start
    for n, (k, last) in enumerate(runs):
        hi = end
        if n + 1 < len(runs):
            hi = start + next((i for i in range(last + 1, len(span)) if span[i].located), len(span))
        pieces.append((lo, hi, k))
        lo = hi
    return pieces


def _camera_shots(items: Sequence[MissionItem], area: TransectArea) -> int:
    """Pictures the survey takes: one per capture item, plus the legs flown with distance
    triggering on, over the trigger distance (QGC shows this count; it flies nothing)."""
    import numpy as np

    from scoutgcs.mission.geo import GeoOrigin, geodetic2enu

    shots = sum(1 for it in items if it.command == MavCmd.IMAGE_START_CAPTURE)
    triggering = False
    legs: list[tuple[MissionItem, MissionItem]] = []
    previous: MissionItem | None = None
    for item in items:
        if item.command == MavCmd.DO_SET_CAM_TRIGG_DIST:
            triggering = item.param1 > 0
        elif item.located:
            if previous is not None and triggering:
                legs.append((previous, item))
            previous = item
    if area.trigger_distance_m > 0 and legs:
        first = legs[0][0]
        origin = GeoOrigin(first.lat_deg, first.lon_deg, 0.0)
        ends = np.array([[a.lat_deg, a.lon_deg, b.lat_deg, b.lon_deg] for a, b in legs])
        a_enu = geodetic2enu(ends[:, 0], ends[:, 1], 0.0, origin)[:, :2]
        b_enu = geodetic2enu(ends[:, 2], ends[:, 3], 0.0, origin)[:, :2]
        length_m = float(np.linalg.norm(b_enu - a_enu, axis=1).sum())
        shots += math.floor(length_m / area.trigger_distance_m) + 1
    return shots


def transect_item(
    items: Sequence[MissionItem],
    area: TransectArea,
    simple_item: Callable[[MissionItem, int], dict[str, Any]],
    first_jump_id: int,
) -> dict[str, Any]:
    """The ComplexItem dict for ``items`` (ours, flown as they are) over ``area``.

    ``simple_item(item, jump_id)`` writes one item as QGC's ``MissionItem::save`` does.
    """
    located = [it for it in items if it.located]
    frames = {MavFrame(it.frame) for it in located if it.frame in _DISTANCE_MODE}
    modes = {_DISTANCE_MODE[f] for f in frames}
    if len(modes) != 1:
        raise MissionFormatError(
            "--qgc-survey: a QGC survey flies one altitude frame; the survey's waypoints use "
            f"frames {sorted(int(f) for f in frames)}"
        )
    (distance_mode,) = modes
    camera_calc = {
        "version": CAMERA_CALC_VERSION,
        "CameraName": MANUAL_CAMERA_NAME,
        "DistanceMode": distance_mode,
        "DistanceToSurface": float(area.distance_to_surface_m),
        "AdjustedFootprintSide": float(area.spacing_m),
        "AdjustedFootprintFrontal": float(area.trigger_distance_m),
    }
    transect = {
        "version": TRANSECT_VERSION,
        "TurnAroundDistance": 0.0,
        "CameraTriggerInTurnAround": False,
        "HoverAndCapture": any(it.command == MavCmd.IMAGE_START_CAPTURE for it in items),
        "Refly90Degrees": False,
        "CameraShots": _camera_shots(items, area),
        "CameraCalc": camera_calc,
        "VisualTransectPoints": [[it.lat_deg, it.lon_deg] for it in located],
        "Items": [simple_item(it, first_jump_id + i) for i, it in enumerate(items)],
    }
    out: dict[str, Any] = {
        "type": COMPLEX_ITEM_TYPE,
        "complexItemType": area.kind,
        "TransectStyleComplexItem": transect,
    }
    if area.kind == "survey":
        out |= {
            "version": SURVEY_VERSION,
            "angle": float(area.angle_deg),
            "entryLocation": ENTRY_LOCATION_TOP_LEFT,
            "flyAlternateTransects": False,
            "splitConcavePolygons": True,
            "polygon": [[lat, lon] for lat, lon in area.outline_deg],
        }
    else:
        raise MissionFormatError(f"QGC ComplexItem {area.kind!r} is not written yet")
    return out
