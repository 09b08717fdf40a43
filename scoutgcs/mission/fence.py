"""Geofence and rally points: from a height map to MAV_CMD 5001/5002 (fence) and 5100 (rally) items.

The fence is a backstop for the planner, not a second planner: an inclusion polygon on the map
boundary less a margin, and one convex exclusion polygon around each obstacle that reaches above the
ceiling (nothing can overfly those). A convex outline of a concave obstacle may cover free space the
path uses; such a polygon is left out and said so, because a fence the mission breaches is worse
than none. Fence lists are also read and written by the formats, through :class:`FenceShapes`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from scoutgcs.config import MissionSettings
from scoutgcs.errors import ConfigError, MissionFormatError
from scoutgcs.mission.geo import GeoOrigin, enu2geodetic
from scoutgcs.mission.items import (
    ITEM_LIMITS,
    MavCmd,
    MavFrame,
    MissionItem,
    MissionType,
    autopilot_from_name,
    deg2e7,
    e72deg,
    wire_float,
)
from scoutgcs.trajectory import FloatArray, GridSpec, resample_polyline

MIN_POLYGON_VERTICES = 3
BOX_VERTICES = 4
PATH_CHECK_SPACING_CELLS = 0.5
"""Path samples per cell when checking that no exclusion polygon covers the planned path."""


@dataclass(frozen=True)
class FencePolygon:
    """A fence polygon, open (first vertex not repeated), vertices as (lat_deg, lon_deg)."""

    inclusion: bool
    vertices_deg: tuple[tuple[float, float], ...]


@dataclass(frozen=True)
class FenceCircle:
    inclusion: bool
    center_deg: tuple[float, float]
    radius_m: float


@dataclass(frozen=True)
class FenceShapes:
    """A fence list as shapes; item order is return point, polygons, then circles."""

    polygons: tuple[FencePolygon, ...] = ()
    circles: tuple[FenceCircle, ...] = ()
    return_point: tuple[float, float, float] | None = None
    """(lat_deg, lon_deg, alt_m) of MAV_CMD_NAV_FENCE_RETURN_POINT, if any."""


def _fence_item(
    seq: int, command: MavCmd, lat_deg: float, lon_deg: float, param1: float = 0.0, z: float = 0.0
) -> MissionItem:
    return MissionItem(
        seq=seq,
        frame=MavFrame.GLOBAL,
        command=command,
        current=1 if seq == 0 else 0,
        autocontinue=0,  # fence points do not sequence a flight (QGC, MAVSDK, ArduPilot: 0)
        param1=param1,
        x=deg2e7(lat_deg),
        y=deg2e7(lon_deg),
        z=z,
        mission_type=MissionType.FENCE,
    )


def fence_items(shapes: FenceShapes) -> tuple[MissionItem, ...]:
    """The fence list (mission_type 1) for ``shapes``; polygon vertices carry p1 = vertex count."""
    items: list[MissionItem] = []
    if shapes.return_point is not None:
        lat, lon, alt = shapes.return_point
        items.append(_fence_item(0, MavCmd.NAV_FENCE_RETURN_POINT, lat, lon, z=wire_float(alt)))
    for number, polygon in enumerate(shapes.polygons):
        if len(polygon.vertices_deg) < MIN_POLYGON_VERTICES:
            raise MissionFormatError(
                f"fence polygon {number}: {len(polygon.vertices_deg)} vertices, need at least 3"
            )
        command = (
            MavCmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION
            if polygon.inclusion
            else MavCmd.NAV_FENCE_POLYGON_VERTEX_EXCLUSION
        )
        for lat, lon in polygon.vertices_deg:
            items.append(
                _fence_item(len(items), command, lat, lon, param1=float(len(polygon.vertices_deg)))
            )
    for circle in shapes.circles:
        command = (
            MavCmd.NAV_FENCE_CIRCLE_INCLUSION
            if circle.inclusion
            else MavCmd.NAV_FENCE_CIRCLE_EXCLUSION
        )
        lat, lon = circle.center_deg
        items.append(_fence_item(len(items), command, lat, lon, param1=wire_float(circle.radius_m)))
    return tuple(items)


_VERTEX_COMMANDS = {
    MavCmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION: True,
    MavCmd.NAV_FENCE_POLYGON_VERTEX_EXCLUSION: False,
}
_CIRCLE_COMMANDS = {
    MavCmd.NAV_FENCE_CIRCLE_INCLUSION: True,
    MavCmd.NAV_FENCE_CIRCLE_EXCLUSION: False,
}


def fence_shapes(items: Sequence[MissionItem]) -> FenceShapes:
    """Group a fence list into shapes; raises :class:`MissionFormatError` naming a malformed item.

    Consecutive vertices of one command form a polygon of exactly p1 vertices.
    """
    polygons: list[FencePolygon] = []
    circles: list[FenceCircle] = []
    return_point: tuple[float, float, float] | None = None
    index = 0
    while index < len(items):
        item = items[index]
        if item.command in _VERTEX_COMMANDS:
            count = item.param1
            if not (count >= MIN_POLYGON_VERTICES and float(count).is_integer()):
                raise MissionFormatError(
                    f"fence item {item.seq}: polygon vertex count p1={count}, need an integer >= 3"
                )
            group = items[index : index + int(count)]
            if len(group) < count or any(
                g.command != item.command or g.param1 != count for g in group
            ):
                raise MissionFormatError(
                    f"fence item {item.seq}: polygon says {int(count)} vertices, but the next "
                    f"items do not all continue it"
                )
            polygons.append(
                FencePolygon(
                    inclusion=_VERTEX_COMMANDS[MavCmd(item.command)],
                    vertices_deg=tuple((g.lat_deg, g.lon_deg) for g in group),
                )
            )
            index += int(count)
            continue
        if item.command in _CIRCLE_COMMANDS:
            circles.append(
                FenceCircle(
                    inclusion=_CIRCLE_COMMANDS[MavCmd(item.command)],
                    center_deg=(item.lat_deg, item.lon_deg),
                    radius_m=item.param1,
                )
            )
        elif item.command == MavCmd.NAV_FENCE_RETURN_POINT and return_point is None:
            return_point = (item.lat_deg, item.lon_deg, item.z)
        else:
            raise MissionFormatError(
                f"fence item {item.seq}: command {item.command} is not a fence vertex, circle or "
                f"a single return point"
            )
        index += 1
    return FenceShapes(tuple(polygons), tuple(circles), return_point)


def rally_items(
    points_m: Sequence[Sequence[float]], origin: GeoOrigin, default_alt_m: float
) -> tuple[MissionItem, ...]:
    """Rally points from local (x, y[, z]) metres: 5100 items, mission_type 2, relative altitude."""
    if not points_m:
        return ()
    xyz = np.array(
        [(p[0], p[1], p[2] if len(p) > 2 else default_alt_m) for p in points_m], dtype=np.float64
    )
    lat, lon, _ = enu2geodetic(xyz, origin)
    lat_a, lon_a = np.atleast_1d(lat), np.atleast_1d(lon)
    return tuple(
        MissionItem(
            seq=i,
            frame=MavFrame.GLOBAL_RELATIVE_ALT,
            command=MavCmd.NAV_RALLY_POINT,
            current=1 if i == 0 else 0,
            autocontinue=0,  # rally points are not flown in sequence (QGC, MAVSDK: 0)
            x=deg2e7(float(lat_a[i])),
            y=deg2e7(float(lon_a[i])),
            z=wire_float(float(xyz[i, 2])),
            mission_type=MissionType.RALLY,
        )
        for i in range(len(xyz))
    )


# --- Fence from a height map ---------------------------------------------------------------------


@dataclass(frozen=True)
class Geofence:
    """The fence items plus one note per obstacle left out (and why)."""

    items: tuple[MissionItem, ...]
    notes: tuple[str, ...] = ()


def _convex_hull_m(points_m: FloatArray) -> FloatArray:
    """Counter-clockwise convex hull vertices (K, 2) of a point set (monotone chain)."""
    pts = np.unique(np.round(points_m, 9), axis=0)
    order = np.lexsort((pts[:, 1], pts[:, 0]))
    pts = pts[order]

    def half(seq: FloatArray) -> list[FloatArray]:
        chain: list[FloatArray] = []
        for p in seq:
            while len(chain) >= 2:
                a, b = chain[-2], chain[-1]
                cross = (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0])
                if cross > 0:
                    break
                chain.pop()
            chain.append(p)
        return chain

    lower = half(pts)
    upper = half(pts[::-1])
    return np.array(lower[:-1] + upper[:-1], dtype=np.float64)


def _box_m(points_m: FloatArray) -> FloatArray:
    lo, hi = points_m.min(axis=0), points_m.max(axis=0)
    return np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]])


def _inside_convex(polygon_m: FloatArray, points_m: FloatArray) -> NDArray[np.bool_]:
    """True where a point lies inside (or on) a counter-clockwise convex polygon."""
    a = polygon_m
    b = np.roll(polygon_m, -1, axis=0)
    edge = b - a
    rel = points_m[:, None, :] - a[None, :, :]
    cross = edge[None, :, 0] * rel[..., 1] - edge[None, :, 1] * rel[..., 0]
    result: NDArray[np.bool_] = np.all(cross >= 0, axis=1)
    return result


def _component_points_m(cells: FloatArray, grid: GridSpec, margin_m: float) -> FloatArray:
    """Corners of the component's cells, pushed out by ``margin_m`` (a square buffer)."""
    res = grid.resolution_m
    lower = cells * res + np.asarray(grid.origin_m)
    corners = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    grow = np.array([[-1.0, -1.0], [1.0, -1.0], [-1.0, 1.0], [1.0, 1.0]]) * margin_m
    pts = lower[:, None, :] + corners[None] * res + grow[None]
    reshaped: FloatArray = pts.reshape(-1, 2)
    return reshaped


