"""The per-map taut visibility graph of convex corners, and one compiled query over it.

Why: on maps of up to some tens of thousands of corners a query through the general exact search
(:mod:`~scoutgcs.planning.path2d.visgraph`) spends most of its time not searching but finding
each expanded corner's neighbours again, plus milliseconds of Python around it (labelling,
arrays, checks), while an 8-connected grid A* in C answers in a tenth of a millisecond. Sites,
surveys and campaigns plan hundreds of legs on one map, so the neighbours are found once per map:

* **Preprocessing** (once per map, cached by the grid and a hash of the mask like
  :func:`~scoutgcs.planning.path2d.visgraph.map_corners`): every corner's taut neighbours, the
  corners it sees whose edge is tangent at both ends (a shortest path has no other edges), in CSR
  arrays; and the 4-connected free components, which decide reachability of a query at once
  (under the supercover rule two free cells are joined by a free path exactly when they are
  4-connected). Up to ``CORNER_GRAPH_MAX_CORNERS`` corners and ``CORNER_GRAPH_MAX_EDGES`` edges;
  past either the caller keeps the general search.
* **Query** (one compiled call): the direct sight line, the corners the target sees and those the
  start sees, A* with the Euclidean heuristic over the graph (consistent, so the target is popped
  at its exact length), the path, and the drop of vertices the path runs straight through.

Neighbours are found ring by ring around the point while the blocked squares met so far hide
their directions (merged intervals, and the sectors they cover for a quick look-up): once
every taut direction is hidden nothing farther is visible; past
``CORNER_GRAPH_RING_RADIUS_CELLS`` only the blocks of vertices that reach into a direction still
in view are read. Every candidate not
hidden gets the compiled sight test, the rule of
:func:`~scoutgcs.planning.geometry.segments_free`, on the bend points the path will use
(``EXACT_CORNER_OFFSET_M`` off their vertices), so every edge of the graph is collision-free.
"""

from __future__ import annotations

import hashlib
import math
import time
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import NDArray
from scipy import ndimage

from scoutgcs.config import (
    CORNER_GRAPH_EAGER_CELLS,
    CORNER_GRAPH_EAGER_CORNERS,
    CORNER_GRAPH_LAZY_QUERIES,
    CORNER_GRAPH_MAX_CELL_ENTRIES,
    CORNER_GRAPH_MAX_CELLS,
    CORNER_GRAPH_MAX_CORNERS,
    CORNER_GRAPH_MAX_EDGES,
    CORNER_GRAPH_MAX_FAR,
    CORNER_GRAPH_RING_RADIUS_CELLS,
    CORNER_GRAPH_SECTORS,
    EXACT_BLOCK_CELLS,
    EXACT_CORNER_OFFSET_M,
    EXACT_MAP_CACHE_SIZE,
    EXACT_TOL_M,
    GEOMETRY_EPS_CELLS,
)
from scoutgcs.planning.path2d.kernels import (
    _SHADOW_MARGIN_RAD,
    _grow,
    _heap_pop,
    _heap_push,
    _sectors_hidden,
    segment_free_cells,
    square_span,
)
from scoutgcs.planning.path2d.visgraph import Corners, _taut_sector_table, map_corners
from scoutgcs.trajectory import FloatArray, GridSpec, IntArray

BoolArray = NDArray[np.bool_]

START_NODE = -1
"""Path node id of the query's start (corners are 0 .. n - 1)."""
TARGET_NODE = -2
"""Path node id of the query's target."""
COVER_CAPACITY = 4096
"""Most disjoint hidden-direction intervals a scan keeps (pieces past it are forgotten: safe)."""


@dataclass(frozen=True)
class CornerGraph:
    """One map's corners, their taut neighbours (CSR) and its free components."""

    corners: Corners
    uxy: FloatArray
    """Bend points in cell units (n, 2): the ends of sight lines and the lengths' points."""
    vert: FloatArray
    """Corner vertices in cell units (n, 2), integers: tangency is judged on them."""
    q_sign: IntArray
    """Sign product of each corner's diagonal into its blocked square."""
    node_at: IntArray
    """Corner index at each grid vertex ((nx + 1, ny + 1), -1 where there is none; int64 like
    every other corner id the compiled code reads, so each helper compiles once)."""
    offsets: IntArray
    """Corner u's neighbours are ``targets[offsets[u]:offsets[u + 1]]``."""
    targets: NDArray[np.int32]
    bucket_start: IntArray
    """Corners grouped by block of ``EXACT_BLOCK_CELLS`` vertices: each block's run, and the end."""
    bucket_items: IntArray
    cell_offsets: IntArray
    """Free cell k (flat id ix * ny + iy) may see the corners ``cell_items[cell_offsets[k]:
    cell_offsets[k + 1]]`` (every corner that any point of it sees, and some more)."""
    cell_items: NDArray[np.int32]
    far: IntArray
    """Corners that still see out past the rings: every start checks them."""
    labels: NDArray[np.int32]
    """4-connected free component of each cell (0 on blocked cells)."""
    built_s: float
    """What building this graph (corners included) cost."""


