"""A QGroundControl TransectStyle ComplexItem (``survey``; ``CorridorScan`` later) around items we
planned ourselves.

QGC keeps a survey as its polygon and camera numbers plus the items it flies
(``TransectStyleComplexItem.Items``), and uploads those items as they are until the survey is
edited. Editing it (moving a vertex, changing the angle or spacing) makes QGC regenerate its own
lanes, which know nothing of the obstacles scoutgcs planned around. The keys and versions are the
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
