"""How much of a survey area the pictures cover, how much they overlap, and why the rest is not
covered.

Counted on the map's cells (centres) inside the area. The *flyable* part is the area inside the
map, less obstacles too tall to overfly and ground no vehicle can reach (enclosed by them). A cell
is covered when its centre lies inside the footprint of some picture: the rectangle a nadir
camera sees from the height above the surface right below it (:mod:`scoutgcs.tasks.photos`),
along track in the direction of travel. :func:`swaths` is the older lane-swath model, kept for
layouts without a flight (the QGroundControl baseline of the benchmark).

Overlap is reported per surface: pictures over the ground and over overflown roofs, each with the
side overlap (lane spacing against the footprint width there) and the front overlap (distance to
the next picture against the footprint length there); the worst picture of each counts.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import shapely
from numpy.typing import NDArray
from shapely.geometry import LineString, Polygon, box
from shapely.geometry.base import BaseGeometry

from scoutgcs.config import SURVEY_FOOTPRINT_BATCH
from scoutgcs.tasks.camera import Camera
from scoutgcs.tasks.lanes import Lane, axes
from scoutgcs.tasks.photos import Photos, SurfaceModel
from scoutgcs.trajectory import FloatArray, GridSpec

ENCLOSED = "enclosed by obstacles too tall to overfly"
"""The reason given for ground no vehicle can reach from the take-off point."""
ROOF_GAPS = "on overflown roofs, between the pictures (too close to the camera for the overlap)"
"""The reason given for roof cells the pictures miss (see ``--overlap-at surface``)."""


@dataclass(frozen=True)
class SurfaceOverlap:
    """The worst side and front overlap of the pictures over one kind of surface."""

    side: float
    front: float
    photos: int
    highest_top_m: float
    """The highest obstacle top under these pictures (0 for the ground)."""

    def as_dict(self) -> dict[str, float | int]:
        return {
            "side": self.side,
            "front": self.front,
            "photos": self.photos,
            "highest_top_m": self.highest_top_m,
        }


@dataclass(frozen=True)
class OverlapReport:
    """Asked overlaps, the surface they were kept on, and what the ground and roofs get."""

    asked_side: float
    asked_front: float
    kept_at: str
    ground: SurfaceOverlap | None
    roofs: SurfaceOverlap | None

    def as_dict(self) -> dict[str, object]:
        return {
            "asked": {"side": self.asked_side, "front": self.asked_front},
            "kept_at": self.kept_at,
            "ground": self.ground.as_dict() if self.ground else None,
            "roofs": self.roofs.as_dict() if self.roofs else None,
        }


@dataclass(frozen=True)
class CoverageReport:
    """Areas in square metres; ``uncovered_m2`` says why each uncovered part is left out."""

    area_m2: float
    flyable_m2: float
    covered_m2: float
    uncovered_m2: dict[str, float] = field(default_factory=dict)
    overlap: OverlapReport | None = None
    photos: int | None = None
    """How many pictures the flights take (None for the lane-swath model)."""
    seen: NDArray[np.bool_] | None = field(default=None, repr=False, compare=False)
    """Map cells some picture sees (None for the lane-swath model), for the survey picture."""

    @property
    def fraction(self) -> float:
        """Covered share of the flyable part (1 when nothing is flyable)."""
        return self.covered_m2 / self.flyable_m2 if self.flyable_m2 > 0 else 1.0

    def as_dict(self) -> dict[str, object]:
        return {
            "area_m2": self.area_m2,
            "flyable_m2": self.flyable_m2,
            "covered_m2": self.covered_m2,
            "coverage": self.fraction,
            "uncovered_m2": dict(self.uncovered_m2),
            "photos": self.photos,
            "overlap": self.overlap.as_dict() if self.overlap else None,
        }


def swaths(
    lanes: Sequence[Lane], angle_deg: float, footprint_m: tuple[float, float]
) -> BaseGeometry:
    """The union of the ground every lane's pictures see (see the module docstring)."""
    along, _ = axes(angle_deg)
    half_across, half_along = footprint_m[0] / 2, footprint_m[1] / 2
    strips = [
        LineString(
            [np.asarray(lane.a_m) - half_along * along, np.asarray(lane.b_m) + half_along * along]
        ).buffer(half_across, cap_style="flat")
        for lane in lanes
    ]
    return shapely.union_all(strips) if strips else Polygon()


