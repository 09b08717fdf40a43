"""A plain summary of an obstacle map, for ``scoutgcs map info`` and for reports."""

from __future__ import annotations

from pathlib import PurePath

import numpy as np

from scoutgcs.maps.base import ObstacleMap


def map_kind(m: ObstacleMap) -> str:
    """``2D`` (no heights: obstacles unbounded), ``2.5D`` (height map) or ``3D`` (layered grid)."""
    if not m.has_heights:
        return "2D"
    if m.occupancy is not None and m.occupancy.ndim == 3:
        return "3D"
    return "2.5D"


ARRAY_AXES = "array axis 0 is x (east), axis 1 y (north); cell [0, 0] at the south-west corner"
IMAGE_AXES = "image row 0 is the north edge, column 0 the west edge"
MESH_AXES = "mesh x is east, y north, z up, in metres"
LOCAL_AXES = "x is east, y north, in metres"
MOVINGAI_AXES = "the first row after 'map' is the north edge, column 0 the west edge"
_AXES_BY_SUFFIX = {
    ".npz": ARRAY_AXES,
    ".npy": ARRAY_AXES,
    ".png": IMAGE_AXES,
    ".map": MOVINGAI_AXES,
}
_MESH_SUFFIXES = (".obj", ".stl", ".ply", ".glb", ".gltf", ".off")


def axes_note(m: ObstacleMap) -> str:
    """Which way the map file's axes run on the ground (what an endpoint outside it raises)."""
    from scoutgcs.maps.registry import split_options

    if m.source.startswith("builtin:") or not m.source:
        return LOCAL_AXES
    suffix = PurePath(split_options(m.source)[0]).suffix.lower()
    if suffix in _MESH_SUFFIXES:
        return MESH_AXES
    return _AXES_BY_SUFFIX.get(suffix, LOCAL_AXES)


def edge_note(m: ObstacleMap) -> str:
    """Where the map ends, when the source chose it: a mesh's margin of ground or given extent."""
    from scoutgcs.config import MESH_MARGIN_M
    from scoutgcs.maps.registry import parse_options, split_options

    name, query = split_options(m.source)
    if PurePath(name).suffix.lower() not in _MESH_SUFFIXES or m.source.startswith("builtin:"):
        return ""
    options = parse_options(query, m.source)
    if "extent" in options:
        return f"as given (?extent={options['extent']})"
    margin = f"{float(options['margin']):g} m" if "margin" in options else f"{MESH_MARGIN_M:g} m"
    how = "" if "margin" in options else "by default; --extent X0,Y0,X1,Y1 or M to change"
    return f"the mesh's bounds plus {margin} of open ground ({how.lstrip('; ') or 'as given'})"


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
        "axes": axes_note(m),
        "edge": edge_note(m) or None,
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
