"""How much of a survey area the pictures cover, and why the rest is not covered.

Counted on the map's cells (centres) inside the area. The *flyable* part is the area inside the
map, less obstacles too tall to overfly. A cell is covered when it lies inside some lane's swath:
the camera footprint swept from the lane's first to its last picture (footprint width across,
half a footprint beyond each end along track).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import shapely
from numpy.typing import NDArray
from shapely.geometry import LineString, Polygon, box
from shapely.geometry.base import BaseGeometry

from scoutgcs.tasks.lanes import Lane, axes
from scoutgcs.trajectory import GridSpec


@dataclass(frozen=True)
class CoverageReport:
    """Areas in square metres; ``uncovered_m2`` says why each uncovered part is left out."""

    area_m2: float
    flyable_m2: float
    covered_m2: float
    uncovered_m2: dict[str, float] = field(default_factory=dict)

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


def coverage_report(
    area: Polygon,
    grid: GridSpec,
    too_tall: NDArray[np.bool_],
    covered_by: BaseGeometry,
    edge_margin_m: float,
) -> CoverageReport:
    """Coverage of ``area`` by ``covered_by`` (from :func:`swaths`); ``too_tall`` is the raw
    footprint (before inflation): obstacles that cannot be overflown, hence not flyable."""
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
    flyable = inside & ~tall
    seen = flyable & shapely.contains_xy(covered_by, cx, cy)
    missed = flyable & ~seen
    near_edge = (
        (cx < x0 + edge_margin_m)
        | (cx > x1 - edge_margin_m)
        | (cy < y0 + edge_margin_m)
        | (cy > y1 - edge_margin_m)
    )
    uncovered = {
        "outside the map": outside_map_m2,
        "obstacles too tall to overfly": float(tall.sum()) * cell_m2,
        "outside the geofence margin": float((missed & near_edge).sum()) * cell_m2,
        "beside tall obstacles, out of the lanes' reach": float((missed & ~near_edge).sum())
        * cell_m2,
    }
    return CoverageReport(
        area_m2=float(area.area),
        flyable_m2=float(flyable.sum()) * cell_m2,
        covered_m2=float(seen.sum()) * cell_m2,
        uncovered_m2={k: v for k, v in uncovered.items() if v > 0},
    )