def footprints_mask(
    grid: GridSpec, photos: Photos, camera: Camera, surface: SurfaceModel
) -> NDArray[np.bool_]:
    """Map cells some picture sees: a nadir camera at height H above a cell's own surface sees
    it when it lies within H tan(fov / 2) of the camera across and along track (a roof is seen
    in a smaller rectangle than the ground around it, from the same picture)."""
    res = grid.resolution_m
    x0, y0, _, _ = grid.bounds_m
    nx, ny = grid.shape
    seen = np.zeros(grid.shape, dtype=np.bool_)
    tan_across = math.tan(math.radians(camera.hfov_deg) / 2)
    tan_along = math.tan(math.radians(camera.vfov_deg) / 2)
    ground_m, top_m = surface.ground_m, surface.top_m
    lowest_m = float(ground_m.min()) if ground_m.size else 0.0  # tops are never below ground
    xyz, t = photos.xyz_m, photos.along
    n = np.column_stack([-t[:, 1], t[:, 0]])
    # The largest rectangle a picture can see (on the lowest surface), as cell reach in x and y.
    h_max = np.maximum(xyz[:, 2] - lowest_m, 0.0)
    reach_x = np.abs(t[:, 0]) * h_max * tan_along + np.abs(n[:, 0]) * h_max * tan_across
    reach_y = np.abs(t[:, 1]) * h_max * tan_along + np.abs(n[:, 1]) * h_max * tan_across
    centre = np.floor((xyz[:, :2] - np.array([x0, y0])) / res).astype(np.int64)
    for lo in range(0, len(xyz), SURVEY_FOOTPRINT_BATCH):
        k = slice(lo, lo + SURVEY_FOOTPRINT_BATCH)
        rx = int(np.ceil(reach_x[k].max() / res)) + 1
        ry = int(np.ceil(reach_y[k].max() / res)) + 1
        ix = centre[k, 0, None, None] + np.arange(-rx, rx + 1)[None, :, None]
        iy = centre[k, 1, None, None] + np.arange(-ry, ry + 1)[None, None, :]
        ix, iy = np.broadcast_arrays(ix, iy)
        inside = (ix >= 0) & (ix < nx) & (iy >= 0) & (iy < ny)
        dx = x0 + (ix + 0.5) * res - xyz[k, 0, None, None]
        dy = y0 + (iy + 0.5) * res - xyz[k, 1, None, None]
        u = dx * t[k, 0, None, None] + dy * t[k, 1, None, None]
        v = dx * n[k, 0, None, None] + dy * n[k, 1, None, None]
        cx, cy = np.clip(ix, 0, nx - 1), np.clip(iy, 0, ny - 1)
        h = xyz[k, 2, None, None] - ground_m[cx, cy] - top_m[cx, cy]
        hit = inside & (np.abs(u) <= h * tan_along) & (np.abs(v) <= h * tan_across)
        seen[ix[hit], iy[hit]] = True
    return seen


def overlap_report(
    photos: Photos,
    camera: Camera,
    side_gap_m: FloatArray,
    *,
    asked_side: float,
    asked_front: float,
    kept_at: str,
) -> OverlapReport:
    """Side and front overlap at each picture's own surface, worst over the ground and over
    roofs apart; ``side_gap_m`` is each picture's distance to the neighbouring lane."""
    across_m, along_m = camera.footprints_m(photos.height_above_m)
    side = 1.0 - np.asarray(side_gap_m, dtype=np.float64) / np.maximum(across_m, 1e-9)
    xy = photos.xyz_m[:, :2]
    step_m = np.linalg.norm(np.diff(xy, axis=0), axis=1)
    same_run = photos.run[1:] == photos.run[:-1]
    front = np.full(len(photos), np.inf)
    front[:-1] = np.where(same_run, 1.0 - step_m / np.maximum(along_m[:-1], 1e-9), np.inf)
    roof = photos.surface_top_m > 0

    def worst(mask: NDArray[np.bool_]) -> SurfaceOverlap | None:
        if not mask.any():
            return None
        fronts = front[mask]
        finite = fronts[np.isfinite(fronts)]
        return SurfaceOverlap(
            side=float(side[mask].min()),
            front=float(finite.min()) if finite.size else asked_front,
            photos=int(mask.sum()),
            highest_top_m=float(photos.surface_top_m[mask].max()),
        )

    return OverlapReport(asked_side, asked_front, kept_at, worst(~roof), worst(roof))


