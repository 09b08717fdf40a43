"""Missions for scouting tasks: a verified task flight plus what to do at its vertices.

The path becomes items through the one expansion (:func:`scoutgcs.app.outputs.build_mission`,
camera off), then task actions are put in: DO_SET_CAM_TRIGG_DIST on where a survey lane starts
and off where it ends (so transits take no pictures), each with param3 = 1 so the camera also takes
one picture right there, as QGroundControl writes a survey (ArduPilot triggers once immediately;
:mod:`scoutgcs.tasks.photos` models the rule), a hold and IMAGE_START_CAPTURE for a hover
picture or a site photo, a hold for a loiter. Items are renumbered after insertion.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

from scoutgcs.config import MissionSettings

if TYPE_CHECKING:
    from scoutgcs.maps.base import ObstacleMap
    from scoutgcs.mission.geo import GeoOrigin
    from scoutgcs.mission.items import Mission, MissionItem
    from scoutgcs.trajectory import FloatArray

CAPTURE_ALL_CAMERAS = 0.0
"""IMAGE_START_CAPTURE param1 (target camera id): 0 addresses every camera."""
CAPTURE_SINGLE_IMAGE = 1.0
"""IMAGE_START_CAPTURE param3 (total images): one picture, param2 (interval) 0."""
TRIGGER_ONCE_NOW = 1.0
"""DO_SET_CAM_TRIGG_DIST param3: 1 = also take one picture as the item runs (lane entry, exit)."""


@dataclass(frozen=True)
class VertexAction:
    """What the vehicle does on reaching a path vertex: hold there, then run commands."""

    hold_s: float = 0.0
    photo: bool = False
    camera_trigger_m: float | None = None
    """Start distance triggering with this spacing (0 stops it)."""


def lane_actions(
    work_leg: Sequence[bool], trigger_distance_m: float | Sequence[float]
) -> dict[int, VertexAction]:
    """Camera on at each vertex where work legs begin, off where they end (vertex index); the
    distance is one for all lanes, or one per run of work legs in order."""
    actions: dict[int, VertexAction] = {}
    previous = False
    runs = 0
    for j, working in enumerate([*work_leg, False]):
        if working and not previous:
            distance_m = (
                trigger_distance_m
                if isinstance(trigger_distance_m, (int, float))
                else trigger_distance_m[runs]
            )
            runs += 1
            actions[j] = VertexAction(camera_trigger_m=float(distance_m))
        elif previous and not working:
            actions[j] = VertexAction(camera_trigger_m=0.0)
        previous = working
    return actions


def task_mission(
    path_enu: FloatArray,
    actions: Mapping[int, VertexAction],
    origin: GeoOrigin,
    settings: MissionSettings,
    *,
    obstacle_map: ObstacleMap | None,
    ceiling_m: float,
) -> tuple[Mission, tuple[str, ...]]:
    """The mission flying ``path_enu`` with ``actions`` keyed by path vertex (0 = take-off)."""
    from scoutgcs.app.outputs import build_mission
    from scoutgcs.mission.items import (
        Autopilot,
        MavCmd,
        MavFrame,
        Mission,
        MissionItem,
        wire_float,
    )

    base, notes = build_mission(
        path_enu,
        origin,
        dataclasses.replace(settings, camera=False),
        obstacle_map=obstacle_map,
        ceiling_m=ceiling_m,
    )

    def command(cmd: MavCmd, *params: float) -> MissionItem:
        p = [wire_float(v) for v in (*params, 0.0, 0.0, 0.0, 0.0)[:4]]
        return MissionItem(0, MavFrame.MISSION, cmd, 0, 1, p[0], p[1], p[2], p[3])

    def extra(action: VertexAction) -> list[MissionItem]:
        out: list[MissionItem] = []
        if action.photo:
            out.append(
                command(MavCmd.IMAGE_START_CAPTURE, CAPTURE_ALL_CAMERAS, 0.0, CAPTURE_SINGLE_IMAGE)
            )
        if action.camera_trigger_m is not None:
            out.append(
                command(
                    MavCmd.DO_SET_CAM_TRIGG_DIST, action.camera_trigger_m, 0.0, TRIGGER_ONCE_NOW
                )
            )
        return out

    items: list[MissionItem] = []
    vertex = 0
    # ArduPilot's seq 0 is the home placeholder, not a path vertex.
    skip_home = base.autopilot == Autopilot.ARDUPILOT
    for index, item in enumerate(base.items):
        if index == 0 and skip_home:
            items.append(item)
            continue
        if item.command == MavCmd.NAV_WAYPOINT:
            vertex += 1
            action = actions.get(vertex)
            if action is not None and action.hold_s > 0:
                item = dataclasses.replace(item, param1=wire_float(action.hold_s))
            items.append(item)
            if action is not None:
                items.extend(extra(action))
            continue
        items.append(item)
        if item.command == MavCmd.DO_CHANGE_SPEED and 0 in actions:
            items.extend(extra(actions[0]))
    renumbered = tuple(
        dataclasses.replace(it, seq=i, current=1 if i == 0 else 0) for i, it in enumerate(items)
    )
    mission = Mission(
        items=renumbered,
        fence=base.fence,
        rally=base.rally,
        home_lat_deg=base.home_lat_deg,
        home_lon_deg=base.home_lon_deg,
        home_alt_amsl_m=base.home_alt_amsl_m,
        autopilot=base.autopilot,
    )
    return mission, notes