@njit(cache=True)
def _direction(dx: float, dy: float) -> float:
    """A monotone stand-in for ``atan2(dy, dx)`` on [-pi, pi] (the diamond angle, scaled): exact
    on the axes and diagonals, opposite directions pi apart, and a few divisions instead of a
    transcendental call. Shadows only compare directions, so any monotone measure keeps them
    exact; its slope against the true angle lies in [pi / 4, pi / 2] (see the taut margin)."""
    s = abs(dx) + abs(dy)
    if s == 0.0:
        return 0.0
    if dx >= 0.0:
        return 0.5 * math.pi * (dy / s)
    if dy >= 0.0:
        return 0.5 * math.pi * (2.0 - dy / s)
    return 0.5 * math.pi * (-2.0 - dy / s)


@njit(cache=True)
def _box_hidden(
    shadow: np.ndarray,
    taut: np.ndarray,
    cover_lo: np.ndarray,
    cover_hi: np.ndarray,
    m: int,
    px: float,
    py: float,
    x0: float,
    y0: float,
    side: float,
) -> bool:
    """True when every direction from (px, py) into the square [x0, x0 + side]^2 (cell units)
    is hidden (one hidden interval holds it) or lies in hidden or non-taut sectors
    (kernels._block_hidden in :func:`_direction` units, plus the exact intervals)."""
    if x0 <= px <= x0 + side and y0 <= py <= y0 + side:
        return False
    a0 = _direction(x0 - px, y0 - py)
    a1 = _direction(x0 + side - px, y0 - py)
    a2 = _direction(x0 - px, y0 + side - py)
    a3 = _direction(x0 + side - px, y0 + side - py)
    wraps, lo, hi = square_span(a0, a1, a2, a3)
    if wraps:  # [lo, pi] and [-pi, hi]
        upper = _covered(cover_lo, cover_hi, m, lo, math.pi) or _hidden_run(
            shadow, taut, lo, math.pi
        )
        return upper and (
            _covered(cover_lo, cover_hi, m, -math.pi, hi) or _hidden_run(shadow, taut, -math.pi, hi)
        )
    return _covered(cover_lo, cover_hi, m, lo, hi) or _hidden_run(shadow, taut, lo, hi)


@njit(cache=True)
def _consider(
    mask: np.ndarray,
    px: float,
    py: float,
    ox: float,
    oy: float,
    q_origin: int,
    w: int,
    uxy: np.ndarray,
    vert: np.ndarray,
    q_sign: np.ndarray,
    shadow: np.ndarray,
    cover_lo: np.ndarray,
    cover_hi: np.ndarray,
    m: int,
    width: float,
    eps: float,
) -> bool:
    """True when corner w is a taut neighbour of the point: tangent at w (and at the origin
    corner, ``q_origin`` != 0), in a direction not yet hidden, and in sight."""
    ddx = vert[w, 0] - ox
    ddy = vert[w, 1] - oy
    if q_sign[w] * ddx * ddy > 0 or q_origin * ddx * ddy > 0:
        return False
    theta = _direction(uxy[w, 0] - px, uxy[w, 1] - py)
    n_sec = shadow.shape[0]
    k = min(max(math.floor((theta + math.pi) / width), 0), n_sec - 1)
    if shadow[k] or _covered(cover_lo, cover_hi, m, theta, theta):
        return False
    return segment_free_cells(mask, px, py, uxy[w, 0], uxy[w, 1], eps)


@njit(cache=True)
def _covered(cover_lo: np.ndarray, cover_hi: np.ndarray, m: int, a: float, b: float) -> bool:
    """True when the directions [a, b] lie inside one hidden interval, with the margin."""
    lo = a - _SHADOW_MARGIN_RAD
    i_lo = 0
    i_hi = m
    while i_lo < i_hi:  # the first interval starting above lo
        mid = (i_lo + i_hi) >> 1
        if cover_lo[mid] <= lo:
            i_lo = mid + 1
        else:
            i_hi = mid
    return i_lo > 0 and cover_hi[i_lo - 1] >= b + _SHADOW_MARGIN_RAD