def _to_polygon(vertices_m: FloatArray, origin: GeoOrigin, inclusion: bool) -> FencePolygon:
    enu = np.column_stack([vertices_m, np.zeros(len(vertices_m))])
    lat, lon, _ = enu2geodetic(enu, origin)
    return FencePolygon(
        inclusion=inclusion,
        vertices_deg=tuple(
            (e72deg(deg2e7(float(a))), e72deg(deg2e7(float(b))))
            for a, b in zip(np.atleast_1d(lat), np.atleast_1d(lon), strict=True)
        ),
    )


@dataclass(frozen=True)
class FenceOutlines:
    """The geofence in the local frame: the boundary to stay inside and the outlines to keep out
    of, each a (K, 2) array of ENU metres; notes say which obstacles were left out and why."""

    boundary_m: FloatArray
    exclusions_m: tuple[FloatArray, ...]
    notes: tuple[str, ...] = ()


def geofence_from_heightmap(
    heightmap_m: FloatArray,
    grid: GridSpec,
    origin: GeoOrigin,
    settings: MissionSettings,
    ceiling_m: float,
    path_enu: FloatArray | None = None,
) -> Geofence:
    """The geofence for a map as mission items (see :func:`fence_outlines_m`)."""
    outlines = fence_outlines_m(heightmap_m, grid, settings, ceiling_m, path_enu)
    polygons = [_to_polygon(outlines.boundary_m, origin, inclusion=True)]
    polygons += [_to_polygon(o, origin, inclusion=False) for o in outlines.exclusions_m]
    return Geofence(fence_items(FenceShapes(polygons=tuple(polygons))), outlines.notes)


