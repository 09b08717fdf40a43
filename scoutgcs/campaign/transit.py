"""The transit between a launch site and its block: a straight line at a safe altitude, planned
apart from the block's survey so that no task reads more than its block's window.

The line from the launch spot to the block's entry point is cut into legs of
``CAMPAIGN_TRANSIT_STEP_M``. For each leg the DSM is read in its own small window (rasterio
windows, never one envelope of the whole line) and the highest surface within the vehicle radius
(plus half a pixel's diagonal) of the leg is found; each leg asks for the vehicle's band
(``clearance_m``) above the highest ground beneath it, and at least
``CAMPAIGN_TRANSIT_CLEARANCE_M`` above that highest surface, and every vertex flies at what the
legs beside it ask. The profile is then raised where needed so that
no leg climbs or descends steeper than ``CAMPAIGN_TRANSIT_SLOPE_SHARE`` of the vehicle's limit
(the lowest profile over every floor within that slope: the upper envelope of cones). Since the
altitude is linear along a leg and both ends are above the leg's highest surface, the whole leg is.
The take-off at the launch and the descent to the survey at the entry are vertical moves.
Where the height above the ground beneath (the DTM, every metre, as the check measures it) would
pass the ceiling, the transit is refused in one line: a straight line cannot fly there.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from scoutgcs.config import (
    CAMPAIGN_TRANSIT_CLEARANCE_M,
    CAMPAIGN_TRANSIT_SLOPE_SHARE,
    CAMPAIGN_TRANSIT_STEP_M,
    CAMPAIGN_TRANSIT_TOL_M,
)
from scoutgcs.errors import MapError, PlanningError
from scoutgcs.geodata.georef import EnuFrame
from scoutgcs.trajectory import FloatArray

__all__ = ["Transit", "free_ground", "ground_amsl_at", "plan_transit"]


@dataclass(frozen=True)
class Transit:
    """A transit from the launch spot (first vertex) to above the entry point (last vertex)."""

    xy_m: FloatArray
    """(K, 2) vertices in the task's local frame, launch first."""
    z_amsl_m: FloatArray
    """(K,) altitude AMSL of each vertex."""
    floor_amsl_m: FloatArray
    """(K - 1,) the highest surface within the radius of each leg."""
    ground_min_amsl_m: float
    """The lowest ground under the line."""
    launch_ground_amsl_m: float
    """The ground at the launch spot (bilinear, as home is placed)."""
    windows: int
    """How many raster windows were read."""
    window_cells_max: int
    """The largest window read (cells)."""


def _segment_distance_m(p: FloatArray, a: FloatArray, b: FloatArray) -> FloatArray:
    ab = b - a
    n2 = float(ab @ ab)
    t = np.zeros(len(p)) if n2 == 0 else np.clip((p - a) @ ab / n2, 0.0, 1.0)
    return np.asarray(np.linalg.norm(p - (a + t[:, None] * ab), axis=1), dtype=np.float64)