@njit(cache=True)
def _hide(
    shadow: np.ndarray,
    taut: np.ndarray,
    cover_lo: np.ndarray,
    cover_hi: np.ndarray,
    m: int,
    a: float,
    b: float,
) -> tuple[int, int]:
    """Add the hidden directions [a, b] to the sorted, disjoint intervals ``cover_*[:m]``
    (merging the ones it overlaps or touches) and close the sectors the merged interval now
    covers with ``_SHADOW_MARGIN_RAD`` to spare; returns (intervals, taut sectors closed).

    Why intervals, not per-sector reaches: squares meet the rings in no particular order, and a
    piece of a sector hidden before its neighbours would be forgotten, leaving the sector open
    (and the scan running) for ever. Touching squares share a grid point's direction exactly,
    and a ray through that point touches both, so touching intervals merge.
    """
    if _covered(cover_lo, cover_hi, m, a, b):
        return m, 0  # hidden already (most squares past the first rings)
    cap = cover_lo.shape[0]
    # First interval that ends at or after a, then every one that starts at or before b.
    i_lo = 0
    i_hi = m
    while i_lo < i_hi:
        mid = (i_lo + i_hi) >> 1
        if cover_hi[mid] < a:
            i_lo = mid + 1
        else:
            i_hi = mid
    i = i_lo
    j = i
    lo = a
    hi = b
    while j < m and cover_lo[j] <= b:
        lo = min(lo, cover_lo[j])
        hi = max(hi, cover_hi[j])
        j += 1
    merged = j - i
    if merged == 0:
        if m >= cap:
            return m, 0  # full: forgetting a piece only keeps directions open
        for k in range(m, i, -1):
            cover_lo[k] = cover_lo[k - 1]
            cover_hi[k] = cover_hi[k - 1]
        m += 1
    elif merged > 1:
        drop = merged - 1
        for k in range(i + 1, m - drop):
            cover_lo[k] = cover_lo[k + drop]
            cover_hi[k] = cover_hi[k + drop]
        m -= drop
    cover_lo[i] = lo
    cover_hi[i] = hi
    n_sec = shadow.shape[0]
    width = 2.0 * math.pi / n_sec
    # -pi and pi are one direction: a piece reaching the seam closes the sector beside it.
    k0 = 0 if lo <= -math.pi else max(math.ceil((lo + _SHADOW_MARGIN_RAD + math.pi) / width), 0)
    k_top = n_sec if hi >= math.pi else math.floor((hi - _SHADOW_MARGIN_RAD + math.pi) / width)
    k1 = min(k_top - 1, n_sec - 1)
    shut = 0
    for k in range(k0, k1 + 1):
        if not shadow[k]:
            shadow[k] = True
            if taut[k]:
                shut += 1
    return m, shut


@njit(cache=True)
def _ring_square(ring: int, i: int) -> tuple[int, int]:
    """Lower-left offset of the i-th of the 8 ring - 4 squares between the boxes of rings
    ring - 1 and ring."""
    if i < 2 * ring:
        return -ring + i, -ring
    if i < 4 * ring:
        return -ring + (i - 2 * ring), ring - 1
    if i < 6 * ring - 2:
        return -ring, -ring + 1 + (i - 4 * ring)
    return ring - 1, -ring + 1 + (i - 6 * ring + 2)


