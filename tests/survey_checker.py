"""An independent check of what a written survey mission photographs (imports nothing of scoutgcs).

It reads a QGroundControl ``.plan`` with ``json``, walks the mission items in order, and flies them
as ArduPilot would for the camera: NAV_TAKEOFF climbs over home, NAV_WAYPOINT flies a straight leg
(altitude linear along it), DO_SET_CAM_TRIGG_DIST sets the trigger distance (0 stops it) and, with
param3 = 1, takes one picture at once (AP_Mission ``start_command_camera``); while the distance is
set, a picture is taken each time the vehicle is that far (horizontally, in a straight line) from
the last one (AP_Camera_Backend ``update``). IMAGE_START_CAPTURE takes its pictures where the
vehicle holds (a hover survey: coverage only, they belong to no lane).

Each picture is a nadir pinhole camera: a flat surface H metres below it is seen in a rectangle
2 H tan(hfov / 2) across track by 2 H tan(vfov / 2) along it (the direction of the leg it was taken
on). The ground and each overflown roof are separate surfaces (shapely polygons from the map's
height grid), so a roof is seen in the smaller rectangle at its own height; surfaces at or above
the camera are not seen. Coverage is the area of the union of those pieces inside the survey area;
overlap is measured between the rectangles on one surface: front with the next picture of the
same lane, side with the strip swept by the neighbouring lane.

Local frame: east/north metres from a geodetic origin (pymap3d), z = height above home (the
plan's relative-altitude frame). Maps are flat ground (the test maps are).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pymap3d
import shapely
from shapely.geometry import Polygon, box
from shapely.geometry.base import BaseGeometry

NAV_WAYPOINT = 16
NAV_TAKEOFF = 22
DO_SET_CAM_TRIGG_DIST = 206
IMAGE_START_CAPTURE = 2000
FRAME_GLOBAL = 0
FRAME_GLOBAL_RELATIVE_ALT = 3
HOVER_LANE = -1
"""The lane of held pictures (not grouped into lanes: their overlap is not measured)."""
SPAN_TOL_M = 0.5
"""A neighbouring lane spans a picture when its pictures reach this close to it along track."""


@dataclass(frozen=True)
class Shot:
    """One picture: camera position (east, north, up from home) and travel direction."""

    x_m: float
    y_m: float
    z_m: float
    heading: tuple[float, float]
    lane: int


@dataclass(frozen=True)
class Surface:
    """A flat surface the camera may see: its height above the ground and where it is."""

    height_m: float
    where: BaseGeometry


def read_items(plan_path: Path) -> tuple[list[dict[str, object]], list[float]]:
    """The mission items and the planned home [lat, lon, alt AMSL] of a ``.plan`` file."""
    doc = json.loads(plan_path.read_text(encoding="utf-8"))
    mission = doc["mission"]
    return list(mission["items"]), [float(v) for v in mission["plannedHomePosition"]]


def shots_from_plan(plan_path: Path, origin: tuple[float, float, float]) -> list[Shot]:
    """Every picture the autopilot takes flying the plan (see the module docstring)."""
    items, home = read_items(plan_path)
    lat0, lon0, alt0 = origin

    def local(lat: float, lon: float) -> tuple[float, float]:
        e, n, _ = pymap3d.geodetic2enu(lat, lon, alt0, lat0, lon0, alt0)
        return float(e), float(n)

    hx, hy = local(home[0], home[1])
    here = np.array([hx, hy, 0.0])
    trigger_m = 0.0
    last_shot: np.ndarray | None = None
    lane = -1
    raw: list[tuple[np.ndarray, int, int]] = []  # (position, lane, index of the leg it was on)
    legs: list[np.ndarray] = []  # horizontal direction of each leg flown
    for item in items:
        command = int(item["command"])  # type: ignore[call-overload]
        p = [float(v) if v is not None else math.nan for v in item["params"]]  # type: ignore[attr-defined]
        frame = int(item["frame"])  # type: ignore[call-overload]
        if command in (NAV_WAYPOINT, NAV_TAKEOFF):
            x, y = local(p[4], p[5])
            z = p[6] if frame == FRAME_GLOBAL_RELATIVE_ALT else p[6] - home[2]
            if frame not in (FRAME_GLOBAL, FRAME_GLOBAL_RELATIVE_ALT):
                raise ValueError(f"frame {frame} is not handled by this checker")
            target = np.array([x, y, z])
            d = target[:2] - here[:2]
            legs.append(d / max(float(np.hypot(*d)), 1e-12))
            if trigger_m > 0 and last_shot is not None:
                for t in _distance_triggers(here, target, last_shot, trigger_m):
                    pos = here + t * (target - here)
                    raw.append((pos, lane, len(legs) - 1))
                    last_shot = pos
            here = target
        elif command == IMAGE_START_CAPTURE:
            # Held pictures face the way the vehicle arrived (ArduCopter keeps its yaw).
            for _ in range(max(1, int(p[2]))):
                raw.append((here.copy(), HOVER_LANE, len(legs) - 1))
        elif command == DO_SET_CAM_TRIGG_DIST:
            starting = p[0] > 0 and trigger_m <= 0
            if starting:
                lane += 1
            if p[2] == 1:
                # The entry picture faces the leg to come (-1, filled in below), the exit one the
                # leg flown.
                raw.append((here.copy(), lane, -1 if starting else len(legs) - 1))
                last_shot = here.copy()
            elif starting:
                # Without the immediate picture ArduPilot measures from where it first sees the
                # distance set: the first picture comes d metres into the lane.
                last_shot = here.copy()
            trigger_m = p[0]
            if trigger_m <= 0:
                last_shot = None
    shots = []
    for pos, ln, leg in raw:
        heading = legs[leg] if leg >= 0 else _next_leg(raw, legs, ln)
        shots.append(Shot(float(pos[0]), float(pos[1]), float(pos[2]), tuple(heading), ln))  # type: ignore[arg-type]
    return shots


def _next_leg(
    raw: list[tuple[np.ndarray, int, int]], legs: list[np.ndarray], lane: int
) -> np.ndarray:
    """The direction of the first leg of ``lane`` (for its entry picture)."""
    on_legs = [leg for _, ln, leg in raw if ln == lane and leg >= 0]
    return legs[min(on_legs)] if on_legs else np.array([1.0, 0.0])


def _distance_triggers(
    a: np.ndarray, b: np.ndarray, last: np.ndarray, distance_m: float
) -> list[float]:
    """Fractions along a -> b where the horizontal distance from the last picture reaches d."""
    out: list[float] = []
    ab = b[:2] - a[:2]
    seg = float(np.hypot(*ab))
    if seg == 0:
        return out
    # Step along the leg finely and refine each crossing by bisection: a method unlike the
    # planner's closed form.
    ref = last[:2].copy()
    t_prev = 0.0
    steps = max(8, math.ceil(seg / (distance_m / 8)))
    for k in range(1, steps + 1):
        t = k / steps
        while math.dist(a[:2] + t * ab, ref) >= distance_m:
            lo, hi = t_prev, t
            for _ in range(60):
                mid = (lo + hi) / 2
                if math.dist(a[:2] + mid * ab, ref) >= distance_m:
                    hi = mid
                else:
                    lo = mid
            out.append(hi)
            ref = a[:2] + hi * ab
            t_prev = hi
        t_prev = t
    return out


def surfaces_from_heights(
    heightmap_m: np.ndarray, resolution_m: float, *, overflown_below_m: float
) -> list[Surface]:
    """The ground and each roof lower than ``overflown_below_m`` as polygons (runs of equal
    cells along each column, merged); taller obstacles are never seen (the camera flies round
    them, below their tops)."""
    r = resolution_m
    boxes: dict[float, list[Polygon]] = {}
    for i, column in enumerate(heightmap_m):
        j = 0
        while j < len(column):
            k = j
            while k + 1 < len(column) and column[k + 1] == column[j]:
                k += 1
            boxes.setdefault(float(column[j]), []).append(
                box(i * r, j * r, (i + 1) * r, (k + 1) * r)
            )
            j = k + 1
    return [
        Surface(level, shapely.union_all(parts))
        for level, parts in sorted(boxes.items())
        if level < overflown_below_m
    ]


def footprint(shot: Shot, surface_m: float, hfov_deg: float, vfov_deg: float) -> Polygon:
    """The rectangle ``shot`` sees on a flat surface ``surface_m`` above the ground."""
    h = shot.z_m - surface_m
    if h <= 0:
        return Polygon()
    half_across = h * math.tan(math.radians(hfov_deg) / 2)
    half_along = h * math.tan(math.radians(vfov_deg) / 2)
    tx, ty = shot.heading
    nx, ny = -ty, tx
    corners = [
        (
            shot.x_m + su * half_along * tx + sv * half_across * nx,
            shot.y_m + su * half_along * ty + sv * half_across * ny,
        )
        for su, sv in ((-1, -1), (1, -1), (1, 1), (-1, 1))
    ]
    return Polygon(corners)


def covered(
    shots: list[Shot], surfaces: list[Surface], hfov_deg: float, vfov_deg: float
) -> BaseGeometry:
    """Where some picture sees the surface (union over surfaces of their seen pieces)."""
    pieces = []
    for s in surfaces:
        seen = shapely.union_all([footprint(p, s.height_m, hfov_deg, vfov_deg) for p in shots])
        pieces.append(seen.intersection(s.where))
    return shapely.union_all(pieces)


def surface_under(shot: Shot, surfaces: list[Surface]) -> Surface | None:
    """The surface right below a picture, the highest one on a shared edge (None: over an
    obstacle too tall to be a surface, or off the map)."""
    inside = [s for s in surfaces if shapely.intersects_xy(s.where, shot.x_m, shot.y_m)]
    return max(inside, key=lambda s: s.height_m) if inside else None


@dataclass(frozen=True)
class Overlap:
    side: float
    front: float
    shots: int


def overlap_on(
    shots: list[Shot], surface: Surface, hfov_deg: float, vfov_deg: float, surfaces: list[Surface]
) -> Overlap | None:
    """Worst front and side overlap, measured on ``surface``, of the pictures taken over it."""
    mine = [i for i, s in enumerate(shots) if surface_under(s, surfaces) is surface]
    if not mine:
        return None
    fronts, sides = [], []
    by_lane: dict[int, list[int]] = {}
    for i, s in enumerate(shots):
        by_lane.setdefault(s.lane, []).append(i)
    strips = {
        lane: shapely.union_all(
            [footprint(shots[i], surface.height_m, hfov_deg, vfov_deg) for i in idx]
        ).convex_hull
        for lane, idx in by_lane.items()
    }
    xy = np.array([(s.x_m, s.y_m) for s in shots])
    lanes_in_order = np.array([s.lane for s in shots])
    starts = np.flatnonzero(np.r_[True, lanes_in_order[1:] != lanes_in_order[:-1]])
    lane_ids = lanes_in_order[starts]
    for i in mine:
        fp = footprint(shots[i], surface.height_m, hfov_deg, vfov_deg)
        nxt = i + 1
        if nxt < len(shots) and shots[nxt].lane == shots[i].lane:
            step = math.dist((shots[i].x_m, shots[i].y_m), (shots[nxt].x_m, shots[nxt].y_m))
            if step > 1e-6:  # the exit picture may fall on the last distance picture
                other = footprint(shots[nxt], surface.height_m, hfov_deg, vfov_deg)
                fronts.append(fp.intersection(other).area / fp.area)
        # Side: the nearest lane on each side whose pictures span this one along track.
        tx, ty = shots[i].heading
        rel = xy - xy[i]
        along, cross = rel @ np.array([tx, ty]), rel @ np.array([-ty, tx])
        lo = np.minimum.reduceat(along, starts)
        hi = np.maximum.reduceat(along, starts)
        offset = cross[starts]  # lanes are straight: any of their pictures gives the offset
        spans = (lo <= SPAN_TOL_M) & (hi >= -SPAN_TOL_M) & (lane_ids != shots[i].lane)
        near = []
        for side in (offset > SPAN_TOL_M, offset < -SPAN_TOL_M):
            candidates = np.flatnonzero(spans & side)
            if candidates.size:
                near.append(int(lane_ids[candidates[np.argmin(np.abs(offset[candidates]))]]))
        ratios = [fp.intersection(strips[ln]).area / fp.area for ln in near]
        if ratios:
            sides.append(min(ratios))
    return Overlap(
        side=min(sides) if sides else math.nan,
        front=min(fronts) if fronts else math.nan,
        shots=len(mine),
    )
