"""A plain summary of an obstacle map, for ``scoutgcs map info`` and for reports."""

from __future__ import annotations

import numpy as np

from scoutgcs.maps.base import ObstacleMap


def map_kind(m: ObstacleMap) -> str:
    """``2D`` (no heights: obstacles unbounded), ``2.5D`` (height map) or ``3D`` (layered grid)."""
    if not m.has_heights:
        return "2D"
    if m.occupancy is not None and m.occupancy.ndim == 3:
        return "3D"
    return "2.5D"


def map_summary(m: ObstacleMap) -> dict[str, object]:
    """JSON-ready facts about ``m``; ``max_height_m`` is None when obstacles are unbounded (2D)."""
    x0, y0, x1, y1 = m.bounds_m
    finite = m.heightmap_m[np.isfinite(m.heightmap_m)]
    unbounded = bool(np.any(np.isinf(m.heightmap_m)))
    max_height = None if unbounded else float(finite.max()) if finite.size else 0.0
    shape = list(m.occupancy.shape) if m.occupancy is not None else list(m.shape)
    unknown = 0.0 if m.unknown is None else float(np.count_nonzero(m.unknown) / m.unknown.size)
    return {
        "source": m.source,
        "kind": map_kind(m),
        "shape": shape,
        "resolution_m": m.resolution_m,
        "z_resolution_m": m.z_resolution_m,
        "origin_m": list(m.grid.origin_m),
        "bounds_m": [x0, y0, x1, y1],
        "extent_m": list(m.grid.extent_m),
        "occupied_fraction": m.occupied_fraction,
        "unknown_fraction": unknown,
        "max_height_m": max_height,
        **terrain_summary(m),
    }


def terrain_summary(m: ObstacleMap) -> dict[str, object]:
    """Facts only a georeferenced or terrain map has: CRS, WGS84 extent, ground and obstacle
    heights over the known cells (nodata excluded); empty for a flat local map."""
    if m.geo is None and not m.has_terrain:
        return {}
    unknown = np.zeros(m.shape, dtype=bool) if m.unknown is None else np.asarray(m.unknown)
    known = ~(unknown.any(axis=2) if unknown.ndim == 3 else unknown)
    ground = m.ground[known] if known.any() else m.ground.ravel()
    tops = m.heightmap_m[known & np.isfinite(m.heightmap_m)]
    out: dict[str, object] = {
        "ground_range_m": [float(ground.min()), float(ground.max())],
        "max_obstacle_height_m": float(tops.max()) if tops.size else 0.0,
    }
    if m.geo is not None:
        g = m.geo
        out.update(
            crs=g.crs,
            home={"lat_deg": g.lat_deg, "lon_deg": g.lon_deg, "alt_amsl_m": g.alt_amsl_m},
            bounds_lonlat=list(g.bounds_lonlat),
            ground_range_amsl_m=[
                float(ground.min()) + g.alt_amsl_m,
                float(ground.max()) + g.alt_amsl_m,
            ],
        )
    return out