@njit(cache=True)
def _scan(
    mask: np.ndarray,
    px: float,
    py: float,
    origin: int,
    taut_row: np.ndarray,
    uxy: np.ndarray,
    vert: np.ndarray,
    q_sign: np.ndarray,
    node_at: np.ndarray,
    bucket_start: np.ndarray,
    bucket_items: np.ndarray,
    bucket_cells: int,
    radius: int,
    shadow: np.ndarray,
    cover_lo: np.ndarray,
    cover_hi: np.ndarray,
    out: np.ndarray,
    eps: float,
    cell_out: np.ndarray,
    info: np.ndarray,
) -> int:
    """The taut neighbours of point (px, py) (cell units) into ``out``; returns how many.

    With a ``cell_out`` of more than one slot it also lists the free cells of the rings from
    which some point could see this corner (flat ids, ``info[0]`` of them: a cell is left out
    only when every direction into it is hidden or not taut), and ``info[1]`` says whether
    directions stayed open past the rings (then the cells beyond are not listed).

    ``origin`` is the point's corner id (its tangency counts, ``taut_row`` its taut sectors) or
    -1 for a start or target (every direction counts). Rings of vertices and squares grow around
    the vertex c nearest the point: after the squares of ring k are recorded, a direction they
    hide is blocked before the ray leaves the box of ring k, so no vertex of a farther ring in it
    is visible.
    """
    nx, ny = mask.shape
    nvx, nvy = node_at.shape
    n_sec = shadow.shape[0]
    width = 2.0 * math.pi / n_sec
    cx = int(np.rint(px))
    cy = int(np.rint(py))
    open_taut = 0
    for k in range(n_sec):
        shadow[k] = False
        if taut_row[k]:
            open_taut += 1
    record = cell_out.shape[0] > 1
    info[0] = 0
    info[1] = 0
    # Counters read from an array: a literal 0 passed on would make numba compile a callee
    # once more for that literal.
    m = info[1]  # hidden intervals in cover_lo / cover_hi
    q_origin = 0
    ox = px
    oy = py
    if origin >= 0:
        q_origin = q_sign[origin]
        ox = vert[origin, 0]
        oy = vert[origin, 1]
    count = 0
    reach = max(max(cx, nvx - 1 - cx), max(cy, nvy - 1 - cy))
    all_hidden = False
    ring = info[1]
    while ring <= reach and ring <= radius:
        # The vertices of this ring, before its squares hide anything.
        n_vertices = 1 if ring == 0 else 8 * ring
        for i in range(n_vertices):
            if ring == 0:
                dx, dy = 0, 0
            elif i < 2 * ring + 1:
                dx, dy = -ring + i, -ring
            elif i < 4 * ring + 2:
                dx, dy = -ring + (i - 2 * ring - 1), ring
            elif i < 6 * ring + 1:
                dx, dy = -ring, -ring + 1 + (i - 4 * ring - 2)
            else:
                dx, dy = ring, -ring + 1 + (i - 6 * ring - 1)
            vx = cx + dx
            vy = cy + dy
            if vx < 0 or vy < 0 or vx >= nvx or vy >= nvy:
                continue
            w = node_at[vx, vy]
            if w < 0 or w == origin:
                continue
            if _consider(
                mask, px, py, ox, oy, q_origin, w, uxy, vert, q_sign, shadow, cover_lo,
                cover_hi, m, width, eps,
            ):  # fmt: skip
                out[count] = w
                count += 1
        if ring > 0 and record:
            # The ring's free cells some point of which may see the corner, judged before the
            # ring's own squares hide anything (every point of them lies outside the box of
            # ring - 1). The four cells round the corner are all kept: a point that close may
            # see the corner in a direction the taut margin does not cover.
            for i in range(8 * ring - 4):
                sx, sy = _ring_square(ring, i)
                qx = cx + sx
                qy = cy + sy
                if qx < 0 or qy < 0 or qx >= nx or qy >= ny or mask[qx, qy]:
                    continue
                if ring == 1 or not _box_hidden(
                    shadow, taut_row, cover_lo, cover_hi, m, px, py, float(qx), float(qy), 1.0
                ):
                    cell_out[info[0]] = qx * ny + qy
                    info[0] += 1
        if ring > 0:
            # The squares between the boxes of rings ring - 1 and ring (lower-left offsets).
            for i in range(8 * ring - 4):
                sx, sy = _ring_square(ring, i)
                qx = cx + sx
                qy = cy + sy
                # The layer of squares just off the map hides the directions out of it (a segment
                # between two points of the map never enters one); every ray out of the map
                # crosses that layer first, so the squares beyond it would hide nothing more.
                inside = qx >= 0 and qy >= 0 and qx < nx and qy < ny
                if inside:
                    if not mask[qx, qy]:
                        continue
                elif qx < -1 or qy < -1 or qx > nx or qy > ny:
                    continue
                if qx <= px <= qx + 1 and qy <= py <= qy + 1:
                    continue  # an off-map square the point lies on: no direction to hide
                a0 = _direction(qx - px, qy - py)
                a1 = _direction(qx + 1 - px, qy - py)
                a2 = _direction(qx - px, qy + 1 - py)
                a3 = _direction(qx + 1 - px, qy + 1 - py)
                wraps, lo, hi = square_span(a0, a1, a2, a3)
                if wraps:  # seen across the -x direction: [lo, pi] and [-pi, hi]
                    m, shut = _hide(shadow, taut_row, cover_lo, cover_hi, m, lo, math.pi)
                    open_taut -= shut
                    m, shut = _hide(shadow, taut_row, cover_lo, cover_hi, m, -math.pi, hi)
                    open_taut -= shut
                else:
                    m, shut = _hide(shadow, taut_row, cover_lo, cover_hi, m, lo, hi)
                    open_taut -= shut
            if open_taut <= 0:
                all_hidden = True
                break
        ring += 1
    if all_hidden or reach <= radius:
        return count
    info[1] = 1
    # Beyond the rings: the corners of the blocks that reach into a direction still open.
    n_bx = (nvx + bucket_cells - 1) // bucket_cells
    n_by = (nvy + bucket_cells - 1) // bucket_cells
    for bx in range(n_bx):
        for by in range(n_by):
            b = bx * n_by + by
            if bucket_start[b + 1] == bucket_start[b]:
                continue
            # One cell of margin: bend points sit off their vertices.
            if _box_hidden(
                shadow,
                taut_row,
                cover_lo,
                cover_hi,
                m,
                px,
                py,
                float(bx * bucket_cells - 1),
                float(by * bucket_cells - 1),
                float(bucket_cells + 2),
            ):
                continue
            for it in range(bucket_start[b], bucket_start[b + 1]):
                w = bucket_items[it]
                if w == origin:
                    continue
                if max(abs(int(vert[w, 0]) - cx), abs(int(vert[w, 1]) - cy)) <= radius:
                    continue  # met in the rings
                if _consider(
                    mask, px, py, ox, oy, q_origin, w, uxy, vert, q_sign, shadow, cover_lo,
                    cover_hi, m, width, eps,
                ):  # fmt: skip
                    out[count] = w
                    count += 1
    return count