def _leg_surface(
    ds: object, crs: object, frame: EnuFrame, a: FloatArray, b: FloatArray, radius_m: float
) -> tuple[float, int]:
    """The highest known DSM value within ``radius_m`` (+ half a pixel diagonal) of leg a-b,
    read in the leg's own window; and the window's size in cells."""
    import rasterio.windows
    from rasterio.windows import Window

    from scoutgcs.geodata.georef import crs2lonlat, lonlat2crs

    reach0 = radius_m + CAMPAIGN_TRANSIT_TOL_M
    pad = reach0 + 3.0 * max(abs(ds.res[0]), abs(ds.res[1])) * _metres_per_unit(ds, crs)  # type: ignore[attr-defined]
    lo = np.minimum(a, b) - pad
    hi = np.maximum(a, b) + pad
    corners = np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]])
    lon, lat, _ = frame.enu2lonlat(corners)
    cx, cy = lonlat2crs(crs, lon, lat)  # type: ignore[arg-type]
    win = rasterio.windows.from_bounds(
        float(np.min(cx)), float(np.min(cy)), float(np.max(cx)), float(np.max(cy)),
        transform=ds.transform,  # type: ignore[attr-defined]
    )  # fmt: skip
    c0 = max(math.floor(win.col_off), 0)
    r0 = max(math.floor(win.row_off), 0)
    c1 = min(math.ceil(win.col_off + win.width), ds.width)  # type: ignore[attr-defined]
    r1 = min(math.ceil(win.row_off + win.height), ds.height)  # type: ignore[attr-defined]
    if c1 <= c0 or r1 <= r0:
        raise MapError("the transit leaves the DSM")
    band = ds.read(1, window=Window(c0, r0, c1 - c0, r1 - r0), masked=True)  # type: ignore[attr-defined]
    data = np.asarray(band.filled(np.nan), dtype=np.float64)
    known = ~np.ma.getmaskarray(band) & np.isfinite(data)
    rows, cols = np.mgrid[r0:r1, c0:c1]
    t = ds.transform  # type: ignore[attr-defined]
    x = t.c + (cols + 0.5) * t.a + (rows + 0.5) * t.b
    y = t.f + (cols + 0.5) * t.d + (rows + 0.5) * t.e
    lon_c, lat_c = crs2lonlat(crs, x.ravel(), y.ravel())  # type: ignore[arg-type]
    enu = frame.lonlat2enu(lon_c, lat_c)[:, :2]
    shape = data.shape
    if shape[0] > 1 and shape[1] > 1:
        k = np.ravel_multi_index(([0, 1], [0, 1]), shape)
        diag_m = float(np.linalg.norm(enu[k[1]] - enu[k[0]]))
    else:
        diag_m = abs(ds.res[0]) * math.sqrt(2.0) * _metres_per_unit(ds, crs)  # type: ignore[attr-defined]
    near = _segment_distance_m(enu, a, b) <= reach0 + diag_m / 2.0
    values = data.ravel()[near & known.ravel()]
    if not values.size:
        raise MapError("the transit crosses cells the DSM does not know (nodata)")
    return float(values.max()), int(data.size)


def _metres_per_unit(ds: object, crs: object) -> float:
    """Metres per unit of the raster's CRS (a degree taken at the equator, the larger)."""
    if getattr(crs, "is_geographic", False):
        return 111_320.0
    factor = getattr(crs, "linear_units_factor", None)
    return float(factor[1]) if factor else 1.0


def ground_amsl_at(
    dsm: Path, dtm: Path | None, frame: EnuFrame, xy_m: FloatArray, given: str
) -> FloatArray:
    """The ground (the DTM, else the DSM) at local points, bilinear between pixel centres."""
    from scoutgcs.geodata.georef import lonlat2crs, parse_crs
    from scoutgcs.geodata.geotiff import open_raster, sample_raster

    pts = np.asarray(xy_m, dtype=np.float64).reshape(-1, 2)
    path = dtm if dtm is not None else dsm
    with open_raster(path, "ground") as ds:
        crs = parse_crs(ds.crs, str(path))
        lon, lat, _ = frame.enu2lonlat(pts)
        x, y = lonlat2crs(crs, lon, lat)
        s = sample_raster(ds, np.asarray(x), np.asarray(y), bilinear=True)
    if not bool(np.all(s.valid)):
        raise MapError(f"{given}: the ground there is not on the {'DTM' if dtm else 'DSM'}")
    return np.asarray(s.values, dtype=np.float64)


def free_ground(
    dsm: Path, dtm: Path | None, frame: EnuFrame, xy_m: FloatArray, radius_m: float
) -> NDArray[np.bool_]:
    """Which local points (K, 2) stand on free ground: at the point and around it at the vehicle
    radius, the DSM is within ``CAMPAIGN_LAUNCH_OBSTACLE_M`` of the DTM (without a DTM nothing
    tells an obstacle from the ground: every point is free)."""
    from scoutgcs.config import CAMPAIGN_LAUNCH_OBSTACLE_M
    from scoutgcs.geodata.georef import lonlat2crs, parse_crs
    from scoutgcs.geodata.geotiff import open_raster, sample_raster

    pts = np.asarray(xy_m, dtype=np.float64).reshape(-1, 2)
    if dtm is None or not len(pts):
        return np.ones(len(pts), dtype=bool)
    angles = np.linspace(0.0, 2.0 * np.pi, 16, endpoint=False)
    reach = radius_m + CAMPAIGN_TRANSIT_TOL_M
    ring = np.vstack([[0.0, 0.0], reach * np.column_stack([np.cos(angles), np.sin(angles)])])
    probe = (pts[:, None, :] + ring[None, :, :]).reshape(-1, 2)
    lon, lat, _ = frame.enu2lonlat(probe)
    heights = []
    for path in (dsm, dtm):
        with open_raster(path, "map") as ds:
            x, y = lonlat2crs(parse_crs(ds.crs, str(path)), lon, lat)
            s = sample_raster(ds, np.asarray(x), np.asarray(y), bilinear=False)
            heights.append(np.where(s.valid, s.values, np.inf if path == dsm else -np.inf))
    tall = (heights[0] - heights[1]).reshape(len(pts), len(ring)) > CAMPAIGN_LAUNCH_OBSTACLE_M
    free: NDArray[np.bool_] = np.asarray(~tall.any(axis=1), dtype=bool)
    return free


