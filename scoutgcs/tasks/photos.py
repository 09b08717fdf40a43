"""Where the pictures of a survey flight are taken: the autopilot's own camera-trigger rule.

The mission turns the camera on at each lane entry with DO_SET_CAM_TRIGG_DIST (distance d,
param3 = 1) and off at the exit (distance 0, param3 = 1), as QGroundControl writes a survey.
ArduPilot (AP_Mission, AP_Camera) then takes one picture as each of these items runs, and while
the distance is set another whenever the vehicle is d metres (horizontal) from the last picture.
So a lane of length L gets pictures at its entry, at d, 2d, ... and at its exit. A hover survey
holds at each capture stop and takes one picture there.

Each picture is kept with the height above the surface right below it (the ground, or the roof
of an overflown obstacle), which sets the size of its footprint.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from scoutgcs.config import SURVEY_STRAIGHT_TOL_M
from scoutgcs.trajectory import FloatArray, GridSpec, frozen_array

IntArray = NDArray[np.int64]


@dataclass(frozen=True)
class Photos:
    """Pictures in the order taken: camera position (local ENU metres), the direction of travel
    (a unit vector, the footprint's along-track axis), the lane (work run) each belongs to, and
    the height above the photographed surface and that surface's obstacle top (0 on the ground)."""

    xyz_m: FloatArray = field(repr=False)
    along: FloatArray = field(repr=False)
    run: IntArray = field(repr=False)
    height_above_m: FloatArray = field(repr=False)
    surface_top_m: FloatArray = field(repr=False)

    def __post_init__(self) -> None:
        for name in ("xyz_m", "along", "height_above_m", "surface_top_m"):
            object.__setattr__(self, name, frozen_array(getattr(self, name)))
        object.__setattr__(self, "run", frozen_array(self.run, dtype=np.int64))

    def __len__(self) -> int:
        return len(self.xyz_m)

    @staticmethod
    def concat(parts: Sequence[Photos]) -> Photos:
        """Pictures of several flights as one set (runs renumbered so they stay distinct)."""
        if not parts:
            return _empty()
        runs, offset = [], 0
        for p in parts:
            runs.append(p.run + offset)
            offset += int(p.run.max()) + 1 if len(p) else 0
        return Photos(
            np.concatenate([p.xyz_m for p in parts]).reshape(-1, 3),
            np.concatenate([p.along for p in parts]).reshape(-1, 2),
            np.concatenate(runs).astype(np.int64),
            np.concatenate([p.height_above_m for p in parts]),
            np.concatenate([p.surface_top_m for p in parts]),
        )


def _empty() -> Photos:
    z2, z3 = np.zeros((0, 2)), np.zeros((0, 3))
    return Photos(z3, z2, np.zeros(0, dtype=np.int64), np.zeros(0), np.zeros(0))


def work_runs(work_leg: Sequence[bool]) -> list[tuple[int, int]]:
    """Vertex ranges (first, last) of each maximal run of work legs: one per lane flown."""
    runs: list[tuple[int, int]] = []
    start: int | None = None
    for j, working in enumerate([*work_leg, False]):
        if working and start is None:
            start = j
        elif not working and start is not None:
            runs.append((start, j))
            start = None
    return runs


def _trigger_points(points_m: FloatArray, distance_m: float) -> list[tuple[int, float]]:
    """(segment, fraction) of every picture on the polyline ``points_m``: the start, then each
    point d metres (horizontal, straight line) from the previous picture, then the end."""
    shots = [(0, 0.0)]
    last = points_m[0, :2]
    for s in range(len(points_m) - 1):
        a, b = points_m[s, :2], points_m[s + 1, :2]
        ab = b - a
        seg2 = float(ab @ ab)
        t = 0.0
        while seg2 > 0:
            # Smallest t' > t with |a + t' ab - last| = d: the root of a quadratic in t'.
            w = a - last
            bq, cq = float(w @ ab), float(w @ w) - distance_m * distance_m
            disc = bq * bq - seg2 * cq
            if disc < 0:
                break
            t_new = (-bq + math.sqrt(disc)) / seg2
            if t_new > 1.0 or t_new <= t:
                break
            shots.append((s, t_new))
            last = a + t_new * ab
            t = t_new
    shots.append((len(points_m) - 2, 1.0))
    return shots


def distance_trigger_photos(
    points_m: FloatArray,
    work_leg: Sequence[bool],
    trigger_m: Sequence[float],
    surface: SurfaceModel,
) -> Photos:
    """Pictures along each work run of the path ``points_m`` (vertices, local ENU), run k
    triggered every ``trigger_m[k]`` metres (see the module docstring)."""
    runs = work_runs(work_leg)
    if len(trigger_m) != len(runs):
        raise ValueError(f"{len(trigger_m)} trigger distances for {len(runs)} lanes")
    xyz: list[FloatArray] = []
    along: list[FloatArray] = []
    run_of: list[int] = []
    for k, (i, j) in enumerate(runs):
        pts = np.asarray(points_m[i : j + 1], dtype=np.float64)
        straight = _straight_run(pts, float(trigger_m[k]))
        if straight is not None:
            xyz.append(straight[0])
            along.append(straight[1])
            run_of.extend([k] * len(straight[0]))
            continue
        for s, t in _trigger_points(pts, float(trigger_m[k])):
            a, b = pts[s], pts[s + 1]
            xyz.append((a + t * (b - a))[None, :])
            d = b[:2] - a[:2]
            along.append((d / max(float(np.linalg.norm(d)), 1e-12))[None, :])
            run_of.append(k)
    return surface.photos(
        np.vstack(xyz).reshape(-1, 3) if xyz else np.zeros((0, 3)),
        np.vstack(along).reshape(-1, 2) if along else np.zeros((0, 2)),
        run_of,
    )


def _straight_run(pts: FloatArray, distance_m: float) -> tuple[FloatArray, FloatArray] | None:
    """The pictures of a straight run (a lane, with any altitude breakpoints on it) at once: on a
    straight line the distance from the last picture is the distance flown, so they fall at
    0, d, 2d, ... and the end. None when the run bends."""
    xy = pts[:, :2]
    chord = xy[-1] - xy[0]
    length_m = float(np.hypot(*chord))
    if length_m == 0 or distance_m <= 0:
        return None
    t = chord / length_m
    rel = xy - xy[0]
    u = rel @ t
    if np.abs(rel @ np.array([-t[1], t[0]])).max() > SURVEY_STRAIGHT_TOL_M or np.any(
        np.diff(u) < 0
    ):
        return None
    count = math.floor(length_m / distance_m * (1 + 1e-12))
    at = np.concatenate([[0.0], distance_m * np.arange(1, count + 1), [length_m]])
    at = at[(at <= length_m)]
    positions = np.column_stack(
        [xy[0, 0] + at * t[0], xy[0, 1] + at * t[1], np.interp(at, u, pts[:, 2])]
    )
    return positions, np.tile(t, (len(at), 1))


def hover_photos(
    points_m: FloatArray, capture_vertices: Sequence[int], surface: SurfaceModel
) -> Photos:
    """One picture at each hover capture vertex, facing along the leg it arrived by."""
    xyz, along, run_of = [], [], []
    for k, v in enumerate(capture_vertices):
        prev = points_m[max(v - 1, 0), :2]
        nxt = points_m[min(v + 1, len(points_m) - 1), :2]
        d = points_m[v, :2] - prev if v > 0 else nxt - points_m[v, :2]
        xyz.append(np.asarray(points_m[v], dtype=np.float64))
        along.append(d / max(float(np.linalg.norm(d)), 1e-12))
        run_of.append(k)
    return surface.photos(np.asarray(xyz).reshape(-1, 3), np.asarray(along).reshape(-1, 2), run_of)


@dataclass(frozen=True)
class SurfaceModel:
    """The surface a nadir camera sees: the ground plus the top of each overflown obstacle."""

    grid: GridSpec
    ground_m: FloatArray = field(repr=False)
    top_m: FloatArray = field(repr=False)
    """Obstacle top above the ground per cell; 0 where nothing stands or where the obstacle is
    too tall to overfly (flown around, never below the camera)."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "ground_m", frozen_array(self.ground_m))
        object.__setattr__(self, "top_m", frozen_array(self.top_m))

    def at(self, xy_m: FloatArray) -> tuple[FloatArray, FloatArray]:
        """(surface height in local z, obstacle top above ground) under points (N, 2)."""
        idx = self.grid.metres2cell(np.asarray(xy_m, dtype=np.float64).reshape(-1, 2))
        ix = np.clip(idx[:, 0], 0, self.grid.shape[0] - 1)
        iy = np.clip(idx[:, 1], 0, self.grid.shape[1] - 1)
        top = self.top_m[ix, iy]
        return self.ground_m[ix, iy] + top, top

    def photos(self, xyz_m: FloatArray, along: FloatArray, run: Sequence[int]) -> Photos:
        surface, top = self.at(xyz_m[:, :2])
        return Photos(
            xyz_m,
            along,
            np.asarray(run, dtype=np.int64),
            np.maximum(xyz_m[:, 2] - surface, 0.0),
            np.asarray(top, dtype=np.float64),
        )