def fence_outlines_m(
    heightmap_m: FloatArray,
    grid: GridSpec,
    settings: MissionSettings,
    ceiling_m: float,
    path_enu: FloatArray | None = None,
) -> FenceOutlines:
    """The geofence for a map: boundary inclusion polygon and exclusions above ``ceiling_m``.

    ``heightmap_m[ix, iy]`` is the obstacle top above ground (``inf`` for 2D maps). Obstacles are
    the connected components (8-neighbour) above the ceiling, outlined by the convex hull of their
    cells grown by ``settings.fence_margin_m``. The autopilot's fence-item limit (PX4: 64 in all) is
    kept by turning hulls into boxes, then by leaving out the smallest obstacles. With ``path_enu``,
    a polygon that would cover the path is left out, and a path outside the boundary fence raises.
    """
    from scipy import ndimage

    heights = np.asarray(heightmap_m, dtype=np.float64)
    if heights.shape != grid.shape:
        raise ConfigError(
            f"fence: heightmap shape {heights.shape} does not match grid {grid.shape}"
        )
    margin_m = settings.fence_margin_m
    x0, y0, x1, y1 = grid.bounds_m
    if 2 * margin_m >= min(x1 - x0, y1 - y0):
        raise ConfigError(
            f"geofence margin {margin_m:g} m (--fence-margin; fence_margin_m in a scenario) "
            "leaves no room inside a "
            f"{x1 - x0:g} x {y1 - y0:g} m map"
        )
    boundary_m = np.array(
        [
            [x0 + margin_m, y0 + margin_m],
            [x1 - margin_m, y0 + margin_m],
            [x1 - margin_m, y1 - margin_m],
            [x0 + margin_m, y1 - margin_m],
        ]
    )
    samples_m: FloatArray | None = None
    if path_enu is not None:
        path = np.asarray(path_enu, dtype=np.float64)[:, :2]
        # The boundary is convex, so the path is inside it exactly when its vertices are: check
        # them first, so a far-off waypoint (1e7 m) is refused without sampling 1e7 m of legs.
        checked = path
        outside = np.flatnonzero(~_inside_convex(boundary_m, path))
        if not outside.size:
            samples_m = resample_polyline(path, grid.resolution_m * PATH_CHECK_SPACING_CELLS)
            checked = samples_m
            outside = np.flatnonzero(~_inside_convex(boundary_m, samples_m))
        if outside.size:
            p = checked[outside[0]]
            raise ConfigError(
                f"geofence margin {margin_m:g} m (--fence-margin; fence_margin_m in a scenario): "
                "the path passes "
                f"({p[0]:.1f}, {p[1]:.1f}) m, outside the boundary fence; lower the margin or keep "
                "the path off the map edge"
            )

    labels, count = ndimage.label(heights > ceiling_m, structure=np.ones((3, 3)))
    notes: list[str] = []
    hulls: list[tuple[int, FloatArray, FloatArray]] = []  # (cells, hull, points)
    for number in range(1, count + 1):
        cells = np.argwhere(labels == number).astype(np.float64)
        points = _component_points_m(cells, grid, margin_m)
        hull = _convex_hull_m(points)
        if samples_m is not None and np.any(_inside_convex(hull, samples_m)):
            box = _box_m(points)
            notes.append(
                f"obstacle at ({box[0, 0]:.0f}, {box[0, 1]:.0f}) m: its convex outline covers "
                "the path, so it has no exclusion polygon"
            )
            continue
        hulls.append((len(cells), hull, points))

    limit = ITEM_LIMITS[autopilot_from_name(settings.autopilot)][MissionType.FENCE]
    budget = limit - BOX_VERTICES
    outlines = [hull for _, hull, _ in hulls]
    total = sum(len(o) for o in outlines)
    # Largest hulls become boxes first: a box still contains the obstacle, with fewer vertices.
    for index in sorted(range(len(hulls)), key=lambda i: -len(outlines[i])):
        if total <= budget:
            break
        if len(outlines[index]) > BOX_VERTICES:
            total -= len(outlines[index]) - BOX_VERTICES
            outlines[index] = _box_m(hulls[index][2])
    kept = sorted(range(len(hulls)), key=lambda i: -hulls[i][0])
    while total > budget and kept:
        dropped = kept.pop()
        total -= len(outlines[dropped])
        lo = outlines[dropped].min(axis=0)
        notes.append(
            f"obstacle at ({lo[0]:.0f}, {lo[1]:.0f}) m: left out, the {limit}-item fence limit "
            "is reached"
        )
    return FenceOutlines(boundary_m, tuple(outlines[i] for i in sorted(kept)), tuple(notes))


def rally_for_settings(origin: GeoOrigin, settings: MissionSettings) -> tuple[MissionItem, ...]:
    """The rally list the settings ask for (``rally_points_m``, default height ``rally_alt_m``)."""
    return rally_items(settings.rally_points_m, origin, settings.rally_alt_m)