def plan_transit(
    dsm: Path,
    dtm: Path | None,
    frame: EnuFrame,
    launch_m: tuple[float, float],
    entry_m: tuple[float, float],
    *,
    radius_m: float,
    clearance_m: float,
    max_slope: float,
    ceiling_agl_m: float,
    what: str,
) -> Transit:
    """The transit from ``launch_m`` to above ``entry_m`` (see the module docstring)."""
    from scoutgcs.geodata.georef import parse_crs
    from scoutgcs.geodata.geotiff import open_raster

    a = np.asarray(launch_m, dtype=np.float64)
    b = np.asarray(entry_m, dtype=np.float64)
    length_m = float(np.linalg.norm(b - a))
    legs = max(1, math.ceil(length_m / CAMPAIGN_TRANSIT_STEP_M))
    xy = a + np.linspace(0.0, 1.0, legs + 1)[:, None] * (b - a)
    xy[-1] = b
    floors = np.empty(legs)
    largest = 0
    with open_raster(dsm, "map") as ds:
        crs = parse_crs(ds.crs, str(dsm))
        for k in range(legs):
            try:
                floors[k], cells = _leg_surface(ds, crs, frame, xy[k], xy[k + 1], radius_m)
            except MapError as exc:
                raise MapError(f"{what}: {exc}") from None
            largest = max(largest, cells)
    # The ground under the line, every metre or so along it (for the band and the ceiling).
    n = max(2, math.ceil(length_m) + 1)
    frac = np.linspace(0.0, 1.0, n)
    along = a + frac[:, None] * (b - a)
    ground = ground_amsl_at(dsm, dtm, frame, along, what)
    leg_of = np.minimum((frac * legs).astype(int), legs - 1)
    ground_max = np.full(legs, -np.inf)
    np.maximum.at(ground_max, leg_of, ground)
    # Each leg at the band's height above its ground, and clear of its highest surface.
    leg_need = np.maximum(ground_max + clearance_m, floors + CAMPAIGN_TRANSIT_CLEARANCE_M)
    need = np.empty(legs + 1)
    need[0] = leg_need[0]
    need[-1] = leg_need[-1]
    need[1:-1] = np.maximum(leg_need[:-1], leg_need[1:])
    dist = np.linspace(0.0, length_m, legs + 1)
    slope = CAMPAIGN_TRANSIT_SLOPE_SHARE * max_slope
    z = np.max(need[None, :] - slope * np.abs(dist[:, None] - dist[None, :]), axis=1)
    # The height above the ground as the check measures it: the linear profile over the DTM.
    agl = np.interp(frac * length_m, dist, z) - ground
    worst = int(np.argmax(agl))
    if agl[worst] > ceiling_agl_m:
        k = int(leg_of[worst])
        raise PlanningError(
            f"{what}: the straight transit must fly {agl[worst]:.0f} m above the ground "
            f"{frac[worst] * length_m:.0f} m from the launch (a surface of {floors[k]:.1f} m AMSL "
            f"within {radius_m:g} m of the line there), over the ceiling {ceiling_agl_m:g} m; "
            "add a launch site nearer the block or raise --max-alt"
        )
    keep = _bends(dist, z)
    return Transit(
        xy_m=xy[keep],
        z_amsl_m=z[keep],
        floor_amsl_m=floors,
        ground_min_amsl_m=float(ground.min()),
        launch_ground_amsl_m=float(ground[0]),
        windows=legs,
        window_cells_max=largest,
    )


def _bends(dist: FloatArray, z: FloatArray) -> NDArray[np.intp]:
    """The vertices where the profile bends (the others lie on the line between their
    neighbours, so dropping them flies the same 3D line)."""
    keep = np.ones(len(z), dtype=bool)
    if len(z) > 2:
        d0, d1, d2 = dist[:-2], dist[1:-1], dist[2:]
        between = z[:-2] + (z[2:] - z[:-2]) * (d1 - d0) / np.maximum(d2 - d0, 1e-12)
        keep[1:-1] = np.abs(z[1:-1] - between) > 1e-6
    return np.flatnonzero(keep)