def coverage_report(
    area: BaseGeometry,
    grid: GridSpec,
    too_tall: NDArray[np.bool_],
    covered_by: BaseGeometry | NDArray[np.bool_],
    edge_margin_m: float,
    *,
    unreachable: NDArray[np.bool_] | None = None,
    roof: NDArray[np.bool_] | None = None,
) -> CoverageReport:
    """Coverage of ``area`` by ``covered_by`` (a geometry from :func:`swaths`, or a cell mask
    from :func:`footprints_mask`); ``too_tall`` is the raw footprint (before inflation):
    obstacles that cannot be overflown, hence not flyable; ``unreachable`` marks free cells no
    vehicle can reach from the take-off point (not flyable either, and named); ``roof`` marks
    overflown obstacles, whose missed cells are named apart (pictures too small up there)."""
    res = grid.resolution_m
    cell_m2 = res * res
    x0, y0, x1, y1 = grid.bounds_m
    in_map = area.intersection(box(x0, y0, x1, y1))
    outside_map_m2 = float(area.area - in_map.area)
    bx0, by0, bx1, by1 = in_map.bounds if not in_map.is_empty else (x0, y0, x0, y0)
    ix = np.arange(max(0, int((bx0 - x0) / res)), min(grid.shape[0], int((bx1 - x0) / res) + 1))
    iy = np.arange(max(0, int((by0 - y0) / res)), min(grid.shape[1], int((by1 - y0) / res) + 1))
    gx, gy = np.meshgrid(ix, iy, indexing="ij")
    cx, cy = x0 + (gx + 0.5) * res, y0 + (gy + 0.5) * res
    inside = shapely.contains_xy(area, cx, cy)
    tall = inside & too_tall[gx, gy]
    enclosed = (inside & ~tall & unreachable[gx, gy]) if unreachable is not None else None
    flyable = inside & ~tall if enclosed is None else inside & ~tall & ~enclosed
    if isinstance(covered_by, np.ndarray):
        seen = flyable & covered_by[gx, gy]
    else:
        seen = flyable & shapely.contains_xy(covered_by, cx, cy)
    missed = flyable & ~seen
    near_edge = (
        (cx < x0 + edge_margin_m)
        | (cx > x1 - edge_margin_m)
        | (cy < y0 + edge_margin_m)
        | (cy > y1 - edge_margin_m)
    )
    on_roof = (missed & ~near_edge & roof[gx, gy]) if roof is not None else None
    beside = missed & ~near_edge if on_roof is None else missed & ~near_edge & ~on_roof
    uncovered = {
        "outside the map": outside_map_m2,
        "obstacles too tall to overfly": float(tall.sum()) * cell_m2,
        ENCLOSED: float(enclosed.sum()) * cell_m2 if enclosed is not None else 0.0,
        "outside the geofence margin": float((missed & near_edge).sum()) * cell_m2,
        "beside tall obstacles, out of the lanes' reach": float(beside.sum()) * cell_m2,
        ROOF_GAPS: float(on_roof.sum()) * cell_m2 if on_roof is not None else 0.0,
    }
    return CoverageReport(
        area_m2=float(area.area),
        flyable_m2=float(flyable.sum()) * cell_m2,
        covered_m2=float(seen.sum()) * cell_m2,
        uncovered_m2={k: v for k, v in uncovered.items() if v > 0},
    )
