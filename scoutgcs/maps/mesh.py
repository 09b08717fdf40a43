"""Triangle meshes (``.obj .stl .ply .glb .off``, metres, z up) rasterised to a height map.

The map reaches a margin of open ground beyond the mesh (``MESH_MARGIN_M``; ``city.obj?margin=M``
or ``city.obj?extent=X0,Y0,X1,Y1`` to choose), so a building standing alone can be flown round.

Each cell takes the highest surface above its centre: every upward-facing triangle is tested against
the cell centres inside its bounding box, all in numpy (no ray casting, no per-cell loop). Heights
are measured from the ground: the top of a ground plane if the mesh has one (an upward face spanning
the whole extent, e.g. a slab under the city), otherwise the mesh's lowest z.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from scoutgcs.atomic import write_atomically
from scoutgcs.config import (
    DEFAULT_MAP_RESOLUTION_M,
    GEOMETRY_EPS_CELLS,
    MESH_MARGIN_M,
    MESH_RASTER_BATCH_PAIRS,
)
from scoutgcs.errors import MapError
from scoutgcs.maps.base import ObstacleMap
from scoutgcs.maps.registry import parse_options, register_suffix_with_options
from scoutgcs.trajectory import FloatArray, GridSpec

MESH_HEIGHT_DECIMALS = 6
"""Heights read from a mesh are rounded to a micrometre (far below any map resolution)."""

if TYPE_CHECKING:
    import trimesh

MESH_SUFFIXES = (".obj", ".stl", ".ply", ".glb", ".off")

BOX_COLUMNS = ("x_min_m", "y_min_m", "x_max_m", "y_max_m", "height_m")
"""Columns of a box-city array: footprint corners and height above ground (z = 0)."""


def load_mesh(path: Path, resolution_m: float | None, options: str = "") -> ObstacleMap:
    """Read a closed mesh and rasterise it at ``resolution_m`` (default 1 m).

    The map reaches ``MESH_MARGIN_M`` beyond the mesh's bounds unless ``options`` (the text after
    ``?`` in ``city.obj?margin=20``) give ``margin=M`` or ``extent=X0,Y0,X1,Y1`` in metres.
    """
    import trimesh

    src = str(path) + (f"?{options}" if options else "")
    margin_m, extent_m = _extent_options(options, src)
    try:
        loaded = trimesh.load(path, force="mesh")
    except Exception as exc:  # trimesh raises many unrelated types for a bad file
        raise MapError(f"{src}: not a readable mesh ({_reason(exc)})") from None
    if not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0:
        raise MapError(f"{src}: the mesh is empty (no triangles)")
    if not np.all(np.isfinite(loaded.vertices)):
        raise MapError(f"{src}: the mesh has NaN or infinite vertex coordinates")
    if not _is_closed(loaded):
        raise MapError(f"{src}: the mesh is not watertight (closed); obstacles need closed solids")
    res = DEFAULT_MAP_RESOLUTION_M if resolution_m is None else resolution_m
    return mesh_to_map(loaded, res, source=src, margin_m=margin_m, extent_m=extent_m)


def _extent_options(options: str, where: str) -> tuple[float, Extent | None]:
    """``margin=M`` (metres >= 0) or ``extent=X0,Y0,X1,Y1`` (metres, X1 > X0, Y1 > Y0)."""
    raw = parse_options(options, where)
    unknown = sorted(set(raw) - {"margin", "extent"})
    if unknown:
        raise MapError(f"{where}: unknown mesh option {unknown[0]!r}; expected margin or extent")
    if "margin" in raw and "extent" in raw:
        raise MapError(f"{where}: give margin or extent, not both")
    if "extent" in raw:
        try:
            x0, y0, x1, y1 = (float(v) for v in raw["extent"].split(","))
        except ValueError:
            raise MapError(
                f"{where}: extent {raw['extent']!r}: expected X0,Y0,X1,Y1 in metres"
            ) from None
        if not (all(math.isfinite(v) for v in (x0, y0, x1, y1)) and x1 > x0 and y1 > y0):
            raise MapError(
                f"{where}: extent {raw['extent']!r}: expected finite X0 < X1 and Y0 < Y1"
            )
        return 0.0, (x0, y0, x1, y1)
    if "margin" in raw:
        try:
            margin_m = float(raw["margin"])
        except ValueError:
            margin_m = math.nan
        if not (math.isfinite(margin_m) and margin_m >= 0):
            raise MapError(f"{where}: margin {raw['margin']!r}: expected metres >= 0")
        return margin_m, None
    return MESH_MARGIN_M, None


Extent = tuple[float, float, float, float]
"""x0, y0, x1, y1 in metres (the mesh's frame)."""


def mesh_to_map(
    mesh: trimesh.Trimesh,
    resolution_m: float,
    *,
    source: str = "",
    margin_m: float = 0.0,
    extent_m: Extent | None = None,
) -> ObstacleMap:
    """Rasterise ``mesh`` to a height map: over ``extent_m`` if given, else over the mesh's
    bounds grown by ``margin_m`` on every side (open ground there)."""
    vertices = np.asarray(mesh.vertices, dtype=np.float64)
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    if extent_m is None:
        corner = lo[:2] - margin_m
        far = hi[:2] + margin_m
    else:
        corner, far = np.array(extent_m[:2]), np.array(extent_m[2:])
    extent = (far - corner) / resolution_m
    # A mesh exactly 100 m wide at 1 m is 100 cells, not 101 because of rounding noise.
    shape = tuple(max(1, math.ceil(e - GEOMETRY_EPS_CELLS * max(1.0, e))) for e in extent)
    grid = GridSpec(
        (int(shape[0]), int(shape[1])), resolution_m, (float(corner[0]), float(corner[1]))
    )
    triangles = vertices[np.asarray(mesh.faces)]
    # The highest surface over a point of a closed solid is always an upward-facing face, so the
    # downward faces (half of them) need no testing. Winding says which way a face points.
    outward = 1.0 if float(mesh.volume) >= 0 else -1.0
    upward = triangles[outward * _xy_area2(triangles) > 0]
    top = rasterise_top_m(upward, grid)
    ground_z = _ground_z_m(upward, lo, hi)
    heights = np.where(np.isfinite(top), np.maximum(top - ground_z, 0.0), 0.0)
    # Ray casting leaves ~1e-14 m of noise; a roof modelled at exactly 30 m must read as 30 m, or a
    # threshold test (band projection) would flip at scattered cells.
    heights = np.round(heights, MESH_HEIGHT_DECIMALS).astype(np.float64)
    return ObstacleMap(grid, heights, source=source)


def rasterise_top_m(triangles_m: FloatArray, grid: GridSpec) -> FloatArray:
    """Highest z of the triangles (T, 3, 3) above each cell centre; ``-inf`` where none covers it.

    A centre on a shared edge counts for both triangles (a small tolerance keeps it covered).
    """
    tri = np.asarray(triangles_m, dtype=np.float64)
    top = np.full(grid.shape[0] * grid.shape[1], -np.inf)
    res = grid.resolution_m
    origin = np.asarray(grid.origin_m)
    xy = (tri[:, :, :2] - origin) / res - 0.5  # vertices in "cell-centre index" units
    p0, p1, p2 = xy[:, 0], xy[:, 1], xy[:, 2]
    area2 = (p1[:, 0] - p0[:, 0]) * (p2[:, 1] - p0[:, 1]) - (p1[:, 1] - p0[:, 1]) * (
        p2[:, 0] - p0[:, 0]
    )
    keep = np.abs(area2) > GEOMETRY_EPS_CELLS  # walls are edges seen from above
    lo_idx = np.ceil(xy.min(axis=1) - GEOMETRY_EPS_CELLS).astype(np.int64)
    hi_idx = np.floor(xy.max(axis=1) + GEOMETRY_EPS_CELLS).astype(np.int64)
    lo_idx = np.maximum(lo_idx, 0)
    hi_idx[:, 0] = np.minimum(hi_idx[:, 0], grid.shape[0] - 1)
    hi_idx[:, 1] = np.minimum(hi_idx[:, 1], grid.shape[1] - 1)
    span = np.maximum(hi_idx - lo_idx + 1, 0)
    counts = np.where(keep, span[:, 0] * span[:, 1], 0)
    order = np.flatnonzero(counts)
    cumulative = np.cumsum(counts[order])
    start = 0
    while start < len(order):
        base = cumulative[start - 1] if start > 0 else 0
        stop = int(np.searchsorted(cumulative, base + MESH_RASTER_BATCH_PAIRS, side="right"))
        stop = max(stop, start + 1)
        _rasterise_batch(
            top, grid, order[start:stop], counts, lo_idx, span, xy, area2, tri[:, :, 2]
        )
        start = stop
    return top.reshape(grid.shape)


def _rasterise_batch(
    top: FloatArray,
    grid: GridSpec,
    ids: NDArray[np.int64],
    counts: NDArray[np.int64],
    lo_idx: NDArray[np.int64],
    span: NDArray[np.int64],
    xy: FloatArray,
    area2: FloatArray,
    z: FloatArray,
) -> None:
    """Test every (triangle, cell centre in its box) pair of triangles ``ids``; keep the max z."""
    n = counts[ids]
    tri_of = np.repeat(ids, n)
    offsets = np.concatenate([[0], np.cumsum(n)[:-1]])
    local = np.arange(len(tri_of)) - np.repeat(offsets, n)
    width = span[tri_of, 1]
    ix = lo_idx[tri_of, 0] + local // width
    iy = lo_idx[tri_of, 1] + local % width
    px, py = ix.astype(np.float64), iy.astype(np.float64)
    v = xy[tri_of]
    # Barycentric weights from signed areas; all >= 0 (within tolerance) means inside.
    w0 = (v[:, 1, 0] - px) * (v[:, 2, 1] - py) - (v[:, 1, 1] - py) * (v[:, 2, 0] - px)
    w1 = (v[:, 2, 0] - px) * (v[:, 0, 1] - py) - (v[:, 2, 1] - py) * (v[:, 0, 0] - px)
    a = area2[tri_of]
    w0, w1 = w0 / a, w1 / a
    w2 = 1.0 - w0 - w1
    tol = -GEOMETRY_EPS_CELLS
    inside = (w0 >= tol) & (w1 >= tol) & (w2 >= tol)
    zt = z[tri_of]
    height = w0 * zt[:, 0] + w1 * zt[:, 1] + w2 * zt[:, 2]
    flat = ix[inside] * grid.shape[1] + iy[inside]
    np.maximum.at(top, flat, height[inside])


def box_city_mesh(
    boxes_m: FloatArray, ground_m: tuple[float, float, float, float] | None = None
) -> trimesh.Trimesh:
    """One closed box per row of ``boxes_m`` (columns :data:`BOX_COLUMNS`), standing on z = 0.

    ``ground_m`` (x_min, y_min, x_max, y_max) adds a thin ground slab whose top is z = 0, so the map
    covers the streets around the buildings too.
    """
    import trimesh

    boxes = _checked_boxes(boxes_m)
    parts = []
    for x0, y0, x1, y1, h in boxes:
        extents = (x1 - x0, y1 - y0, h)
        centre = np.eye(4)
        centre[:3, 3] = ((x0 + x1) / 2, (y0 + y1) / 2, h / 2)
        parts.append(trimesh.creation.box(extents=extents, transform=centre))
    if ground_m is not None:
        gx0, gy0, gx1, gy1 = ground_m
        slab = np.eye(4)
        slab[:3, 3] = ((gx0 + gx1) / 2, (gy0 + gy1) / 2, -GROUND_SLAB_M / 2)
        parts.append(
            trimesh.creation.box(extents=(gx1 - gx0, gy1 - gy0, GROUND_SLAB_M), transform=slab)
        )
    if not parts:
        raise ValueError("a box city needs at least one box or a ground slab")
    city = trimesh.util.concatenate(parts)
    assert isinstance(city, trimesh.Trimesh)
    return city


GROUND_SLAB_M = 1.0
"""Thickness of the optional ground slab under a box city (its top is the ground, z = 0)."""


def box_city_heightmap(boxes_m: FloatArray, grid: GridSpec) -> FloatArray:
    """The height map of a box city sampled at cell centres (the tallest box covering each centre).

    Sampling the same centres as :func:`rasterise_top_m` makes the two agree everywhere except
    where a box edge passes (within rounding) through a row of cell centres: there the mesh's
    tolerance says covered while this half-open test may say not.
    """
    boxes = _checked_boxes(boxes_m)
    heights = np.zeros(grid.shape)
    cx = grid.origin_m[0] + (np.arange(grid.shape[0]) + 0.5) * grid.resolution_m
    cy = grid.origin_m[1] + (np.arange(grid.shape[1]) + 0.5) * grid.resolution_m
    for x0, y0, x1, y1, h in boxes:
        ix = np.flatnonzero((cx >= x0) & (cx < x1))
        iy = np.flatnonzero((cy >= y0) & (cy < y1))
        if len(ix) and len(iy):
            block = heights[ix[0] : ix[-1] + 1, iy[0] : iy[-1] + 1]
            np.maximum(block, h, out=block)
    return heights


def export_mesh(mesh: trimesh.Trimesh, path: str | Path) -> None:
    """Write a mesh atomically; the format follows the suffix (any of :data:`MESH_SUFFIXES`)."""
    file_type = Path(path).suffix.lower().lstrip(".")

    def write(tmp: Path) -> None:
        mesh.export(tmp, file_type=file_type)

    write_atomically(path, write)


def _is_closed(mesh: trimesh.Trimesh) -> bool:
    """True if every edge is walked as often in one direction as in the other.

    That is what "watertight" means for a union of closed solids: trimesh's own test wants each edge
    in exactly two faces, which refuses buildings that touch or coincide (their shared edges have
    four faces), although each is closed.
    """
    if mesh.is_watertight:
        return True
    edges = np.asarray(mesh.edges, dtype=np.int64)
    n = int(edges.max()) + 1
    forward = np.sort(edges[:, 0] * n + edges[:, 1])
    backward = np.sort(edges[:, 1] * n + edges[:, 0])
    return bool(np.array_equal(forward, backward))


def _ground_z_m(upward_m: FloatArray, lo_m: FloatArray, hi_m: FloatArray) -> float:
    """The ground: the top of a ground plane if the mesh has one, else the mesh's lowest z.

    A ground plane is an upward face spanning the whole xy extent (the top of a slab under the
    city, in two triangles); if several do, the lowest one is the ground.
    """
    tol = GEOMETRY_EPS_CELLS * max(
        1.0, float(np.abs(hi_m[:2]).max()), float(np.abs(lo_m[:2]).max())
    )
    spans = np.all(upward_m[:, :, :2].min(axis=1) <= lo_m[:2] + tol, axis=1) & np.all(
        upward_m[:, :, :2].max(axis=1) >= hi_m[:2] - tol, axis=1
    )
    if not np.any(spans):
        return float(lo_m[2])
    return float(upward_m[spans][:, :, 2].max(axis=1).min())


def _xy_area2(triangles_m: FloatArray) -> FloatArray:
    """Twice the signed area of each triangle seen from above (> 0: counter-clockwise, up)."""
    p0, p1, p2 = triangles_m[:, 0, :2], triangles_m[:, 1, :2], triangles_m[:, 2, :2]
    d1, d2 = p1 - p0, p2 - p0
    return np.asarray(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0], dtype=np.float64)


def _checked_boxes(boxes_m: FloatArray) -> NDArray[np.float64]:
    boxes = np.asarray(boxes_m, dtype=np.float64).reshape(-1, len(BOX_COLUMNS))
    if not np.all(np.isfinite(boxes)):
        raise ValueError("box coordinates must be finite")
    bad = (boxes[:, 2] <= boxes[:, 0]) | (boxes[:, 3] <= boxes[:, 1]) | (boxes[:, 4] <= 0)
    if np.any(bad):
        raise ValueError(
            f"box {int(np.argmax(bad))} has no volume: {boxes[np.argmax(bad)].tolist()}"
        )
    return boxes


def _reason(exc: BaseException) -> str:
    return str(exc).splitlines()[0] if str(exc) else type(exc).__name__


register_suffix_with_options(MESH_SUFFIXES, load_mesh)