@njit(cache=True)
def _build_edges(
    mask: np.ndarray,
    uxy: np.ndarray,
    vert: np.ndarray,
    q_sign: np.ndarray,
    kind: np.ndarray,
    taut_table: np.ndarray,
    node_at: np.ndarray,
    bucket_start: np.ndarray,
    bucket_items: np.ndarray,
    bucket_cells: int,
    radius: int,
    max_edges: int,
    max_cell_entries: int,
    eps: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, bool]:
    """Every corner's taut neighbours in CSR form, the corners each free cell may see (CSR by
    flat cell id) and the corners still open past the rings; False past a budget."""
    n = uxy.shape[0]
    nx, ny = mask.shape
    n_sec = taut_table.shape[1]
    offsets = np.zeros(n + 1, dtype=np.int64)
    targets = np.empty(max(16, min(max_edges, 8 * n)), dtype=np.int32)
    out = np.empty(max(n, 1), dtype=np.int64)
    shadow = np.zeros(n_sec, dtype=np.bool_)
    cover_lo = np.empty(COVER_CAPACITY)
    cover_hi = np.empty(COVER_CAPACITY)
    cell_out = np.empty(max(2, 4 * radius * radius), dtype=np.int64)
    info = np.zeros(2, dtype=np.int64)
    pair_cell = np.empty(max(16, min(max_cell_entries, 32 * n)), dtype=np.int64)
    pair_corner = np.empty(len(pair_cell), dtype=np.int32)
    n_pairs = 0
    far = np.empty(max(n, 1), dtype=np.int64)
    n_far = 0
    failed = (offsets, targets[:0].copy(), offsets[:1].copy(), targets[:0].copy(), far[:0], False)
    for u in range(n):
        c = _scan(
            mask,
            uxy[u, 0],
            uxy[u, 1],
            u,
            taut_table[kind[u]],
            uxy,
            vert,
            q_sign,
            node_at,
            bucket_start,
            bucket_items,
            bucket_cells,
            radius,
            shadow,
            cover_lo,
            cover_hi,
            out,
            eps,
            cell_out,
            info,
        )
        end = offsets[u] + c
        if end > max_edges:
            return failed
        if end > len(targets):
            grown = np.empty(min(max_edges, max(2 * len(targets), end)), dtype=np.int32)
            grown[: offsets[u]] = targets[: offsets[u]]
            targets = grown
        for i in range(c):
            targets[offsets[u] + i] = out[i]
        offsets[u + 1] = end
        if info[1]:
            far[n_far] = u  # every query start checks it: its cells are not all listed
            n_far += 1
            continue
        cells = info[0]
        if n_pairs + cells > max_cell_entries:
            return failed
        if n_pairs + cells > len(pair_cell):
            size = min(max_cell_entries, max(2 * len(pair_cell), n_pairs + cells))
            grown_cell = np.empty(size, dtype=np.int64)
            grown_corner = np.empty(size, dtype=np.int32)
            grown_cell[:n_pairs] = pair_cell[:n_pairs]
            grown_corner[:n_pairs] = pair_corner[:n_pairs]
            pair_cell = grown_cell
            pair_corner = grown_corner
        for i in range(cells):
            pair_cell[n_pairs] = cell_out[i]
            pair_corner[n_pairs] = u
            n_pairs += 1
    # The pairs by cell (a counting sort).
    cell_offsets = np.zeros(nx * ny + 1, dtype=np.int64)
    for i in range(n_pairs):
        cell_offsets[pair_cell[i] + 1] += 1
    for k in range(nx * ny):
        cell_offsets[k + 1] += cell_offsets[k]
    fill = cell_offsets[:-1].copy()
    cell_items = np.empty(n_pairs, dtype=np.int32)
    for i in range(n_pairs):
        cell_items[fill[pair_cell[i]]] = pair_corner[i]
        fill[pair_cell[i]] += 1
    return offsets, targets[: offsets[n]].copy(), cell_offsets, cell_items, far[:n_far].copy(), True


@njit(cache=True)
def _push(
    keys: np.ndarray, ids: np.ndarray, size: int, key: float, node: int
) -> tuple[np.ndarray, np.ndarray, int]:
    """One heap push, growing the heap when full (one call site of the inlined heap code keeps
    numba's compile time down)."""
    keys, ids = _grow(keys, ids, size)
    return keys, ids, _heap_push(keys, ids, size, key, node)


@njit(cache=True)
def _hidden_run(shadow: np.ndarray, taut: np.ndarray, lo: float, hi: float) -> bool:
    """True when no sector of [lo, hi] (one further each side) is both taut and open."""
    return _sectors_hidden(shadow, taut, lo, hi, 2.0 * math.pi / len(shadow))


