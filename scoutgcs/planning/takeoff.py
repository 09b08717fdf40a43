"""Take-off and landing stand on the ground: a start or target on a roof is refused unless asked.

A start inside the footprint of an overflown building would have the vehicle take off inside it
(or land at ground altitude on a roof). A height map says how tall the obstacle under a point is;
above ``ROOF_MIN_HEIGHT_M`` the point is on a roof.
"""

from __future__ import annotations

import math

import numpy as np

from scoutgcs.config import ROOF_MIN_HEIGHT_M
from scoutgcs.maps.base import ObstacleMap
from scoutgcs.wording import position_text

__all__ = ["roof_height_m", "roof_problem"]


def roof_height_m(m: ObstacleMap, point_xy_m: tuple[float, float]) -> float:
    """Height above ground of the obstacle under ``point_xy_m`` (0 on open ground, off the map,
    or under an unbounded 2D obstacle: those are refused as blocked elsewhere)."""
    pt = np.asarray(point_xy_m, dtype=np.float64)
    if not m.has_heights or not bool(m.grid.contains(pt)):
        return 0.0
    ix, iy = (int(v) for v in m.grid.metres2cell(pt))
    top = float(m.heightmap_m[ix, iy])
    return top if math.isfinite(top) else 0.0


def roof_problem(
    m: ObstacleMap, point_xy_m: tuple[float, float], role: str, flag: str
) -> str | None:
    """A one-line refusal when ``role`` (start / target) stands on a roof, else None."""
    height_m = roof_height_m(m, point_xy_m)
    if height_m <= ROOF_MIN_HEIGHT_M:
        return None
    x, y = point_xy_m
    verb = "take off from" if role == "start" else "land on"
    return (
        f"{role} {position_text(x, y)} is on a roof {height_m:.1f} m above the ground; move it to "
        f"open ground, or pass {flag} to {verb} the roof"
    )
