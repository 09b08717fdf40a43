"""Pictures and facade coverage read back from a written QGC ``.plan``, sharing no planner code.

The file is read with json; waypoints are placed in the map's local frame with pymap3d from the
origin the mission was written with; pictures are taken every trigger distance along the flown
legs while DO_SET_CAM_TRIGG_DIST is on, at the heading of the last CONDITION_YAW and the pitch of
the last DO_MOUNT_CONTROL / DO_GIMBAL_MANAGER_PITCHYAW (on PX4 the heading is the yaw of the
waypoint that ends the leg). A facade point of a box building counts
as covered when enough pictures see it: in the field of view, in front of its wall at most 45 deg
off square, within range, and no column of the map reaching the line of sight.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pymap3d

WAYPOINT, CONDITION_YAW, MOUNT_CONTROL, TRIGGER_DISTANCE, GIMBAL_PITCHYAW = 16, 115, 205, 206, 1000
FRAME_GLOBAL, FRAME_RELATIVE = 0, 3


@dataclass(frozen=True)
class PlanPhotos:
    waypoints_m: np.ndarray
    """(N, 3) local x, y, z of every NAV_WAYPOINT, in order."""
    photos_m: np.ndarray
    """(P, 3) picture positions."""
    heading_deg: np.ndarray
    pitch_deg: np.ndarray
    camera_on_m: np.ndarray
    """(S, 3) points every 0.5 m along the legs flown with the camera on."""


def read_plan_photos(path: Path, origin: tuple[float, float, float]) -> PlanPhotos:
    doc = json.loads(Path(path).read_text())
    mission = doc["mission"]
    home_alt = float(mission["plannedHomePosition"][2])
    lat0, lon0, alt0 = origin
    pts: list[np.ndarray] = []
    state: list[tuple[float | None, float, float]] = []  # per waypoint: trigger, heading, pitch
    trigger: float | None = None
    heading = pitch = 0.0
    wp_yaw: list[float | None] = []  # PX4: the heading of the leg a waypoint ends
    for item in mission["items"]:
        cmd, p = item.get("command"), item.get("params", [])
        if cmd == WAYPOINT:
            alt = float(p[6]) + (home_alt if item["frame"] == FRAME_RELATIVE else 0.0)
            e, n, u = pymap3d.geodetic2enu(float(p[4]), float(p[5]), alt, lat0, lon0, alt0)
            pts.append(np.array([e, n, u]))
            state.append((trigger, heading, pitch))
            wp_yaw.append(None if p[3] is None else float(p[3]))
        elif cmd == TRIGGER_DISTANCE:
            trigger = float(p[0]) if float(p[0]) > 0 else None
        elif cmd == CONDITION_YAW:
            heading = float(p[0])
        elif cmd in (MOUNT_CONTROL, GIMBAL_PITCHYAW):
            pitch = float(p[0])
        if cmd != WAYPOINT and state:  # commands after a waypoint act from that waypoint on
            state[-1] = (trigger, heading, pitch)
    wp = np.array(pts)
    yaw_items = any(item.get("command") == CONDITION_YAW for item in mission["items"])
    photos, heads, pitches, on = [], [], [], []
    next_at = 0.0
    prev_trigger: float | None = None
    for k in range(len(wp) - 1):
        trig, head, pit = state[k]
        if not yaw_items and wp_yaw[k + 1] is not None:
            head = float(wp_yaw[k + 1])  # type: ignore[arg-type]
        if trig is not None and prev_trigger is None:
            next_at = 0.0
        prev_trigger = trig
        if trig is None:
            continue
        leg = wp[k + 1] - wp[k]
        length = float(np.linalg.norm(leg))
        for t in np.arange(0.0, length, 0.5):
            on.append(wp[k] + leg * t / max(length, 1e-9))
        while next_at <= length:
            photos.append(wp[k] + leg * next_at / max(length, 1e-9))
            heads.append(head)
            pitches.append(pit)
            next_at += trig
        next_at -= length
    return PlanPhotos(
        wp,
        np.array(photos).reshape(-1, 3),
        np.array(heads),
        np.array(pitches),
        np.array(on).reshape(-1, 3),
    )


def box_facade_coverage(
    photos: PlanPhotos,
    box_m: tuple[float, float, float, float],
    height_m: float,
    heights: np.ndarray,
    resolution_m: float,
    *,
    hfov_deg: float,
    vfov_deg: float,
    need: int,
    max_range_m: float,
    max_incidence_deg: float = 45.0,
) -> dict[str, float]:
    """Share of each side (south, east, north, west) of the box seen by ``need`` pictures."""
    x0, y0, x1, y1 = box_m
    sides = {
        "south": ((x0, y0), (x1, y0), (0.0, -1.0)),
        "east": ((x1, y0), (x1, y1), (1.0, 0.0)),
        "north": ((x1, y1), (x0, y1), (0.0, 1.0)),
        "west": ((x0, y1), (x0, y0), (-1.0, 0.0)),
    }
    own = np.zeros_like(heights, dtype=bool)
    i0, i1 = round(x0 / resolution_m), round(x1 / resolution_m)
    j0, j1 = round(y0 / resolution_m), round(y1 / resolution_m)
    own[i0:i1, j0:j1] = True
    tops = np.where(own, -np.inf, heights)
    out: dict[str, float] = {}
    pch = np.radians(photos.pitch_deg)
    for name, (a, b, normal) in sides.items():
        a_, b_ = np.array(a), np.array(b)
        length = float(np.linalg.norm(b_ - a_))
        s = np.arange(0.25, length, 0.5)
        z = np.arange(0.25, height_m, 0.5)
        base = a_ + np.outer(s / length, b_ - a_)
        q = np.column_stack([np.repeat(base, len(z), axis=0), np.tile(z, len(base))])
        count = np.zeros(len(q), dtype=int)
        for k, p in enumerate(photos.photos_m):
            v = q - p  # from the camera to the point
            dist = np.linalg.norm(v, axis=1)
            facing = (p[:2] - q[:, :2]) @ np.array(normal) > 0
            bearing = np.degrees(np.arctan2(v[:, 0], v[:, 1]))
            dyaw = (bearing - photos.heading_deg[k] + 180.0) % 360.0 - 180.0
            elev = np.degrees(np.arctan2(v[:, 2], np.linalg.norm(v[:, :2], axis=1)))
            dpitch = elev - math.degrees(pch[k])
            square_on = -(v[:, :2] @ np.array(normal)) / np.maximum(dist, 1e-9)
            ok = facing & (dist <= max_range_m) & (np.abs(dyaw) <= hfov_deg / 2)
            ok &= square_on >= math.cos(math.radians(max_incidence_deg))
            ok &= np.abs(dpitch) <= vfov_deg / 2
            idx = np.flatnonzero(ok)
            if not len(idx):
                continue
            n = max(2, int(dist[idx].max() / (resolution_m / 2)))
            t = np.linspace(0, 1, n)[1:-1]
            line = p[None, None, :] + t[None, :, None] * (q[idx] - p)[:, None, :]
            ci = np.clip((line[..., 0] / resolution_m).astype(int), 0, heights.shape[0] - 1)
            cj = np.clip((line[..., 1] / resolution_m).astype(int), 0, heights.shape[1] - 1)
            clear = ~np.any(tops[ci, cj] >= line[..., 2], axis=1)
            count[idx[clear]] += 1
        out[name] = float(np.mean(count >= need))
    return out


def nadir_coverage(
    photos: PlanPhotos,
    centre_m: list[tuple[float, float]],
    width_m: float,
    heights: np.ndarray,
    resolution_m: float,
    *,
    height_m: float,
    clearance_m: float,
    hfov_deg: float,
    vfov_deg: float,
) -> float:
    """Share of a corridor's flyable cells (lower than the height less the clearance) inside
    some nadir picture's ground footprint, each picture aligned with the leg it was taken on."""
    from shapely import contains_xy
    from shapely.geometry import LineString

    area = LineString(centre_m).buffer(width_m / 2, cap_style="flat")
    ix, iy = np.meshgrid(np.arange(heights.shape[0]), np.arange(heights.shape[1]), indexing="ij")
    cx, cy = (ix + 0.5) * resolution_m, (iy + 0.5) * resolution_m
    flyable = contains_xy(area, cx, cy) & (heights + clearance_m <= height_m)
    x0, y0, x1, y1 = area.bounds
    box_cells = (cx >= x0 - 50) & (cx <= x1 + 50) & (cy >= y0 - 50) & (cy <= y1 + 50)
    cx, cy, flyable = cx[box_cells], cy[box_cells], flyable[box_cells]
    seen = np.zeros_like(flyable)
    half_across = height_m * math.tan(math.radians(hfov_deg / 2))
    half_along = height_m * math.tan(math.radians(vfov_deg / 2))
    wp = photos.waypoints_m[:, :2]
    legs = wp[1:] - wp[:-1]
    lengths = np.linalg.norm(legs, axis=1)
    for p in photos.photos_m:
        # The leg the picture lies on gives the track direction.
        rel = p[:2] - wp[:-1]
        t = np.clip(np.einsum("ij,ij->i", rel, legs) / np.maximum(lengths**2, 1e-12), 0, 1)
        off = np.linalg.norm(rel - t[:, None] * legs, axis=1) + 1e9 * (lengths == 0)
        k = int(np.argmin(off))
        u = legs[k] / lengths[k]
        rx, ry = cx - p[0], cy - p[1]
        seen |= (np.abs(rx * u[0] + ry * u[1]) <= half_along) & (
            np.abs(-rx * u[1] + ry * u[0]) <= half_across
        )
    return float((seen & flyable).sum() / max(flyable.sum(), 1))