@njit(cache=True)
def _graph_query(
    mask: np.ndarray,
    sx: float,
    sy: float,
    tx: float,
    ty: float,
    uxy: np.ndarray,
    vert: np.ndarray,
    q_sign: np.ndarray,
    node_at: np.ndarray,
    offsets: np.ndarray,
    targets: np.ndarray,
    bucket_start: np.ndarray,
    bucket_items: np.ndarray,
    bucket_cells: int,
    radius: int,
    n_sec: int,
    cell_offsets: np.ndarray,
    cell_items: np.ndarray,
    far: np.ndarray,
    use_cells: bool,
    eps: float,
    tol: float,
) -> tuple[np.ndarray, int]:
    """The shortest path from s to t (cell units) as node ids (``START_NODE``, corners,
    ``TARGET_NODE``) and the A*'s expansions; no ids when t cannot be reached.

    The start's taut neighbours are the corners its cell's list and the far list hold that
    pass the tangency and sight tests (``use_cells``), or else those one scan finds; each
    expanded corner checks its own sight line to the target (h is that leg's length).
    """
    n = uxy.shape[0]
    if segment_free_cells(mask, sx, sy, tx, ty, eps):
        direct = np.empty(2, dtype=np.int64)
        direct[0] = -1
        direct[1] = -2
        return direct, 0
    every = np.ones(n_sec, dtype=np.bool_)
    shadow = np.zeros(n_sec, dtype=np.bool_)
    cover_lo = np.empty(COVER_CAPACITY)
    cover_hi = np.empty(COVER_CAPACITY)
    out = np.empty(max(n, 1), dtype=np.int64)
    none = np.empty(0, dtype=np.int64)
    # A* over corners 0 .. n - 1 and the target n; parent -1 is the start.
    g = np.full(n + 1, np.inf)
    h = np.full(n + 1, -1.0)
    h[n] = 0.0
    parent = np.full(n + 1, -1, dtype=np.int64)
    closed = np.zeros(n + 1, dtype=np.bool_)
    keys = np.empty(256)
    ids = np.empty(256, dtype=np.int64)
    counters = np.zeros(1, dtype=np.int64)  # a plain int64 (see _scan), not a literal
    size = counters[0]
    c = 0
    if use_cells:
        nx, ny = mask.shape
        cell = min(max(math.floor(sx), 0), nx - 1) * ny + min(max(math.floor(sy), 0), ny - 1)
        first = cell_offsets[cell]
        listed = cell_offsets[cell + 1] - first
        for i in range(listed + len(far)):
            w = cell_items[first + i] if i < listed else far[i - listed]
            ddx = vert[w, 0] - sx
            ddy = vert[w, 1] - sy
            if q_sign[w] * ddx * ddy > 0:
                continue
            if segment_free_cells(mask, sx, sy, uxy[w, 0], uxy[w, 1], eps):
                out[c] = w
                c += 1
    else:
        no_cells = np.empty(1, dtype=np.int64)
        c = _scan(
            mask, sx, sy, counters[0] - 1, every, uxy, vert, q_sign, node_at, bucket_start,
            bucket_items, bucket_cells, radius, shadow, cover_lo, cover_hi, out, eps, no_cells,
            np.zeros(2, dtype=np.int64),
        )  # fmt: skip
    for i in range(c):
        w = out[i]
        g[w] = math.hypot(uxy[w, 0] - sx, uxy[w, 1] - sy)
        h[w] = math.hypot(uxy[w, 0] - tx, uxy[w, 1] - ty)
        keys, ids, size = _push(keys, ids, size, g[w] + h[w], w)
    expansions = 0
    while size > 0:
        u = ids[0]
        size = _heap_pop(keys, ids, size)
        if closed[u]:
            continue
        closed[u] = True
        expansions += 1
        if u == n:
            break
        gu = g[u]
        # The last leg is looked for at each expanded corner, not by a scan around the
        # target: every corner the A* expands before the target pops is checked, which is all
        # an exact answer needs, and far fewer than the target sees.
        ddx = vert[u, 0] - tx
        ddy = vert[u, 1] - ty
        last = gu + h[u]
        if (
            q_sign[u] * ddx * ddy <= 0
            and last < g[n] - tol
            and segment_free_cells(mask, uxy[u, 0], uxy[u, 1], tx, ty, eps)
        ):
            g[n] = last
            parent[n] = u
            keys, ids, size = _push(keys, ids, size, last, n)
        for e in range(offsets[u], offsets[u + 1]):
            w = targets[e] + size * 0  # int64, as every other corner id (one compile)
            if closed[w]:
                continue
            new_g = gu + math.hypot(uxy[w, 0] - uxy[u, 0], uxy[w, 1] - uxy[u, 1])
            if new_g < g[w] - tol:
                if h[w] < 0.0:
                    h[w] = math.hypot(uxy[w, 0] - tx, uxy[w, 1] - ty)
                g[w] = new_g
                parent[w] = u
                keys, ids, size = _push(keys, ids, size, new_g + h[w], w)
    if not closed[n]:
        return none, expansions
    # The chain back from the target, then the vertices it runs straight through dropped.
    length = 1
    v = parent[n]
    while v >= 0:
        length += 1
        v = parent[v]
    chain = np.empty(length + 1, dtype=np.int64)
    chain[length] = -2
    v = parent[n]
    i = length - 1
    while v >= 0:
        chain[i] = v
        i -= 1
        v = parent[v]
    chain[0] = -1
    px = np.empty(length + 1)
    py = np.empty(length + 1)
    for j in range(length + 1):
        if chain[j] == -1:
            px[j], py[j] = sx, sy
        elif chain[j] == -2:
            px[j], py[j] = tx, ty
        else:
            px[j], py[j] = uxy[chain[j], 0], uxy[chain[j], 1]
    keep = np.ones(length + 1, dtype=np.bool_)
    prev = 0
    for j in range(1, length):
        via = math.hypot(px[j] - px[prev], py[j] - py[prev]) + math.hypot(
            px[j + 1] - px[j], py[j + 1] - py[j]
        )
        if math.hypot(px[j + 1] - px[prev], py[j + 1] - py[prev]) <= via + tol and (
            segment_free_cells(mask, px[prev], py[prev], px[j + 1], py[j + 1], eps)
        ):
            keep[j] = False
        else:
            prev = j
    return chain[keep], expansions


