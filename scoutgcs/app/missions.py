"""Missions from the flight plan: one sortie, one :class:`Mission` (items, geofence, rally).

Here the planning half meets the mission half. A sortie's polyline, in the plan's local frame,
takes its relative altitudes from its home (the take-off point on the ground: the vehicle
measures them from where it stands) and is expanded by the one expansion
(:func:`scoutgcs.mission.items.expand_mission`), and then the job's vertex actions are put in:
DO_SET_CAM_TRIGG_DIST on where a survey lane starts and off where it ends (so transits take no
pictures), each with param3 = 1 so the camera also takes one picture right there, as
QGroundControl writes a survey (ArduPilot triggers once immediately; :mod:`scoutgcs.tasks.photos`
models the rule), a hold and IMAGE_START_CAPTURE for a hover picture or a site photo, a hold for a
loiter, the heading (CONDITION_YAW on ArduPilot, the waypoints' yaw on PX4) and a gimbal pitch
(DO_MOUNT_CONTROL on ArduPilot, DO_GIMBAL_MANAGER_PITCHYAW on PX4) where an inspection faces
the camera at a wall. Items are renumbered after insertion. The geofence and rally points stay
in the map's frame, placed by the plan's origin.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from scoutgcs.app.flightplan import Home, VertexAction
from scoutgcs.config import TRIGGER_ONCE_NOW, MissionSettings
from scoutgcs.errors import InputError
from scoutgcs.trajectory import FloatArray

if TYPE_CHECKING:
    from scoutgcs.app.flightplan import FlightPlan, Sortie
    from scoutgcs.maps.base import ObstacleMap
    from scoutgcs.mission.geo import GeoOrigin
    from scoutgcs.mission.items import Mission, MissionItem
    from scoutgcs.terrain_follow import TerrainFollowing

__all__ = [
    "CAPTURE_ALL_CAMERAS",
    "CAPTURE_SINGLE_IMAGE",
    "check_rally_points",
    "lane_actions",
    "mission_for_path_file",
    "sortie_mission",
]

CAPTURE_ALL_CAMERAS = 0.0
"""IMAGE_START_CAPTURE param1 (target camera id): 0 addresses every camera."""
CAPTURE_SINGLE_IMAGE = 1.0
"""IMAGE_START_CAPTURE param3 (total images): one picture, param2 (interval) 0."""
YAW_ABSOLUTE = 0.0
"""CONDITION_YAW param4: the angle is a heading (clockwise from north), not an offset."""
MOUNT_MODE_MAVLINK_TARGETING = 2.0
"""DO_MOUNT_CONTROL param7 (MAV_MOUNT_MODE): point where the pitch and yaw given say."""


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


def _mission(
    points_m: FloatArray,
    home: Home,
    origin: GeoOrigin,
    settings: MissionSettings,
    actions: Mapping[int, VertexAction],
    *,
    obstacle_map: ObstacleMap | None,
    ceiling_m: float,
    terrain: TerrainFollowing | None = None,
) -> tuple[Mission, tuple[str, ...]]:
    """The mission flying ``points_m`` from ``home`` (the ground under its first vertex) with
    ``actions`` keyed by vertex; in the terrain frame ``terrain`` (the ground the autopilot
    follows, in home's frame) adds the items that keep its climb and floor limits."""
    from scoutgcs.mission.fence import geofence_from_heightmap, rally_for_settings
    from scoutgcs.mission.geo import GeoOrigin
    from scoutgcs.mission.items import expand_mission

    pts = np.asarray(points_m, dtype=np.float64).reshape(-1, 3)
    ground_m: FloatArray | None = None
    if obstacle_map is not None and obstacle_map.has_terrain:
        ground_m = obstacle_map.ground_at_m(pts[:, :2]) - home.position_m[2]
    elif home.position_m[2] != 0.0:
        ground_m = np.full(len(pts), -home.position_m[2])
    notes: tuple[str, ...] = ()
    fence_items: tuple[MissionItem, ...] = ()
    if obstacle_map is not None:
        check_rally_points(settings, obstacle_map, ceiling_m, pts)
    if settings.fence and obstacle_map is None:
        notes = ("no map to draw a geofence from: the mission has none",)
    elif settings.fence and obstacle_map is not None:
        fence = geofence_from_heightmap(
            obstacle_map.heightmap_m, obstacle_map.grid, origin, settings, ceiling_m, path_enu=pts
        )
        fence_items = tuple(fence.items)
        notes = tuple(fence.notes)
    # Relative altitudes count from home: the frame's origin raised to home's altitude, every z
    # lowered by as much (latitudes and longitudes stay those of the plan's own frame).
    home_z_m = home.position_m[2]
    at_home = GeoOrigin(origin.lat_deg, origin.lon_deg, origin.alt_amsl_m + home_z_m)
    base = expand_mission(
        pts - np.array([0.0, 0.0, home_z_m]),
        at_home,
        settings,
        fence=fence_items,
        rally=rally_for_settings(origin, settings),
        ground_m=ground_m,
        terrain=terrain,
    )
    return _with_actions(base, actions), notes


def check_rally_points(
    settings: MissionSettings, obstacle_map: ObstacleMap, ceiling_m: float, path_enu: FloatArray
) -> None:
    """Every rally point inside the map and, with a geofence, inside its boundary and outside
    its exclusions: a vehicle sent to a rally point beyond the fence breaches it on the way."""
    if not settings.rally_points_m:
        return
    from shapely.geometry import Point, Polygon

    from scoutgcs.errors import ConfigError
    from scoutgcs.mission.fence import fence_outlines_m

    x0, y0, x1, y1 = obstacle_map.grid.bounds_m
    outlines = (
        fence_outlines_m(obstacle_map.heightmap_m, obstacle_map.grid, settings, ceiling_m, path_enu)
        if settings.fence
        else None
    )
    for index, point in enumerate(settings.rally_points_m):
        x, y = float(point[0]), float(point[1])
        where = f"--rally {x:g},{y:g} (rally point {index + 1})"
        if not (x0 <= x <= x1 and y0 <= y <= y1):
            raise ConfigError(
                f"{where} is outside the map [{x0:.2f}, {x1:.2f}] x [{y0:.2f}, {y1:.2f}] m"
            )
        if outlines is None:
            continue
        if not Polygon(outlines.boundary_m).covers(Point(x, y)):
            raise ConfigError(f"{where} is outside the geofence (the map less --fence-margin)")
        if any(Polygon(o).contains(Point(x, y)) for o in outlines.exclusions_m):
            raise ConfigError(f"{where} is inside a geofence exclusion (an obstacle too tall)")


def _with_actions(base: Mission, actions: Mapping[int, VertexAction]) -> Mission:
    from scoutgcs.mission.items import Autopilot, MavCmd, MavFrame, Mission, MissionItem, wire_float

    if not actions:
        return base

    def command(cmd: MavCmd, *params: float) -> MissionItem:
        p = [wire_float(v) for v in (*params, 0.0, 0.0, 0.0, 0.0)[:4]]
        return MissionItem(0, MavFrame.MISSION, cmd, 0, 1, p[0], p[1], p[2], p[3])

    def extra(action: VertexAction) -> list[MissionItem]:
        out: list[MissionItem] = []
        if action.gimbal_pitch_deg is not None:
            out.append(gimbal_pitch(action.gimbal_pitch_deg))
        if action.yaw_deg is not None and not px4:
            out.append(command(MavCmd.CONDITION_YAW, action.yaw_deg, 0.0, 0.0, YAW_ABSOLUTE))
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

    def gimbal_pitch(pitch_deg: float) -> MissionItem:
        # ArduPilot: DO_MOUNT_CONTROL (pitch, roll, yaw; param7 the mount mode); PX4: the gimbal
        # manager's pitch and yaw (yaw 0: ahead, in the vehicle frame).
        if base.autopilot == Autopilot.ARDUPILOT:
            item = command(MavCmd.DO_MOUNT_CONTROL, pitch_deg, 0.0, 0.0)
            return dataclasses.replace(item, z=MOUNT_MODE_MAVLINK_TARGETING)
        return command(MavCmd.DO_GIMBAL_MANAGER_PITCHYAW, pitch_deg, 0.0)

    items: list[MissionItem] = []
    vertex = 0
    # ArduPilot's seq 0 is the home placeholder, not a path vertex.
    skip_home = base.autopilot == Autopilot.ARDUPILOT
    px4 = base.autopilot == Autopilot.PX4
    # PX4 missions take no CONDITION_YAW: the heading goes into the yaw (param4) of the waypoint
    # that ends each leg, from the last heading set until the camera is switched off.
    yaw_now: float | None = None

    def follow_yaw(action: VertexAction | None) -> None:
        nonlocal yaw_now
        if action is not None and action.yaw_deg is not None:
            yaw_now = action.yaw_deg
        if action is not None and action.camera_trigger_m == 0.0:
            yaw_now = None

    for index, item in enumerate(base.items):
        if index == 0 and skip_home:
            items.append(item)
            continue
        if item.command == MavCmd.NAV_WAYPOINT:
            vertex += 1
            action = actions.get(vertex)
            if action is not None and action.hold_s > 0:
                item = dataclasses.replace(item, param1=wire_float(action.hold_s))
            if px4 and yaw_now is not None:
                item = dataclasses.replace(item, param4=wire_float(yaw_now))
            items.append(item)
            if action is not None:
                items.extend(extra(action))
            follow_yaw(action)
            continue
        items.append(item)
        if item.command == MavCmd.DO_CHANGE_SPEED and 0 in actions:
            items.extend(extra(actions[0]))
            follow_yaw(actions[0])
    renumbered = tuple(
        dataclasses.replace(it, seq=i, current=1 if i == 0 else 0) for i, it in enumerate(items)
    )
    return Mission(
        items=renumbered,
        fence=base.fence,
        rally=base.rally,
        home_lat_deg=base.home_lat_deg,
        home_lon_deg=base.home_lon_deg,
        home_alt_amsl_m=base.home_alt_amsl_m,
        autopilot=base.autopilot,
    )


def sortie_mission(
    plan: FlightPlan, sortie: Sortie, settings: MissionSettings | None = None
) -> tuple[Mission, tuple[str, ...]]:
    """The mission that flies ``sortie`` of ``plan`` from its home, and notes (geofence).

    A route keeps the mission's own camera setting (triggering along the whole flight); a task's
    camera is switched by its vertex actions only.
    """
    chosen = settings or plan.mission
    if plan.origin is None or sortie.home.geo is None:
        raise InputError(
            "a mission file needs the map's geodetic origin "
            "(--origin LAT,LON,ALT or [origin] in the scenario)"
        )
    if plan.job != "route":
        chosen = dataclasses.replace(chosen, camera=False)
    terrain = None
    m = plan.map
    if chosen.alt_frame == "terrain" and m is not None and m.has_terrain:
        from scoutgcs.terrain_follow import TerrainFollowing

        limits = plan.vehicle_limits
        terrain = TerrainFollowing(
            m.ground - sortie.home.position_m[2],
            m.grid,
            limits.max_climb_slope,
            limits.min_agl_floor_m(plan.settings.scout_height_m),
        )
    return _mission(
        sortie.points_m,
        sortie.home,
        plan.origin,
        chosen,
        sortie.actions,
        obstacle_map=plan.map,
        ceiling_m=plan.vehicle_limits.max_alt_m,
        terrain=terrain,
    )


def mission_for_path_file(
    path: str | Path, origin: GeoOrigin | None, settings: MissionSettings
) -> tuple[Mission, tuple[str, ...]]:
    """The mission for a path ``.json`` file: its own origin unless ``origin`` is given, its
    recorded home (older files: the first waypoint on the origin's ground), and the geofence
    from the map it names (resolved against the file's folder)."""
    from scoutgcs.app.georoute import load_map_for_path
    from scoutgcs.app.pathfile import read_path_json
    from scoutgcs.config import VehicleLimits
    from scoutgcs.maps import resolve_map_source
    from scoutgcs.mission.geo import GeoOrigin, enu2geodetic

    pf = read_path_json(path)
    chosen = origin if origin is not None else pf.origin
    if chosen is None:
        raise InputError(
            f"{path}: the path file has no origin; give --origin LAT,LON,ALT to place it on Earth"
        )
    obstacle_map = None
    if pf.map is not None and settings.fence:
        folder = Path(path).resolve().parent
        obstacle_map = load_map_for_path(
            resolve_map_source(pf.map.source, folder),
            pf.map.resolution_m,
            (chosen.lat_deg, chosen.lon_deg, chosen.alt_amsl_m),
            pf.waypoints_m,
            None if pf.map.ground is None else resolve_map_source(pf.map.ground, folder),
            ground_recorded=pf.map.ground_recorded,
        )
    first = pf.waypoints_m[0]
    home_m = pf.home_m or (float(first[0]), float(first[1]), 0.0)
    lat, lon, _ = enu2geodetic(np.asarray(home_m, dtype=np.float64), chosen)
    home = Home(home_m, GeoOrigin(float(lat), float(lon), chosen.alt_amsl_m + home_m[2]))
    ceiling_m = pf.settings.max_alt_m if pf.settings is not None else VehicleLimits().max_alt_m
    return _mission(
        pf.waypoints_m, home, chosen, settings, {}, obstacle_map=obstacle_map, ceiling_m=ceiling_m
    )
