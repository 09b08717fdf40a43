"""Hand-made missions and maps for the ``scoutgcs check`` tests: each mission item written
out by hand (not through the planner's expansion), at local east/north metres from an origin."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from scoutgcs.mission.formats import write_mission
from scoutgcs.mission.geo import GeoOrigin, enu2geodetic
from scoutgcs.mission.items import (
    Autopilot,
    MavCmd,
    MavFrame,
    Mission,
    MissionItem,
    MissionType,
    deg2e7,
)

ORIGIN = GeoOrigin(47.3977, 8.5456, 488.0)
ORIGIN_FLAG = "47.3977,8.5456,488"


def latlon(x_m: float, y_m: float, origin: GeoOrigin = ORIGIN) -> tuple[float, float]:
    lat, lon, _ = enu2geodetic(np.array([x_m, y_m, 0.0]), origin)
    return float(lat), float(lon)  # type: ignore[arg-type]


def _item(
    seq: int,
    command: int,
    frame: int,
    x_m: float = 0.0,
    y_m: float = 0.0,
    z: float = 0.0,
    *,
    params: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0),
    origin: GeoOrigin = ORIGIN,
    located: bool = True,
    mission_type: int = MissionType.MISSION,
) -> MissionItem:
    lat, lon = latlon(x_m, y_m, origin) if located else (0.0, 0.0)
    return MissionItem(
        seq=seq,
        frame=frame,
        command=command,
        current=int(seq == 0),
        param1=params[0],
        param2=params[1],
        param3=params[2],
        param4=params[3],
        x=deg2e7(lat),
        y=deg2e7(lon),
        z=z,
        mission_type=mission_type,
    )


def hand_mission(
    waypoints_m: Sequence[tuple[float, float, float]],
    *,
    home_m: tuple[float, float] = (0.0, 0.0),
    home_amsl_m: float | None = None,
    frame: int = MavFrame.GLOBAL_RELATIVE_ALT,
    takeoff_z: float | None = None,
    end: str | None = "land",
    origin: GeoOrigin = ORIGIN,
    fence_square_m: tuple[float, float, float, float] | None = None,
    rally_m: Sequence[tuple[float, float]] = (),
    speed_m_s: float | None = None,
) -> Mission:
    """An ArduPilot mission: home, NAV_TAKEOFF to the first waypoint's z, [DO_CHANGE_SPEED], a
    NAV_WAYPOINT per point (z in ``frame``), then NAV_LAND at the last point or RTL; optionally an
    inclusion fence (x0, y0, x1, y1) and rally points, all in local metres from ``origin``."""
    home_alt = origin.alt_amsl_m if home_amsl_m is None else home_amsl_m
    items = [_item(0, MavCmd.NAV_WAYPOINT, MavFrame.GLOBAL, *home_m, home_alt, origin=origin)]
    first_z = waypoints_m[0][2] if takeoff_z is None else takeoff_z
    items.append(
        _item(1, MavCmd.NAV_TAKEOFF, frame, *home_m, first_z, origin=origin, located=False)
    )
    if speed_m_s is not None:
        items.append(
            _item(
                len(items),
                MavCmd.DO_CHANGE_SPEED,
                MavFrame.MISSION,
                params=(1.0, speed_m_s, -1.0, 0.0),
                located=False,
            )
        )
    for x, y, z in waypoints_m:
        items.append(_item(len(items), MavCmd.NAV_WAYPOINT, frame, x, y, z, origin=origin))
    if end == "land":
        x, y, _ = waypoints_m[-1]
        items.append(_item(len(items), MavCmd.NAV_LAND, frame, x, y, 0.0, origin=origin))
    elif end == "rtl":
        items.append(
            _item(len(items), MavCmd.NAV_RETURN_TO_LAUNCH, MavFrame.MISSION, located=False)
        )
    fence: list[MissionItem] = []
    if fence_square_m is not None:
        x0, y0, x1, y1 = fence_square_m
        for k, (x, y) in enumerate(((x0, y0), (x1, y0), (x1, y1), (x0, y1))):
            fence.append(
                _item(
                    k,
                    MavCmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION,
                    MavFrame.GLOBAL,
                    x,
                    y,
                    params=(4.0, 0.0, 0.0, 0.0),
                    origin=origin,
                    mission_type=MissionType.FENCE,
                )
            )
    rally = [
        _item(
            k,
            MavCmd.NAV_RALLY_POINT,
            MavFrame.GLOBAL_RELATIVE_ALT,
            x,
            y,
            30.0,
            origin=origin,
            mission_type=MissionType.RALLY,
        )
        for k, (x, y) in enumerate(rally_m)
    ]
    hlat, hlon = latlon(*home_m, origin)
    return Mission(
        items=tuple(items),
        fence=tuple(fence),
        rally=tuple(rally),
        home_lat_deg=hlat,
        home_lon_deg=hlon,
        home_alt_amsl_m=home_alt,
        autopilot=Autopilot.ARDUPILOT,
    )


def write(path: Path, mission: Mission) -> str:
    write_mission(path, mission)
    return str(path)


def box_map(
    path: Path,
    size_cells: tuple[int, int] = (60, 60),
    box_cells: tuple[int, int, int, int] = (25, 25, 35, 35),
    height_m: float = 60.0,
    resolution_m: float = 1.0,
) -> str:
    """A flat ``.npz`` height map with one box (ix0, iy0, ix1, iy1 cells, half-open)."""
    heights = np.zeros(size_cells)
    x0, y0, x1, y1 = box_cells
    heights[x0:x1, y0:y1] = height_m
    np.savez(path, heightmap_m=heights, resolution_m=np.float64(resolution_m))
    return str(path)