def _blocks(vertex_cells: IntArray, shape: tuple[int, int]) -> tuple[IntArray, IntArray]:
    """The corners grouped by block of ``EXACT_BLOCK_CELLS`` vertices (ids from 0)."""
    size = EXACT_BLOCK_CELLS
    n_bx = (shape[0] + 1 + size - 1) // size
    n_by = (shape[1] + 1 + size - 1) // size
    block = (vertex_cells[:, 0] // size) * n_by + vertex_cells[:, 1] // size
    order = np.argsort(block, kind="stable")
    counts = np.bincount(block, minlength=n_bx * n_by)
    start = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    return start, order.astype(np.int64)


def taut_sector_table(n_sectors: int, eps_cells: float) -> BoolArray:
    """(4, S) taut sectors per corner type in :func:`_direction` units: the compiled A*'s table
    (quadrant edges fall on the same values in both measures) with its margin for bend points
    off their vertices doubled, as the measure's slope is at most pi / 2 against the angle's."""
    return _taut_sector_table(n_sectors, 2.0 * eps_cells)


def build_corner_graph(
    blocked: BoolArray,
    grid: GridSpec,
    max_corners: int = CORNER_GRAPH_MAX_CORNERS,
    max_edges: int = CORNER_GRAPH_MAX_EDGES,
    max_cell_entries: int = CORNER_GRAPH_MAX_CELL_ENTRIES,
) -> CornerGraph | None:
    """The graph of one map, or None past the cell, corner, edge or cell-list budget."""
    started = time.perf_counter()
    mask = np.ascontiguousarray(blocked, dtype=np.bool_)
    if mask.size > CORNER_GRAPH_MAX_CELLS:
        return None
    index = map_corners(mask, grid)
    corners = index.corners
    n = len(corners.vertex_cells)
    if n > max_corners:
        return None
    res = grid.resolution_m
    origin = np.asarray(grid.origin_m, dtype=np.float64)
    eps_cells = EXACT_CORNER_OFFSET_M / res
    uxy = np.ascontiguousarray((corners.bend_m - origin) / res, dtype=np.float64).reshape(-1, 2)
    vert = np.ascontiguousarray(corners.vertex_cells, dtype=np.float64).reshape(-1, 2)
    towards = corners.towards.reshape(-1, 2)
    q_sign = np.ascontiguousarray(towards[:, 0] * towards[:, 1], dtype=np.int64)
    kind = np.ascontiguousarray(2 * (towards[:, 0] > 0) + (towards[:, 1] > 0), dtype=np.int64)
    bucket_start, bucket_items = _blocks(corners.vertex_cells.reshape(-1, 2), grid.shape)
    node_at = np.ascontiguousarray(index.node_at, dtype=np.int64)
    offsets, targets, cell_offsets, cell_items, far, fits = _build_edges(
        mask,
        uxy,
        vert,
        q_sign,
        kind,
        taut_sector_table(CORNER_GRAPH_SECTORS, eps_cells),
        node_at,
        bucket_start,
        bucket_items,
        EXACT_BLOCK_CELLS,
        CORNER_GRAPH_RING_RADIUS_CELLS,
        int(max_edges),
        int(max_cell_entries),
        GEOMETRY_EPS_CELLS,
    )
    if not fits:
        return None
    labels, _ = ndimage.label(~mask)
    return CornerGraph(
        corners,
        uxy,
        vert,
        q_sign,
        node_at,
        offsets,
        targets,
        bucket_start,
        bucket_items,
        cell_offsets,
        cell_items,
        far,
        np.asarray(labels, dtype=np.int32),
        time.perf_counter() - started,
    )


_GRAPH_CACHE: OrderedDict[tuple[object, ...], CornerGraph | int | None] = OrderedDict()
"""Per map: its graph, None when over budget, or how many queries it has had without one."""


def corner_graph(
    blocked: BoolArray, grid: GridSpec, *, eager: bool = False
) -> tuple[CornerGraph | None, float]:
    """The map's graph from a cache keyed by the grid and a hash of the mask (so a changed map or
    inflation never meets a stale graph), and what this call spent building it (0 when reused).

    Maps of up to ``CORNER_GRAPH_EAGER_CORNERS`` corners and ``CORNER_GRAPH_EAGER_CELLS`` cells
    get theirs at the first query (well under a second); larger ones only at their
    ``CORNER_GRAPH_LAZY_QUERIES``-th, so a single query on a big map never pays preprocessing
    that only many queries win back. A map over
    budget is remembered as None, so its queries do not try again. ``eager`` builds at once (for
    callers that know many legs follow). The ``EXACT_MAP_CACHE_SIZE`` most recently used maps
    are kept.
    """
    mask = np.ascontiguousarray(blocked, dtype=np.bool_)
    if mask.size > CORNER_GRAPH_MAX_CELLS:
        return None, 0.0
    digest = hashlib.blake2b(np.packbits(mask).tobytes(), digest_size=16).digest()
    key = (mask.shape, float(grid.resolution_m), tuple(map(float, grid.origin_m)), digest)
    entry = _GRAPH_CACHE.get(key, 0)
    if key in _GRAPH_CACHE:
        _GRAPH_CACHE.move_to_end(key)
    if entry is None or isinstance(entry, CornerGraph):
        return entry, 0.0
    seen = entry + 1
    if not eager and seen < CORNER_GRAPH_LAZY_QUERIES:
        corners = len(map_corners(mask, grid).corners.vertex_cells)
        if corners > CORNER_GRAPH_EAGER_CORNERS or mask.size > CORNER_GRAPH_EAGER_CELLS:
            _remember(key, seen)
            return None, 0.0
    started = time.perf_counter()
    graph = build_corner_graph(mask, grid)
    _remember(key, graph)
    return graph, time.perf_counter() - started


def _remember(key: tuple[object, ...], entry: CornerGraph | int | None) -> None:
    _GRAPH_CACHE[key] = entry
    _GRAPH_CACHE.move_to_end(key)
    while len(_GRAPH_CACHE) > EXACT_MAP_CACHE_SIZE:
        _GRAPH_CACHE.popitem(last=False)


def stop_cell(grid: GridSpec, point_m: tuple[float, float]) -> tuple[int, int]:
    """The cell holding a point of the map (the map's far edge belongs to its last cell)."""
    res = grid.resolution_m
    ix = math.floor((float(point_m[0]) - grid.origin_m[0]) / res)
    iy = math.floor((float(point_m[1]) - grid.origin_m[1]) / res)
    return min(max(ix, 0), grid.shape[0] - 1), min(max(iy, 0), grid.shape[1] - 1)


def same_component(
    graph: CornerGraph, grid: GridSpec, a_m: tuple[float, float], b_m: tuple[float, float]
) -> bool:
    """True when a free path joins the two (usable) points: their cells share a component."""
    ax, ay = stop_cell(grid, a_m)
    bx, by = stop_cell(grid, b_m)
    return bool(graph.labels[ax, ay] == graph.labels[bx, by])


@dataclass(frozen=True)
class GraphPath:
    """A shortest path (start and target as given) and the A*'s expansions."""

    points_m: FloatArray
    expansions: int


def graph_path(
    graph: CornerGraph,
    blocked: BoolArray,
    grid: GridSpec,
    start_m: tuple[float, float],
    target_m: tuple[float, float],
) -> GraphPath | None:
    """The exact shortest path between two usable points, None when none joins them."""
    res = grid.resolution_m
    ox, oy = float(grid.origin_m[0]), float(grid.origin_m[1])
    # The vectorised check's arithmetic for cell units.
    sx, sy = (float(start_m[0]) - ox) / res, (float(start_m[1]) - oy) / res
    tx, ty = (float(target_m[0]) - ox) / res, (float(target_m[1]) - oy) / res
    chain, expansions = _graph_query(
        np.ascontiguousarray(blocked, dtype=np.bool_),
        sx,
        sy,
        tx,
        ty,
        graph.uxy,
        graph.vert,
        graph.q_sign,
        graph.node_at,
        graph.offsets,
        graph.targets,
        graph.bucket_start,
        graph.bucket_items,
        EXACT_BLOCK_CELLS,
        CORNER_GRAPH_RING_RADIUS_CELLS,
        CORNER_GRAPH_SECTORS,
        graph.cell_offsets,
        graph.cell_items,
        graph.far,
        len(graph.far) <= CORNER_GRAPH_MAX_FAR,
        GEOMETRY_EPS_CELLS,
        EXACT_TOL_M / res,
    )
    if len(chain) == 0:
        return None
    pts = np.empty((len(chain), 2), dtype=np.float64)
    inner = chain[1:-1]
    pts[0] = start_m
    pts[-1] = target_m
    pts[1:-1] = graph.corners.bend_m[inner]
    return GraphPath(pts, int(expansions))


@njit(cache=True)
def points_usable(mask: np.ndarray, ux: np.ndarray, uy: np.ndarray, eps: float) -> bool:
    """True when every point (cell units) lies strictly inside the map and touches no blocked
    square (the zero-length leg of the compiled sight test); a False sends the caller to the
    checks that name what is wrong."""
    nx, ny = mask.shape
    for i in range(len(ux)):
        if not (0.0 < ux[i] < nx and 0.0 < uy[i] < ny):
            return False
        if not segment_free_cells(mask, ux[i], uy[i], ux[i], uy[i], eps):
            return False
    return True
